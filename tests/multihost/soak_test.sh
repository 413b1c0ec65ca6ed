#!/usr/bin/env bash
# Chaos soak (issue #16 item 6): a 3-stage run (F = 4, 3, 2) of ALGO (ddpg or
# cem) with 4 actors, each on its own actor host whose link is impaired by the
# userspace link emulator (tests/multihost/linkem.py; the kernel has no
# sch_netem): every frame, each direction, 10% lost, else delayed 50 +- 20 ms
# (uniform; reorders). Meanwhile, seeded (SOAK_SEED, default 1):
#   - an actor SIGKILLed every 5-15 s and a new one (next actor id) started on
#     its host at once, until 90% of the run's episodes;
#   - at 25% of the episodes: the learner SIGKILLed, restarted with --resume
#     1 s later (checkpoints every 5 episodes);
#   - at 45%: the discovery server SIGKILLed and started again 3 s later
#     (deploy/discovery-server then waits until 6 s after the kill, when its
#     clients have dropped the old server);
#   - at 65%: the evaluator SIGKILLed and restarted with --resume 1 s later
#     (only if this attractor-evaluator has --resume; otherwise the table says
#     "not injected" and the soak does not pretend it was).
# Requires: learner and evaluator exit 0, summary.json status "completed",
# every stage's final verified success >= 0.9 (deploy/train's default settings: --reward boundary-truth, DDPG also --ddpg-preact-penalty 0.01), eval.csv has every episode of
# every stage exactly once, and every trajectory each actor incarnation
# published is accounted for (README "Chaos soak"): from its log (actors run
# with --log-published) and the envelope sequence numbers the learners saw
# (dds.json "writers", and the killed learner's last dds.json), published =
# used + stale + rejected (final learner) + before the final learner (taken
# by the killed one, or lost with it) + lost with a killed actor + after the
# learner's end; the final learner's used + stale + rejected must equal what
# it took from the writers, no trajectory may be missing inside a surviving
# actor's sequence, and no learner may have seen a sequence number an actor
# did not log (one of slack for an actor SIGKILLed between its write and its
# log line). Prints the faults and the time each cost (the learner's longest
# pause after it; for restarts, the time until the new process worked).
# Outcomes are asserted; timings only printed.
#   soak_test.sh REPO LEARNER ACTOR EVALUATOR MODEL ALGO
# Bounded: SOAK_BUDGET seconds (default 420; CTest TIMEOUT 600).
set -euo pipefail
repo=$1 learner=$2 actor=$3 evaluator=$4 model=$5 algo=${6:-ddpg}
case $algo in
  # 750: the faults need the run to last (~50 s); 150 a stage ended in 8 s
  # once the learner learned fast, before the evaluator's kill at 65%.
  ddpg) episodes=${SOAK_EPISODES:-750} ;;
  cem) episodes=${SOAK_EPISODES:-40} ;;
  *) echo "FAIL: ALGO is ddpg or cem, not '$algo'"; exit 1 ;;
esac
servers=1
budget=${SOAK_BUDGET:-420}
seed=${SOAK_SEED:-1}
bounds=4,3,2
stages=3
rollouts=100
# shellcheck source=tests/multihost/topology.sh
source "$(dirname "${BASH_SOURCE[0]}")/topology.sh"
# SOAK_KEEP=DIR: the logs and the run directory are copied there on exit.
if [[ -n ${SOAK_KEEP:-} ]]; then
  keep() { mkdir -p "$SOAK_KEEP" && { cp -r "$tmp"/. "$SOAK_KEEP"/ 2>/dev/null || true; }; }
  trap 'keep; cleanup' EXIT
fi
# Two more actor hosts: one actor host per actor, each with its own link.
hosts+=(actor3 actor4)
addr[actor3]=10.77.0.6
addr[actor4]=10.77.0.7
actor_hosts=(actor1 actor2 actor3 actor4)
RANDOM=$seed
t_start=$(now)
at() { seconds_between "$t_start" "${1:-$(now)}"; }  # seconds since the start

