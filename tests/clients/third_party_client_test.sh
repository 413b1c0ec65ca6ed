#!/usr/bin/env bash
# A third-party client (tests/clients/third_party_client.cc: its own fastddsgen
# types, not the project's DDS library) in a short real local run:
#   third_party_client_test.sh LEARNER ACTOR EVALUATOR MODEL CLIENT PROFILE
# The shipped profile (PROFILE, deploy/dds/client-profile.xml) gets the run id
# by its documented edit (ATTRACTOR_RUN_ID -> run id). The client starts first,
# then the evaluator and a CEM learner (F = 4, 8 episodes); one actor starts
# once the client's malformed samples are acknowledged. Asserted:
# - the client received Policy samples, every one with payload_kind 1, schema
#   version 1, the run id and a body that parses as PolicySnapshot with a
#   consistent actor network (checked by the client, reported as bad=0), and
#   the final one;
# - its 5 malformed Trajectory envelopes were acknowledged, and the learner
#   rejected and counted exactly those (dds.json rejected == 5), naming the peer
#   'third-party-client' in its log; dds.json reports the client's writer
#   apart from the actor's (max_actors 1, foreign_writers {"third-party-client": 5});
# - learner, evaluator and client exit 0.
# CLIENT_PROFILE_VIA_ENV=1: the client gets the profile through
# FASTRTPS_DEFAULT_PROFILES_FILE instead of loading it explicitly.
# CLIENT_SECURED_RUN=DEPLOY_SECURITY: the run is secured (credentials from
# DEPLOY_SECURITY init, every process --dds-security); the same client,
# without credentials, must receive no Policy sample and reach no reader
# (nothing sent, dds.json rejected == 0), while the run completes. With
# CLIENT_CREDENTIALS=1 as well, the client gets the secured profile
# (DEPLOY_SECURITY client-profile: identity "client") and everything above
# must hold as in an open run. Secured processes start a second apart
# (README "DDS Security").
# Bounded: a 100 s deadline for the whole case (CTest's TIMEOUT is 150 s); every
# process started here is killed on exit, also on failure. Every participant is
# loopback-only (the project's defaults and the shipped profile).
set -euo pipefail
learner=$1 actor=$2 evaluator=$3 model=$4 client=$5 profile=$6
domain=$(($$ % 200 + 10))
run_id="clients-$$"
malformed=5
# shellcheck source=tests/process_lib.sh
source "$(dirname "${BASH_SOURCE[0]}")/../process_lib.sh"

deadline=$((SECONDS + 100))

# The documented edit of the shipped profile: the partition is the run id.
sed "s/ATTRACTOR_RUN_ID/$run_id/g" "$profile" >"$tmp/client-profile.xml"
grep -q "<name>$run_id</name>" "$tmp/client-profile.xml" || fail "the profile has no ATTRACTOR_RUN_ID partition to set"
! grep -q ATTRACTOR_RUN_ID "$tmp/client-profile.xml" || fail "ATTRACTOR_RUN_ID left in the profile"

secured=()
if [[ -n ${CLIENT_SECURED_RUN:-} ]]; then
  "$CLIENT_SECURED_RUN" init "$tmp/creds" --actors 1 >/dev/null
  secured=(--dds-security "$tmp/creds")
fi
if [[ -n ${CLIENT_SECURED_RUN:-} && ${CLIENT_CREDENTIALS:-0} == 1 ]]; then
  "$CLIENT_SECURED_RUN" client-profile "$tmp/creds" "$run_id" >"$tmp/client-profile.xml"
  grep -q "file://.*/client/cert.pem" "$tmp/client-profile.xml" || fail "the secured profile names no client identity"
elif [[ -n ${CLIENT_SECURED_RUN:-} ]]; then
  common=(--run-id "$run_id" --dds-domain "$domain" --basin-model "$model" --idle-timeout 20
    --dds-security "$tmp/creds")
  "$client" "$tmp/client-profile.xml" "$domain" "$run_id" "$malformed" 20 \
    >"$tmp/client.out" 2>"$tmp/client.log" &
  client_pid=$!
  pids+=("$client_pid")
  # The learner first, then the others a second apart: secured participants
  # started in the same instant sometimes never authenticate each other
  # (Fast DDS 2.9; README "DDS Security").
  "$learner" "${common[@]}" --algo cem --bounds 4 --episodes 8 --seed 1 --run-dir "$tmp/run" \
    >"$tmp/learner.out" 2>"$tmp/learner.log" &
  learner_pid=$!
  pids+=("$learner_pid")
  sleep 1
  "$evaluator" run "${common[@]}" --eval-rollouts 10 --run-dir "$tmp/run" \
    >"$tmp/evaluator.out" 2>"$tmp/evaluator.log" &
  evaluator_pid=$!
  pids+=("$evaluator_pid")
  sleep 1
  "$actor" "${common[@]}" --actor-id 0 --envs 15 --seed 1 2>"$tmp/actor0.log" &
  pids+=($!)
  wait_exit learner "$learner_pid"
  wait_exit evaluator "$evaluator_pid"
  rc=0
  while kill -0 "$client_pid" 2>/dev/null; do
    ((SECONDS < deadline)) || fail "the client still runs after 100 s"
    sleep 0.1
  done
  wait "$client_pid" || rc=$?
  ((rc == 1)) || fail "the client without credentials exited $rc, expected 1 (no policy)"
  cat "$tmp/client.out"
  grep -q '^policy samples=0 ' "$tmp/client.out" || fail "the client received policies of a secured run"
  grep -q '^trajectory malformed_sent=0 ' "$tmp/client.out" ||
    fail "the client's trajectories reached the secured learner's reader"
  jq -e '.rejected == 0 and .used > 0 and .max_foreign_writers == 0 and .foreign_writers == {}' \
    "$tmp/run/dds.json" >/dev/null ||
    fail "dds.json: $(jq -c '{used, rejected, max_foreign_writers, foreign_writers}' "$tmp/run/dds.json")"
  echo "secured run: the client without credentials received 0 policies and reached no reader; the run used $(jq .used "$tmp/run/dds.json") trajectories"
  echo "PASS"
  exit 0
