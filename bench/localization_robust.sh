#!/bin/bash
# The robust single-epoch default against --robust off on held-out protocols (docs/localization.md,
# "Robust single-epoch fixes"): clean RMSE of both, and the default's p95 with 5 % injected NLOS.
# The one tuned constant, robust_fit, was chosen on a tuning window (raw epochs 0:645, calibrated
# 430:645) that no row below reports on: bias tables from one window or recording, fixes on another.
# usage: bash bench/localization_robust.sh build/release/apps/dcoupling
B=$1; D=data/uwb-planar; T=${TMPDIR:-/tmp}/dcoupling_robust; mkdir -p $T
$B calibrate --anchors $D/anchors.csv --ranges $D/dynamic_mid_ranges.csv --height 0.964 --epochs 0:430 >$T/b430.csv 2>/dev/null
$B calibrate --anchors $D/anchors.csv --ranges $D/dynamic_mid_ranges.csv --height 0.964 --epochs 0:645 >$T/b645.csv 2>/dev/null
$B calibrate --anchors $D/anchors.csv --ranges $D/dynamic_mid_ranges.csv --height 0.964 >$T/ball.csv 2>/dev/null
stat() { # ranges epochs bias extra... -> "rmse p95 rejected"
  local r=$1 ep=$2 bias=$3; shift 3
  $B locate --anchors $D/anchors.csv --ranges $r --height 0.964 ${ep:+--epochs $ep} ${bias:+--bias $bias} \
    --summary $T/s.json "$@" >/dev/null 2>&1
  /usr/bin/python3 -c "import json;j=json.load(open('$T/s.json'));e=j['error'];print('%.4f %.4f %d'%(e['rmse'],e['p95'],j['rejected_ranges']))"
}
echo "| protocol | --robust off RMSE | default RMSE | difference | rejected | NLOS 5 %: off p95 | NLOS 5 %: default p95 |"
echo "|---|---|---|---|---|---|---|"
row() { # label ranges epochs bias
  read off_r off_p off_n <<<"$(stat "$2" "$3" "$4" --robust off)"
  read def_r def_p def_n <<<"$(stat "$2" "$3" "$4")"
  read noff_r noff_p noff_n <<<"$(stat "$2" "$3" "$4" --robust off --inject-nlos 0.05)"
  read n_r n_p n_n <<<"$(stat "$2" "$3" "$4" --inject-nlos 0.05)"
  /usr/bin/python3 -c "print('| $1 | $off_r | $def_r | %+.4f | $def_n | $noff_p | $n_p |'%($def_r-$off_r))"
}
row "bias from epochs 0:430, fixes on 860: (held-out third)" $D/dynamic_mid_ranges.csv 860: $T/b430.csv
row "bias from epochs 0:645, fixes on 645: (second half)" $D/dynamic_mid_ranges.csv 645: $T/b645.csv
row "bias from all of dynamic_mid, fixes on static_0814 (another recording)" $D/static_0814_ranges.csv "" $T/ball.csv
row "raw ranges, dynamic_mid epochs 645:" $D/dynamic_mid_ranges.csv 645: ""
row "raw ranges, static_0814" $D/static_0814_ranges.csv "" ""
