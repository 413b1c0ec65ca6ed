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
# Cases (the topology above is shared; CASE defaults to ddpg_smoke):
#   ddpg_smoke         the checks above.
#   actor_host_killed  fault drill: DDPG, F = 4 then 2, 500 episodes each; at
#                      the learner's episode 20 every process in actor1 gets
#                      SIGKILL, 2 s later a new actor (id 2) starts there.
#                      Checks: the run finishes (learner and evaluator exit
#                      0), eval.csv reaches verified success >= 0.9 at F = 4,
#                      the restarted actor contributed trajectories; prints
#                      what the fault cost (kill -> restarted actor's first
#                      policy, the learner's dds.json counts).
#   multihost_test.sh REPO LEARNER ACTOR EVALUATOR MODEL [CASE]
set -euo pipefail
repo=$1 learner=$2 actor=$3 evaluator=$4 model=$5 case_name=${6:-ddpg_smoke}
case $case_name in
  ddpg_smoke | actor_host_killed) ;;
  *) echo "FAIL: unknown case '$case_name' (ddpg_smoke, actor_host_killed)"; exit 1 ;;
esac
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

# Shared by the cases: helpers that start and wait for the roles.
wait_for() {  # SECONDS COMMAND...: until COMMAND succeeds, at most SECONDS
  local until=$((SECONDS + $1))
  shift
  until "$@"; do
    ((SECONDS < until)) || return 1
    sleep 0.1
  done
}
start_ds() {
  ATTRACTOR_DS_ID=0 in_ns ds "$repo/deploy/discovery-server" --listen "${addr[ds]}" --port "$port" \
    >"$tmp/ds.out" 2>"$tmp/ds.log" &
  pids+=($!)
  # The server listens before any client starts.
  wait_for 10 ds_listening ||
    fail "fast-discovery-server does not listen on ${addr[ds]}:$port"
}
ds_listening() { in_ns ds cat /proc/net/udp | awk -v p="$(printf ':%04X' "$port")" '$2 ~ p"$" { f = 1 } END { exit !f }'; }
start_actor() {  # HOST ACTOR_ID LOGNAME: deploy/actor in HOST, stderr to $tmp/LOGNAME.log
  in_ns "$1" "$repo/deploy/actor" "${role[@]}" --interface "${addr[$1]}" \
    --basin-model "$model" --idle-timeout 30 --actor-id "$2" --envs 1 --seed 1 \
    >"$tmp/$3.out" 2>"$tmp/$3.log" &
  pids+=($!)
}
start_run() {  # EVAL_ROLLOUTS LEARNER_FLAGS...: evaluator, then learner (ns learner)
  local rollouts=$1
  shift
  run_start=$SECONDS
  in_ns learner "$repo/deploy/evaluator" "${role[@]}" --interface "${addr[learner]}" \
    --basin-model "$model" --idle-timeout 30 --eval-rollouts "$rollouts" --run-dir "$tmp/run" \
    >"$tmp/evaluator.out" 2>"$tmp/evaluator.log" &
  evaluator_pid=$!
  pids+=("$evaluator_pid")
  in_ns learner "$repo/deploy/learner" "${role[@]}" --interface "${addr[learner]}" \
    --basin-model "$model" --idle-timeout 30 "$@" \
    --run-dir "$tmp/run" >"$tmp/learner.out" 2>"$tmp/learner.log" &
  learner_pid=$!
  pids+=("$learner_pid")
}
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
wait_run() {  # learner and evaluator exit 0, eval.csv has rows
  wait_pid "$learner_pid" attractor-learner || fail "the learner exited with status $?"
  wait_pid "$evaluator_pid" attractor-evaluator || fail "the evaluator exited with status $?"
  echo "run finished in $((SECONDS - run_start)) s"
  rows=$(($(wc -l <"$tmp/run/eval.csv") - 1))
  ((rows > 0)) || fail "eval.csv has no rows"
  echo "eval.csv: $rows rows; last: $(tail -n 1 "$tmp/run/eval.csv")"
}
actor_done() {  # LOGNAME: N of its "done: N trajectories" (actors exit on the final snapshot); "" at the deadline
  local n=""
  while ((SECONDS < deadline)); do
    n=$(sed -n 's/.*done: \([0-9]*\) trajectories.*/\1/p' "$tmp/$1.log")
    [[ -n $n ]] && break
    sleep 0.2
  done
  echo "$n"
}
rx_tx() {  # HOST: "RX_BYTES TX_BYTES" of its eth0
  in_ns "$1" cat /sys/class/net/eth0/statistics/rx_bytes /sys/class/net/eth0/statistics/tx_bytes | paste -sd' '
}

