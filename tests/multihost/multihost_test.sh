#!/usr/bin/env bash
# Multi-host tests (issue 7): training across "hosts" that are network
# namespaces (tests/multihost/topology.sh: discovery server, learner +
# evaluator, two actor hosts, optionally a second discovery server; bridged
# veths, 10.77.0.0/24), every DDS process a discovery-server client over UDPv4.
#   multihost_test.sh REPO LEARNER ACTOR EVALUATOR MODEL CASE
# Cases:
#   ddpg_smoke         DDPG, F = 4, 40 episodes, --min-actors 2. Bad discovery flags exit 2
#                      with one line; the run finishes (learner and evaluator
#                      exit 0, eval.csv has rows); both actors contributed; the
#                      samples crossed the veths (namespaces share /dev/shm, so
#                      shared memory would bypass them): each actor interface
#                      receives > 100 KB (the policies) and sends > 20 KB (its
#                      trajectories).
# The fault drills run DDPG (F = 4 then 2, 500 episodes each, for
# learner_killed; F = 4 only, 6000 episodes, for the others: a fast learner
# does 3000 in ~11 s, too short for the fault, a late actor's join and its
# first trajectories) with the fault at the learner's F = 4 episode 20 (30
# for learner_killed). Each checks that the run finishes
# (learner and evaluator exit 0), that the best verified success at F = 4 after
# the fault is >= 0.9 (eval.csv), and prints what the fault cost: seconds, the
# learner's longest pause, trajectories stale or rejected (dds.json).
#   actor_host_killed  SIGKILL every process in actor1; 2 s later a new actor
#                      (id 2) starts there and must contribute.
#   link_cut           actor1's link is down for 10 s (its bridge port, like a
#                      pulled cable), then up: its actor (id 0) must have
#                      trajectories used again (within 20 s; the time is printed).
#   server_killed      SIGKILL the only discovery server (the learner goes on:
#                      episodes in the 5 s it is down; its longest pause in the
#                      first 2 s is printed); an actor (id 2) started
#                      2 s later, while it is down, must not find the learner;
#                      after 5 s the server restarts (deploy/discovery-server
#                      waits until 6 s after the kill, when the clients have
#                      dropped the old server), the new actor must join and
#                      contribute, and the run goes on throughout.
#   two_servers        two redundant servers (ds id 0, ds2 id 1); SIGKILL
#                      server 0: the learner goes on (episodes in the 3 s
#                      after the kill; its longest pause then and in the 3 s
#                      before are printed)
#                      and a new actor (id 2) started then joins through
#                      server 1 and contributes.
#   secured_peers      DDS Security across hosts (--dds-peers, no discovery
#                      server: Fast DDS 2.9 cannot secure one): a discovery-
#                      server process with credentials and one with neither
#                      credentials nor --dds-insecure are refused (exit 2, one
#                      line); learner, evaluator and two actors, each with its
#                      own identity, started a second apart, finish the run
#                      with both actors contributing and >= 0.9 verified at
#                      F = 4, policies and trajectories crossing the veths; an
#                      intruder on an actor host without credentials
#                      (--dds-insecure) gets no policy and is used by nobody.
#   secured_units      secured_peers with each role's DDS settings from its
#                      systemd unit and secured drop-in (deploy/systemd/secured:
#                      no discovery server, ATTRACTOR_PEERS, ATTRACTOR_SECURITY)
#                      instead of flags; the same checks.
#   learner_killed     SIGKILL the learner at episode 30 (checkpoints every 5
#                      episodes) and start it again with --resume 1 s later on
#                      the same host: it resumes at a checkpoint of stage 0,
#                      both remote actors (still running) contribute to the
#                      resumed learner, policy versions keep increasing.
# Outcomes come from the run files (eval.csv by column name, dds.json through
# jq), exit statuses and the interface counters. The logs are read only for
# what no run file holds: the learner's current episode and its per-episode
# progress (to time the faults and the pauses), when an actor got its first
# policy, when the learner used a given actor's trajectories again, where a
# resumed learner resumed. Each such place says so.
# Bounded: 110 s per case (CTest TIMEOUT 180 s).
set -euo pipefail
repo=$1 learner=$2 actor=$3 evaluator=$4 model=$5 case_name=${6:-ddpg_smoke}
cases="ddpg_smoke actor_host_killed link_cut server_killed two_servers learner_killed secured_peers secured_units"
[[ " $cases " == *" $case_name "* ]] || { echo "FAIL: unknown case '$case_name' ($cases)"; exit 1; }
servers=1
[[ $case_name == two_servers ]] && servers=2
secured=0
units=0
[[ $case_name == secured_peers || $case_name == secured_units ]] && secured=1
[[ $case_name == secured_units ]] && units=1
budget=160  # generous: the long drills run 6000 episodes, slower on a loaded machine
# shellcheck source=tests/multihost/topology.sh
source "$(dirname "${BASH_SOURCE[0]}")/topology.sh"
topology_up

