#!/usr/bin/env bash
# One entry point for the README's Quick start and for CI.
#   bash scripts/dev.sh main   install what is missing, build (release), run the main job
#   bash scripts/dev.sh test   install what is missing, build (release), run every test
set -euo pipefail
cd "$(dirname "$0")/.."
job="${1:-main}"
bash scripts/install-deps.sh
jobs=$(nproc 2>/dev/null || echo 2)
cmake --preset release >/dev/null
cmake --build --preset release -j "$jobs"
case "$job" in
  main)
    if ./build/release/apps/dcoupling reproduce --help >/dev/null 2>&1; then
      ./build/release/apps/dcoupling reproduce --out out/reproduce
    else
      ./build/release/apps/dcoupling run examples/homing.yaml --out out/homing
    fi
    ;;
  test)
    ctest --preset release -j "$jobs"
    ;;
  *)
    echo "usage: bash scripts/dev.sh main|test" >&2
    exit 2
    ;;
esac
