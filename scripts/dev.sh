#!/usr/bin/env bash
# One entry point for the README's Quick start and for CI.
#   bash scripts/dev.sh main   install what is missing, build the dcoupling program only
#                              (preset app: no tests, benchmarks or fuzzers), run the main job
#   bash scripts/dev.sh test   install what is missing, build, run every test: the release
#                              suite (every label), then under ASan+UBSan the unit, alloc and
#                              a CLI subset (SANITIZER_CLI_TESTS), and each fuzzer for a bounded
#                              time (FUZZ_SECONDS, default 20: a smoke run over the seed
#                              corpora; fuzz longer by hand). Both builds with -DDCOUPLING_WERROR=ON:
#                              a warning of gcc (release) or clang (asan) fails the job.
#   bash scripts/dev.sh quick  the release suite only
set -euo pipefail
cd "$(dirname "$0")/.."
job="${1:-main}"
bash scripts/install-deps.sh
jobs=$(nproc 2>/dev/null || echo 2)
# With ccache (used when installed), paths relative to this folder: a fresh clone anywhere
# reuses what another clone compiled.
export CCACHE_BASEDIR="${CCACHE_BASEDIR:-$PWD}"
# Elapsed seconds at each stage, so a slow CI run shows where its time went; also the CPU
# seconds of the commands finished so far (user + system, the shell's `times`: comparable
# across loads where wall time is not) and the load average (the machine may be shared).
cpu_file=$(mktemp)
trap 'rm -f "$cpu_file"' EXIT
stage() {
  times >"$cpu_file"
  local cpu
  cpu=$(awk 'END { n = split($0, t, /[ ms]+/); s = 0; for (i = 1; i + 1 <= n; i += 2) s += 60 * t[i] + t[i + 1]; printf "%.0f", s }' "$cpu_file")
  echo "== [$(date -u +%H:%M:%S), ${SECONDS} s, ${cpu} CPU s, load $(cut -d' ' -f1-3 /proc/loadavg)] $*"
}
# cmake --preset, afresh in a build folder another generator configured (the presets were
# Unix Makefiles before Ninja; CMake refuses to switch generators in place).
configure() {
  local preset=$1
  shift
  local cache="build/$preset/CMakeCache.txt"
  if [ -f "$cache" ] && ! grep -qx 'CMAKE_GENERATOR:INTERNAL=Ninja' "$cache"; then
    echo "build/$preset: configured by another generator; configuring it afresh for Ninja"
    rm -rf "$cache" "build/$preset/CMakeFiles"
  fi
  cmake --preset "$preset" "$@" >/dev/null
}
if [ "$job" = main ]; then
  # The main job runs only the program: build it and what it links, nothing else.
  stage "build the dcoupling program (preset app)"
  configure app
  cmake --build --preset app -j "$jobs"
else
  stage "release build"
  # CI (test) treats the project's warnings as errors; quick keeps what the build folder has.
  werror=()
  [ "$job" = test ] && werror=(-DDCOUPLING_WERROR=ON)
  configure release "${werror[@]}"
  cmake --build --preset release -j "$jobs"
fi
case "$job" in
  main)
    stage "reproduce"
    ./build/app/apps/dcoupling reproduce --out out/reproduce
    stage "done"
    ;;
  quick)
    ctest --preset release -j "$jobs"
    ;;
  test)
    stage "release suite"
    ctest --preset release -j "$jobs"
    # One clang build serves both: the suite under ASan+UBSan, and the fuzzers (the library
    # is compiled once, with coverage instrumentation, instead of twice).
    # The sanitizer pass covers the library through the unit and allocation tests, the
    # program through the CLI tests that feed it bad or odd input (SANITIZER_CLI_TESTS, a
    # ctest regex; live and plant without the wall-clock cases), and the input readers through
    # the fuzzers; the slow end-to-end cases (reproduce, firmware, MPI, Python, install) ran
    # once above, in the release build. The CLI tests are the release build's binary run
    # against the sanitized program (DCOUPLING_TEST_PROGRAM): what they check is the program,
    # and their test code is not compiled a second time.
    stage "ASan+UBSan build (clang: the program, unit and alloc tests, the fuzzers)"
    configure asan -DDCOUPLING_WERROR=ON
    cmake --build --preset asan -j "$jobs" --target dcoupling_cli dcoupling_unit_tests dcoupling_extension_tests \
      dcoupling_alloc_tests fuzz_ranges fuzz_scenario
    stage "ASan+UBSan suite"
    cli_subset="${SANITIZER_CLI_TESTS:-^(BadInputCli|CheckJson|StdinCli|ContractCli|LocateCli|TrackCli|SweepVaryCli|SweepCli|SampledCli|ScheduleCli|FormationCli|QuietCli|MessagesCli|NewCli|PredictionCli|SampledConvergenceCli|FarTargetCli|ViewCli|RangeFaultsCli|SafetyCli)\.|^LiveCli\.(Lockstep|OneJson|Signals|AFormation|FormationPlantRefuses)}"
    ASAN_OPTIONS=detect_leaks=1 UBSAN_OPTIONS=print_stacktrace=1 ctest --preset asan -j "$jobs" -L "unit|alloc"
    asan_program="$PWD/build/asan/apps/dcoupling"
    # (grep without -q reads nm's whole output: with pipefail, -q's early exit would fail nm on SIGPIPE)
    nm "$asan_program" | grep __asan_init >/dev/null || { echo "$asan_program: not built with ASan" >&2; exit 1; }
    ASAN_OPTIONS=detect_leaks=1 UBSAN_OPTIONS=print_stacktrace=1 DCOUPLING_TEST_PROGRAM="$asan_program" \
      ctest --preset release -j "$jobs" -R "$cli_subset"
    stage "fuzzers"
    # One fuzzer per core at once: each for FUZZ_SECONDS, its log shown if it fails.
    fuzz_pids=()
    fuzz_dirs=()
    fuzz_names=()
    for fuzzer in build/asan/fuzz/fuzz_*; do
      name=$(basename "$fuzzer")
      corpus="fuzz/corpus/${name#fuzz_}"
      work=$(mktemp -d)
      echo "-- $name for ${FUZZ_SECONDS:-20} s"
      "$fuzzer" -max_total_time="${FUZZ_SECONDS:-20}" -timeout=10 -rss_limit_mb=2048 -print_final_stats=1 \
        -artifact_prefix="$work/" "$work" "$corpus" 2>"$work/log" &
      fuzz_pids+=($!)
      fuzz_dirs+=("$work")
      fuzz_names+=("$name")
    done
    fuzz_failed=0
    for i in "${!fuzz_pids[@]}"; do
      work=${fuzz_dirs[$i]}
      echo "-- ${fuzz_names[$i]}:"
      if wait "${fuzz_pids[$i]}"; then
        grep -E "stat::number_of_executed_units|Done" "$work/log" | tail -2
      else
        tail -50 "$work/log"
        fuzz_failed=1
      fi
      rm -rf "$work"
    done
    [ "$fuzz_failed" -eq 0 ] || exit 1
    stage "all tests passed"
    ;;
  *)
    echo "usage: bash scripts/dev.sh main|test|quick" >&2
    exit 2
    ;;
esac
