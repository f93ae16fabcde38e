#!/usr/bin/env bash
# The figures of docs/localization.md, from the shipped recording data/uwb-planar:
#   docs/localization_error.svg  error over time of tag 0 on the second half of dynamic_mid
#                                (bias from the first half), single-epoch without and with the
#                                robust fix and tracked, clean and with 5 % seeded NLOS ranges;
#   docs/survey_anchors.svg      anchors surveyed from the ranges alone (no prior), rigidly
#                                aligned once to the hand-surveyed anchors, against those.
# usage: bash bench/localization_figures.sh [build/release/apps/dcoupling]   (needs gnuplot)
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
B=${1:-$root/build/release/apps/dcoupling}
D=$root/data/uwb-planar
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

$B calibrate --anchors $D/anchors.csv --ranges $D/dynamic_mid_ranges.csv --height 0.964 --epochs 0:645 \
  > "$work/bias.csv" 2>/dev/null
# t,err of tag 0, by the header's column names.
errors() {  # out args...
  local out=$1; shift
  $B locate --anchors $D/anchors.csv --ranges $D/dynamic_mid_ranges.csv --height 0.964 --epochs 645: \
    --bias "$work/bias.csv" -q "$@" |
    awk -F, 'NR == 1 { for (i = 1; i <= NF; ++i) c[$i] = i; next } $c["tag_id"] == "0" { print $c["t"], $c["err"] }' > "$out"
}
errors "$work/single.dat" --robust off
errors "$work/robust.dat"
errors "$work/track.dat" --track
errors "$work/single_nlos.dat" --robust off --inject-nlos 0.05
errors "$work/robust_nlos.dat" --inject-nlos 0.05
errors "$work/track_nlos.dat" --track --inject-nlos 0.05

gnuplot <<GP
set terminal svg size 900,620 dynamic font 'sans,11' background '#ffffff'
set output '$work/localization_error.svg'
set multiplot layout 2,1
set grid
set ylabel 'error (m)'
set key top right opaque box
set title 'Tag 0, second half of dynamic\_mid (bias from the first half), raw ranges'
plot [][0:0.6] '$work/single.dat' w l lw 1 lc rgb '#999999' t 'single-epoch, --robust off', \
     '$work/robust.dat' w l lw 1 lc rgb '#1f77b4' t 'single-epoch, robust', \
     '$work/track.dat' w l lw 2 lc rgb '#d62728' t '--track (EKF)'
set title 'The same with 5 % of the ranges made NLOS (+0.5 to 3 m, seeded)'
set xlabel 't (s)'
plot [][0:1.5] '$work/single_nlos.dat' w l lw 1 lc rgb '#999999' t 'single-epoch, --robust off', \
     '$work/robust_nlos.dat' w l lw 1 lc rgb '#1f77b4' t 'single-epoch, robust', \
     '$work/track_nlos.dat' w l lw 2 lc rgb '#d62728' t '--track (EKF)'
unset multiplot
GP

$B survey --ranges $D/dynamic_mid_ranges.csv --anchor-height 1.044 --tag-height 0.964 -q --out "$work/surveyed.csv"
/usr/bin/python3 - "$D/anchors.csv" "$work/surveyed.csv" "$work" <<'PY'
import csv, sys
import numpy as np
def load(path):
    with open(path) as f:
        rows = {r["anchor_id"]: (float(r["x"]), float(r["y"])) for r in csv.DictReader(f)}
    return rows
hand, surveyed = load(sys.argv[1]), load(sys.argv[2])
ids = sorted(hand, key=lambda k: int(k) if k.isdigit() else k)
P = np.array([surveyed[i] for i in ids]); Q = np.array([hand[i] for i in ids])
# One rigid alignment of the surveyed anchors onto the hand-surveyed ones. Ranges alone fix
# the anchors up to a rotation, a translation and a mirror image, so the best orthogonal map
# (proper or not, whichever fits) is the alignment.
pc, qc = P.mean(0), Q.mean(0)
U, _, Vt = np.linalg.svd((P - pc).T @ (Q - qc))
R = (U @ Vt).T
A = (P - pc) @ R.T + qc
print("alignment:", "with a mirror image" if np.linalg.det(R) < 0 else "a rotation")
with open(sys.argv[3] + "/anchors.dat", "w") as f:
    for i, a, q in zip(ids, A, Q):
        f.write(f"{q[0]} {q[1]} {a[0]} {a[1]} {i}\n")
d = np.linalg.norm(A - Q, axis=1)
print(f"surveyed vs hand-surveyed after one rigid alignment: RMS {np.sqrt((d**2).mean()):.3f} m, max {d.max():.3f} m")
PY
gnuplot <<GP
set terminal svg size 640,560 dynamic font 'sans,11' background '#ffffff'
set output '$work/survey_anchors.svg'
set title 'Anchors: surveyed from the ranges alone (no prior, aligned once) and hand-surveyed'
set size ratio -1
set grid
set xlabel 'x (m)'; set ylabel 'y (m)'
set key outside bottom center horizontal
set offsets 0.5, 0.5, 0.5, 0.5
plot '$work/anchors.dat' u 1:2 w p pt 6 ps 2 lw 2 lc rgb '#1f77b4' t 'hand-surveyed', \
     '' u 3:4 w p pt 2 ps 1.5 lw 2 lc rgb '#d62728' t 'surveyed (dcoupling survey)', \
     '' u 1:2:5 w labels offset 1.2,1.2 notitle
GP
# Both figures or neither: a failure above leaves docs/ as it was.
mv "$work/localization_error.svg" "$work/survey_anchors.svg" "$root/docs/"
echo "wrote docs/localization_error.svg docs/survey_anchors.svg"
