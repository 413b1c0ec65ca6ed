#!/usr/bin/env bash
# Multi-host smoke test (issue 7): a short DDPG training across four "hosts",
# each a network namespace this test creates, joined by veth pairs to a bridge
# in a fifth (hub) namespace; nothing is created in the host's namespace and
# every address is the test's own (10.77.0.0/24):
#   ds       10.77.0.1  deploy/discovery-server (fast-discovery-server -i 0)
#   learner  10.77.0.2  deploy/learner + deploy/evaluator (DDPG, F = 4, 40 episodes)
#   actor1   10.77.0.3  deploy/actor, actor id 0
#   actor2   10.77.0.4  deploy/actor, actor id 1
# every DDS process with --dds-discovery-server 10.77.0.1:PORT --dds-interface
# <its address> (UDPv4 only, no shared memory, no multicast). Checks: bad
# discovery flags exit 2 with one line; the run finishes (learner and
# evaluator exit 0, eval.csv has rows); both actors contributed trajectories;
# the samples crossed the veths (namespaces share /dev/shm, so shared memory
# would bypass them): each actor interface receives more than 100 KB (the
# policies) and sends more than 20 KB (its trajectories). Every process and namespace (and so every link) is removed on exit,
# also on failure or interruption; the whole test is bounded (110 s).
#   multihost_test.sh REPO LEARNER ACTOR EVALUATOR MODEL
set -euo pipefail
repo=$1 learner=$2 actor=$3 evaluator=$4 model=$5
[[ $EUID -eq 0 ]] || { echo "SKIP: needs root for ip netns"; exit 77; }
command -v ip >/dev/null || { echo "SKIP: needs iproute2 (ip)"; exit 77; }
command -v fast-discovery-server >/dev/null || { echo "SKIP: needs fast-discovery-server (fastdds-tools)"; exit 77; }
bin=$(dirname "$learner")
for b in "$actor" "$evaluator"; do
  [[ $(dirname "$b") == "$bin" ]] || { echo "FAIL: learner, actor and evaluator must share a directory"; exit 1; }
done

id=$$
hosts=(ds learner actor1 actor2)
declare -A addr=([ds]=10.77.0.1 [learner]=10.77.0.2 [actor1]=10.77.0.3 [actor2]=10.77.0.4)
ns() { echo "attr-mh-$1-$id"; }
hub=$(ns hub)
port=11811
run_id="multihost-$id"
domain=$((id % 200 + 10))
tmp=$(mktemp -d)
pids=()
cleanup() {
  for p in "${pids[@]}"; do kill -KILL "$p" 2>/dev/null || true; done
  wait 2>/dev/null || true
  for h in "${hosts[@]}" hub; do
    local n
    n=$(ns "$h")
    # Anything still running inside our own namespaces (started by this test).
    for p in $(ip netns pids "$n" 2>/dev/null); do kill -KILL "$p" 2>/dev/null || true; done
    ip netns del "$n" 2>/dev/null || true
  done
  rm -rf "$tmp"
}
trap cleanup EXIT
trap 'exit 130' INT TERM
deadline=$((SECONDS + 110))

