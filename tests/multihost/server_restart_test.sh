#!/usr/bin/env bash
# A discovery server SIGKILLed and restarted at once (README "Running across
# machines"), on loopback (127.0.0.1 only):
#   server_restart_test.sh REPO LEARNER ACTOR MODEL CASE
# deploy/discovery-server, a learner and an actor run (discovery-server
# clients with --dds-insecure); CHURN more actors start, contribute and are
# SIGKILLed one after another, so the server relays more discovery samples
# than a new server will have sent when the next peer starts. Then the server
# is SIGKILLed, started again at once, and a new actor (id 2) starts.
# CASE:
#   waits    the restarted server says it waits until its clients have
#            dropped the old one, and the new actor's trajectories are used
#            within 30 s
#   control  the file that records the old server's end is removed first, so
#            the new server answers at once: the learner, which still holds
#            the old server's lease, ignores what it relays and uses none of
#            the new actor's trajectories in 20 s (so the wait is what makes
#            the difference)
# Every process started here is killed on exit; every wait is bounded
# (CTest TIMEOUT 150).
set -euo pipefail
repo=$1 learner=$2 actor=$3 model=$4 case=$5
[[ $case == waits || $case == control ]] || { echo "FAIL: unknown case '$case'"; exit 1; }
command -v fast-discovery-server >/dev/null || { echo "SKIP: needs fast-discovery-server (fastdds-tools)"; exit 77; }
# shellcheck source=tests/process_lib.sh
source "$(dirname "${BASH_SOURCE[0]}")/../process_lib.sh"
churn=5
port=$((20000 + $$ % 20000))
common=(--run-id "restart-$case-$$" --dds-domain $(($$ % 200 + 10)) --dds-discovery-server "127.0.0.1:$port"
  --dds-interface 127.0.0.1 --dds-insecure --basin-model "$model" --idle-timeout 60)
export XDG_RUNTIME_DIR=$tmp  # where the server records its end
alive=$tmp/attractor-discovery-server.$(stat -L -c %i /proc/self/ns/net).127.0.0.1.$port.alive

start_server() {  # the wrapper and its fast-discovery-server in a process group of their own
  setsid "$repo/deploy/discovery-server" --listen 127.0.0.1 --port "$port" >>"$tmp/ds.out" 2>>"$tmp/ds.log" &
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
used() { grep -q "actor $1: first trajectory used" "$tmp/learner.log"; }

start_server
sleep 0.5
"$learner" "${common[@]}" --algo ddpg --bounds 4 --episodes 100000 --seed 1 --run-dir "$tmp/run" \
  >"$tmp/learner.out" 2>"$tmp/learner.log" &
pids+=($!)
"$actor" "${common[@]}" --actor-id 0 >"$tmp/actor0.out" 2>"$tmp/actor0.log" &
pids+=($!)
wait_for 30 used 0 || fail "the learner used no trajectory of actor 0"
for ((k = 1; k <= churn; k++)); do
  "$actor" "${common[@]}" --actor-id $((100 + k)) >"$tmp/churn$k.out" 2>"$tmp/churn$k.log" &
  p=$!
  pids+=($p)
  wait_for 30 used $((100 + k)) || fail "the learner used no trajectory of churn actor $((100 + k))"
  kill -KILL $p
  wait $p 2>/dev/null || true
done
echo "$churn actors started, contributed and were SIGKILLed"

kill -KILL -- "-$server"
wait_for 5 bash -c "! kill -0 $server 2>/dev/null" || fail "the server survived SIGKILL"
[[ -e $alive ]] || fail "the server did not record that it ran ($alive)"
[[ $case == control ]] && rm -f "$alive"
t0=$SECONDS
start_server
started_twice() { (($(grep -c "fast-discovery-server -i 0" "$tmp/ds.log") == 2)); }
wait_for 15 started_twice || fail "the server did not start again within 15 s"
echo "server SIGKILLed and started again; it ran after $((SECONDS - t0)) s"
"$actor" "${common[@]}" --actor-id 2 >"$tmp/actor2.out" 2>"$tmp/actor2.log" &
pids+=($!)

if [[ $case == waits ]]; then
  grep -q "waiting .* until its clients have dropped it" "$tmp/ds.log" || fail "the restarted server did not wait"
  wait_for 30 used 2 || fail "the new actor's trajectories were not used within 30 s of its start"
  echo "the new actor's trajectories used $((SECONDS - t0)) s after the restart began"
else
  ! grep -q "waiting" "$tmp/ds.log" || fail "the server waited although its record was removed"
  ! wait_for 20 used 2 || fail "the learner used the new actor's trajectories although it still held the old server's lease"
  echo "without the wait the learner used none of the new actor's trajectories in 20 s"
fi
echo PASS
