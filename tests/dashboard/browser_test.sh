#!/usr/bin/env bash
# The dashboard in a real headless browser against a live distributed run:
#   browser_test.sh LEARNER ACTOR EVALUATOR MODEL OUT_DIR
# Starts `attractor-evaluator serve RUN_DIR --run-id ID --dds-domain D` on
# 127.0.0.1 (a free port), a second one for a run id nobody publishes, then a
# DDPG run (learner, evaluator, actors 0 and 1 on loopback DDS), and hands
# over to browser_test.py (chromium headless via chromedriver), which SIGKILLs
# actor 1 mid-run; this script then starts its replacement (as deploy/train
# does). The run must complete (learner and evaluator exit 0). Screenshots go
# to OUT_DIR (the build directory). Exit 77 (SKIP) without chromium,
# chromedriver or python3-selenium. Bounded: 110 s (CTest TIMEOUT 150).
set -euo pipefail
learner=$1 actor=$2 evaluator=$3 model=$4 out=$5
# (CHROMIUM and CHROMEDRIVER override the Debian paths, e.g. to see the SKIP.)
chromium=${CHROMIUM:-/usr/bin/chromium} chromedriver=${CHROMEDRIVER:-/usr/bin/chromedriver}
for need in "$chromium" "$chromedriver"; do
  [[ -x $need ]] || { echo "SKIP: $need is missing (apt-get install chromium chromium-driver)"; exit 77; }
done
/usr/bin/python3 -c 'import selenium' 2>/dev/null ||
  { echo "SKIP: python3-selenium is missing (apt-get install python3-selenium)"; exit 77; }

domain=$(($$ % 200 + 10))
run_id="dashboard-$$"
# shellcheck source=tests/process_lib.sh
source "$(dirname "${BASH_SOURCE[0]}")/../process_lib.sh"
deadline=$((SECONDS + 110))
mkdir -p "$out" "$tmp/$run_id"
run_dir=$tmp/$run_id
common=(--run-id "$run_id" --dds-domain "$domain" --basin-model "$model" --idle-timeout 30)

start_serve() {  # NAME ARGS...: sets url_NAME
  local name=$1
  shift
  "$evaluator" serve "$@" --listen 127.0.0.1:0 >"$tmp/serve-$name.out" 2>"$tmp/serve-$name.log" &
  pids+=($!)
  while ! grep -q '^serving http' "$tmp/serve-$name.out" 2>/dev/null; do
    kill -0 "$!" 2>/dev/null || fail "serve $name exited"
    ((SECONDS < deadline)) || fail "serve $name did not start"
    sleep 0.1
  done
  printf -v "url_$name" '%s' "$(sed -n 's/^serving \(http[^ ]*\).*/\1/p' "$tmp/serve-$name.out")"
}

start_actor() {  # ID LOG
  "$actor" "${common[@]}" --actor-id "$1" --envs 1 --seed 1 2>"$tmp/$2.log" &
  pids+=($!)
  last_actor=$!
}

start_serve run "$run_dir" --run-id "$run_id" --dds-domain "$domain"
start_serve nobody --run-id "nobody-$$" --dds-domain $(((domain + 100) % 200 + 10))
echo "dashboard: $url_run (run $run_id, DDS domain $domain); nobody: $url_nobody"

# A DDPG run long enough to watch: F = 4 then 2, 4 updates per env step.
"$evaluator" run "${common[@]}" --eval-rollouts 20 --run-dir "$run_dir" \
  >"$tmp/evaluator.out" 2>"$tmp/evaluator.log" &
evaluator_pid=$!
pids+=("$evaluator_pid")
"$learner" "${common[@]}" --algo ddpg --bounds 4,2 --episodes "${DASHBOARD_EPISODES:-100}" \
  --updates-per-step 4 --seed 1 --run-dir "$run_dir" >"$tmp/learner.out" 2>"$tmp/learner.log" &
learner_pid=$!
pids+=("$learner_pid")
start_actor 0 actor0
start_actor 1 actor1
killed_actor=$last_actor

/usr/bin/python3 "$(dirname "${BASH_SOURCE[0]}")/browser_test.py" --url "$url_run" \
  --run "$run_id" --run-dir "$run_dir" --kill-pid "$killed_actor" --marker "$tmp/killed" \
  --nobody-url "$url_nobody" --out "$out" --chromium "$chromium" --chromedriver "$chromedriver" >"$tmp/browser.out" 2>&1 &
browser_pid=$!
pids+=("$browser_pid")
# The replacement of the killed actor, as deploy/train restarts one.
while [[ ! -e $tmp/killed ]] && kill -0 "$browser_pid" 2>/dev/null; do
  ((SECONDS < deadline)) || fail "no kill before the deadline"
  sleep 0.1
done
[[ -e $tmp/killed ]] && start_actor 1 actor1-restarted && echo "actor 1 restarted"
rc=0
while kill -0 "$browser_pid" 2>/dev/null; do
  ((SECONDS < deadline)) || fail "the browser checks still run at the deadline"
  sleep 0.2
done
wait "$browser_pid" || rc=$?
cat "$tmp/browser.out"
((rc == 0)) || fail "browser checks failed (exit $rc)"
wait_exit learner "$learner_pid"
wait_exit evaluator "$evaluator_pid"
cat "$tmp/learner.out"
grep '^\[dds\]' "$tmp/learner.log" | tail -n 1 || true
ls -l "$out"/dashboard-*.png
echo "PASS: screenshots in $out"
