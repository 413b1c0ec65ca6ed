# shellcheck shell=bash disable=SC2154
# Sourced by the multi-host test and benchmark (bash, set -euo pipefail):
# "hosts" that are network namespaces this file creates, joined by veth pairs
# to a bridge in one more (hub) namespace. Nothing is created in the caller's
# namespace and every address is our own (10.77.0.0/24):
#   ds       10.77.0.1  discovery server id 0
#   learner  10.77.0.2  learner + evaluator
#   actor1   10.77.0.3  actors
#   actor2   10.77.0.4  actors
#   ds2      10.77.0.5  discovery server id 1 (only when servers=2)
# Every DDS process runs through the deploy/ role scripts with
# --dds-discovery-server and --dds-interface <its address> (UDPv4 only, no
# shared memory, no multicast), so samples cross the veths. Every process and
# namespace (and so every link) is removed on exit, also on failure or
# interruption.
#
# Before sourcing set: repo learner actor evaluator model (paths), servers (1
# or 2), budget (seconds: the deadline). Gives: topology_up, in_ns, start_ds,
# start_actor, start_run, restart_learner, wait_for, wait_pid, wait_run,
# actor_exit, rx_tx, learner_episodes, monitor_progress, longest_pause, fail,
# now, plus, seconds_between, kill_host, emulate_link and stop_links (the
# userspace link emulator on an actor host's link, tests/multihost/linkem.py),
# and csv_col, csv_awk (tests/run_files.sh); variables tmp, hub, addr, pids,
# actor_pid, learner_pid, evaluator_pid, evaluator_flags.

# shellcheck source=tests/run_files.sh
source "$(dirname "${BASH_SOURCE[0]}")/../run_files.sh"
[[ $EUID -eq 0 ]] || { echo "SKIP: needs root for ip netns"; exit 77; }
command -v ip >/dev/null || { echo "SKIP: needs iproute2 (ip)"; exit 77; }
command -v fast-discovery-server >/dev/null || { echo "SKIP: needs fast-discovery-server (fastdds-tools)"; exit 77; }
bin=$(dirname "$learner")
for b in "$actor" "$evaluator"; do
  [[ $(dirname "$b") == "$bin" ]] || { echo "FAIL: learner, actor and evaluator must share a directory"; exit 1; }
done

id=$$
readonly topo_id=$$  # the namespaces' suffix (a caller's own $id cannot change what cleanup removes)
hosts=(ds learner actor1 actor2)
((servers == 2)) && hosts+=(ds2)
declare -A addr=([ds]=10.77.0.1 [learner]=10.77.0.2 [actor1]=10.77.0.3 [actor2]=10.77.0.4 [ds2]=10.77.0.5)
ns() { echo "attr-mh-$1-$topo_id"; }
hub=$(ns hub)
port=11811
run_id="multihost-$topo_id"
domain=$((id % 200 + 10))
tmp=$(mktemp -d)
pids=()
declare -A actor_pid=()  # LOGNAME of start_actor -> pid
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
deadline=$((SECONDS + budget))

