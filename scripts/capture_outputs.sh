#!/bin/bash
# Runs every verb of the program on the examples/ scenarios (and small derived inputs) with small
# settings, and keeps what each writes: stdout, stderr, exit code and the files of its output
# folder, so a refactor that must not change outputs can be checked byte for byte.
#   bash scripts/capture_outputs.sh BUILD_DIR OUT_DIR          # capture, e.g. build/release /tmp/before
#   bash scripts/capture_outputs.sh --compare BEFORE AFTER     # diff two captures; exit 1 on a difference
# Run from the source root. Paths in the captured text are written as $W (the work folder) and
# $B (the program), so two captures from different trees compare; nothing else is normalised
# but the elapsed seconds reproduce and survey report. The localization verbs' full matrix is
# scripts/localization_capture.sh; here each runs a few times.
set -u
if [ "${1:-}" = --compare ]; then
  diff -r "$2" "$3" >/dev/null && { echo "capture: identical ($(find "$2" -type f | wc -l) files)"; exit 0; }
  diff -r "$2" "$3" | head -60
  echo "capture: DIFFERENT"
  exit 1
fi
[ $# -eq 2 ] || { echo "usage: capture_outputs.sh BUILD_DIR OUT_DIR | --compare BEFORE AFTER" >&2; exit 2; }
B=$(cd "$1" && pwd)/apps/dcoupling
O=$2
rm -rf "$O"
mkdir -p "$O"
O=$(cd "$O" && pwd)
W=$(mktemp -d)
trap 'rm -rf "$W"' EXIT
D=data/uwb-planar
export OMP_NUM_THREADS=1
exec </dev/null # a verb reads standard input only where a capture gives it one

# Paths, and the elapsed times reproduce and survey report (its only output that changes between runs).
clean() {
  sed -e "s|$W|\$W|g" -e "s|$B|\$B|g" -e 's/"elapsed_seconds": [0-9.e+-]*/"elapsed_seconds": T/' \
    -e 's/(\([0-9.e+-]*\) s)/(T s)/g' -e 's/(seed \([0-9]*\), [0-9.e+-]* s)/(seed \1, T s)/' \
    -e 's/; [0-9.e+-]* s; report:/; T s; report:/' -e 's/"seconds": [0-9.e+-]*/"seconds": T/' \
    -e 's/) in [0-9.e+-]* s, /) in T s, /'
}
# cap NAME ARGS...: stdout, stderr and the exit code of `dcoupling ARGS...`
cap() {
  local name=$1
  shift
  "$B" "$@" >"$W/.out" 2>"$W/.err"
  echo "rc $?" >"$O/$name.rc"
  clean <"$W/.out" >"$O/$name.out"
  clean <"$W/.err" >"$O/$name.err"
}
# keep NAME FOLDER: the folder's files (not its .dcoupling bookkeeping), text normalised as above
keep() {
  local name=$1 dir=$2 f rel
  [ -d "$dir" ] || return 0
  (cd "$dir" && find . -path ./.dcoupling -prune -o -type f -print | LC_ALL=C sort) | while read -r rel; do
    f=$dir/${rel#./}
    mkdir -p "$(dirname "$O/$name/${rel#./}")"
    if grep -Iq . "$f" 2>/dev/null || [ ! -s "$f" ]; then clean <"$f" >"$O/$name/${rel#./}"; else cp "$f" "$O/$name/${rel#./}"; fi
  done
}

# Help: the top level, and each verb's.
cap help --help
for v in $("$B" --help | sed -n '/^Subcommands:/,/^$/s/^  \([a-z][a-z0-9-]*\) .*/\1/p'); do cap "help_$v" "$v" --help; done
cap version --version
cap unknown_verb nosuchverb

# new: every template, and a file written with --out.
for t in homing formation; do
  cap "new_$t" new "$t"
  cap "new_${t}_3d" new "$t" --dimension 3
done
cap new_gradient new formation --law gradient
cap new_keys new --keys formation
cap new_out new homing --out "$W/new.yaml"
clean <"$W/new.yaml" >"$O/new_out.yaml"

# check and run on every example (short runs: the examples are a few thousand steps at most).
for s in examples/*.yaml; do
  n=$(basename "$s" .yaml)
  cap "check_$n" check "$s"
  cap "checkjson_$n" check --json "$s"
  cap "run_$n" run "$s" --out "$W/run_$n" --figures none
  keep "run_$n" "$W/run_$n"
  cap "export_$n" export "$s"
  cap "exportf_$n" export "$s" --precision float
done
cap run_figures run examples/homing.yaml --out "$W/run_fig" --figures svg
keep run_figures "$W/run_fig"
cap run_stdin run - --out "$W/run_stdin" --figures none <examples/formation.yaml
cap check_bad check - <<<"task: homing
anchors: 3
"
cap check_missing check "$W/none.yaml"
cap checkjson_bad check --json "$W/none.yaml"

# sweep: rotations, perturbations, a --vary axis; a formation sweep.
cap sweep_rot sweep examples/homing.yaml --rotations -180:180:90 --trials 2 --threads 1 --out "$W/sweep_rot" --figures none
keep sweep_rot "$W/sweep_rot"
cap sweep_vary sweep examples/homing.yaml --vary controller.gain=-6:-2:2 --trials 2 --threads 2 --out "$W/sweep_vary" --figures svg
keep sweep_vary "$W/sweep_vary"
cap sweep_formation sweep examples/formation.yaml --perturbations 1:5:4 --trials 2 --threads 1 --out "$W/sweep_f" --figures none
keep sweep_formation "$W/sweep_f"
cap sweep_ckpt sweep examples/homing.yaml --rotations 0:90:90 --trials 2 --threads 1 --out "$W/sweep_c" --figures none --checkpoint "$W/ckpt.txt"
keep sweep_ckpt "$W/sweep_c"
clean <"$W/ckpt.txt" >"$O/sweep_ckpt.checkpoint"

# view: a run, a sweep.
cap view_run view "$W/run_homing" --out "$W/view_run.html"
clean <"$W/view_run.html" >"$O/view_run.html"
cap view_sweep view "$W/sweep_rot" --out "$W/view_sweep.html"
clean <"$W/view_sweep.html" >"$O/view_sweep.html"

# locate, calibrate, survey on the shipped recording (short slices).
A=$D/anchors.csv
R=$D/dynamic_mid_ranges.csv
head -600 "$R" >"$W/short.csv"
cap calibrate calibrate --anchors "$A" --ranges "$W/short.csv" --height 0.964
cap locate locate --anchors "$A" --ranges "$W/short.csv" --height 0.964 --summary "$W/loc.json"
clean <"$W/loc.json" >"$O/locate.json"
cap locate_track locate --anchors "$A" --ranges "$W/short.csv" --height 0.964 --track --smooth
cap survey survey --ranges "$W/short.csv" --anchor-height 1.044 --tag-height 0.964 --summary "$W/survey.json"
clean <"$W/survey.json" >"$O/survey.json"

# reproduce --quick, data only (the slowest capture: about a minute).
if [ "${CAPTURE_REPRODUCE:-1}" = 1 ]; then
  cap reproduce reproduce --quick --threads 2 --figures none --out "$W/reproduce"
  keep reproduce "$W/reproduce"
fi
echo "capture: $(find "$O" -type f | wc -l) files in $O"