# Lossy links: every DDS process sends datagrams of at most one frame (1472
# bytes of UDP payload on the 1500-byte MTU; larger samples go as RTPS
# fragments, so a lost frame costs one fragment instead of a whole 64 KB
# datagram), and reliable writers heartbeat every 0.1 s (Fast DDS: 3 s), so a
# lost last fragment is repaired soon.
role+=(--dds-max-message 1472 --dds-heartbeat 0.1)
# Generous on lossy links: actors and the evaluator wait up to 90 s for a
# policy (default 30 s).
actor_idle_timeout=90
evaluator_idle_timeout=90
topology_up
i=0
for h in "${actor_hosts[@]}"; do
  emulate_link "$h" $((seed * 100 + i)) "$budget"
  i=$((i + 1))
done
echo "links: ${actor_hosts[*]} through linkem (10% loss, 50 +- 20 ms each way, reordering); seed $seed"

start_ds ds
declare -A on_host=()   # actor host -> LOGNAME of its current actor
declare -A actor_id=()  # LOGNAME -> actor id
declare -A first_policy_at=()
declare -A after_resume=()  # LOGNAME -> 1: started after the learner's restart
killed=()               # LOGNAMEs of SIGKILLed actors
learner_restarted=0
new_actor() {  # HOST ID
  local log="actor-$2"
  start_actor "$1" "$2" "$log" --log-published
  on_host[$1]=$log
  actor_id[$log]=$2
  if ((learner_restarted)); then after_resume[$log]=1; fi

}
i=0
for h in "${actor_hosts[@]}"; do
  new_actor "$h" "$i"
  i=$((i + 1))
done
next_id=$i
for h in "${actor_hosts[@]}"; do
  wait_for 30 grep -q "waiting for a policy" "$tmp/${on_host[$h]}.log" || fail "the actor in $h did not start"
done
sleep 1
monitor_progress
evaluator_flags=(--every-episode)
# deploy/train's default settings (README "Reliability of the default run"),
# not the paper's exact ones.
settings=(--reward boundary-truth)
[[ $algo == ddpg ]] && settings+=(--ddpg-preact-penalty 0.01)
start_run "$rollouts" --algo "$algo" --bounds "$bounds" --episodes "$episodes" --seed 1 --checkpoint-every 5 \
  "${settings[@]}"
total=$((stages * episodes))
pct() { echo $(($(learner_episodes) * 100 / total)); }

# The fault table: KIND|AT (s)|PROGRESS (%)|DETAIL, the cost added after the run.
faults=()
fault_t=()
record() {  # KIND TIME DETAIL
  faults+=("$1|$(at "$2")|$(pct)|$3")
  fault_t+=("$2")
}

kill_actor() {
  local h=${actor_hosts[$((RANDOM % 4))]} log pid t
  log=${on_host[$h]}
  pid=${actor_pid[$log]}
  kill -0 "$pid" 2>/dev/null || return 0  # it ended (idle): nothing to kill
  t=$(now)
  kill -KILL "$pid"
  wait "$pid" 2>/dev/null || true
  killed+=("$log")
  new_actor "$h" "$next_id"
  record "actor SIGKILL" "$t" "actor ${actor_id[$log]} on $h; actor $next_id started there"
  next_id=$((next_id + 1))
}

learner_restart_cost=""
kill_learner() {
  local t t_used line
  t=$(now)
  kill -KILL "$learner_pid"
  wait "$learner_pid" 2>/dev/null || true
  # Its last dds.json (rewritten about once a second): what it had taken.
  cp "$tmp/run/dds.json" "$tmp/dds-killed-learner.json"
  sleep 1
  start_learner learner-resumed --resume
  learner_restarted=1
  wait_for 60 grep -qs "first trajectory used" "$tmp/learner-resumed.log" ||
    fail "the resumed learner used no trajectory within 60 s"
  t_used=$(now)
  line=$(grep -m1 '^resumed from' "$tmp/learner-resumed.log") || fail "the learner did not resume"
  learner_restart_cost="$(seconds_between "$t" "$t_used") s to the resumed learner's first used trajectory"
  record "learner SIGKILL + --resume" "$t" "$line"
}

