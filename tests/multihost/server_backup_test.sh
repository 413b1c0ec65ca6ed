#!/usr/bin/env bash
# deploy/discovery-server --backup when the kill cut its database file
# (README "Running across machines"), on loopback (127.0.0.1 only):
#   server_backup_test.sh REPO LEARNER ACTOR MODEL CASE
# A backup server, a learner and an actor run (discovery-server clients with
# --dds-insecure); once the server's database holds the learner's Policy
# writer the server is SIGKILLed and its database file emptied, as a kill
# while Fast DDS 2.9 rewrites it in place leaves it. The server restarts on
# the same folder and a new actor (id 2) starts.
# CASE:
#   restored   the last complete copy is there: the server says it restored
#              it, and the new actor gets a policy within 30 s and its
#              trajectories are used
#   control    the copy is removed too: the new actor finds no learner in 15 s
#              (so the copy is what makes the difference)
# Every process started here is killed on exit; bounded (90 s).
set -euo pipefail
repo=$1 learner=$2 actor=$3 model=$4 case=$5
[[ $case == restored || $case == control ]] || { echo "FAIL: unknown case '$case'"; exit 1; }
command -v fast-discovery-server >/dev/null || { echo "SKIP: needs fast-discovery-server (fastdds-tools)"; exit 77; }
# shellcheck source=tests/process_lib.sh
source "$(dirname "${BASH_SOURCE[0]}")/../process_lib.sh"
deadline=$((SECONDS + 90))
port=$((20000 + $$ % 20000))
common=(--run-id "backup-$case-$$" --dds-domain $(($$ % 200 + 10)) --dds-discovery-server "127.0.0.1:$port"
  --dds-interface 127.0.0.1 --dds-insecure --basin-model "$model" --idle-timeout 40)
db=$tmp/ds/server-44-53-00-5f-45-50-52-4f-53-49-4d-41.json
copy=$tmp/ds/.server-44-53-00-5f-45-50-52-4f-53-49-4d-41.json.complete

start_server() {  # the wrapper and its fast-discovery-server in a process group of their own
  setsid "$repo/deploy/discovery-server" --listen 127.0.0.1 --port "$port" --backup "$tmp/ds" \
    >>"$tmp/ds.out" 2>>"$tmp/ds.log" &
  server=$!
  pids+=("-$server")
}
wait_for() {  # SECONDS COMMAND...: until COMMAND succeeds, at most SECONDS
  local until=$((SECONDS + $1))
  shift
  until "$@"; do
    ((SECONDS < until)) || return 1
    sleep 0.2
  done
}
copy_has_learner() { jq -e '[.writers[] | select(.topic == "attractor/Policy")] | length > 0' "$copy" >/dev/null 2>&1; }

start_server
sleep 0.5
"$learner" "${common[@]}" --algo ddpg --bounds 4 --episodes 100000 --seed 1 --run-dir "$tmp/run" \
  >"$tmp/learner.out" 2>"$tmp/learner.log" &
pids+=($!)
"$actor" "${common[@]}" --actor-id 0 >"$tmp/actor0.out" 2>"$tmp/actor0.log" &
pids+=($!)
wait_for 30 grep -q "first trajectory used" "$tmp/learner.log" || fail "the learner used no trajectory"
wait_for 10 copy_has_learner || fail "the server's last complete copy never held the learner's Policy writer"
sleep 1

kill -KILL -- "-$server"
wait_for 5 bash -c "! kill -0 $server 2>/dev/null" || fail "the server survived SIGKILL"
: >"$db"
[[ $case == control ]] && rm -f "$copy"
echo "server SIGKILLed; its database file emptied ($case)"
start_server
sleep 0.5
"$actor" "${common[@]}" --actor-id 2 >"$tmp/actor2.out" 2>"$tmp/actor2.log" &
pids+=($!)

if [[ $case == restored ]]; then
  grep -q "restored the last complete copy" "$tmp/ds.log" || fail "the server did not restore its last complete copy"
  t0=$SECONDS
  wait_for 30 grep -q "first policy" "$tmp/actor2.log" || fail "the new actor got no policy within 30 s"
  echo "the new actor's first policy $((SECONDS - t0)) s after the restart"
  wait_for 15 grep -q "actor 2: first trajectory used" "$tmp/learner.log" || fail "the new actor's trajectories were not used"
else
  ! grep -q "restored" "$tmp/ds.log" || fail "the server restored a copy that was removed"
  ! wait_for 15 grep -q "first policy" "$tmp/actor2.log" ||
    fail "the new actor found the learner although the server's database was lost"
  echo "without the copy the new actor found no learner in 15 s"
fi
echo PASS
