#!/usr/bin/env bash
# A full disk is a failed run, never a completed one (issue #16): learner,
# evaluator and an actor over local DDS write into a run directory on a
# 256 KiB tmpfs, mounted in a mount namespace of this test's own (unshare), so
# nothing outside sees it. The learner's first checkpoint (~800 KB) does not
# fit: it must exit non-zero naming the file and the cause, and the
# evaluator's summary.json must say status "failed" with the learner's reason
# (the first version wrote finished: true, as if the run had completed).
#   full_disk_test.sh LEARNER ACTOR EVALUATOR MODEL
# Bounded: each process by timeout 90; loopback only (default participants).
set -euo pipefail
learner=$1 actor=$2 evaluator=$3 model=$4
# shellcheck source=tests/process_lib.sh
source "$(dirname "${BASH_SOURCE[0]}")/../process_lib.sh"
[[ $EUID -eq 0 ]] && command -v unshare >/dev/null || { echo "SKIP: needs root and unshare"; exit 77; }

# Inside the namespace: mount, run, copy the run directory out (the tmpfs goes
# with the namespace), and the exit statuses to $tmp/status.
cat >"$tmp/inside.sh" <<'INSIDE'
set -u
learner=$1 actor=$2 evaluator=$3 model=$4 tmp=$5
run=$tmp/run
mkdir -p "$run" && mount -t tmpfs -o size=256k tmpfs "$run" || exit 99
common=(--run-id "full-disk-$$" --dds-domain $(($$ % 200 + 10)) --basin-model "$model")
timeout 90 "$evaluator" run "${common[@]}" --eval-rollouts 20 --run-dir "$run" >"$tmp/evaluator.out" 2>"$tmp/evaluator.log" &
e=$!
timeout 90 "$learner" "${common[@]}" --algo ddpg --bounds 4 --episodes 60 --checkpoint-every 10 --seed 1 \
  --run-dir "$run" >"$tmp/learner.out" 2>"$tmp/learner.log" &
l=$!
timeout 90 "$actor" "${common[@]}" --actor-id 0 --idle-timeout 20 2>"$tmp/actor0.log" &
a=$!
wait "$l"; lrc=$?
wait "$e"; erc=$?
kill "$a" 2>/dev/null; wait "$a" 2>/dev/null
echo "$lrc $erc" >"$tmp/status"
df -k "$run" | tail -n 1 >"$tmp/df"
cp -a "$run" "$tmp/out"
INSIDE
unshare -m --propagation private bash "$tmp/inside.sh" "$learner" "$actor" "$evaluator" "$model" "$tmp" ||
  fail "the namespace's script failed ($?)"
read -r lrc erc <"$tmp/status"
echo "learner exit $lrc, evaluator exit $erc; the tmpfs at the end: $(cat "$tmp/df")"
((lrc != 0 && lrc != 124)) || fail "the learner exited $lrc on a full disk"
grep -q "cannot write '.*checkpoint.pb': No space left on device" "$tmp/learner.log" ||
  fail "the learner did not name the file and the cause"
[[ -s $tmp/out/summary.json ]] || fail "no summary.json"
jq -c '{status, reason}' "$tmp/out/summary.json"
jq -e '.status == "failed" and (.reason | test("the learner failed: cannot write .*checkpoint.pb.*No space left"))' \
  "$tmp/out/summary.json" >/dev/null || fail "summary.json does not say that the run failed and why"
# What the evaluator could not write (the report's figures, on the full disk) it names, and exits non-zero.
((erc == 0)) || grep -q "No space left on device" "$tmp/evaluator.log" ||
  fail "the evaluator exited $erc without saying why"
echo PASS