ds_restart_cost=""
kill_ds() {
  local t t_up
  t=$(now)
  kill_host ds >/dev/null
  sleep 3
  start_ds ds
  t_up=$(now)
  grep -q "waiting .* until its clients have dropped it" "$tmp/ds.log" ||
    fail "the restarted discovery server did not wait for its clients to drop the old one"
  ds_restart_cost="down $(seconds_between "$t" "$t_up") s"
  record "discovery server SIGKILL, restart" "$t" "started again after 3 s; it waited until its clients had dropped the old one"
}

evaluator_cost=""
evaluator_resumes() { "$evaluator" run --help 2>&1 | grep -q -- '--resume'; }
kill_evaluator() {
  local t rows t_row
  if ! evaluator_resumes; then
    faults+=("evaluator SIGKILL, rejoin|-|-|NOT INJECTED: this attractor-evaluator has no --resume")
    fault_t+=("")
    return 0
  fi
  rows=$(wc -l <"$tmp/run/eval.csv")
  t=$(now)
  kill -KILL "$evaluator_pid"
  wait "$evaluator_pid" 2>/dev/null || true
  sleep 1
  start_evaluator "$rollouts" evaluator-resumed --resume
  wait_for 100 bash -c "(( \$(wc -l <'$tmp/run/eval.csv') > $rows ))" ||
    fail "the resumed evaluator wrote no eval.csv row within 100 s"
  t_row=$(now)
  evaluator_cost="$(seconds_between "$t" "$t_row") s to its next eval.csv row"
  record "evaluator SIGKILL, rejoin (--resume)" "$t" "restarted after 1 s"
}

next_kill=$(plus "$(now)" $((5 + RANDOM % 11)))
stage=0
while kill -0 "$learner_pid" 2>/dev/null; do
  ((SECONDS < deadline)) || fail "the run still goes at the deadline ($budget s)"
  p=$(pct)
  for h in "${actor_hosts[@]}"; do
    log=${on_host[$h]}
    [[ -n ${first_policy_at[$log]:-} ]] || ! grep -qs "first policy" "$tmp/$log.log" || first_policy_at[$log]=$(now)
  done
  if ((stage == 0 && p >= 25)); then
    kill_learner
    stage=1
  elif ((stage == 1 && p >= 45)); then
    kill_ds
    stage=2
  elif ((stage == 2 && p >= 65)); then
    kill_evaluator
    stage=3
  elif ((p < 90)) && awk -v a="$(now)" -v b="$next_kill" 'BEGIN { exit !(a >= b) }'; then
    kill_actor
    next_kill=$(plus "$(now)" $((5 + RANDOM % 11)))
  fi
  sleep 0.2
done
t_end=$(now)
wait_run
t_done=$(now)
((stage == 3)) || fail "the run ended before every fault was injected (at stage $stage of the schedule; make it longer)"
for h in "${actor_hosts[@]}"; do actor_exit "${on_host[$h]}"; done
stop_links

# ---- outcomes --------------------------------------------------------------
status=$(jq -r .status "$tmp/run/summary.json")
echo "summary.json: status $status; stages: $(jq -c '[.stages[] | {bound, verified_success, episodes_to_90}]' "$tmp/run/summary.json")"
[[ $status == completed ]] || fail "summary.json status is '$status', not completed"
# Each stage's final evaluation >= 0.9 verified.
jq -e --argjson n "$stages" '(.stages | length) == $n and all(.stages[]; .verified_success >= 0.9)' \
  "$tmp/run/summary.json" >/dev/null || fail "a stage's final verified success is below 0.9"
# eval.csv: each (stage, episode) once, episodes 1..N of each stage.
csv_awk "$tmp/run/eval.csv" stage episode -- -v n="$episodes" -v s="$stages" '
  NR > 1 { k = $stage "," $episode; if (seen[k]++) { print "twice: stage " $stage " episode " $episode; bad = 1 }
           if ($episode < 1 || $episode > n || $stage < 0 || $stage >= s) { print "out of range: " k; bad = 1 } }
  END { for (a = 0; a < s; ++a) for (e = 1; e <= n; ++e) if (!((a "," e) in seen)) { print "missing: stage " a " episode " e; bad = 1 }
        exit bad }' >"$tmp/eval-check.txt" || fail "eval.csv: $(head -n 5 "$tmp/eval-check.txt")"
