#!/usr/bin/env bash
# Multi-process tests of the distributed runtime on local DDS (default,
# loopback-only participants; no profile):
#   distributed_test.sh LEARNER ACTOR EVALUATOR MODEL CASE [ROGUE]
# CASE:
#   cem          CEM, F = 4, 30 episodes, 2 actors x 15 envs (--min-actors 2)
#   ddpg         DDPG, F = 4, 100 episodes, 2 actors (--min-actors 2)
#   late_actor   CEM, F = 4, 2, 1; actor 1 starts after episode 10: it gets the
#                current version (v > 0, from the durable history, not the next
#                publication) and contributes trajectories; the time from
#                joining to the weights is printed (a figure, not asserted:
#                README "Distributed runtime figures")
#   killed_actor DDPG, 3 actors; actor 2 is SIGKILLed after episode 20
#   killed_learner DDPG, F = 4 then 2; the learner is SIGKILLed after episode
#                30 and restarted with --resume: it continues from its
#                checkpoint (replay buffer restored), published versions keep
#                increasing (eval.csv policy_version), the run completes
#   rogue        DDPG, F = 4, 2, 1; attractor-rogue (ROGUE) publishes malformed
#                trajectories of all seven kinds (100) during the run: every
#                one is rejected and counted (dds.json), the peer is named in
#                the learner's log, training still succeeds
#   two_learners DDPG, F = 4 then 2; at episode 30 a second learner resumes the
#                run while the first still runs: the first exits 1 naming the
#                resumed one, the actors go on with the second, which finishes
#   no_learner   an actor alone exits 1 after its idle timeout, naming its discovery
#   evaluator_rejoin DDPG, F = 4 then 2 (250 episodes each), --every-episode;
#                the evaluator is SIGKILLed after episode 20 and restarted with --resume while
#                the learner goes on: eval.csv has every (stage, episode) once,
#                in order (the episodes published while it was down come from
#                the learner's transient-local EpisodePolicy history), and
#                evaluator.json counts the resume, the episodes received again
#                and no missed ones
# Every case but no_learner runs learner, actors and evaluator as separate processes; the
# evaluator's eval.csv must reach >= 90% verified success (verified_success) at F = 4.
# Outcomes come from the run files (eval.csv by column name, dds.json through
# jq) and exit statuses; the actors' and the learner's logs are read only for
# what no run file holds (each such place says so). The domain id comes from
# this shell's pid, the run id from the case; every process started here is
# killed on exit, also on failure, and the whole case is bounded by a 100 s
# deadline (CTest's TIMEOUT is 150 s).
set -euo pipefail
# shellcheck source=tests/run_files.sh
source "$(dirname "${BASH_SOURCE[0]}")/../run_files.sh"
learner=$1 actor=$2 evaluator=$3 model=$4 case=$5 rogue=${6:-}
domain=$(($$ % 200 + 10))
run_id="distributed-$case-$$"
# shellcheck source=tests/process_lib.sh
source "$(dirname "${BASH_SOURCE[0]}")/../process_lib.sh"
declare -A actor_pid=()  # actor id -> pid

deadline=$((SECONDS + 100))
common=(--run-id "$run_id" --dds-domain "$domain" --basin-model "$model" --idle-timeout 60)

