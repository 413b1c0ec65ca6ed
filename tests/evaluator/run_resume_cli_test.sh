#!/usr/bin/env bash
# attractor-evaluator run --resume refuses a run directory it cannot continue:
# one line, exit 2, no file changed, before any DDS entity or basin model.
#   run_resume_cli_test.sh EVALUATOR
# Cases: no eval.csv, a cut last line, rows out of order, another run's
# evaluator.json, other --eval-rollouts, a completed summary.json.
set -euo pipefail
evaluator=$1
# shellcheck source=tests/process_lib.sh
source "$(dirname "${BASH_SOURCE[0]}")/../process_lib.sh"
run=$tmp/run
mkdir -p "$run"
header="stage,bound,episode,global_episode,env_steps,policy_version,success,verified_success,mean_return,std_return,mean_control_time,mean_impulse,wall_seconds,max_impulse,limit_violation_fraction"
row1="0,4,1,1,100,1,1,1,1,0,1,1,0.5,0,0"
row2="0,4,2,2,200,2,1,1,1,0,1,1,0.6,0,0"
refused() {  # EXPECTED
  local out rc=0 before
  before=$(cd "$run" && find . -type f -print0 | sort -z | xargs -0 -r md5sum)
  out=$("$evaluator" run --run-id rid --run-dir "$run" --eval-rollouts 30 --resume 2>&1) || rc=$?
  echo "($rc) $out"
  ((rc == 2)) || fail "exit $rc, expected 2: $out"
  [[ $(wc -l <<<"$out") -eq 1 ]] || fail "more than one line: $out"
  grep -q -- "$1" <<<"$out" || fail "expected '$1' in: $out"
  [[ $(cd "$run" && find . -type f -print0 | sort -z | xargs -0 -r md5sum) == "$before" ]] ||
    fail "a refused --resume changed the run directory"
}
refused "has no eval.csv"
printf '%s\n%s\n%s' "$header" "$row1" "$row2" >"$run/eval.csv"
refused "line 3: truncated"
printf '%s\n%s\n%s\n' "$header" "$row2" "$row1" >"$run/eval.csv"
refused "line 3: episode out of order"
printf '%s\n%s\n%s\n' "$header" "$row1" "$row2" >"$run/eval.csv"
echo '{"received":2,"evaluated":2,"rejected":0,"rewinds":0,"rewound_rows":0,"finished":false,"skipped_versions":[],"run_id":"other","eval_rollouts":30}' >"$run/evaluator.json"
refused "is of run 'other'"
echo '{"received":2,"evaluated":2,"rejected":0,"rewinds":0,"rewound_rows":0,"finished":false,"skipped_versions":[],"run_id":"rid","eval_rollouts":100}' >"$run/evaluator.json"
refused "evaluated with 100 rollouts"
rm "$run/evaluator.json"
echo '{"algo":"ddpg","from":"SA","to":"LA","seed":1,"eval_rollouts":30,"wall_seconds":1,"rejected":0,"refused_updates":0,"stages":[],"status":"completed","reason":""}' >"$run/summary.json"
refused "holds a completed run"
echo "PASS"