# The learner's own episode, from its log: the fault's episode must be the one
# the learner is at (eval.csv lags it, and check_after counts only what came
# after the fault).
learner_episode() {  # the last N of the learner's "[F=4 episode N] version ..." lines (0: none yet)
  sed -n 's/.*\[F=4 episode \([0-9]*\)\] version.*/\1/p' "$tmp/learner.log" 2>/dev/null | tail -n 1 | grep . || echo 0
}
reached_episode() { (($(learner_episode) >= $1)); }
learner_said() { cat "$tmp"/learner*.log | grep -q -- "$1"; }  # TEXT: in a learner log (timing only)
drill_run() {  # BOUNDS EPISODES [FLAGS...]: hosts up, the run started, the learner at F = 4 episode 20
  start_hosts
  monitor_progress
  start_run 20 --algo ddpg --bounds "$1" --episodes "$2" --seed 1 "${@:3}"
  wait_for 40 reached_episode 20 || fail "the learner did not reach episode 20 at F = 4 (at $(learner_episode))"
}
check_after() {  # EPISODE: verified_success at F = 4 (bound) after EPISODE (episode) >= 0.9 in eval.csv
  local best
  best=$(csv_awk "$tmp/run/eval.csv" bound episode verified_success -- -v k="$1" '
    NR > 1 && $bound + 0 == 4 && $episode > k && $verified_success > b { b = $verified_success }
    END { print b + 0 }') || fail "eval.csv lacks a column"
  echo "F = 4: best verified success after episode $1: $best"
  awk -v a="$best" 'BEGIN { exit !(a >= 0.9) }' || fail "after the fault the best verified success at F = 4 is $best < 0.9"
}
check_contributed() {  # ACTOR_ID...: trajectories of these actors used by the (last) learner
  local a
  for a in "$@"; do
    jq -e --arg a "$a" '.used_per_actor[$a] > 0' "$tmp/run/dds.json" >/dev/null ||
      fail "actor $a has no used trajectories in dds.json: $(jq -c .used_per_actor "$tmp/run/dds.json")"
  done
  echo "dds.json: $(jq -c '{trajectories, used, stale, rejected, max_actors, used_per_actor}' "$tmp/run/dds.json")"
  (($(jq .rejected "$tmp/run/dds.json") == 0)) || fail "the learner rejected trajectories"
}
still_running() { kill -0 "$learner_pid" 2>/dev/null || fail "the run ended before the drill did (make it longer)"; }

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
  # --min-actors 2: the 40 episodes (~1 s) wait for both actors' discovery.
  start_run 20 --algo ddpg --bounds 4 --episodes 40 --seed 1 --min-actors 2
  wait_run
  check_contributed 0 1  # actor1 runs actor id 0, actor2 id 1
  for h in actor1 actor2; do
    actor_exit "$h"
    read -r rx0 tx0 <<<"${before[$h]}"
    read -r rx1 tx1 <<<"$(rx_tx "$h")"
    drx=$((rx1 - rx0)) dtx=$((tx1 - tx0))
    echo "$h (${addr[$h]}): eth0 RX +$drx bytes, TX +$dtx bytes"
    # In: policies (~70 KB each in float32); out: its trajectories (a few KB each).
    ((drx > 100000)) || fail "$h: only RX +$drx bytes crossed its veth (expected > 100 KB of policies)"
    ((dtx > 20000)) || fail "$h: only TX +$dtx bytes crossed its veth (expected > 20 KB of trajectories)"
    mc=$(in_ns "$h" cat /sys/class/net/eth0/statistics/multicast)
    echo "$h: multicast frames received on eth0: $mc"
  done
}