fail() {
  echo "FAIL: $*" >&2
  for f in "$tmp"/*.log; do [[ -e $f ]] && { echo "--- $f" >&2; tail -n 15 "$f" >&2; }; done
  exit 1
}
now() { date +%s.%N; }

# The bridge and every host-side veth end live in the hub namespace; a link
# is cut with `ip -n "$hub" link set p-HOST down`.
topology_up() {
  ip netns add "$hub"
  ip -n "$hub" link add br0 type bridge
  ip -n "$hub" link set br0 up
  ip -n "$hub" link set lo up
  local h n err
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
}

in_ns() { local h=$1; shift; ip netns exec "$(ns "$h")" "$@"; }
# Processes start as `ip netns exec NS deploy/ROLE ... &`: ip and the role
# script exec, so $! is the process itself (a backgrounded shell function
# would be a subshell, and killing it would leave the process running).
server_list="${addr[ds]}:$port"
((servers == 2)) && server_list+=",${addr[ds2]}:$port"
# Discovery-server runs cannot be secured with Fast DDS 2.9 (README "DDS
# Security"): they say --dds-insecure. With secured=1 (before sourcing) every
# process uses --dds-peers and the credentials in $tmp/creds instead.
if ((${secured:-0})); then
  "$repo/deploy/security" init "$tmp/creds" --actors 4 >/dev/null
  role=(--run-id "$run_id" --dds-domain "$domain" --peers "${addr[learner]},${addr[actor1]},${addr[actor2]}"
    --bin "$bin" --dds-security "$tmp/creds")
  # With units=1 too: no such flags; each role's environment is its systemd
  # unit's plus the secured drop-in's (deploy/systemd, %i the actor id), with
  # the site's values an operator sets there (run id, domain, peers,
  # credentials folder, bin folder) replaced by this test's (unit_vars).
  ((${units:-0})) && role=()
else
  role=(--run-id "$run_id" --dds-domain "$domain" --discovery-server "$server_list" --bin "$bin" --dds-insecure)
fi

uenv=()
unit_vars() {  # UNIT INSTANCE: uenv=(KEY=VALUE...) for env(1), empty unless units=1
  uenv=()
  ((${units:-0})) || return 0
  local f
  for f in "$repo/deploy/systemd/$1" "$repo/deploy/systemd/secured/$1.d/secured.conf"; do
    [[ -f $f ]] || fail "$f is missing"
    mapfile -t -O "${#uenv[@]}" uenv < <(sed -n 's/^Environment=//p' "$f" | sed 's/^"\(.*\)"$/\1/; s/%i/'"$2"'/g')
  done
  uenv+=(ATTRACTOR_RUN_ID="$run_id" ATTRACTOR_DDS_DOMAIN="$domain" ATTRACTOR_BIN="$bin"
    ATTRACTOR_PEERS="${addr[learner]},${addr[actor1]},${addr[actor2]}" ATTRACTOR_SECURITY="$tmp/creds"
    ATTRACTOR_FLAGS=)
}

wait_for() {  # SECONDS COMMAND...: until COMMAND succeeds, at most SECONDS
  local until=$((SECONDS + $1))
  shift
  until "$@"; do
    ((SECONDS < until)) || return 1
    sleep 0.1
  done
}
listening() {  # HOST: a UDP socket on $port in HOST
  in_ns "$1" cat /proc/net/udp | awk -v p="$(printf ':%04X' "$port")" '$2 ~ p"$" { f = 1 } END { exit !f }'
}
start_ds() {  # HOST: deploy/discovery-server in HOST (ds: id 0, ds2: id 1), listening before it returns
  local h=$1 sid=0
  [[ $h == ds2 ]] && sid=1
  # XDG_RUNTIME_DIR: where it records its end (for a restart's wait), removed with $tmp
  ip netns exec "$(ns "$h")" env XDG_RUNTIME_DIR="$tmp" "$repo/deploy/discovery-server" --id "$sid" --listen "${addr[$h]}" --port "$port" \
    >>"$tmp/$h.out" 2>>"$tmp/$h.log" &
  pids+=($!)
  wait_for 20 listening "$h" || fail "fast-discovery-server does not listen on ${addr[$h]}:$port within 20 s"
}
start_actor() {  # HOST ACTOR_ID LOGNAME [FLAGS...]: deploy/actor in HOST, stderr to $tmp/LOGNAME.log
  local h=$1 aid=$2 log=$3
  shift 3
  unit_vars attractor-actor@.service "$aid"
  ip netns exec "$(ns "$h")" env "${uenv[@]}" "$repo/deploy/actor" "${role[@]}" --interface "${addr[$h]}" \
    --basin-model "$model" --idle-timeout "${actor_idle_timeout:-30}" --actor-id "$aid" --envs "${actor_envs:-1}" --seed 1 "$@" \
    >"$tmp/$log.out" 2>"$tmp/$log.log" &
  actor_pid[$log]=$!
  pids+=($!)
}
learner_flags=()
start_learner() {  # LOGNAME [MORE FLAGS...]: deploy/learner in ns learner with $learner_flags
  local log=$1
  shift
  unit_vars attractor-learner.service ""
  ip netns exec "$(ns learner)" env "${uenv[@]}" "$repo/deploy/learner" "${role[@]}" --interface "${addr[learner]}" \
    --basin-model "$model" --idle-timeout 30 "${learner_flags[@]}" "$@" \
    --run-dir "$tmp/run" >"$tmp/$log.out" 2>"$tmp/$log.log" &
  learner_pid=$!
  pids+=("$learner_pid")
}
start_run() {  # EVAL_ROLLOUTS LEARNER_FLAGS...: evaluator, then learner (ns learner)
  local rollouts=$1
  shift
  learner_flags=("$@")
  run_start=$SECONDS
  start_evaluator "$rollouts"
  start_learner learner
}
evaluator_flags=()  # more flags of start_evaluator's evaluator
start_evaluator() {  # EVAL_ROLLOUTS [LOGNAME [MORE FLAGS...]]: the evaluator in ns learner (log: evaluator)
  local log=${2:-evaluator}
  unit_vars attractor-evaluator.service ""
  ip netns exec "$(ns learner)" env "${uenv[@]}" "$repo/deploy/evaluator" "${role[@]}" --interface "${addr[learner]}" \
    --basin-model "$model" --idle-timeout "${evaluator_idle_timeout:-30}" --eval-rollouts "$1" --run-dir "$tmp/run" "${evaluator_flags[@]}" \
    "${@:3}" >"$tmp/$log.out" 2>"$tmp/$log.log" &
  evaluator_pid=$!
  pids+=("$evaluator_pid")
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
actor_exit() {  # LOGNAME: the actor of start_actor exits 0 (on the final snapshot) before the deadline
  local rc=0
  wait_pid "${actor_pid[$1]}" "the actor $1" || rc=$?
  ((rc == 0)) || fail "the actor $1 exited with status $rc"
}
rx_tx() {  # HOST: "RX_BYTES TX_BYTES" of its eth0
  in_ns "$1" cat /sys/class/net/eth0/statistics/rx_bytes /sys/class/net/eth0/statistics/tx_bytes | paste -sd' '
}

# The learner's progress: its episode lines so far (all stages, all of its
# logs: a resumed learner writes another). From the log on purpose: the pauses
# are timed per episode, which no run file records (eval.csv holds the
# evaluated ones only).
learner_episodes() { cat "$tmp"/learner*.log 2>/dev/null | grep -c 'episode [0-9]*\] version' || true; }
# In the background, "TIME EPISODES" every 0.1 s into $tmp/progress.txt.
monitor_progress() {
  while :; do
    printf '%s %s\n' "$(now)" "$(learner_episodes)"
    sleep 0.1
  done >"$tmp/progress.txt" &
  pids+=($!)
}
longest_pause() {  # FROM TO (times from now): the longest time in [FROM, TO] without a new learner episode
  awk -v a="$1" -v b="$2" '$1 >= a && $1 <= b {
      if (n == "") { t = $1; n = $2 } else if ($2 != n) { if ($1 - t > m) m = $1 - t; t = $1; n = $2 } }
    END { if (n != "" && b - t > m) m = b - t; printf "%.1f\n", m }' "$tmp/progress.txt"
}
seconds_between() { awk -v a="$1" -v b="$2" 'BEGIN { printf "%.1f", b - a }'; }
plus() { awk -v a="$1" -v b="$2" 'BEGIN { printf "%.3f", a + b }'; }  # TIME SECONDS
kill_host() {  # HOST: SIGKILL every process in HOST's namespace (prints their pids), wait until none is left
  local victims
  victims=$(ip netns pids "$(ns "$1")" | paste -sd' ')
  [[ -n $victims ]] || fail "no process runs in $1"
  # shellcheck disable=SC2086
  kill -KILL $victims 2>/dev/null || true  # one may have exited since (a helper of the role script)
  wait_for 5 bash -c "[[ -z \$(ip netns pids $(ns "$1")) ]]" || fail "processes survive SIGKILL in $1"
  echo "$victims"
}

# The discovery server(s) and one actor per actor host, all up (and met the
# server) before the learner starts: a short run would finish before an actor
# that joins late.
start_hosts() {
  start_ds ds
  ((servers == 2)) && start_ds ds2
  start_actor actor1 0 actor1
  start_actor actor2 1 actor2
  local h
  # Started: only its log says so (waiting for a policy).
  for h in actor1 actor2; do
    wait_for 20 grep -q "waiting for a policy" "$tmp/$h.log" || fail "the actor in $h did not start"
  done
  sleep 1
}

# The actor links' impairment (the kernel has no sch_netem): HOST's veth end
# p-HOST leaves the bridge and tests/multihost/linkem.py (in the hub
# namespace, seeded, bounded to SECONDS) forwards its frames to and from a TAP
# device t-HOST on the bridge, each direction with LOSS, DELAY ms +- JITTER ms
# (uniform; reorders). Its counters go to $tmp/linkem-HOST.json when it stops
# (stop_links, or its own deadline); the TAP goes with the process.
linkem_pids=()
emulate_link() {  # HOST SEED SECONDS [LOSS DELAY JITTER]
  local h=$1
  rm -f "$tmp/linkem-$h.ready"
  ip -n "$hub" link set "p-$h" nomaster
  ip -n "$hub" link set "p-$h" promisc on
  ip netns exec "$hub" /usr/bin/python3 "$(dirname "${BASH_SOURCE[0]}")/linkem.py" --port "p-$h" --tap "t-$h" \
    --seed "$2" --duration "$3" --loss "${4:-0.10}" --delay "${5:-50}" --jitter "${6:-20}" \
    --stats "$tmp/linkem-$h.json" --ready "$tmp/linkem-$h.ready" >"$tmp/linkem-$h.out" 2>"$tmp/linkem-$h.err" &
  pids+=($!)
  linkem_pids+=($!)
  wait_for 10 test -e "$tmp/linkem-$h.ready" || fail "linkem on p-$h did not start: $(cat "$tmp/linkem-$h.err")"
  ip -n "$hub" link set "t-$h" master br0 up
}
stop_links() {  # SIGTERM the emulators; they write their counters
  local p
  for p in "${linkem_pids[@]}"; do kill -TERM "$p" 2>/dev/null || true; done
  for p in "${linkem_pids[@]}"; do wait "$p" 2>/dev/null || true; done
  linkem_pids=()
}
