#!/bin/bash
# The rigid-body tables of docs/localization.md: the trolley's three tags tracked as one pose
# (--rigid-body data/uwb-planar/tag_offsets_body.csv) against one filter per tag, on the tuning
# windows and the held-out parts of both protocols (calibrate on the first part, clean and with
# 5 % seeded NLOS). usage: bash bench/localization_rigid_body.sh build/release/apps/dcoupling
B=$1; D=data/uwb-planar; T=${TMPDIR:-/tmp}/dcoupling_rigid_body
mkdir -p $T
for k in 430 645; do
  $B calibrate --anchors $D/anchors.csv --ranges $D/dynamic_mid_ranges.csv --height 0.964 --epochs 0:$k > $T/c$k.csv 2>/dev/null
  $B calibrate --anchors $D/anchors.csv --ranges $D/dynamic_mid_ranges.csv --height 0.964 --epochs 0:$k --pattern heading > $T/p$k.csv 2>/dev/null
done
run() { # label epochs bias extra...
  local label=$1 ep=$2 bias=$3; shift 3
  $B locate --anchors $D/anchors.csv --ranges $D/dynamic_mid_ranges.csv --height 0.964 --epochs $ep --bias $T/$bias.csv --summary $T/r.json "$@" >/dev/null 2>&1
  /usr/bin/python3 -c "import json;j=json.load(open('$T/r.json'));e=j['error'];n=j['nees'];print('| %s | %.4f | %.3f / %.3f / %.3f | %.3f | %d |'%('$label',e['rmse'],e['median'],e['p95'],e['max'],n['inside_95'] if n else float('nan'),j['rejected_ranges']))"
}
R="--rigid-body $D/tag_offsets_body.csv"
for split in "860: 430 held-out-third" "645: 645 second-half" "430:860 430 tuning-window-of-the-third" "430:645 430 tuning-window-of-the-half"; do
  set -- $split; ep=$1; k=$2; name=$3
  echo "## $name (epochs $ep, calibrated on 0:$k)"
  run "per tag: --track, pattern" $ep p$k --track
  run "per tag: --smooth, pattern" $ep p$k --smooth
  run "rigid body: --track, constants only" $ep c$k --track $R
  run "rigid body: --track, pattern" $ep p$k --track $R
  run "rigid body: --smooth, pattern" $ep p$k --smooth $R
  run "NLOS 5%: rigid body: --track, pattern" $ep p$k --track --inject-nlos 0.05 $R
  run "NLOS 5%: rigid body: --smooth, pattern" $ep p$k --smooth --inject-nlos 0.05 $R
done
