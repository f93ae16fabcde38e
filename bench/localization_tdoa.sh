#!/bin/bash
# TDoA against TWR on simulated measurements of the same geometry (docs/localization.md, "TDoA"):
# the anchors of data/uwb-planar and the true path of its moving recording (3873 fixes of 3 tags),
# `locate --simulate twr|tdoa` with 0.05 m Gaussian error per arrival (a difference: 0.071 m),
# clean and with 5 % NLOS outliers (+U[0.5, 3] m on one arrival), then located with the same
# options (planar, known height 0.964 m; sigma per measurement as simulated). No tuning here:
# every option is the default but --range-sigma, which is the simulation's.
# usage: bash bench/localization_tdoa.sh build/release/apps/dcoupling
B=$1; D=data/uwb-planar; T=${TMPDIR:-/tmp}/dcoupling_tdoa; mkdir -p $T
sim() { # kind pairs nlos out
  $B locate --anchors $D/anchors.csv --ranges $D/dynamic_mid_ranges.csv --simulate $1 --simulate-pairs $2 \
    --simulate-sigma 0.05 --simulate-seed 1 ${3:+--inject-nlos $3 --nlos-seed 2} >$4 2>/dev/null
}
sim twr chain "" $T/twr.csv; sim twr chain 0.05 $T/twr_nlos.csv
sim tdoa chain "" $T/chain.csv; sim tdoa chain 0.05 $T/chain_nlos.csv
sim tdoa star "" $T/star.csv; sim tdoa star 0.05 $T/star_nlos.csv
stat() { # file sigma extra... -> "| rmse | median / p95 / max | nees | rejected |"
  local f=$1 s=$2; shift 2
  $B locate --anchors $D/anchors.csv --ranges $f --height 0.964 --range-sigma $s --summary $T/s.json "$@" >/dev/null 2>&1
  /usr/bin/python3 -c "
import json;j=json.load(open('$T/s.json'));e=j['error'];n=j['nees']
print('| %.4f | %.3f / %.3f / %.3f | %.3f | %d |'%(e['rmse'],e['median'],e['p95'],e['max'],n['inside_95'] if n else float('nan'),j['rejected_ranges']))"
}
echo "| measurements | method | RMSE | median / p95 / max | NEES in 95 % | rejected |"
echo "|---|---|---|---|---|---|"
for data in "TWR ranges:twr:0.05:" "TDoA, chain pairs (7 per fix):chain:0.0707:--tdoa" "TDoA, star pairs (7 per fix):star:0.0707:--tdoa"; do
  IFS=: read label file sigma flag <<<"$data"
  for nlos in "" _nlos; do
    for method in "single:" "single --robust off:--robust off" "single --refine:--refine" "--track:--track" "--smooth:--smooth"; do
      IFS=: read mlabel margs <<<"$method"
      [ "$file" != twr ] && [ "$mlabel" = "single --refine" ] && continue  # TDoA fixes are always Gauss-Newton
      prefix=$([ -n "$nlos" ] && echo "NLOS 5 %: ")
      echo "| $label | $prefix$mlabel $(stat $T/$file$nlos.csv $sigma $flag $margs)"
    done
  done
done
