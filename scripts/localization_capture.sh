#!/bin/bash
# Captures what `locate`, `calibrate` and `survey` write (stdout, stderr, --summary JSON) on the
# shipped recordings and on small derived fixtures, and what the Python package returns for
# the same calls, so a refactor can be checked byte for byte:
#   bash scripts/localization_capture.sh BUILD_DIR OUT_DIR      # e.g. build/release /tmp/before
#   diff -r /tmp/before /tmp/after                              # must print nothing
# BUILD_DIR holds apps/dcoupling and python/ (the built package). Run from the source root.
set -u
B=$1/apps/dcoupling; PY=$1/python; O=$2; D=data/uwb-planar
mkdir -p "$O"; W=$(mktemp -d); trap 'rm -rf "$W"' EXIT
A=$D/anchors.csv; R=$D/dynamic_mid_ranges.csv; S=$D/static_0814_ranges.csv

cap() { # name args... : stdout, stderr, exit code, and the summary when --summary is given
  local name=$1; shift
  "$B" "$@" >"$O/$name.out" 2>"$O/$name.err"; echo "rc $?" >"$O/$name.rc"
  [ -f "$W/summary.json" ] && mv "$W/summary.json" "$O/$name.json"
  return 0
}
# Fixtures derived from the recordings: bad rows, a time jump, no truth, no epoch column.
head -400 $R >"$W/short.csv"
{ head -50 $R; echo "1.0,3,0,0,abc,0,0,0"; echo "1.1,3,99,0,3.0,0,0,0"; sed -n 51,300p $R; } >"$W/bad.csv"
cut -d, -f1-5 $R | head -3000 >"$W/notruth.csv"
cut -d, -f1,3- $R | head -3000 >"$W/noepoch.csv"

$B calibrate --anchors $A --ranges $R --height 0.964 --epochs 0:645 >"$W/bias.csv" 2>"$O/calibrate_half.err"
cp "$W/bias.csv" "$O/calibrate_half.out"
$B calibrate --anchors $A --ranges $R --height 0.964 --epochs 0:430 --pattern heading >"$W/pattern.csv" 2>"$O/calibrate_pattern.err"
cp "$W/pattern.csv" "$O/calibrate_pattern.out"
cap calibrate_pattern12 calibrate --anchors $A --ranges $R --height 0.964 --time 0:200 --pattern heading --pattern-harmonics 1,2 --pattern-min-speed 0.2
cap calibrate_dim2 calibrate --anchors $A --ranges $R --dimension 2 --epochs 100:
cap calibrate_static calibrate --anchors $A --ranges $S --height 0.964
cap calibrate_notruth calibrate --anchors $A --ranges "$W/notruth.csv" --height 0.964
cap calibrate_bad calibrate --anchors $A --ranges "$W/bad.csv" --height 0.964
cap calibrate_badskip calibrate --anchors $A --ranges "$W/bad.csv" --height 0.964 --skip-bad

L="locate --anchors $A --summary $W/summary.json"
cap raw $L --ranges $R --height 0.964
cap raw_off $L --ranges $R --height 0.964 --robust off
cap raw_thr $L --ranges $R --height 0.964 --robust-threshold 0.3 --range-sigma 0.1
cap refine $L --ranges $R --height 0.964 --epochs 645: --bias "$W/bias.csv" --refine
cap bias $L --ranges $R --height 0.964 --epochs 645: --bias "$W/bias.csv"
cap bias_off $L --ranges $R --height 0.964 --epochs 645: --bias "$W/bias.csv" --robust off
cap nlos $L --ranges $R --height 0.964 --epochs 645: --bias "$W/bias.csv" --inject-nlos 0.05
cap nlos_off $L --ranges $R --height 0.964 --epochs 645: --bias "$W/bias.csv" --inject-nlos 0.05 --robust off --nlos-seed 7 --nlos-extra 0.2:1
cap track $L --ranges $R --height 0.964 --epochs 645: --bias "$W/bias.csv" --track
cap track_raw $L --ranges $R --height 0.964 --track --process-noise 0.2 --gate 4
cap track_nlos $L --ranges $R --height 0.964 --epochs 645: --bias "$W/bias.csv" --track --inject-nlos 0.05
cap smooth $L --ranges $R --height 0.964 --epochs 645: --bias "$W/bias.csv" --smooth
cap smooth_rts $L --ranges $R --height 0.964 --epochs 645: --bias "$W/bias.csv" --smooth --smooth-covariance rts
cap pattern $L --ranges $R --height 0.964 --epochs 860: --bias "$W/pattern.csv" --track
cap pattern_off $L --ranges $R --height 0.964 --epochs 860: --bias "$W/pattern.csv" --track --pattern-below off --pattern-jacobian off --pattern-min-speed 0.3
cap pattern_single $L --ranges $R --height 0.964 --epochs 860: --bias "$W/pattern.csv"
cap dim2 $L --ranges $R --dimension 2 --time 10:60
cap dim3 $L --ranges $R --time 10:20
cap static $L --ranges $S --height 0.964 --bias "$W/bias.csv"
cap noepoch $L --ranges "$W/noepoch.csv" --height 0.964
cap notruth $L --ranges "$W/notruth.csv" --height 0.964 --track
cap bad $L --ranges "$W/bad.csv" --height 0.964
cap badskip $L --ranges "$W/bad.csv" --height 0.964 --skip-bad
cap badnlos $L --ranges "$W/short.csv" --height 0.964 --inject-nlos 2
cap weights_norefine $L --ranges "$W/short.csv" --height 0.964 --weights $A

