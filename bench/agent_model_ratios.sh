#!/usr/bin/env bash
# The issue-14 target side by side: the double-integrator and unicycle formation steps against
# the single integrator's (BM_ModelStep_*), run interleaved in random order so that a change in
# the shared machine's load falls on all three bodies alike, and printed as ratios of medians.
#   bash bench/agent_model_ratios.sh [BENCH_BINARY] [REPETITIONS]   (default build/bench/bench/..., 15)
# Prints one line per (path, m): the three medians of the time per step and the two ratios,
# plus the machine and its load average (record them with the figures).
set -euo pipefail
binary=${1:-build/bench/bench/dcoupling_bench_agent_models}
repetitions=${2:-15}
[ -x "$binary" ] || { echo "agent_model_ratios: expected the benchmark binary at $binary (cmake --preset bench && cmake --build build/bench --target dcoupling_bench_agent_models)" >&2; exit 2; }
out=$(mktemp)
trap 'rm -f "$out"' EXIT
echo "machine: $(lscpu | sed -n 's/^Model name: *//p' | head -1), $(nproc) cores; load before: $(cut -d' ' -f1-3 /proc/loadavg); $(date -u '+%Y-%m-%d %H:%M UTC')"
"$binary" --benchmark_filter='BM_ModelStep_(Exact|Noisy)/(256|1024)/' --benchmark_enable_random_interleaving=true \
  --benchmark_repetitions="$repetitions" --benchmark_min_time=0.05 --benchmark_format=json --benchmark_out="$out" \
  --benchmark_out_format=json > /dev/null
echo "load after: $(cut -d' ' -f1-3 /proc/loadavg)"
/usr/bin/python3 - "$out" <<'PY'
import json, statistics, sys
runs = [b for b in json.load(open(sys.argv[1]))["benchmarks"] if b.get("run_type") == "iteration"]
per_step = {}
for b in runs:
    path, m, body = b["run_name"].split("/")[0].removeprefix("BM_ModelStep_"), *b["run_name"].split("/")[1:3]
    per_step.setdefault((path, int(m)), {}).setdefault(int(body), []).append(b["step_ns"])
print(f"{'path':6} {'m':>5} {'single':>10} {'double':>10} {'unicycle':>10} {'double/single':>14} {'unicycle/single':>16}")
for (path, m), bodies in sorted(per_step.items()):
    med = [statistics.median(bodies[k]) for k in (0, 1, 2)]
    unit, scale = ("us", 1e3) if med[0] < 1e6 else ("ms", 1e6)
    cells = " ".join(f"{v / scale:8.2f}{unit}" for v in med)
    print(f"{path:6} {m:5d} {cells} {med[1] / med[0]:13.2f}x {med[2] / med[0]:15.2f}x")
PY
