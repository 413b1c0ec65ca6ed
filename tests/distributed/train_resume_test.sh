#!/usr/bin/env bash
# deploy/train --resume RUN_DIR (issue #16 item 5): a run stopped mid-stage
# continues where it was, with the settings it started with.
#   train_resume_test.sh REPO BUILD_DIR MODEL
# A DDPG run (F = 4, 2; 60 episodes each; --every-episode, 30 evaluation
# rollouts) in its own process group gets SIGINT to the group once eval.csv
# has 10 rows. Asserted:
# - bad --resume input: one line, exit 2, no file of the run changed (flags
#   that change the settings, a directory without a run, a missing one, an
#   eval.csv with a cut last line in a copy of the run);
# - deploy/train --resume RUN_DIR exits 0; summary.json status completed;
#   eval.csv has every (stage, episode) exactly once, in order (120 rows);
#   the learner resumed at the checkpoint's stage and episode; a policy per
#   stage; evaluator.json counts the resume and no missed episode;
# - a completed run is refused (exit 2, "already completed").
# Then the hard stop: a second run is SIGKILLed as a whole group mid-run and
# resumed; it completes, eval.csv holds no episode twice and is in order, and
# every episode is there but the ones evaluator.json reports missed (a
# SIGKILL can land before the evaluator saved a received policy; the figure
# is printed).
# Bounded: a 240 s deadline (CTest's TIMEOUT is 300 s); every process group
# started is killed on exit. Loopback only (deploy/train's processes are local).
set -euo pipefail
repo=$1 build=$2 model=$3
# shellcheck source=tests/process_lib.sh
source "$(dirname "${BASH_SOURCE[0]}")/../process_lib.sh"
deadline=$((SECONDS + 240))
run=$tmp/run
groups=()
trap 'for g in "${groups[@]}"; do kill -KILL -- -"$g" 2>/dev/null || true; done; cleanup' EXIT

train() {  # LOG ARGS...: deploy/train in its own process group, in the background
  local log=$1
  shift
  ATTRACTOR_TRAIN_SET_UP=1 ATTRACTOR_BUILD_DIR="$build" setsid "$repo/deploy/train" "$@" \
    >"$log.out" 2>"$log.log" &
  train_pid=$!
  groups+=("$train_pid")
}
wait_train() { wait_rc deploy/train "$train_pid"; }  # rc: its exit status
wait_rows() {  # DIR N: eval.csv has N rows
  until [[ -f $1/eval.csv ]] && (($(wc -l <"$1/eval.csv") - 1 >= $2)); do
    kill -0 "$train_pid" 2>/dev/null || fail "deploy/train ended before eval.csv had $2 rows"
    ((SECONDS < deadline)) || fail "eval.csv did not reach $2 rows"
    sleep 0.1
  done
}
# Every (stage, episode) at most once, in order; prints the rows; with
# "all", every one of the 2 x 60 there.
check_curve() {  # DIR [all]
  csv_awk "$1/eval.csv" stage episode global_episode -- -v all="${2:-}" '
    NR > 1 { n++; g = $stage * 60 + $episode
             if ($global_episode != g || g <= prev) { print "line " NR ": stage " $stage " episode " $episode " global " $global_episode " after " prev; bad = 1 }
             if (all == "all" && g != n) { print "line " NR ": global episode " g ", expected " n; bad = 1 }
             prev = g }
    END { print n " rows"; exit bad }'
}
snapshot() { (cd "$1" && find . -type f -print0 | sort -z | xargs -0 md5sum); }
# shellcheck source=tests/run_files.sh
source "$(dirname "${BASH_SOURCE[0]}")/../run_files.sh"

flags=(--algo ddpg --bounds 4,2 --episodes 60 --seed 3 --every-episode --eval-rollouts 30
  --basin-model "$model")
train "$tmp/first" "${flags[@]}" --run-dir "$run"
wait_rows "$run" 10
kill -INT -- -"$train_pid"
wait_train
((rc == 130)) || fail "the interrupted deploy/train exited $rc, expected 130"
jq -e '.status == "interrupted"' "$run/summary.json" >/dev/null || fail "summary.json: $(jq -c '{status, reason}' "$run/summary.json")"
[[ -s $run/train.json ]] || fail "no train.json"
grep -q "deploy/train --resume $run continues it" "$tmp/first.log" || fail "deploy/train did not say how to continue"
ckpt=$(protoc --decode=attractor.pb.Checkpoint -I"$repo/idl" "$repo/idl/attractor.proto" <"$run/checkpoint.pb" |
  grep -E '^(stage|episode): ')