echo "eval.csv: every episode of the $stages stages exactly once ($((stages * episodes)) rows)"
[[ -e $tmp/run/eval-rewound.csv ]] && echo "eval-rewound.csv: $(($(wc -l <"$tmp/run/eval-rewound.csv") - 1)) rows moved by the learner's rewind"

# ---- trajectory accounting --------------------------------------------------
final=$tmp/run/dds.json
old=$tmp/dds-killed-learner.json
jq -e '.rejected == 0' "$final" >/dev/null || fail "the learner rejected trajectories: $(jq -c .rejected_by_reason "$final")"
writer_of() {  # FILE ID: "RECEIVED FIRST LAST" of the writer with sender id ID ("0 -1 -1": none)
  jq -r --argjson k "$2" '[.writers[]? | select(.sender_id == $k)] |
    if length == 0 then "0 -1 -1" elif length > 1 then "many" else "\(.[0].received) \(.[0].first_sequence) \(.[0].last_sequence)" end' "$1"
}
is_killed() { [[ " ${killed[*]} " == *" $1 "* ]]; }
sum_p=0 sum_rf=0 sum_rk=0 lost_learner=0 lost_actor=0 after_end=0
printf '%-9s %-7s %9s %9s %9s %9s %9s %9s\n' actor fate published final_lrn killed_lrn lost_lrn lost_act after_end >"$tmp/accounting.txt"
for log in "${!actor_id[@]}"; do
  aid=${actor_id[$log]}
  p_log=$(sed -n 's/.*published trajectory [0-9]* (\([0-9]*\) in all).*/\1/p' "$tmp/$log.log" | tail -n 1)
  p_log=${p_log:-0}
  read -r rf ff lf <<<"$(writer_of "$final" "$aid")" || true
  [[ $rf != many ]] || fail "several writers with sender id $aid in dds.json"
  rk=0 lk=-1
  [[ -e $old ]] && read -r rk _ lk <<<"$(writer_of "$old" "$aid")"
  seen=$((lf > lk ? lf + 1 : lk + 1))
  if is_killed "$log"; then
    fate=killed
    ((seen <= p_log + 1)) || fail "actor $aid: a learner saw sequence $((seen - 1)); its log says $p_log published"
  else
    fate=exited
    ((seen <= p_log)) || fail "actor $aid: a learner saw sequence $((seen - 1)); its log says $p_log published"
    n_exit=$(sed -n 's/.*exiting after \([0-9]*\) trajectories.*/\1/p' "$tmp/$log.log" | tail -n 1)
    ((n_exit == p_log)) || fail "actor $aid: exited after ${n_exit:-?} trajectories, its published lines say $p_log"
  fi
  p=$((seen > p_log ? seen : p_log))
  if ((rf > 0)); then
    head=$ff gap=$((lf - ff + 1 - rf)) tail=$((p - lf - 1))
    ((lk < ff)) || fail "actor $aid: the killed learner saw sequence $lk, the resumed one started at $ff"
  else
    head=$p gap=0 tail=0
  fi
  ((rk <= head)) || fail "actor $aid: the killed learner took $rk, more than the $head before the final learner"
  # An actor publishes only with a Trajectory reader matched: one started
  # after the restart can have published nothing the resumed learner missed
  # at the start of its sequence.
  [[ -z ${after_resume[$log]:-} ]] || ((head == 0)) ||
    fail "actor $aid (started after the learner's restart): its first $head trajectories never reached the learner"
  la=0 ae=0
  if [[ $fate == exited ]]; then
    ((gap == 0)) || fail "actor $aid (exited normally): $gap trajectories missing inside its sequence range at the learner"
    ae=$tail
  else
    la=$((gap + tail))
  fi
  after_end=$((after_end + ae)) lost_actor=$((lost_actor + la))
  lost_learner=$((lost_learner + head - rk))
  sum_p=$((sum_p + p)) sum_rf=$((sum_rf + rf)) sum_rk=$((sum_rk + rk))
  printf '%-9s %-7s %9d %9d %9d %9d %9d %9d\n' "$aid" "$fate" "$p" "$rf" "$rk" $((head - rk)) "$la" "$ae" >>"$tmp/accounting.body"