case_actor_host_killed() {
  # 6000 episodes: the run must outlast the 2 s pause, the restarted actor's
  # discovery (~2 s) and its first trajectories; 500 + 500 episodes at
  # F = 4, 2 took 4 s once the policy learned fast, and the restarted actor
  # joined after the end (CI of 2026-12-25).
  drill_run 4 6000
  local victims t_kill kill_ep t_first first n
  t_kill=$(now)
  kill_ep=$(learner_episode)
  victims=$(kill_host actor1)
  echo "episode $kill_ep at F = 4: SIGKILL to every process in actor1 (pids $victims)"
  sleep 2
  start_actor actor1 2 actor1-restarted
  # When it got its first policy: only its log says (a figure).
  wait_for 30 grep -qs "first policy" "$tmp/actor1-restarted.log" ||
    fail "the restarted actor in actor1 got no policy"
  t_first=$(now)
  still_running
  first=$(grep -m1 "first policy" "$tmp/actor1-restarted.log")
  wait_run
  check_after "$kill_ep"
  actor_exit actor2
  actor_exit actor1-restarted
  check_contributed 1 2
  echo "fault cost: $(seconds_between "$t_kill" "$t_first") s from the kill to the restarted actor's first policy" \
    "(2 s of it the pause before the restart; its log: ${first#*first policy: }); the learner's longest pause" \
    "in the 5 s after the kill: $(longest_pause "$t_kill" "$(plus "$t_kill" 5)") s"
}

case_link_cut() {
  # 6000 episodes: the run must outlast the 10 s cut and the reuse after it;
  # a learner that learns fast ends episodes in ~7 steps and did 3000 of them
  # in 11 s.
  drill_run 4 6000
  local cut_ep ep_cut t_up t_back back
  cut_ep=$(learner_episode)
  ep_cut=$(learner_episodes)
  ip -n "$hub" link set p-actor1 down
  echo "episode $cut_ep at F = 4: actor1's link cut"
  sleep 10
  still_running
  echo "during the 10 s cut the learner did $(($(learner_episodes) - ep_cut)) episodes (actor2 alone)"
  t_up=$(now)
  ip -n "$hub" link set p-actor1 up
  # The time of the reuse is in the learner's log only (dds.json: the totals).
  wait_for 20 learner_said "actor 0: trajectories used again" ||
    fail "actor1's trajectories were not used again within 20 s of the restore"
  t_back=$(now)
  back=$(seconds_between "$t_up" "$t_back")
  still_running
  echo "link restored: actor 0's trajectories used again after $back s ($(grep -h -m1 'actor 0: trajectories used again' "$tmp"/learner.log))"
  wait_run
  check_after "$cut_ep"
  check_contributed 0 1
  echo "fault cost: 10 s of actor1's production; $back s from the restore to its next used trajectory;" \
    "stale $(jq .stale "$tmp/run/dds.json") trajectories in the whole run (its queued ones among them)"
}

case_server_killed() {
  drill_run 4 6000
  local kill_ep t_kill t_restart t_join pause
  kill_ep=$(learner_episode)
  t_kill=$(now)
  echo "episode $kill_ep at F = 4: the discovery server SIGKILLed (pid $(kill_host ds))"
  sleep 2
  pause=$(longest_pause "$t_kill" "$(now)")
  start_actor actor2 2 actor-new
  sleep 3
  still_running
  # Matched peers go on while the server is down (the pause is printed, not asserted).
  (($(learner_episode) > kill_ep)) || fail "the learner did no episode in the 5 s the server was down"
  # Whether (and when) the new actor got a policy: only its log says.
  ! grep -qs "first policy" "$tmp/actor-new.log" ||
    fail "an actor found the learner while the only discovery server was down"
  echo "server down 5 s: the learner's longest pause in its first 2 s $pause s; a new actor (id 2)" \
    "started after 2 s has not found the learner"
  t_restart=$(now)
  start_ds ds
  wait_for 20 grep -qs "first policy" "$tmp/actor-new.log" || fail "the new actor got no policy within 20 s of the server's restart"
  t_join=$(now)
  wait_for 10 learner_said "actor 2: first trajectory used" || fail "the new actor's trajectories were not used"
  still_running
  echo "server restarted: the new actor's first policy $(seconds_between "$t_restart" "$t_join") s later"
  wait_run
  check_after "$kill_ep"
  check_contributed 0 1 2
  echo "fault cost: no new peer can join while the server is down; matched peers go on (longest pause $pause s);" \
    "$(seconds_between "$t_restart" "$t_join") s from the restart to the new actor's first policy"
}