# The discovery server and one actor per actor host, both up (and met the
# server) before the learner starts: a short run would finish before an actor
# that joins late.
start_hosts() {
  start_ds
  start_actor actor1 0 actor1
  start_actor actor2 1 actor2
  for h in actor1 actor2; do
    wait_for 20 grep -q "waiting for a policy" "$tmp/$h.log" || fail "the actor in $h did not start"
  done
  sleep 1
}

case_ddpg_smoke() {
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

  declare -A before
  for h in actor1 actor2; do before[$h]=$(rx_tx "$h"); done

  start_hosts
  start_run 20 --algo ddpg --bounds 4 --episodes 40 --seed 1
  wait_run
  for h in actor1 actor2; do
    n=$(actor_done "$h")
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
}

# Fault drill: SIGKILL everything on the actor1 host mid-run, restart an actor there.
learner_episode() {  # the last N of the learner's "[F=4 episode N] version ..." lines (0: none yet)
  sed -n 's/.*\[F=4 episode \([0-9]*\)\] version.*/\1/p' "$tmp/learner.log" | tail -n 1 | grep . || echo 0
}
learner_at() {  # the learner's last "F=B episode N"
  sed -n 's/.*\[\(F=[0-9.]* episode [0-9]*\)\] version.*/\1/p' "$tmp/learner.log" | tail -n 1
}
reached_episode() { (($(learner_episode) >= $1)); }
case_actor_host_killed() {
  start_hosts
  start_run 20 --algo ddpg --bounds 4,2 --episodes 500 --seed 1
  wait_for 40 reached_episode 20 || fail "the learner did not reach episode 20 at F = 4 (at $(learner_episode))"
  local victims t_kill kill_ep t_first first ep_first n
  victims=$(ip netns pids "$(ns actor1)" | paste -sd' ')
  [[ -n $victims ]] || fail "no process runs in actor1 at episode 20"
  t_kill=$(date +%s.%N)
  kill_ep=$(learner_episode)
  # shellcheck disable=SC2086
  kill -KILL $victims
  echo "episode $kill_ep at F = 4: SIGKILL to every process in actor1 (pids $victims)"
  wait_for 5 bash -c "[[ -z \$(ip netns pids $(ns actor1)) ]]" || fail "processes survive SIGKILL in actor1"
  sleep 2
  start_actor actor1 2 actor1-restarted
  wait_for 30 grep -q "first policy" "$tmp/actor1-restarted.log" ||
    fail "the restarted actor in actor1 got no policy"
  t_first=$(date +%s.%N)
  first=$(grep -m1 "first policy" "$tmp/actor1-restarted.log")
  ep_first=$(learner_at)
  wait_run
  # Verified success (column 8) at F = 4 (column 2): the best row, the first episode (column 3)
  # at >= 0.9, the best after the kill and the stage's last row.
  read -r best ep90 after last <<<"$(awk -F, -v k="$kill_ep" 'NR > 1 && $2 + 0 == 4 {
      if ($8 > b) b = $8; if ($8 >= 0.9 && e == "") e = $3; if ($3 > k && $8 > a) a = $8; l = $8 }
    END { printf "%s %s %s %s\n", b + 0, (e == "" ? "-" : e), a + 0, l + 0 }' "$tmp/run/eval.csv")"
  echo "F = 4 verified success: best $best, first >= 0.9 at episode $ep90, best after the kill $after, last $last"
  [[ $ep90 != - ]] || fail "eval.csv never reaches verified success >= 0.9 at F = 4 (best $best)"
  # Recovery: the policies learned after the kill still succeed.
  awk -v a="$after" 'BEGIN { exit !(a >= 0.9) }' ||
    fail "after the kill the best verified success at F = 4 is $after < 0.9"
  for h in actor2 actor1-restarted; do
    n=$(actor_done "$h")
    ((${n:-0} > 0)) || fail "the actor $h contributed no trajectories (done: '${n}')"
    echo "$h: $n trajectories"
  done
  n=$(sed -n 's/.*done: \([0-9]*\) trajectories.*/\1/p' "$tmp/actor1.log")
  echo "actor1 (killed): ${n:-no 'done' line (killed)}"
  [[ -s $tmp/run/dds.json ]] || fail "the learner wrote no dds.json"
  echo "fault cost: $(awk -v a="$t_kill" -v b="$t_first" 'BEGIN { printf "%.1f", b - a }') s from the kill to the restarted actor's first policy" \
    "(learner F=4 episode $kill_ep -> ${ep_first:-?}; its log: ${first#*first policy: })"
  echo "dds.json: $(jq -c '{trajectories, used, stale, rejected, max_actors}' "$tmp/run/dds.json")"
}

"case_$case_name"
echo "PASS"