done
sort -n "$tmp/accounting.body" >>"$tmp/accounting.txt"
cat "$tmp/accounting.txt"
read -r used stale rejected queued lost <<<"$(jq -r '"\(.used) \(.stale) \(.rejected) \(.queued) \(.lost)"' "$final")"
((sum_rf == used + stale + rejected)) ||
  fail "the final learner took $sum_rf trajectories from the actors but counts used $used + stale $stale + rejected $rejected"
old_line="no learner killed"
if [[ -e $old ]]; then
  read -r ou os orj <<<"$(jq -r '"\(.used) \(.stale) \(.rejected)"' "$old")"
  ((sum_rk == ou + os + orj)) || fail "the killed learner's last dds.json: took $sum_rk, counts $ou + $os + $orj"
  old_line="taken by the killed learner by its last dds.json $sum_rk (used $ou, stale $os)"
fi
total_acc=$((used + stale + rejected + sum_rk + lost_learner + lost_actor + after_end))
echo "trajectories published by ${#actor_id[@]} actor processes: $sum_p = used $used + stale $stale + rejected $rejected" \
  "(final learner) + $old_line + lost with the killed learner $lost_learner (taken after its last dds.json, in flight, or" \
  "sent to it dead before its lease ran out) + lost with a killed actor $lost_actor (in flight at its kill)" \
  "+ after the learner's end $after_end (of them queued unread at its end: $queued) = $total_acc; DDS-reported lost: $lost"
((total_acc == sum_p)) || fail "the counts do not add up: $total_acc != $sum_p"

# ---- the fault table ----------------------------------------------------------
echo "linkem: $(for h in "${actor_hosts[@]}"; do jq -r --arg h "$h" '"\($h) \(.host_to_bridge.frames + .bridge_to_host.frames) frames, \(.host_to_bridge.dropped + .bridge_to_host.dropped) dropped, \(.host_to_bridge.reordered + .bridge_to_host.reordered) reordered, mean delay \(.host_to_bridge.mean_delay_ms)/\(.bridge_to_host.mean_delay_ms) ms"' "$tmp/linkem-$h.json"; done | paste -sd';')"
echo "faults injected ($algo, $bounds x $episodes episodes; the learner ended $(at "$t_end") s after the start, the evaluator $(at "$t_done") s):"
# For scale: the learner's median time between episodes (new episode lines).
median_gap=$(awk '{ if (n == "") { n = $2; t = $1 } else if ($2 != n) { printf "%.3f\n", $1 - t; t = $1; n = $2 } }' \
  "$tmp/progress.txt" | sort -n | awk '{ a[NR] = $1 } END { print (NR ? a[int((NR + 1) / 2)] : "?") }')
echo "  (the learner's median time between episode lines: $median_gap s; 'pause': its longest time without one in the 5 s after the fault)"
printf '  %-38s %7s %5s  %s\n' fault "at s" "%" "cost; detail"
for i in "${!faults[@]}"; do
  IFS='|' read -r kind t_at prog detail <<<"${faults[$i]}"
  t=${fault_t[$i]}
  cost="-"
  if [[ -n $t ]]; then
    cost="pause $(longest_pause "$t" "$(plus "$t" 5)") s"
    case $kind in
      learner*) cost="$cost; $learner_restart_cost" ;;
      discovery*) cost="$cost; $ds_restart_cost" ;;
      evaluator*) cost="$cost; $evaluator_cost" ;;
      actor*)
        newlog="actor-${detail##*actor }"
        newlog=${newlog%% started*}
        [[ -n ${first_policy_at[$newlog]:-} ]] &&
          cost="$cost; new actor's first policy $(seconds_between "$t" "${first_policy_at[$newlog]}") s"
        ;;
    esac
  fi
  printf '  %-38s %7s %5s  %s; %s\n' "$kind" "$t_at" "$prog" "$cost" "$detail"
done
echo "PASS"