case_two_servers() {
  drill_run 4 6000
  local kill_ep t_kill t_new t_join pause base
  # The learner's normal gaps: its longest pause in 3 s before the fault.
  sleep 3
  base=$(longest_pause "$(plus "$(now)" -3)" "$(now)")
  kill_ep=$(learner_episode)
  t_kill=$(now)
  echo "episode $kill_ep at F = 4: discovery server 0 SIGKILLed (pid $(kill_host ds); server 1 on ${addr[ds2]} stays)"
  sleep 3
  still_running
  (($(learner_episode) > kill_ep)) || fail "the learner did no episode in the 3 s after server 0 died"
  pause=$(longest_pause "$t_kill" "$(now)")
  echo "server 0 down: the learner's longest pause in the next 3 s $pause s (in the 3 s before: $base s)"
  t_new=$(now)
  start_actor actor2 2 actor-new
  wait_for 20 grep -qs "first policy" "$tmp/actor-new.log" || fail "a new actor found no learner through server 1"
  t_join=$(now)
  wait_for 10 learner_said "actor 2: first trajectory used" || fail "the new actor's trajectories were not used"
  still_running
  echo "a new actor's first policy $(seconds_between "$t_new" "$t_join") s after its start" \
    "($(grep -m1 'first policy' "$tmp/actor-new.log" | sed 's/.*first policy: //'))"
  wait_run
  check_after "$kill_ep"
  check_contributed 0 1 2
}

case_secured_peers() {
  local rc
  for bad in "--dds-discovery-server ${addr[ds]}:$port --dds-security $tmp/creds" \
    "--dds-discovery-server ${addr[ds]}:$port" "--dds-peers ${addr[actor1]}"; do
    set +e
    # shellcheck disable=SC2086
    in_ns learner timeout 10 "$actor" --run-id "$run_id" --actor-id 9 --dds-interface "${addr[learner]}" \
      $bad >"$tmp/bad.out" 2>"$tmp/bad.err"
    rc=$?
    set -e
    ((rc == 2)) || fail "attractor-actor $bad: exit $rc, expected 2"
    (($(wc -l <"$tmp/bad.err") == 1)) || fail "attractor-actor $bad: not one line: $(cat "$tmp/bad.err")"
    grep -qE "cannot secure a discovery server|without credentials" "$tmp/bad.err" ||
      fail "attractor-actor $bad: $(cat "$tmp/bad.err")"
    echo "refused ($bad): $(cat "$tmp/bad.err")"
  done

  declare -A before
  for h in actor1 actor2; do before[$h]=$(rx_tx "$h"); done
  # Secured participants that start in the same instant sometimes never
  # authenticate each other (Fast DDS 2.9, README "DDS Security"): the
  # learner first, then the others a second apart. 600 episodes: the run must
  # outlast the second actor's start and authentication (200 took 5 s once
  # the policy learned fast, and the second actor contributed nothing).
  learner_flags=(--algo ddpg --bounds 4 --episodes 600 --seed 1)
  run_start=$SECONDS
  start_learner learner
  sleep 1
  start_evaluator 20
  sleep 1
  start_actor actor1 0 actor1
  sleep 1
  start_actor actor2 1 actor2
  # An intruder on actor2's host, without credentials.
  in_ns actor2 "$actor" --run-id "$run_id" --dds-domain "$domain" --dds-peers "${addr[learner]},${addr[actor2]}" \
    --dds-interface "${addr[actor2]}" --dds-insecure --basin-model "$model" --idle-timeout 15 --actor-id 7 \
    >"$tmp/intruder.out" 2>"$tmp/intruder.log" &
  local intruder=$!
  pids+=("$intruder")
  wait_run
  check_contributed 0 1
  check_after 0
  jq -e '.used_per_actor["7"] == null' "$tmp/run/dds.json" >/dev/null || fail "the intruder's trajectories were used"
  for h in actor1 actor2; do
    actor_exit "$h"
    read -r rx0 tx0 <<<"${before[$h]}"
    read -r rx1 tx1 <<<"$(rx_tx "$h")"
    echo "$h (${addr[$h]}): eth0 RX +$((rx1 - rx0)) bytes, TX +$((tx1 - tx0)) bytes"
    ((rx1 - rx0 > 100000)) || fail "$h: only RX +$((rx1 - rx0)) bytes crossed its veth"
    ((tx1 - tx0 > 20000)) || fail "$h: only TX +$((tx1 - tx0)) bytes crossed its veth"
  done
  rc=0
  wait_pid "$intruder" "the intruder" || rc=$?
  ((rc != 0)) || fail "the intruder exited 0"
  ! grep -q "first policy" "$tmp/intruder.log" || fail "the intruder received a policy"
  echo "intruder without credentials: exit $rc, $(tail -n 1 "$tmp/intruder.log")"
}

