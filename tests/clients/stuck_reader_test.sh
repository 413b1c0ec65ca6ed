#!/usr/bin/env bash
# A stuck foreign reader cannot stall the actors (issue #21):
#   stuck_reader_test.sh LEARNER ACTOR EVALUATOR MODEL STUCK_READER PROFILE
# A third-party Trajectory reader that never takes a sample and acknowledges
# at most one (tests/clients/stuck_reader.cc, through the shipped profile)
# joins the run first; once it has matched the actor's Trajectory writer it is
# also SIGSTOPped (a frozen process), and only then the learner starts. A CEM
# run (F = 4, 12 episodes of 30 trajectories, one actor) must then go as usual. Asserted:
# - the stuck reader matched the actor's writer;
# - the actor's writes never failed (0 publish failures): none blocked on the
#   stuck or the frozen reader (Trajectory writers are KEEP_LAST,
#   common/dds/topics.h; dds.Topics.StuckReaderDoesNotBlockTrajectoryWriter
#   writes 4 histories' worth beside such a reader);
# - the learner used all 360 trajectories of its 12 episodes, lost none
#   (dds.json lost == 0), and counts one actor and no foreign writer.
# It prints how long the run took. Bounded: a 100 s deadline (CTest's TIMEOUT
# is 150 s); every process started here is killed on exit, also on failure.
# Every participant is loopback-only (the project's defaults, the shipped profile).
set -euo pipefail
learner=$1 actor=$2 evaluator=$3 model=$4 stuck=$5 profile=$6
domain=$(($$ % 200 + 10))
run_id="stuck-$$"
episodes=12 batch=30
# shellcheck source=tests/process_lib.sh
source "$(dirname "${BASH_SOURCE[0]}")/../process_lib.sh"
deadline=$((SECONDS + 100))

sed "s/ATTRACTOR_RUN_ID/$run_id/g" "$profile" >"$tmp/client-profile.xml"
"$stuck" "$tmp/client-profile.xml" "$domain" 95 >"$tmp/stuck.out" 2>"$tmp/stuck.log" &
stuck_pid=$!
pids+=("$stuck_pid")

common=(--run-id "$run_id" --dds-domain "$domain" --basin-model "$model" --idle-timeout 20)
"$evaluator" run "${common[@]}" --eval-rollouts 10 --run-dir "$tmp/run" \
  >"$tmp/evaluator.out" 2>"$tmp/evaluator.log" &
evaluator_pid=$!
pids+=("$evaluator_pid")
# The actor first (it waits for a policy, its Trajectory writer exists): the
# learner starts only once the stuck reader holds that writer and is frozen,
# so the whole run (a fraction of a second) goes beside it.
start=$SECONDS
"$actor" "${common[@]}" --actor-id 0 --envs 15 --seed 1 2>"$tmp/actor0.log" &
actor_pid=$!
pids+=("$actor_pid")
until grep -q '^matched writers=1$' "$tmp/stuck.out"; do
  kill -0 "$stuck_pid" 2>/dev/null || fail "the stuck reader ended before matching the actor"
  kill -0 "$actor_pid" 2>/dev/null || fail "the actor ended before the stuck reader matched it"
  ((SECONDS < deadline)) || fail "the stuck reader matched no Trajectory writer in 100 s"
  sleep 0.1
done
kill -STOP "$stuck_pid"
echo "stuck reader matched the actor's Trajectory writer after $((SECONDS - start)) s; SIGSTOPped"
"$learner" "${common[@]}" --algo cem --bounds 4 --episodes "$episodes" --seed 1 --run-dir "$tmp/run" \
  >"$tmp/learner.out" 2>"$tmp/learner.log" &
learner_pid=$!
pids+=("$learner_pid")

wait_exit learner "$learner_pid"
wait_exit actor "$actor_pid"
wait_exit evaluator "$evaluator_pid"
took=$((SECONDS - start))

done_line=$(grep 'done: ' "$tmp/actor0.log") || fail "no done line from the actor"
echo "actor: ${done_line#*] }"
published=$(sed -n 's/.*done: \([0-9]*\) trajectories.*/\1/p' <<<"$done_line")
failures=$(sed -n 's/.*, \([0-9]*\) publish failures.*/\1/p' <<<"$done_line")
[[ -n $published && -n $failures ]] || fail "cannot read the actor's done line: $done_line"
((failures == 0)) || fail "$failures of the actor's writes failed: the stuck reader stalled it"
((published >= episodes * batch)) || fail "the actor published only $published trajectories"

echo "dds.json: $(jq -c '{used, stale, lost, rejected, max_actors, max_foreign_writers, foreign_writers}' "$tmp/run/dds.json")"
jq -e --argjson n $((episodes * batch)) '.used == $n' "$tmp/run/dds.json" >/dev/null ||
  fail "the learner did not use its $((episodes * batch)) trajectories"
jq -e '.lost == 0' "$tmp/run/dds.json" >/dev/null || fail "the learner lost trajectories"
jq -e '.max_actors == 1 and .max_foreign_writers == 0 and .foreign_writers == {}' \
  "$tmp/run/dds.json" >/dev/null || fail "dds.json counts other writers than the one actor"
echo "the run took $took s with a stuck, then frozen, foreign Trajectory reader; $published trajectories published, 0 failed"