V="survey --summary $W/summary.json"
cap survey_planar $V --ranges $R --anchor-height 1.044 --tag-height 0.964 --epochs 0:300
cap survey_prior $V --ranges $R --anchor-height 1.044 --tag-height 0.964 --prior $A --time 0:120 --loss cauchy
cap survey_3d $V --ranges "$W/short.csv" --dimension 3 --prior $A
cap survey_bad $V --ranges "$W/bad.csv" --anchor-height 1.044
cap survey_few $V --ranges "$W/short.csv" --anchor-height 1.044 --epochs 0:2

# The Python package on the same data: every returned column, printed exactly.
PYTHONPATH=$PY /usr/bin/python3 - "$A" "$R" "$W/bias.csv" "$W/pattern.csv" >"$O/python.txt" 2>&1 <<'PY'
import csv, sys, warnings
import numpy as np
import dcoupling
warnings.simplefilter("ignore")
def table(path):
    rows = list(csv.DictReader(open(path)))
    out = {}
    for key in rows[0]:
        vals = [r[key] for r in rows]
        try:
            out[key] = np.array([float(v) if v else np.nan for v in vals])
        except ValueError:
            out[key] = np.array(vals)
    return out
anchors, ranges, bias, pattern = (table(p) for p in sys.argv[1:5])
for key in ("epoch",):
    ranges[key] = ranges[key].astype(np.int64)
ranges["anchor_id"] = ranges["anchor_id"].astype(np.int64).astype(str)
ranges["tag_id"] = ranges["tag_id"].astype(np.int64).astype(str)
anchors["anchor_id"] = anchors["anchor_id"].astype(np.int64).astype(str)
for b in (bias, pattern):
    b["anchor_id"] = np.array([a[:-2] if a.endswith(".0") else a for a in b["anchor_id"].astype(str)])
    b["tag_id"] = np.array([a[:-2] if a.endswith(".0") else a for a in b["tag_id"].astype(str)])
def show(name, result):
    positions, summary = result[0], result[-1]
    print("==", name)
    for key, col in positions.items():
        print(key, col.dtype, np.asarray(col).tolist()[:4000:7])
    print(sorted(summary.items()))
calls = {
    "single": dict(height=0.964),
    "single_off": dict(height=0.964, robust=False, epochs="645:", bias=bias),
    "refine": dict(height=0.964, refine=True, epochs="645:", bias=bias),
    "track": dict(height=0.964, track=True, epochs="645:", bias=bias),
    "smooth_rts": dict(height=0.964, smooth=True, smooth_covariance="rts", epochs="645:", bias=bias),
    "pattern": dict(height=0.964, track=True, epochs="860:", bias=pattern, pattern_below="off"),
    "nlos": dict(height=0.964, inject_nlos=0.05, nlos_seed=3, nlos_extra=(0.2, 1.0), times="100:200"),
}
for name, kw in calls.items():
    show(name, dcoupling.locate(anchors, ranges, **kw))
for name, kw in {"cal": dict(height=0.964, epochs="0:645"),
                 "cal_pattern": dict(height=0.964, epochs="0:430", pattern="heading")}.items():
    show(name, dcoupling.calibrate(anchors, ranges, **kw))
small = {k: v[:6000] for k, v in ranges.items()}
a, path, summary = dcoupling.survey(small, anchor_height=1.044, tag_height=0.964)
print("== survey", {k: v.tolist() for k, v in a.items()}, {k: v.tolist()[::50] for k, v in path.items()},
      sorted(summary.items()))
for kw in (dict(height=0.964, refine=True, track=True), dict(height=0.964, inject_nlos=2.0),
           dict(height=0.964, smooth_covariance="x"), dict(dimension=4)):
    try:
        dcoupling.locate(anchors, small, **kw)
    except Exception as e:
        print("error", type(e).__name__, e)
PY
# The work folder's random name is no part of the outputs.
# Neither are the survey's timings.
sed -i -E -e "s|$W|WORK|g" -e 's/ in [0-9.e+-]+ s, / in T s, /' -e 's/"seconds": [0-9.e+-]+/"seconds": T/' "$O"/*
echo "captured into $O"
