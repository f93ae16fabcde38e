#!/bin/bash
# The bearing-pattern tables of docs/localization.md: calibrate --pattern heading on the first
# part of the mid recording, locate --track / --smooth on the rest (clean and with 5 % seeded
# NLOS), against the constants alone. usage: bash bench/localization_pattern_report.sh build/release/apps/dcoupling
B=$1; D=data/uwb-planar; T=${TMPDIR:-/tmp}/dcoupling_pattern
mkdir -p $T
cal() { # out epochs extra...
  local out=$1 ep=$2; shift 2
  $B calibrate --anchors $D/anchors.csv --ranges $D/dynamic_mid_ranges.csv --height 0.964 --epochs $ep "$@" > $T/$out.csv 2>/dev/null
}
cal c430 0:430; cal p430 0:430 --pattern heading; cal q430 0:430 --pattern heading --pattern-harmonics 1,2
cal c645 0:645; cal p645 0:645 --pattern heading; cal q645 0:645 --pattern heading --pattern-harmonics 1,2
run() { # label epochs bias extra...
  local label=$1 ep=$2 bias=$3; shift 3
  $B locate --anchors $D/anchors.csv --ranges $D/dynamic_mid_ranges.csv --height 0.964 --epochs $ep --bias $T/$bias.csv --summary $T/r.json "$@" >/dev/null 2>&1
  /usr/bin/python3 -c "import json;j=json.load(open('$T/r.json'));e=j['error'];n=j['nees'];print('| %s | %.4f | %.3f / %.3f / %.3f | %.3f | %d |'%('$label',e['rmse'],e['median'],e['p95'],e['max'],n['inside_95'] if n else float('nan'),j['rejected_ranges']))"
}
for split in "860: 430 held-out-third" "645: 645 second-half" "430:860 430 tuning-window"; do
  set -- $split; ep=$1; k=$2; name=$3
  echo "## $name (epochs $ep, calibrated on 0:$k)"
  run "--track, constants only" $ep c$k --track
  run "--track, pattern (2nd harmonic)" $ep p$k --track
  run "--track, pattern, --pattern-below off" $ep p$k --track --pattern-below off
  run "--track, pattern, --pattern-jacobian off" $ep p$k --track --pattern-jacobian off
  run "--track, pattern with 1st harmonic" $ep q$k --track
  run "--smooth, pattern" $ep p$k --smooth
  run "NLOS 5%: --track, constants only" $ep c$k --track --inject-nlos 0.05
  run "NLOS 5%: --track, pattern" $ep p$k --track --inject-nlos 0.05
  run "NLOS 5%: --smooth, pattern" $ep p$k --smooth --inject-nlos 0.05
done
