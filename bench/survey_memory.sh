#!/bin/bash
# Survey memory and time at about 10^6 ranges (docs/performance.md, "survey at 10^6 ranges"):
# data/uwb-planar's moving recording concatenated 32 times (epochs and t shifted so they keep
# increasing: 991,488 ranges, 123,936 tag positions), surveyed with the hand-surveyed anchors as
# the prior (one start) and without (three starts), under /usr/bin/time -v (peak RSS, CPU).
# usage: bash bench/survey_memory.sh build/release/apps/dcoupling [COPIES] [SOLVER: schur (default) or ceres]
B=$1; N=${2:-32}; SOLVER=${3:-schur}; D=data/uwb-planar; T=${TMPDIR:-/tmp}/dcoupling_survey_memory; mkdir -p $T
awk -F, -v OFS=, 'FNR==1{copy=(NR==1?0:copy+1); if(NR==1)print; next}
  {$1=sprintf("%.3f",$1+copy*130); $2=$2+copy*1291; print}' \
  $(for i in $(seq $N); do echo $D/dynamic_mid_ranges.csv; done) > $T/ranges.csv
echo "ranges: $(($(wc -l < $T/ranges.csv) - 1))"
for prior in "--prior $D/anchors.csv" ""; do
  /usr/bin/time -v $B survey --ranges $T/ranges.csv --anchor-height 1.044 --tag-height 0.964 $prior --solver $SOLVER \
    --out $T/anchors.csv 2>$T/err >/dev/null
  echo "survey --solver $SOLVER ${prior:-without a prior}: $(grep -E '^survey:' $T/err | sed 's/.*) in //')"
  grep -E "Maximum resident|User time|System time|Elapsed" $T/err | sed 's/^\s*/  /'
done
