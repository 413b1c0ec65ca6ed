#!/usr/bin/env bash
# deploy/train stops restarting actors that fail the same way twice and says
# why (issue #16): --envs 100000000 (over the actor's limit) used to restart
# the actors 259 times, then end on "no trajectory arrived for 30 s".
#   train_actor_fails_test.sh REPO BUILD_DIR MODEL
# Asserted: deploy/train exits non-zero, its stderr names the repeated failure
# and the actor's own error, and it restarted an actor at most once.
# Bounded: a 90 s timeout; loopback only (deploy/train's processes are local).
set -euo pipefail
repo=$1 build=$2 model=$3
# shellcheck source=tests/process_lib.sh
source "$(dirname "${BASH_SOURCE[0]}")/../process_lib.sh"
rc=0
ATTRACTOR_TRAIN_SET_UP=1 ATTRACTOR_BUILD_DIR="$build" timeout 90 "$repo/deploy/train" --bounds 4 \
  --episodes 2 --envs 100000000 --basin-model "$model" --run-dir "$tmp/run" \
  >"$tmp/train.out" 2>"$tmp/train.log" || rc=$?
((rc != 0 && rc != 124)) || fail "deploy/train exited $rc (124: still running after 90 s)"
grep -q 'actors failed the same way twice (exit 2: attractor-actor: --envs: Value 100000000 not in range 1 to 100000)' \
  "$tmp/train.log" || fail "deploy/train did not name the repeated failure and the actor's error"
restarts=$(grep -c 'restarting it as actor' "$tmp/train.out" || true)
((restarts <= 1)) || fail "$restarts actor restarts"
echo "deploy/train exited $rc after $restarts restart: $(grep 'same way twice' "$tmp/train.log")"