fi

# The client loads the profile itself, or (CLIENT_PROFILE_VIA_ENV=1) Fast DDS
# loads it from FASTRTPS_DEFAULT_PROFILES_FILE, set for the client only.
if [[ ${CLIENT_PROFILE_VIA_ENV:-0} == 1 ]]; then
  FASTRTPS_DEFAULT_PROFILES_FILE=$tmp/client-profile.xml \
    "$client" - "$domain" "$run_id" "$malformed" 90 >"$tmp/client.out" 2>"$tmp/client.log" &
else
  "$client" "$tmp/client-profile.xml" "$domain" "$run_id" "$malformed" 90 \
    >"$tmp/client.out" 2>"$tmp/client.log" &
fi
client_pid=$!
pids+=("$client_pid")

common=(--run-id "$run_id" --dds-domain "$domain" --basin-model "$model" --idle-timeout 20 "${secured[@]}")
start_evaluator() {
  "$evaluator" run "${common[@]}" --eval-rollouts 10 --run-dir "$tmp/run" \
    >"$tmp/evaluator.out" 2>"$tmp/evaluator.log" &
  evaluator_pid=$!
  pids+=("$evaluator_pid")
}
start_learner() {
  "$learner" "${common[@]}" --algo cem --bounds 4 --episodes 8 --seed 1 --run-dir "$tmp/run" \
    >"$tmp/learner.out" 2>"$tmp/learner.log" &
  learner_pid=$!
  pids+=("$learner_pid")
}
if ((${#secured[@]})); then
  sleep 1
  start_learner
  sleep 1
  start_evaluator
  sleep 1
else
  start_evaluator
  start_learner
fi
# The actor only after the learner acknowledged the client's malformed
# samples: they sit in the learner's queue before any real trajectory, so the
# learner pops (and counts) them before it can finish.
until grep -q '^trajectory ' "$tmp/client.out"; do
  kill -0 "$client_pid" 2>/dev/null || fail "the client ended before sending its malformed trajectories"
  kill -0 "$learner_pid" 2>/dev/null || fail "the learner ended before the client sent"
  ((SECONDS < deadline)) || fail "the client sent nothing in 100 s"
  sleep 0.1
done
"$actor" "${common[@]}" --actor-id 0 --envs 15 --seed 1 2>"$tmp/actor0.log" &
pids+=($!)

wait_exit learner "$learner_pid"
wait_exit evaluator "$evaluator_pid"
wait_exit client "$client_pid"
cat "$tmp/client.out"

# What the client decoded (its own report, stdout).
policy=$(grep '^policy ' "$tmp/client.out") || fail "no policy line from the client"
field() { sed -n "s/.* $1=\([^ ]*\).*/\1/p" <<<"$policy"; }
samples=$(field samples) layers=$(field layers) body=$(field body_bytes)
((samples >= 1)) || fail "the client received no Policy sample"
[[ $(field bad) == 0 ]] || fail "the client got $(field bad) Policy samples that did not decode"
[[ $(field final) == 1 ]] || fail "the client did not receive the final policy"
[[ $(field kind) == 1 && $(field schema) == 1 ]] || fail "unexpected payload kind / schema version"
[[ $layers =~ ^[0-9]+(,[0-9]+)+,1$ ]] || fail "actor network $layers: expected input,...,1"
((body > 1000)) || fail "Policy body of only $body bytes"
grep -q '^trajectory malformed_sent=5 acknowledged=1$' "$tmp/client.out" ||
  fail "the client's malformed trajectories were not all sent and acknowledged"

# The learner rejected and counted exactly the client's samples (dds.json).
rejected=$(jq -e .rejected "$tmp/run/dds.json") || fail "dds.json has no rejected count"
max_actors=$(jq -e .max_actors "$tmp/run/dds.json") || fail "dds.json has no max_actors"
echo "client: $samples policies ($body body bytes, actor $layers); learner rejected $rejected of $malformed; dds.json max_actors $max_actors"
((rejected == malformed)) || fail "the learner rejected $rejected, expected the client's $malformed"
jq -e --argjson n "$malformed" '[.rejected_by_reason[]] | add == $n' "$tmp/run/dds.json" >/dev/null ||
  fail "dds.json rejected_by_reason does not add up to $malformed: $(jq -c .rejected_by_reason "$tmp/run/dds.json")"
echo "rejected by reason: $(jq -c .rejected_by_reason "$tmp/run/dds.json")"
# The client's writer is reported apart from the actor's (dds.json): one
# actor, and the client as a foreign writer with the samples it sent.
jq -e --argjson n "$malformed" '.max_actors == 1 and .max_foreign_writers == 1 and
    .foreign_writers == {"third-party-client": $n}' "$tmp/run/dds.json" >/dev/null ||
  fail "dds.json does not report the client apart from the actor: $(jq -c '{max_actors, max_foreign_writers, foreign_writers}' "$tmp/run/dds.json")"
echo "writers: $(jq -c '{max_actors, max_foreign_writers, foreign_writers}' "$tmp/run/dds.json")"
# The peer and the reason are only in the learner's log (no run file names them).
grep -q "ignoring samples from peer 'third-party-client'.*does not parse" "$tmp/learner.log" ||
  fail "the learner's log does not name 'third-party-client' with 'does not parse'"