fail() {
  echo "FAIL: $*" >&2
  for f in "$tmp"/*.log; do [[ -e $f ]] && { echo "--- $f" >&2; tail -n 15 "$f" >&2; }; done
  exit 1
}

# Topology: the bridge and every host-side veth end live in the hub namespace.
ip netns add "$hub"
ip -n "$hub" link add br0 type bridge
ip -n "$hub" link set br0 up
ip -n "$hub" link set lo up
for h in "${hosts[@]}"; do
  n=$(ns "$h")
  ip netns add "$n"
  ip netns exec "$n" sysctl -qw net.ipv6.conf.all.disable_ipv6=1
  ip netns exec "$n" sysctl -qw net.ipv6.conf.default.disable_ipv6=1
  ip -n "$n" link set lo up
  ip -n "$hub" link add "p-$h" type veth peer name eth0 netns "$n"
  ip -n "$hub" link set "p-$h" master br0 up
  ip -n "$n" addr add "${addr[$h]}/24" dev eth0
  ip -n "$n" link set eth0 up
done
# The network works before DDS starts: a TCP connect to a closed port of the
# ds host is refused at once when it is reachable (no ping needed).
for h in learner actor1 actor2; do
  err=$(ip netns exec "$(ns "$h")" timeout 3 bash -c "exec 3<>/dev/tcp/${addr[ds]}/9" 2>&1 || true)
  [[ $err == *refused* ]] || fail "$h cannot reach ${addr[ds]}: ${err:-timeout}"
done

in_ns() { local h=$1; shift; ip netns exec "$(ns "$h")" "$@"; }
role=(--run-id "$run_id" --dds-domain "$domain" --discovery-server "${addr[ds]}:$port" --bin "$bin")

# Bad input: one line, exit 2, before any DDS entity exists.
for bad in "--dds-discovery-server ${addr[ds]}:$port" "--dds-discovery-server ${addr[ds]} --dds-interface ${addr[learner]}" \
  "--dds-discovery-server 10.77.0.1:99999 --dds-interface ${addr[learner]}"; do
  set +e
  # shellcheck disable=SC2086
  in_ns learner timeout 10 "$actor" --run-id "$run_id" --actor-id 9 $bad >"$tmp/bad.out" 2>"$tmp/bad.err"
  rc=$?
  set -e
  ((rc == 2)) || fail "attractor-actor $bad: exit $rc, expected 2"
  (($(wc -l <"$tmp/bad.err") == 1)) || fail "attractor-actor $bad: not one line: $(cat "$tmp/bad.err")"
  echo "bad input ($bad): $(cat "$tmp/bad.err")"
done

rx_tx() {  # HOST: "RX_BYTES TX_BYTES" of its eth0
  in_ns "$1" cat /sys/class/net/eth0/statistics/rx_bytes /sys/class/net/eth0/statistics/tx_bytes | paste -sd' '
}
declare -A before
for h in actor1 actor2; do before[$h]=$(rx_tx "$h"); done

ATTRACTOR_DS_ID=0 in_ns ds "$repo/deploy/discovery-server" --listen "${addr[ds]}" --port "$port" \
  >"$tmp/ds.out" 2>"$tmp/ds.log" &
pids+=($!)
wait_for() {  # SECONDS COMMAND...: until COMMAND succeeds, at most SECONDS
  local until=$((SECONDS + $1))
  shift
  until "$@"; do
    ((SECONDS < until)) || return 1
    sleep 0.1
  done
}
# The server listens before any client starts.
ds_listening() { in_ns ds cat /proc/net/udp | awk -v p="$(printf ':%04X' "$port")" '$2 ~ p"$" { f = 1 } END { exit !f }'; }
wait_for 10 ds_listening ||
  fail "fast-discovery-server does not listen on ${addr[ds]}:$port"
k=0
for h in actor1 actor2; do
  in_ns "$h" "$repo/deploy/actor" "${role[@]}" --interface "${addr[$h]}" \
    --basin-model "$model" --idle-timeout 30 --actor-id "$k" --envs 1 --seed 1 \
    >"$tmp/$h.out" 2>"$tmp/$h.log" &
  pids+=($!)
  k=$((k + 1))
done
# Both actors are up (and have met the server) before the learner starts:
# a 40-episode run takes a few seconds, an actor joining late would miss it.
for h in actor1 actor2; do
  wait_for 20 grep -q "waiting for a policy" "$tmp/$h.log" || fail "the actor in $h did not start"
done
sleep 1
in_ns learner "$repo/deploy/evaluator" "${role[@]}" --interface "${addr[learner]}" \
  --basin-model "$model" --idle-timeout 30 --eval-rollouts 20 --run-dir "$tmp/run" \
  >"$tmp/evaluator.out" 2>"$tmp/evaluator.log" &
evaluator_pid=$!
pids+=("$evaluator_pid")
in_ns learner "$repo/deploy/learner" "${role[@]}" --interface "${addr[learner]}" \
  --basin-model "$model" --idle-timeout 30 --algo ddpg --bounds 4 --episodes 40 --seed 1 \
  --run-dir "$tmp/run" >"$tmp/learner.out" 2>"$tmp/learner.log" &
learner_pid=$!
pids+=("$learner_pid")

wait_pid() {  # PID NAME: its exit status; failure at the deadline
  local rc
  while kill -0 "$1" 2>/dev/null; do
    ((SECONDS < deadline)) || fail "$2 still runs at the deadline"
    sleep 0.2
  done
  set +e
  wait "$1"
  rc=$?
  set -e
  return "$rc"
}
start=$SECONDS
wait_pid "$learner_pid" attractor-learner || fail "the learner exited with status $?"
wait_pid "$evaluator_pid" attractor-evaluator || fail "the evaluator exited with status $?"
echo "run finished in $((SECONDS - start)) s"
rows=$(($(wc -l <"$tmp/run/eval.csv") - 1))
((rows > 0)) || fail "eval.csv has no rows"
echo "eval.csv: $rows rows; last: $(tail -n 1 "$tmp/run/eval.csv")"
for h in actor1 actor2; do
  n=""
  while ((SECONDS < deadline)); do  # actors exit on the final snapshot
    n=$(sed -n 's/.*done: \([0-9]*\) trajectories.*/\1/p' "$tmp/$h.log")
    [[ -n $n ]] && break
    sleep 0.2
  done
  ((${n:-0} > 0)) || fail "the actor in $h contributed no trajectories (done: '${n}')"
  read -r rx0 tx0 <<<"${before[$h]}"
  read -r rx1 tx1 <<<"$(rx_tx "$h")"
  drx=$((rx1 - rx0)) dtx=$((tx1 - tx0))
  echo "$h (${addr[$h]}): $n trajectories; eth0 RX +$drx bytes, TX +$dtx bytes"
  # In: policies (~70 KB each in float32); out: its trajectories (a few KB each).
  ((drx > 100000)) || fail "$h: only RX +$drx bytes crossed its veth (expected > 100 KB of policies)"
  ((dtx > 20000)) || fail "$h: only TX +$dtx bytes crossed its veth (expected > 20 KB of trajectories)"
  mc=$(in_ns "$h" cat /sys/class/net/eth0/statistics/multicast)
  echo "$h: multicast frames received on eth0: $mc"
done
echo "PASS"