ck_stage=$(sed -n 's/^stage: //p' <<<"$ckpt")
ck_episode=$(sed -n 's/^episode: //p' <<<"$ckpt")
rows=$(($(wc -l <"$run/eval.csv") - 1))
echo "interrupted: checkpoint stage ${ck_stage:-0} episode ${ck_episode:-0}; eval.csv $rows rows;" \
  "pending-policies.pb $( [[ -f $run/pending-policies.pb ]] && stat -c %s "$run/pending-policies.pb" || echo 0) bytes"
check_curve "$run" all || fail "eval.csv of the interrupted run has gaps or repeats"

# Bad input: one line, exit 2, nothing of the run changed.
refused() {  # EXPECTED ARGS...
  local expected=$1 out rc=0
  shift
  out=$(ATTRACTOR_TRAIN_SET_UP=1 ATTRACTOR_BUILD_DIR="$build" "$repo/deploy/train" "$@" 2>&1 >/dev/null) || rc=$?
  echo "refused ($rc): $out"
  ((rc == 2)) || fail "deploy/train $* exited $rc, expected 2"
  [[ $(wc -l <<<"$out") -eq 1 ]] || fail "more than one line: $out"
  grep -q -- "$expected" <<<"$out" || fail "expected '$expected' in: $out"
}
before=$(snapshot "$run")
refused "change the run's settings" --resume "$run" --episodes 61
refused "change the run's settings" --resume "$run" --algo cem
refused "conflicts with it" --resume "$run" --run-dir "$tmp/other"
mkdir -p "$tmp/empty"
refused "holds no deploy/train run" --resume "$tmp/empty"
refused "no run directory" --resume "$tmp/missing"
cp -r "$run" "$tmp/cut"
head -c -3 "$run/eval.csv" >"$tmp/cut/eval.csv"
cut_before=$(snapshot "$tmp/cut")
refused "truncated" --resume "$tmp/cut"
[[ $(snapshot "$tmp/cut") == "$cut_before" ]] || fail "the refused --resume changed files of the cut copy"
[[ $(snapshot "$run") == "$before" ]] || fail "a refused --resume changed files of the run"

train "$tmp/resumed" --resume "$run"
wait_train
((rc == 0)) || { tail -n 5 "$tmp/resumed.log" >&2; fail "deploy/train --resume exited $rc"; }
jq -e '.status == "completed"' "$run/summary.json" >/dev/null || fail "summary.json after --resume: $(jq -c '{status, reason}' "$run/summary.json")"
check_curve "$run" all || fail "eval.csv is not every (stage, episode) once, in order"
(($(wc -l <"$run/eval.csv") - 1 == 120)) || fail "eval.csv has $(($(wc -l <"$run/eval.csv") - 1)) rows, expected 120"
# Where the learner resumed is only in its log.
line=$(grep -m1 '^resumed from' "$run/learner.log") || fail "the learner did not resume"
echo "$line"
grep -q "stage ${ck_stage:-0}, episode ${ck_episode:-0}," <<<"$line" ||
  fail "the learner did not resume at the checkpoint (stage ${ck_stage:-0}, episode ${ck_episode:-0})"
for b in 4 2; do [[ -s $run/policy-F$b.pb ]] || fail "policy-F$b.pb is missing"; done
jq -e '.resumes == 1 and .missed_episodes == 0' "$run/evaluator.json" >/dev/null ||
  fail "evaluator.json: $(jq -c '{resumes, missed_episodes}' "$run/evaluator.json")"
jq -c '{resumes, already_evaluated, missed_episodes, evaluated, received}' "$run/evaluator.json"
[[ -s $run/actor2.log ]] || fail "the resumed run's actors did not get new ids (no actor2.log)"
refused "already completed" --resume "$run"

# The hard stop: SIGKILL to the whole group mid-run, then --resume.
hard=$tmp/hard
train "$tmp/hard1" "${flags[@]}" --run-dir "$hard"
wait_rows "$hard" 15
kill -KILL -- -"$train_pid"
wait_train
rows=$(($(wc -l <"$hard/eval.csv") - 1))
echo "SIGKILLed with $rows rows in eval.csv"
train "$tmp/hard2" --resume "$hard"
wait_train
((rc == 0)) || { tail -n 5 "$tmp/hard2.log" >&2; fail "deploy/train --resume after SIGKILL exited $rc"; }
jq -e '.status == "completed"' "$hard/summary.json" >/dev/null || fail "summary.json: $(jq -c '{status, reason}' "$hard/summary.json")"
check_curve "$hard" || fail "eval.csv after SIGKILL and --resume has repeats or is out of order"
missed=$(jq .missed_episodes "$hard/evaluator.json")
n=$(($(wc -l <"$hard/eval.csv") - 1))
echo "after SIGKILL and --resume: $n rows, $missed missed (reported)"
((n + missed == 120)) || fail "$n rows and $missed missed do not make the 120 episodes"
echo "PASS"
