#!/usr/bin/env bash
# Distributed sweep speed-up: `mpirun -np 1` against `mpirun -np 2` (one thread per rank), run
# in alternating pairs so a slow spell of the shared machine hits both sides of a pair, on
#   balanced:   every point converges and runs the whole duration (equal cost per point);
#   unbalanced: rotations 0..180: the converging half (|theta| < 90, the whole duration) comes
#               first in grid order and the diverging half (stops within a few steps, ~100x
#               cheaper) last, so fixed slices would leave one rank with nearly all the work.
# Also one run without mpirun (MPI never initialised) as the reference. Ranks are not bound to
# cores (--bind-to none): on a shared machine a bound rank is stuck on whichever core the other
# jobs crowd (the scheduler then rightly hands it little work). `sweep --rank-stats` makes rank 0
# print each rank's trials and CPU seconds: the split of the work, whatever the load. Writes
# bench/results/mpi_sweep.md (bench/report.py copies it into docs/performance.md).
#   bash bench/mpi_sweep.sh [PAIRS]     (default 3 pairs per grid)
# Environment: DCOUPLING_CLI (default build/release/apps/dcoupling), MPIEXEC (default mpirun).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cli=${DCOUPLING_CLI:-$root/build/release/apps/dcoupling}
mpiexec=${MPIEXEC:-mpirun}
pairs=${1:-3}
results=$root/bench/results
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
mkdir -p "$results"

cat > "$work/s.yaml" <<'EOF'
task: homing
anchors: [[-5, -5], [5, -5], [0, 5], [4, 4]]
controller: {gain: -5}
agents:
  - {start: [1, 1]}
noise: {model: uniform, magnitude: 0.3}
seed: 5
simulation: {dt: 0.01, duration: 200, converged_below: 1.0e-12, diverged_above: 1.0e4}
EOF

# Seconds of wall clock for one run (a 2-D grid: no figure is rendered, only trials count).
run() {  # run RANKS ROTATIONS TRIALS
  local start end
  start=$(date +%s.%N)
  if [ "$1" = 0 ]; then
    "$cli" sweep "$work/s.yaml" --rotations "$2" --perturbations 0:0:1 --trials "$3" --threads 1 --out "$work/out0" >/dev/null
  else
    "$mpiexec" --bind-to none --allow-run-as-root --oversubscribe -np "$1" "$cli" sweep \
      "$work/s.yaml" --rotations "$2" --perturbations 0:0:1 --trials "$3" --threads 1 --rank-stats --out "$work/out$1" \
      >/dev/null 2>"$work/stats$1"
  fi
  end=$(date +%s.%N)
  echo "$end - $start" | bc -l
}

load_before=$(cut -d' ' -f1-3 /proc/loadavg)
{
  echo "## Distributed sweep: MPI ranks (\`bench/mpi_sweep.sh\`)"
  echo
  echo "\`mpirun -np 1\` against \`mpirun -np 2\`, \`--threads 1\`, wall clock of the whole command (mpirun start-up"
  echo "included), $pairs alternating pairs per grid; speed-up per pair = time(1 rank) / time(2 ranks)."
  echo "$(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2- | sed 's/^ *//'), $(nproc) cores, shared with other"
  echo "builds: load average before $load_before."
  echo
  echo "| grid | points x trials | no mpirun | 1 rank (s) | 2 ranks (s) | speed-up per pair | median | last 2-rank run: trials, CPU s per rank |"
  echo "|---|---|---|---|---|---|---|---|"
} > "$work/report.md"

for grid in balanced unbalanced; do
  if [ "$grid" = balanced ]; then rotations=-60:60:2; trials=60; else rotations=0:180:2; trials=80; fi
  points=$(( $(echo "$rotations" | awk -F: '{print int(($2 - $1) / $3) + 1}') ))
  plain=$(run 0 "$rotations" "$trials")
  ones=() twos=() ratios=()
  for ((p = 0; p < pairs; ++p)); do
    one=$(run 1 "$rotations" "$trials")
    two=$(run 2 "$rotations" "$trials")
    cmp -s "$work/out1/roa.csv" "$work/out2/roa.csv" || { echo "roa.csv differs between 1 and 2 ranks" >&2; exit 1; }
    cmp -s "$work/out0/roa.csv" "$work/out1/roa.csv" || { echo "roa.csv differs from the plain run" >&2; exit 1; }
    ones+=("$(printf '%.2f' "$one")") twos+=("$(printf '%.2f' "$two")")
    ratios+=("$(printf '%.2f' "$(echo "$one / $two" | bc -l)")")
    echo "$grid pair $p: 1 rank ${ones[-1]} s, 2 ranks ${twos[-1]} s, speed-up ${ratios[-1]}" >&2
  done
  median=$(printf '%s\n' "${ratios[@]}" | sort -n | awk '{a[NR] = $1} END {print (NR % 2) ? a[(NR + 1) / 2] : (a[NR / 2] + a[NR / 2 + 1]) / 2}')
  split=$(sed -n 's/^rank \([0-9]*\) trials,cpu_seconds: \([0-9]*\) \([0-9.]*\)$/r\1: \2, \3/p' "$work/stats2" | awk '{printf "%s%s", sep, $0; sep = "; "}')
  echo "| $grid ($rotations) | $points x $trials | $(printf '%.2f' "$plain") s | ${ones[*]} | ${twos[*]} | ${ratios[*]} | **$median** | $split |" >> "$work/report.md"
done
{
  echo
  echo "Load average after: $(cut -d' ' -f1-3 /proc/loadavg). Target: speed-up >= 1.7 on both grids. Every run's roa.csv"
  echo "was compared byte for byte with the 1-rank and the no-mpirun runs."
} >> "$work/report.md"
cp "$work/report.md" "$results/mpi_sweep.md"
cat "$results/mpi_sweep.md"
