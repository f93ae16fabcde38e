"""Anchors from ranges alone, then a tracked tag: the UWB recording in data/uwb-planar
surveyed as `dcoupling survey` does (no anchor positions given, a rough prior only fixes the
frame), and the tag tracked (EKF) and smoothed (RTS) with the surveyed anchors, as
`dcoupling locate --track/--smooth` does, against the hand-surveyed anchors.

    PYTHONPATH=build/release/python /usr/bin/python3 examples/python/survey_track.py [OUT.png]
"""
import csv
import pathlib
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

import dcoupling

DATA = pathlib.Path(__file__).resolve().parents[2] / "data" / "uwb-planar"
out = sys.argv[1] if len(sys.argv) > 1 else "survey_track.png"


def columns(path):
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    text = ("anchor_id", "tag_id")
    return {k: np.array([r[k] if k in text else (int(r[k]) if k == "epoch" else float(r[k] or "nan")) for r in rows])
            for k in rows[0]}


hand = columns(DATA / "anchors.csv")
ranges = columns(DATA / "dynamic_mid_ranges.csv")
window = "0:400"
# The hand-surveyed anchors only as a prior: they seed the solve and give the output frame.
surveyed, path, stats = dcoupling.survey(ranges, anchor_height=1.044, tag_height=0.964, prior=hand, epochs=window)
print(f"survey: {stats['anchors']} anchors, {stats['positions']} tag positions, residual RMS "
      f"{stats['residual_rms']:.3f} m (inliers {stats['residual_rms_inliers']:.3f} m), "
      f"{stats['ranges_rejected']} ranges rejected; {stats['prior_rmsd']:.3f} m from the hand survey")

tracks = {}
for name, anchors in (("hand-surveyed anchors", hand), ("surveyed anchors", surveyed)):
    for mode in ("track", "smooth"):
        positions, summary = dcoupling.locate(anchors, ranges, height=0.964, epochs=window, smooth=mode == "smooth",
                                              track=True)
        tracks[name, mode] = positions
        print(f"{mode:6s} with {name}: RMSE {summary['error']['rmse']:.4f} m over {len(positions['x'])} fixes")

fig, (ax, bx) = plt.subplots(1, 2, figsize=(11, 4.5))
tag = tracks["surveyed anchors", "smooth"]["tag_id"] == "0"
truth = (ranges["tag_id"] == "0") & (ranges["epoch"] < 400)
ax.plot(ranges["gt_x"][truth], ranges["gt_y"][truth], ",", color="0.6", label="ground truth (tag 0)")
ax.plot(tracks["surveyed anchors", "smooth"]["x"][tag], tracks["surveyed anchors", "smooth"]["y"][tag], lw=1,
        label="smoothed, surveyed anchors")
ax.plot(hand["x"], hand["y"], "ks", mfc="none", label="anchors (hand)")
ax.plot(surveyed["x"], surveyed["y"], "r+", ms=10, label="anchors (surveyed)")
ax.set(xlabel="x (m)", ylabel="y (m)", aspect="equal")
ax.legend(fontsize=8)
for (name, mode), positions in tracks.items():
    one = positions["tag_id"] == "0"
    bx.plot(positions["t"][one], positions["err"][one], lw=0.8, label=f"{mode}, {name}")
bx.set(xlabel="t (s)", ylabel="position error of tag 0 (m)")
bx.legend(fontsize=8)
fig.tight_layout()
fig.savefig(out, dpi=120)
print("wrote", out)
