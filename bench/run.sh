#!/usr/bin/env bash
# Runs every benchmark (5 repetitions, aggregates), the numpy side-by-side comparison, the
# peak-RSS measurement and one timed `dcoupling reproduce`, then writes docs/performance.md
# and docs/formation_step_cost.{svg,png} through bench/report.py.
#   bash bench/run.sh            (builds the `bench` preset when its binaries are missing)
# Environment: DCOUPLING_PYTHON (default /usr/bin/python3), DCOUPLING_BENCH_DIR (default build/bench/bench), DCOUPLING_CLI
# (default build/release/apps/dcoupling; skipped when absent).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"
bin=${DCOUPLING_BENCH_DIR:-$root/build/bench/bench}
cli=${DCOUPLING_CLI:-$root/build/release/apps/dcoupling}
results=$root/bench/results
# Debian's python3-numpy lives with the system interpreter (a pyenv shim may come first in PATH).
py=${DCOUPLING_PYTHON:-/usr/bin/python3}
mkdir -p "$results"

if [ ! -x "$bin/dcoupling_bench_formation" ] || [ ! -x "$bin/dcoupling_bench_peer_driver" ]; then
  cmake --preset bench
  cmake --build --preset bench -j2
fi

# Machine state at the start (the machine may be shared: load is recorded with the numbers).
{
  echo "cpu=$(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2- | sed 's/^ *//')"
  echo "cores=$(nproc)"
  echo "load_before=$(cut -d' ' -f1-3 /proc/loadavg)"
  echo "date=$(date -u +%Y-%m-%dT%H:%M:%SZ)"
  echo "compiler=$(c++ --version | head -1)"
  echo "numpy=$("$py" -c 'import numpy; print(numpy.__version__)')"
} > "$results/machine.txt"

# Random interleaving spreads the repetitions of every benchmark over the whole run, so a slow
# spell of the shared machine does not land on one benchmark alone.
flags=(--benchmark_repetitions=5 --benchmark_enable_random_interleaving=true --benchmark_report_aggregates_only=true
       --benchmark_out_format=json)
for b in estimator formation locate; do
  echo "== bench_$b"
  "$bin/dcoupling_bench_$b" "${flags[@]}" --benchmark_out="$results/$b.json"
done
# The agent models' step against the single integrator's, as ratios (a body should cost at most 1.3x).
if [ -x "$bin/dcoupling_bench_agent_models" ]; then
  echo "== agent model ratios"
  bash "$root/bench/agent_model_ratios.sh" "$bin/dcoupling_bench_agent_models" 10 | tee "$results/agent_model_ratios.txt"
fi

echo "== numpy peer"
"$py" bench/peers/compare.py --driver "$bin/dcoupling_bench_peer_driver" --json "$results/peer.json"

echo "== a whole dcoupling run against the numpy peer (256 agents, 200 noisy steps, --figures none)"
if [ -x "$cli" ]; then
  "$py" bench/peers/run_vs_numpy.py --binary "$cli" --json "$results/run_vs_numpy.json"
fi

echo "== peak RSS (noisy distance-coupled run, path (b), 20 steps)"
: > "$results/rss.txt"
for m in 256 1024 4096; do
  kb=$(/usr/bin/time -v "$bin/dcoupling_bench_peer_driver" --agents "$m" --steps 20 --path measured --noise 0.1 \
         2>&1 >/dev/null | awk -F: '/Maximum resident set size/ {gsub(/ /, "", $2); print $2}')
  echo "$m $kb" | tee -a "$results/rss.txt"
done

echo "== dcoupling reproduce"
if [ -x "$cli" ]; then
  out=$(mktemp -d)
  /usr/bin/time -f "%e" -o "$results/reproduce_seconds.txt" "$cli" reproduce --out "$out" > /dev/null
  rm -rf "$out"
  cat "$results/reproduce_seconds.txt"
else
  echo "skipped: $cli not built" | tee "$results/reproduce_seconds.txt"
fi
echo "load_after=$(cut -d' ' -f1-3 /proc/loadavg)" >> "$results/machine.txt"

# Figure time of `dcoupling run` against agents and steps (writes results/figures.json).
if [ -x "$cli" ]; then "$py" bench/figures.py --cli "$cli"; fi

"$py" bench/report.py --results "$results" --docs "$root/docs"
echo "wrote docs/performance.md"