start_learner() {  # ALGO EPISODES [BOUNDS [MORE FLAGS...]]
  local algo=$1 episodes=$2 bounds=${3:-4}
  shift $(($# < 3 ? $# : 3))
  "$learner" "${common[@]}" --algo "$algo" --bounds "$bounds" --episodes "$episodes" \
    --seed 1 --run-dir "$tmp/run" "$@" >>"$tmp/learner.out" 2>>"$tmp/learner.log" &
  learner_pid=$!
  pids+=("$learner_pid")
}

start_evaluator() {  # [MORE FLAGS...]
  "$evaluator" run "${common[@]}" --eval-rollouts 30 --run-dir "$tmp/run" "$@" \
    >"$tmp/evaluator.out" 2>>"$tmp/evaluator.log" &
  evaluator_pid=$!
  pids+=("$evaluator_pid")
}

start_actor() {  # ID ENVS
  "$actor" "${common[@]}" --actor-id "$1" --envs "$2" --seed 1 \
    2>"$tmp/actor$1.log" &
  actor_pid[$1]=$!
  pids+=($!)
}

# N: the run reached F = 4 (stage 0) episode N: eval.csv has a row of it or
# later (the evaluator evaluates the newest policy, so it lags the learner a
# little; the faults below only need the run to be that far).
wait_for_episode() {
  local csv=$tmp/run/eval.csv
  while ((SECONDS < deadline)); do
    [[ -s $csv ]] && csv_awk "$csv" stage episode -- -v n="$1" \
      'NR > 1 && $stage == 0 && $episode >= n { found = 1 } END { exit !found }' && return 0
    kill -0 "$learner_pid" 2>/dev/null || return 1
    sleep 0.1
  done
  return 1
}

wait_learner() { wait_exit learner "$learner_pid"; }
wait_evaluator() { wait_exit evaluator "$evaluator_pid"; }

check_run() {
  wait_learner
  wait_evaluator
  cat "$tmp/learner.out" "$tmp/evaluator.out"
  grep '^\[dds\]' "$tmp/learner.log" | tail -n 1
  for f in eval.csv summary.json config.toml dds.json checkpoint.pb evaluator.json report.md \
    learning_curve.png; do
    [[ -s "$tmp/run/$f" ]] || fail "missing $f"
  done
  csv_awk "$tmp/run/eval.csv" bound episode verified_success -- '
    NR > 1 && $bound == 4 { if ($verified_success > best) { best = $verified_success; at = $episode }
                            last = $verified_success }
    END { printf "best verified success at F = 4: %.2f at episode %d, final %.2f\n", best, at, last;
          exit !(best >= 0.9) }' || fail "verified success < 0.9"
}

# dds.json counts every used trajectory under its actor's id.
check_used_per_actor() {  # ID...: each of these actors contributed
  local per
  per=$(jq -c .used_per_actor "$tmp/run/dds.json")
  echo "used per actor: $per (used $(jq .used "$tmp/run/dds.json"))"
  jq -e '([.used_per_actor[]] | add) + .used_other_actors == .used' "$tmp/run/dds.json" >/dev/null ||
    fail "dds.json: used_per_actor does not add up to used"
  for id in "$@"; do
    jq -e --arg id "$id" '.used_per_actor[$id] > 0' "$tmp/run/dds.json" >/dev/null ||
      fail "dds.json: actor $id has no used trajectories"
  done
}

# An actor exits 0 after the learner's final snapshot, saying so in its log
# ("final policy ... exiting"; its other exit with status 0, no new policy for
# --idle-timeout, says "no new policy"). Waited for up to 60 s after the end of
# the run (check_run); the time it took is printed, not asserted.
check_actor_done() {  # ID
  local pid=${actor_pid[$1]} rc=0 t0=$SECONDS
  for _ in $(seq 1 600); do
    kill -0 "$pid" 2>/dev/null || break
    sleep 0.1
  done
  ! kill -0 "$pid" 2>/dev/null || fail "actor $1 still runs 60 s after the run ended (no final policy)"
  wait "$pid" || rc=$?
  ((rc == 0)) || fail "actor $1 exited with $rc, expected 0 after the final policy"
  grep -q "final policy (version [0-9]*): exiting" "$tmp/actor$1.log" ||
    fail "actor $1 exited 0 without the final policy: $(tail -n 1 "$tmp/actor$1.log")"
  echo "actor $1 exited on the final policy, $((SECONDS - t0)) s after the run's end was seen"
}

case "$case" in
  cem)
    # --min-actors 2: both actors contribute however fast the run goes.
    start_evaluator
    start_learner cem 30 4 --min-actors 2
    start_actor 0 15
    start_actor 1 15
    check_run
    check_used_per_actor 0 1
    check_actor_done 0
    check_actor_done 1
    ;;
  ddpg)
    start_evaluator
    start_learner ddpg 100 4 --min-actors 2
    start_actor 0 1
    start_actor 1 1
    check_run
    check_used_per_actor 0 1
    check_actor_done 0
    check_actor_done 1
    ;;
  late_actor)
    start_evaluator
    # 450 episodes (3 s on 2026-12-25): the late actor joins at episode 10.
    start_learner cem 150 4,2,1
    start_actor 0 15
    wait_for_episode 10 || fail "the learner did not reach episode 10"
    start_actor 1 15
    # The version and the time to it are only in the actor's log (no run file).
    # Waited for up to 60 s; the time is printed (README's figure), not asserted.
    got=""
    for _ in $(seq 1 600); do
      got=$(sed -n 's/.*first policy: version \([0-9]*\).*/\1/p' "$tmp/actor1.log")
      [[ -n $got ]] && break
      sleep 0.1
    done
    [[ -n $got ]] || fail "the late actor got no policy within 60 s"
    ((got > 0)) || fail "the late actor got version $got, expected the current one (> 0)"
    after=$(sed -n 's/.*first policy: version [0-9]*, \([0-9.]*\) s after joining.*/\1/p' "$tmp/actor1.log")
    echo "late actor: first policy version $got, $after s after joining"
    check_run
    check_actor_done 1
    check_used_per_actor 1  # the late actor contributed
    ;;
  killed_actor)
    start_evaluator
    start_learner ddpg 100
    start_actor 0 1
    start_actor 1 1
    start_actor 2 1
    victim=${actor_pid[2]}
    wait_for_episode 20 || fail "the learner did not reach episode 20"
    kill -KILL "$victim"
    echo "killed actor 2 at episode 20"
    check_run
    check_actor_done 0
    ! kill -0 "$victim" 2>/dev/null || fail "the killed actor still runs"
    rc=0
    wait "$victim" || rc=$?
    ((rc == 137)) || fail "the killed actor exited with $rc, not by the SIGKILL (137): it saw the end of the run"
    ;;
  killed_learner)
    start_evaluator
    start_learner ddpg 100 4,2 --checkpoint-every 5
    start_actor 0 1
    start_actor 1 1
    wait_for_episode 30 || fail "the learner did not reach episode 30"
    kill -KILL "$learner_pid"
    wait "$learner_pid" 2>/dev/null || true
    echo "killed the learner after episode 30"
    [[ -s $tmp/run/checkpoint.pb ]] || fail "no checkpoint after 30 episodes"
    start_learner ddpg 100 4,2 --checkpoint-every 5 --resume
    check_run
    # Where it resumed and the restored replay buffer are only in the learner's log.
    line=$(grep -m1 '^resumed from' "$tmp/learner.log") || fail "the learner did not resume"
    echo "$line"
    at=$(sed -n 's/.*stage \([0-9]*\), episode \([0-9]*\),.*/\1 \2/p' <<<"$line")
    replay=$(sed -n 's/.*replay \([0-9]*\) transitions.*/\1/p' <<<"$line")
    read -r stage episode <<<"$at"
    ((stage == 0 && episode >= 25)) || fail "resumed at stage $stage episode $episode, expected stage 0 episode >= 25"
    ((replay > 0)) || fail "the replay buffer was not restored (replay $replay)"
    # Versions never decrease through the restart; the resumed ones carry incarnation 1.
    csv_awk "$tmp/run/eval.csv" policy_version -- '
      NR > 2 && $policy_version + 0 < prev + 0 { print "version " $policy_version " after " prev; bad = 1 }
      NR > 1 { prev = $policy_version; if ($policy_version + 0 >= 2^40) resumed++ }
      END { printf "%d evaluations of the resumed learner\n", resumed; exit bad || resumed == 0 }' ||
      fail "policy versions did not keep increasing across the restart"
    csv_awk "$tmp/run/eval.csv" bound -- 'NR > 1 && $bound == 2 { n++ } END { exit !(n > 0) }' ||
      fail "the resumed run did not reach stage F = 2"
    check_actor_done 0
    ;;
  two_learners)
    # A learner resumed while the old one still runs (it was thought dead):
    # the old one must stop on seeing the newer incarnation, without a final
    # snapshot (the actors go on with the new one) and without a checkpoint.
    start_evaluator
    start_learner ddpg 300 4,2 --checkpoint-every 5
    old_pid=$learner_pid
    start_actor 0 1
    start_actor 1 1
    wait_for_episode 30 || fail "the learner did not reach episode 30"
    mv "$tmp/learner.log" "$tmp/learner-old.log"
    start_learner ddpg 300 4,2 --checkpoint-every 5 --resume
    t0=$SECONDS
    for _ in $(seq 1 600); do
      kill -0 "$old_pid" 2>/dev/null || break
      sleep 0.1
    done
    ! kill -0 "$old_pid" 2>/dev/null || fail "the old learner still runs 60 s after the resumed one started"
    echo "the old learner stopped $((SECONDS - t0)) s after the resumed one started"
    rc=0
    wait "$old_pid" || rc=$?
    ((rc == 1)) || fail "the old learner exited with $rc, expected 1"
    # The reason is an error message (its wording is what is checked here).
    grep -h "error: a resumed learner (incarnation 1) publishes run" "$tmp/learner-old.log" ||
      fail "the old learner did not say why it stopped"
    # No final snapshot from the old learner: both actors still run (an actor
    # exits on the final policy) and contribute to the resumed learner (dds.json).
    for a in 0 1; do
      kill -0 "${actor_pid[$a]}" 2>/dev/null || fail "the old learner's stop ended actor $a"
    done
    check_run
    check_used_per_actor 0 1
    check_actor_done 0  # each exits 0 on the resumed learner's final policy
    check_actor_done 1
    ;;
  rogue)
    # 1200 episodes (~11 s): the run outlasts the rogue's discovery and its
    # 1 s of sending (450 took 4 s on 2026-12-25).
    start_evaluator
    start_learner ddpg 400 4,2,1
    start_actor 0 1
    start_actor 1 1
    wait_for_episode 5 || fail "the learner did not reach episode 5"
    # 100 samples at 100/s; up to 60 s for discovery and sending on a loaded machine.
    "$rogue" --run-id "$run_id" --dds-domain "$domain" --seconds 60 --count 100 --rate 100 \
      >"$tmp/rogue.out" 2>"$tmp/rogue.log" || fail "attractor-rogue failed"
    cat "$tmp/rogue.out"
    # What the rogue sent is in its own report only (stdout).
    sent=$(sed -n 's/.*total=\([0-9]*\).*/\1/p' "$tmp/rogue.out")
    kill -0 "$learner_pid" 2>/dev/null || fail "the learner ended before the rogue did; lengthen the run"
    check_run
    rejected=$(jq -e .rejected "$tmp/run/dds.json") || fail "dds.json has no rejected count"
    echo "rogue sent $sent, learner rejected $rejected"
    ((sent == 100)) || fail "the rogue sent $sent of its 100 samples"
    ((rejected == sent)) || fail "the learner rejected $rejected of $sent rogue samples"
    # The learner names the peer and the reason in its log (that is the feature).
    for reason in "wrong schema" "wrong run" "does not parse" "validator"; do
      grep -q "ignoring samples from peer 'rogue-publisher'.*$reason" "$tmp/learner.log" ||
        fail "no '$reason' rejection of rogue-publisher in the learner's log"
    done
    ;;
  evaluator_rejoin)
    # The learner must outlive the evaluator's restart (a finished learner's
    # history is gone with it): 8 updates per environment step slow it ~8x.
    # At the paper's one it ran 250 episodes a stage in ~2.5 s once the
    # update reached 5,000/s, and a fresh-clone CI run lost that race.
    start_evaluator --every-episode
    start_learner ddpg 250 4,2 --updates-per-step 8
    start_actor 0 1
    start_actor 1 1
    wait_for_episode 20 || fail "the evaluator did not reach episode 20"
    kill -KILL "$evaluator_pid"
    wait "$evaluator_pid" 2>/dev/null || true
    before=$(($(wc -l <"$tmp/run/eval.csv") - 1))
    sleep 1  # the learner goes on without it
    echo "killed the evaluator after $before evaluations"
    start_evaluator --every-episode --resume
    until grep -q '^\[evaluator\] resumed' "$tmp/evaluator.log"; do
      kill -0 "$evaluator_pid" 2>/dev/null || fail "the resumed evaluator ended before it resumed"
      ((SECONDS < deadline)) || fail "the evaluator did not resume"
      sleep 0.1
    done
    kill -0 "$learner_pid" 2>/dev/null ||
      fail "the learner ended before the evaluator rejoined; lengthen the run"
    check_run
    grep -m1 '^\[evaluator\] resumed' "$tmp/evaluator.log" || fail "the evaluator did not say it resumed"
    # Every episode once, in order: global_episode is the row number, and the
    # (stage, episode) pairs follow 100 per stage.
    csv_awk "$tmp/run/eval.csv" stage episode global_episode -- '
      NR > 1 { n++; if ($global_episode != n || $stage * 250 + $episode != n) { print "row " n ": stage " $stage " episode " $episode " global " $global_episode; bad = 1 } }
      END { printf "%d rows\n", n; exit bad || n != 500 }' || fail "eval.csv is not every episode once, in order"
    jq -e '.resumes == 1 and .missed_episodes == 0 and .already_evaluated > 0 and .evaluated == 500' \
      "$tmp/run/evaluator.json" >/dev/null || fail "evaluator.json: $(jq -c '{resumes, missed_episodes, already_evaluated, evaluated}' "$tmp/run/evaluator.json")"
    jq -c '{resumes, already_evaluated, missed_episodes, evaluated, received}' "$tmp/run/evaluator.json"
    jq -e '.status == "completed"' "$tmp/run/summary.json" >/dev/null || fail "summary.json: $(jq -c '{status, reason}' "$tmp/run/summary.json")"
    for b in 4 2; do [[ -s $tmp/run/policy-F$b.pb ]] || fail "policy-F$b.pb is missing"; done
    [[ ! -e $tmp/run/pending-policies.pb ]] || fail "pending-policies.pb left at the end"
    ;;
  no_learner)
    # An actor that never hears from a learner: exit 1 after its idle timeout,
    # saying so and how it discovers peers (its message is what is checked).
    rc=0
    "$actor" --run-id "$run_id" --dds-domain "$domain" --basin-model "$model" --idle-timeout 1 \
      --actor-id 0 2>"$tmp/actor0.log" || rc=$?
    ((rc == 1)) || fail "actor without a learner exited $rc, expected 1"
    grep -q "no policy from a learner" "$tmp/actor0.log" || fail "no 'no policy' message"
    grep -q "loopback" "$tmp/actor0.log" || fail "the message does not say how it discovers peers"
    tail -n 2 "$tmp/actor0.log"
    ;;
  *)
    echo "unknown case $case" >&2
    exit 2
    ;;
esac