case_learner_killed() {
  drill_run 4,2 500 --checkpoint-every 5
  wait_for 40 reached_episode 30 || fail "the learner did not reach episode 30 at F = 4"
  local kill_ep t_kill t_first line stage episode
  kill_ep=$(learner_episode)
  t_kill=$(now)
  kill -KILL "$learner_pid"
  wait_pid "$learner_pid" attractor-learner || true
  echo "episode $kill_ep at F = 4: the learner SIGKILLed; the actors on actor1 and actor2 keep running"
  [[ -s $tmp/run/checkpoint.pb ]] || fail "no checkpoint after $kill_ep episodes"
  sleep 1
  start_learner learner-resumed --resume
  # When the resumed learner used a trajectory and where it resumed: only its log says.
  wait_for 30 grep -q "actor [01]: first trajectory used" "$tmp/learner-resumed.log" ||
    fail "the resumed learner used no trajectory within 30 s"
  t_first=$(now)
  line=$(grep -m1 '^resumed from' "$tmp/learner-resumed.log") || fail "the learner did not resume"
  echo "$line"
  read -r stage episode <<<"$(sed -n 's/.*stage \([0-9]*\), episode \([0-9]*\),.*/\1 \2/p' <<<"$line")"
  ((stage == 0 && episode >= 20)) || fail "resumed at stage $stage episode $episode, expected stage 0, episode >= 20"
  wait_run
  check_after "$kill_ep"
  check_contributed 0 1
  csv_awk "$tmp/run/eval.csv" policy_version -- '
    NR > 2 && $policy_version + 0 < prev + 0 { bad = 1 }
    NR > 1 { prev = $policy_version; if ($policy_version + 0 >= 2^40) r++ }
    END { exit bad || r == 0 }' || fail "policy versions did not keep increasing across the restart"
  echo "fault cost: $(seconds_between "$t_kill" "$t_first") s from the kill to the resumed learner's first used trajectory" \
    "(1 s of it the pause before the restart); episodes $((episode + 1))..$kill_ep redone;" \
    "stale in the resumed learner: $(jq .stale "$tmp/run/dds.json")"
}

case_secured_units() {
  case_secured_peers
  # The commands the role scripts printed: peers and credentials came from the
  # units' environment (no such flag was given).
  local log line
  for log in learner evaluator actor1 actor2; do
    line=$(grep -m 1 '^deploy/[a-z]*: ' "$tmp/$log.log") || fail "$log: no command printed"
    [[ $line == *"--dds-peers ${addr[learner]},${addr[actor1]},${addr[actor2]}"* &&
      $line == *"--dds-security $tmp/creds"* && $line != *--dds-discovery-server* &&
      $line != *--dds-insecure* ]] || fail "$log: not the secured unit's command: $line"
    echo "$log: $line"
  done
}

"case_$case_name"
echo "PASS"
