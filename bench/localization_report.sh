#!/bin/bash
# The accuracy tables of docs/localization.md (locate: single-epoch, robust, tracked, smoothed;
# clean and with 5 % seeded NLOS injection). usage: bash bench/localization_report.sh build/release/apps/dcoupling
B=$1; D=data/uwb-planar
$B calibrate --anchors $D/anchors.csv --ranges $D/dynamic_mid_ranges.csv --height 0.964 --epochs 0:645 > ${TMPDIR:-/tmp}/dcoupling_loc_bias_h1.csv 2>/dev/null
$B calibrate --anchors $D/anchors.csv --ranges $D/dynamic_mid_ranges.csv --height 0.964 --epochs 0:430 > ${TMPDIR:-/tmp}/dcoupling_loc_bias3.csv 2>/dev/null
run() { # label epochs bias extra...
  local label=$1 ep=$2 bias=$3; shift 3
  $B locate --anchors $D/anchors.csv --ranges $D/dynamic_mid_ranges.csv --height 0.964 --epochs $ep --bias $bias --summary ${TMPDIR:-/tmp}/dcoupling_loc_r.json "$@" >/dev/null 2>&1
  /usr/bin/python3 -c "import json;j=json.load(open('${TMPDIR:-/tmp}/dcoupling_loc_r.json'));e=j['error'];n=j['nees'];print('| %s | %.4f | %.3f / %.3f / %.3f | %.3f | %d |'%('$label',e['rmse'],e['median'],e['p95'],e['max'],n['inside_95'] if n else float('nan'),j['rejected_ranges']))"
}
for split in "860: ${TMPDIR:-/tmp}/dcoupling_loc_bias3.csv held-out-third" "645: ${TMPDIR:-/tmp}/dcoupling_loc_bias_h1.csv second-half"; do
  set -- $split; ep=$1; bias=$2; name=$3
  echo "## $name"
  run "single, --robust off" $ep $bias --robust off
  run "single, robust" $ep $bias
  run "single, robust, --refine" $ep $bias --refine
  run "--track" $ep $bias --track
  run "--smooth" $ep $bias --smooth
  run "NLOS 5%: single, --robust off" $ep $bias --robust off --inject-nlos 0.05
  run "NLOS 5%: single, robust" $ep $bias --inject-nlos 0.05
  run "NLOS 5%: --track" $ep $bias --track --inject-nlos 0.05
  run "NLOS 5%: --track --gate 0" $ep $bias --track --inject-nlos 0.05 --gate 0
  run "NLOS 5%: --smooth" $ep $bias --smooth --inject-nlos 0.05
done
