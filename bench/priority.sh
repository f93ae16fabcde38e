#!/usr/bin/env bash
# Runs a command as if the shared machine were quiet: in its own session (setsid) whose
# scheduler autogroup gets the highest priority. `nice` alone acts only inside an autogroup,
# and every other builder on the machine sits in its own. Needs root (as CI and the Quick
# start run); otherwise runs the command unchanged, with a warning. Ctrl-C and SIGTERM are
# passed on to the command's session (it has no terminal of its own).
#   bash bench/priority.sh COMMAND [ARGS...]     e.g. bash bench/priority.sh bash bench/mpi_sweep.sh
set -uo pipefail
if [ -z "${DCOUPLING_PRIORITY_SESSION:-}" ]; then
  DCOUPLING_PRIORITY_SESSION=1 setsid "$0" "$@" &
  child=$!
  trap 'kill -TERM -- "-$child" 2>/dev/null' INT TERM
  status=0
  while kill -0 "$child" 2>/dev/null; do
    wait "$child"
    status=$?
  done
  exit "$status"
fi
if ! { echo -19 > /proc/self/autogroup; } 2>/dev/null; then
  echo "warning: cannot raise the autogroup's priority (not root, or no autogroup); running at normal priority" >&2
  exec "$@"
fi
exec nice -n -19 "$@"
