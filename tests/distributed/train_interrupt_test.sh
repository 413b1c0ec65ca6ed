#!/usr/bin/env bash
# Ctrl-C on deploy/train keeps the run (issue #16): a terminal's SIGINT goes to
# the whole process group (deploy/train, the learner, the evaluator, the
# actors), and deploy/train then stops its children in order with SIGTERM, a
# second signal each.
#   train_interrupt_test.sh REPO BUILD_DIR MODEL
# A DDPG run (F = 4, 2) in its own process group gets SIGINT to the group
# twice, 0.1 s apart, once the evaluator has evaluated a few F = 2 episodes.
# Asserted:
# - deploy/train exits 130 and says the run is interrupted;
# - checkpoint.pb, dds.json (the end-of-run file: no "running"), eval.csv,
#   summary.json, report.md and a policy per stage in summary.json exist;
# - summary.json says status "interrupted" with a reason, and report.md's
#   first line says "interrupted";
# - they agree: the checkpoint is of the last stage, at or after the last
#   evaluated episode, and summary.json's stage episodes are eval.csv's last;
#   dds.json used at least the trajectories of the evaluated episodes' count.
# Bounded: a 150 s deadline (CTest's TIMEOUT is 200 s); the process group is
# killed on exit. Loopback only (deploy/train's processes are local).
set -euo pipefail
repo=$1 build=$2 model=$3
# shellcheck source=tests/process_lib.sh
source "$(dirname "${BASH_SOURCE[0]}")/../process_lib.sh"
deadline=$((SECONDS + 150))
run=$tmp/run

ATTRACTOR_TRAIN_SET_UP=1 ATTRACTOR_BUILD_DIR="$build" setsid "$repo/deploy/train" --algo ddpg --bounds 4,2 --episodes 400 --seed 3 \
  --basin-model "$model" --run-dir "$run" >"$tmp/train.out" 2>"$tmp/train.log" &
train_pid=$!
pids+=("$train_pid")
trap 'kill -KILL -- -"$train_pid" 2>/dev/null || true; cleanup' EXIT

# Mid-run: a few F = 2 episodes evaluated.
until [[ -f $run/eval.csv ]] && (($(awk -F, 'NR > 1 && $1 == 1' "$run/eval.csv" | wc -l) >= 3)); do
  kill -0 "$train_pid" 2>/dev/null || fail "deploy/train ended before the interrupt"
  ((SECONDS < deadline)) || fail "no F = 2 evaluation in 150 s"
  sleep 0.2
done
# Ctrl-C twice, as an impatient user does: the second must not cut the saving short.
kill -INT -- -"$train_pid"
sleep 0.1
kill -INT -- -"$train_pid"
start=$SECONDS
rc=0
while kill -0 "$train_pid" 2>/dev/null; do
  ((SECONDS < deadline)) || fail "deploy/train still runs at the deadline after SIGINT"
  sleep 0.1
done
wait "$train_pid" || rc=$?
echo "deploy/train exited $rc $((SECONDS - start)) s after two SIGINTs to its process group"
((rc == 130)) || fail "deploy/train exited $rc after SIGINT, expected 130"
grep -q 'deploy/train: run interrupted' "$tmp/train.log" || fail "deploy/train did not say the run was interrupted"

for f in checkpoint.pb dds.json eval.csv summary.json report.md; do
  [[ -s $run/$f ]] || fail "$f is missing after the interrupt"
done
jq -e 'has("running") | not' "$run/dds.json" >/dev/null || fail "dds.json is the live file, not the run's end"
jq -e '.status == "interrupted" and (.reason | length) > 0' "$run/summary.json" >/dev/null ||
  fail "summary.json: $(jq -c '{status, reason}' "$run/summary.json")"
head -n 1 "$run/report.md" | grep -q 'interrupted' || fail "report.md's first line: $(head -n 1 "$run/report.md")"
for b in $(jq -r '.stages[].bound' "$run/summary.json"); do
  [[ -s $run/policy-F$b.pb ]] || fail "policy-F$b.pb is missing"
done

# deploy/train's default settings (README "Reliability of the default run").
grep -qx 'reward = "boundary-truth"' "$run/config.toml" && grep -qx 'ddpg_preact_penalty = 0.01' "$run/config.toml" ||
  fail "config.toml does not hold the default run's settings: $(grep -E '^(reward|ddpg_)' "$run/config.toml")"

# They agree.
ckpt=$(protoc --decode=attractor.pb.Checkpoint -I"$repo/idl" "$repo/idl/attractor.proto" <"$run/checkpoint.pb" |
  grep -E '^(stage|episode|policy_version): ')
ck_stage=$(sed -n 's/^stage: //p' <<<"$ckpt")
ck_episode=$(sed -n 's/^episode: //p' <<<"$ckpt")
last=$(tail -n 1 "$run/eval.csv")
ev_stage=$(cut -d, -f1 <<<"$last") ev_episode=$(cut -d, -f3 <<<"$last")
echo "checkpoint: stage ${ck_stage:-0} episode ${ck_episode:-0}; eval.csv last: stage $ev_stage episode $ev_episode; summary: $(jq -c '{status, reason, episodes: [.stages[].episodes]}' "$run/summary.json"); dds.json used $(jq .used "$run/dds.json")"
((${ck_stage:-0} == 1)) || fail "the checkpoint is of stage ${ck_stage:-0}, the run was in stage 1"
((${ck_episode:-0} >= ev_episode)) || fail "the checkpoint (episode ${ck_episode:-0}) is behind the last evaluation ($ev_episode)"
jq -e --argjson e "$ev_episode" '.stages[-1].episodes == $e' "$run/summary.json" >/dev/null ||
  fail "summary.json's last stage does not end at eval.csv's last episode $ev_episode"
jq -e --argjson n "$(($(wc -l <"$run/eval.csv") - 1))" '.used >= $n' "$run/dds.json" >/dev/null ||
  fail "dds.json used fewer trajectories than there are evaluated episodes"
echo "PASS"
