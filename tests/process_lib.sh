# shellcheck shell=bash
# The process harness of the multi-process shell tests (sourced; the caller
# runs under set -euo pipefail): a temporary folder, the processes it starts,
# and how a case fails.
#   tmp                    a fresh temporary folder, removed on exit
#   pids                   the caller appends every process it starts; each is
#                          SIGKILLed on exit, also on failure or interruption
#   fail MESSAGE...        prints "FAIL: MESSAGE" and the last 20 lines of every
#                          $tmp/*.log and $tmp/*.out, then exits 1
#   wait_rc NAME PID       waits for PID, failing if it still runs at the
#                          caller's $deadline (a SECONDS value); its exit
#                          status in rc
#   wait_exit NAME PID     wait_rc, and fails unless the status is 0
tmp=$(mktemp -d)
pids=()
cleanup() {
  for p in "${pids[@]}"; do kill -KILL "$p" 2>/dev/null || true; done
  wait 2>/dev/null || true
  rm -rf "$tmp"
}
trap cleanup EXIT
trap 'exit 130' INT TERM

fail() {
  echo "FAIL: $*" >&2
  for f in "$tmp"/*.log "$tmp"/*.out; do [[ -e $f ]] && { echo "--- $f" >&2; tail -n 20 "$f" >&2; }; done
  exit 1
}

wait_rc() {
  while kill -0 "$2" 2>/dev/null; do
    ((SECONDS < deadline)) || fail "the $1 still runs at the case's deadline"
    sleep 0.1
  done
  rc=0
  wait "$2" || rc=$?
}

wait_exit() {
  wait_rc "$1" "$2"
  ((rc == 0)) || fail "$1 exited with $rc"
}
