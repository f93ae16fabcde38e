#!/usr/bin/env bash
# Converts the static summary of data/uwb-planar (one row per run and anchor-tag pair, with
# the median range of about 100 s) to the ranges format `dcoupling locate` reads: each run
# becomes one epoch (numbered in file order; t = epoch), its range the pair's median range,
# its ground truth gt_x, gt_y and the assumed tag height. pose_id, nominal_deg and n ride along.
#   bash scripts/uwb-static-to-ranges.sh data/uwb-planar/static_0814_summary.csv > data/uwb-planar/static_0814_ranges.csv
set -euo pipefail
in="${1:?usage: uwb-static-to-ranges.sh static_0814_summary.csv}"
awk -F, '
  NR == 1 {
    for (i = 1; i <= NF; i++) col[$i] = i
    split("pose_id nominal_deg anchor_id tag_id n median_range gt_x gt_y gt_z_assumed", need, " ")
    for (k in need) if (!(need[k] in col)) { print "missing column " need[k] > "/dev/stderr"; exit 2 }
    print "t,epoch,anchor_id,tag_id,range,gt_x,gt_y,gt_z,pose_id,nominal_deg,n"
    next
  }
  {
    run = $col["pose_id"] "/" $col["nominal_deg"]
    if (!(run in epoch)) epoch[run] = runs++
    e = epoch[run]
    print e "," e "," $col["anchor_id"] "," $col["tag_id"] "," $col["median_range"] "," $col["gt_x"] "," \
          $col["gt_y"] "," $col["gt_z_assumed"] "," $col["pose_id"] "," $col["nominal_deg"] "," $col["n"]
  }' "$in"
