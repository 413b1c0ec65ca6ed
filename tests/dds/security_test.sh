#!/usr/bin/env bash
# DDS Security with real processes on local DDS (README "DDS Security"):
#   security_test.sh SECURITY LEARNER ACTOR EVALUATOR MODEL CASE
# SECURITY is deploy/security; credentials are made here, in a temporary folder.
# CASE:
#   secured_run      learner, evaluator and 2 actors, all with --dds-security:
#                    the run completes, every trajectory is used, eval.csv reaches
#                    >= 90% verified success at F = 4
#   no_credentials   a secured learner; an actor without credentials, and one
#                    with credentials of another CA: neither receives a policy,
#                    the learner matches no actor and receives no trajectory
#   access_control   an actor's identity cannot publish Policy (a learner
#                    started as actor-0 fails creating that writer) nor read
#                    EpisodePolicy (an evaluator started as actor-0 fails)
#   bad_files        a missing file, a key that does not match its certificate,
#                    an encrypted key, an expired certificate, a certificate of another CA, an
#                    unknown identity: one line naming the file, exit 2, no run
#                    directory made
#   foreign_policy   (defence in depth, no security) a learner of another system
#                    (delta = 0.12) publishes to an actor of the default one: the
#                    actor's Policy reader rejects every snapshot, the final one
#                    too, names the reason and the peer, and the actor idles out
#                    (exit 1, restartable) instead of exiting 2 or taking a final
#   deploy_train     deploy/train --secure (CEM, F = 4): the run's credentials in
#                    <run dir>/security, the run completes with >= 90% verified
#   tool             deploy/security: init refuses an existing folder; add-actor
#                    adds an identity and re-signs the permissions; bad options
#   attacks          issue #15's attacks on a secured CEM run (learner, evaluator,
#                    2 actors), each by attractor-rogue (ROGUE) with the most
#                    privileged identity that is not the learner's: the Policy
#                    attacks (hijack, final, incarnation, foreign system) as
#                    actor-0, client and evaluator are denied at writer creation
#                    (exit 3, nothing sent, Fast DDS: "topic not found in allow
#                    rule"); without credentials, or as the learner (Policy) and
#                    an actor (Trajectory) of another CA, they reach no reader
#                    (exit 1, nothing sent); poisoned
#                    (+1000 per step) and foreign-system trajectories of the
#                    current version as 'actor' are rejected and counted by the
#                    learner (dds.json rejected_by_reason); the actors never
#                    adopt a rogue version nor take a rogue final, the learner is
#                    not stopped, the run reaches >= 90% verified at F = 4; it
#                    then ends by SIGINT (exit 130, summary "interrupted")
#   attacks_control  the same rogue holding the learner's identity (what access
#                    control keeps from everyone else): the actor adopts its
#                    hijack, its final ends the actor (exit 0 at a rogue
#                    version) and its incarnation stops the learner (exit 1):
#                    the checks of 'attacks' can fail
# Every process started here is killed on exit; each case is bounded (100 s;
# attacks 170 s).
set -euo pipefail
# shellcheck source=tests/run_files.sh
source "$(dirname "${BASH_SOURCE[0]}")/../run_files.sh"
security=$1 learner=$2 actor=$3 evaluator=$4 model=$5 case=$6 rogue=${7:-}
domain=$(($$ % 200 + 10))
run_id="security-$case-$$"
# shellcheck source=tests/process_lib.sh
source "$(dirname "${BASH_SOURCE[0]}")/../process_lib.sh"

"$security" init "$tmp/creds" --actors 2 >/dev/null
common=(--run-id "$run_id" --dds-domain "$domain" --basin-model "$model")
secured=(--dds-security "$tmp/creds")

# Runs a command that must fail with bad input: exit 2 and one line matching
# the pattern.
expect_bad_input() {  # PATTERN COMMAND...
  local pattern=$1 rc=0
  shift
  "$@" >"$tmp/out" 2>"$tmp/err" || rc=$?
  ((rc == 2)) || fail "exit $rc, expected 2: $* ($(cat "$tmp/err"))"
  (($(wc -l <"$tmp/err") == 1)) || fail "not one line: $(cat "$tmp/err")"
  grep -qE -- "$pattern" "$tmp/err" || fail "'$(cat "$tmp/err")' does not match '$pattern'"
  echo "refused: $(cat "$tmp/err")"
}

case $case in
  secured_run)
    "$learner" "${common[@]}" "${secured[@]}" --idle-timeout 30 --algo cem --bounds 4 \
      --episodes 20 --seed 1 --run-dir "$tmp/run" >"$tmp/learner.out" 2>"$tmp/learner.log" &
    learner_pid=$!
    pids+=("$learner_pid")
    # Secured participants started in the same instant sometimes never
    # authenticate each other (Fast DDS 2.9; README "DDS Security"): the
    # learner first, as deploy/train --secure does.
    sleep 1
    "$evaluator" run "${common[@]}" "${secured[@]}" --idle-timeout 30 --eval-rollouts 30 \
      --run-dir "$tmp/run" --no-report >"$tmp/evaluator.out" 2>"$tmp/evaluator.log" &
    evaluator_pid=$!
    pids+=("$evaluator_pid")
    sleep 1
    for k in 0 1; do
      "$actor" "${common[@]}" "${secured[@]}" --idle-timeout 30 --actor-id $k --envs 15 --seed 1 \
        2>"$tmp/actor$k.log" &
      pids+=($!)
    done
    rc=0
    timeout 100 tail --pid="$learner_pid" -f /dev/null || fail "the learner still runs after 100 s"
    wait "$learner_pid" || rc=$?
    ((rc == 0)) || fail "learner exited $rc"
    rc=0
    timeout 60 tail --pid="$evaluator_pid" -f /dev/null || fail "the evaluator still runs"
    wait "$evaluator_pid" || rc=$?
    ((rc == 0)) || fail "evaluator exited $rc"
    cat "$tmp/learner.out"
    jq -e '.used > 0 and .rejected == 0' "$tmp/run/dds.json" >/dev/null ||
      fail "dds.json: $(jq -c '{used, rejected}' "$tmp/run/dds.json")"
    csv_awk "$tmp/run/eval.csv" bound verified_success -- '
      NR > 1 && $bound == 4 && $verified_success > best { best = $verified_success }
      END { printf "best verified success at F = 4, secured: %.2f\n", best; exit !(best >= 0.9) }' ||
      fail "verified success < 0.9"
    ;;

  no_credentials)
    # A second CA: valid-looking credentials that the run's CA did not sign.
    "$security" init "$tmp/other" --actors 1 >/dev/null
    "$learner" "${common[@]}" "${secured[@]}" --idle-timeout 8 --algo cem --bounds 4 \
      --episodes 2 --seed 1 --run-dir "$tmp/run" >"$tmp/learner.out" 2>"$tmp/learner.log" &
    learner_pid=$!
    pids+=("$learner_pid")
    "$actor" "${common[@]}" --idle-timeout 6 --actor-id 0 --envs 4 2>"$tmp/plain.log" &
    plain_pid=$!
    "$actor" "${common[@]}" --dds-security "$tmp/other" --idle-timeout 6 --actor-id 0 --envs 4 \
      2>"$tmp/other.log" &
    other_pid=$!
    pids+=("$plain_pid" "$other_pid")
    for pid in "$plain_pid" "$other_pid" "$learner_pid"; do
      rc=0
      timeout 60 tail --pid="$pid" -f /dev/null || fail "a process still runs after 60 s"
      wait "$pid" || rc=$?
      ((rc == 1)) || fail "exit $rc, expected 1 (idle timeout)"
    done
    # The actors' and the learner's logs: no run file records what never arrived.
    for f in plain other; do
      grep -q 'done: 0 trajectories, 0 env steps, versions 0..0 (0 received)' "$tmp/$f.log" ||
        fail "the $f actor received something: $(tail -n 2 "$tmp/$f.log")"
      echo "$f actor: $(grep 'done:' "$tmp/$f.log")"
    done
    grep -q 'no trajectory arrived for 8 s (0 actors matched' "$tmp/learner.log" ||
      fail "the learner matched an actor: $(tail -n 1 "$tmp/learner.log")"
    echo "learner: $(tail -n 1 "$tmp/learner.log")"
    ;;

  access_control)
    rc=0
    "$learner" "${common[@]}" "${secured[@]}" --dds-identity actor-0 --idle-timeout 5 \
      --algo cem --bounds 4 --episodes 2 --run-dir "$tmp/run" >"$tmp/learner.out" \
      2>"$tmp/learner.log" || rc=$?
    ((rc == 1)) || fail "a learner as actor-0 exited $rc, expected 1"
    grep -q 'cannot create writer on attractor/Policy' "$tmp/learner.log" ||
      fail "not refused the Policy writer: $(tail -n 1 "$tmp/learner.log")"
    echo "learner as actor-0: $(grep -o 'attractor-learner: error: .*' "$tmp/learner.log")"
    rc=0
    "$evaluator" run "${common[@]}" "${secured[@]}" --dds-identity actor-0 --idle-timeout 5 \
      --run-dir "$tmp/run2" --no-report >"$tmp/evaluator.out" 2>"$tmp/evaluator.log" || rc=$?
    ((rc == 1)) || fail "an evaluator as actor-0 exited $rc, expected 1"
    grep -q 'cannot create reader on attractor/EpisodePolicy' "$tmp/evaluator.log" ||
      fail "not refused the EpisodePolicy reader: $(tail -n 1 "$tmp/evaluator.log")"
    echo "evaluator as actor-0: $(grep -o 'attractor-evaluator: error: .*' "$tmp/evaluator.log")"
    ;;

  bad_files)
    c=$tmp/creds
    args=("${common[@]}" --actor-id 0 --idle-timeout 5)
    expect_bad_input "'$tmp/none/ca.pem' is missing" "$actor" "${args[@]}" --dds-security "$tmp/none"
    expect_bad_input "'$c/actor-7/cert.pem' is missing" "$actor" "${common[@]}" --actor-id 7 \
      --dds-security "$c"
    cp -r "$c" "$tmp/swapped"
    cp "$c/actor-1/key.pem" "$tmp/swapped/actor-0/key.pem"
    expect_bad_input "'$tmp/swapped/actor-0/key.pem' does not match" "$actor" "${args[@]}" \
      --dds-security "$tmp/swapped"
    # An encrypted key is refused at once, never prompted for.
    cp -r "$c" "$tmp/encrypted"
    openssl ec -in "$c/actor-0/key.pem" -aes256 -passout pass:secret \
      -out "$tmp/encrypted/actor-0/key.pem" 2>/dev/null
    expect_bad_input "'$tmp/encrypted/actor-0/key.pem' holds no PEM private key" \
      timeout 20 "$actor" "${args[@]}" --dds-security "$tmp/encrypted" </dev/null
    "$security" init "$tmp/other" --actors 1 >/dev/null
    cp -r "$c" "$tmp/foreign"
    cp "$tmp/other/actor-0/"*.pem "$tmp/foreign/actor-0/"
    expect_bad_input "'$tmp/foreign/actor-0/cert.pem' is not signed by" "$actor" "${args[@]}" \
      --dds-security "$tmp/foreign"
    # An identity that expired: valid for 1 day from 2 days ago (openssl x509 -days
    # counts from now, so sign it with a backdated start through openssl ca).
    cp -r "$c" "$tmp/expired"
    e=$tmp/expired
    openssl req -new -key "$e/actor-0/key.pem" -subj "/O=attractor-selection/CN=actor-0" \
      -out "$e/req.pem" 2>/dev/null
    mkdir -p "$e/ca-db"
    : >"$e/ca-db/index.txt"
    printf '[ca]\ndefault_ca = c\n[c]\ndatabase = %s\nnew_certs_dir = %s\nserial = %s\npolicy = p\ndefault_md = sha256\n[p]\nO = supplied\nCN = supplied\n' \
      "$e/ca-db/index.txt" "$e/ca-db" "$e/ca-db/serial" >"$e/ca.cnf"
    echo 01 >"$e/ca-db/serial"
    openssl ca -batch -config "$e/ca.cnf" -cert "$e/ca.pem" -keyfile "$e/ca.key" \
      -startdate 20200101000000Z -enddate 20200102000000Z -in "$e/req.pem" \
      -out "$e/actor-0/cert.pem" >/dev/null 2>&1 || fail "openssl ca could not sign"
    expect_bad_input "'$e/actor-0/cert.pem' has expired" "$actor" "${args[@]}" --dds-security "$e"
    # The learner refuses before its run directory exists.
    expect_bad_input "'$tmp/none/ca.pem' is missing" "$learner" "${common[@]}" \
      --dds-security "$tmp/none" --run-dir "$tmp/never"
    [[ ! -e $tmp/never ]] || fail "the learner made its run directory"
    expect_bad_input "'$e/actor-0/cert.pem' has expired" "$evaluator" run "${common[@]}" \
      --dds-security "$e" --dds-identity actor-0 --run-dir "$tmp/never"
    [[ ! -e $tmp/never ]] || fail "the evaluator made its run directory"
    ;;

  foreign_policy)
    "$evaluator" basins build --param delta=0.12 --classifier truth --no-progress \
      --out "$tmp/other.pb" >/dev/null 2>"$tmp/build.log" || fail "no model for delta = 0.12"
    "$learner" "${common[@]/$model/$tmp/other.pb}" --param delta=0.12 --idle-timeout 6 \
      --algo cem --bounds 4 --episodes 2 --run-dir "$tmp/run" >/dev/null 2>"$tmp/learner.log" &
    learner_pid=$!
    pids+=("$learner_pid")
    rc=0
    timeout 60 "$actor" "${common[@]}" --idle-timeout 8 --actor-id 0 --envs 4 \
      2>"$tmp/actor.log" || rc=$?
    ((rc == 1)) || fail "the actor exited $rc, expected 1 (idle)"
    grep -q "policy samples rejected, the last from 'attractor-learner'.*made for delta=0.12" \
      "$tmp/actor.log" || fail "no rejection named: $(tail -n 3 "$tmp/actor.log")"
    ! grep -q "final policy" "$tmp/actor.log" || fail "the actor took the foreign final"
    grep -o '[0-9]* policy samples rejected' "$tmp/actor.log"
    ;;

  deploy_train)
    ATTRACTOR_TRAIN_SET_UP=1 ATTRACTOR_BUILD_DIR="$(dirname "$(dirname "$learner")")" \
      timeout 120 "$(dirname "$security")/train" --secure --algo cem --bounds 4 --episodes 10 \
      --basin-model "$model" --run-dir "$tmp/run" >"$tmp/train.log" 2>&1 ||
      fail "deploy/train --secure failed: $(tail -n 5 "$tmp/train.log")"
    grep -q "DDS Security: $tmp/run/security" "$tmp/train.log" || fail "not announced as secured"
    [[ -s $tmp/run/security/actor/cert.pem && -s $tmp/run/security/permissions.smime ]] ||
      fail "no credentials in the run directory"
    jq -e '.stages[0].verified_success >= 0.9' "$tmp/run/summary.json" >/dev/null ||
      fail "verified success: $(jq -c '.stages' "$tmp/run/summary.json")"
    echo "deploy/train --secure: verified $(jq '.stages[0].verified_success' "$tmp/run/summary.json")"
    ;;

  tool)
    expect_bad_input "'$tmp/creds' exists; credentials are never overwritten" \
      "$security" init "$tmp/creds"
    expect_bad_input "--actors must be in \[0, 1000\]" "$security" init "$tmp/x" --actors 1001
    expect_bad_input "holds no CA" "$security" add-actor "$tmp/nothing" 3
    before=$(md5sum <"$tmp/creds/permissions.smime")
    "$security" add-actor "$tmp/creds" 5
    [[ -s $tmp/creds/actor-5/cert.pem && -s $tmp/creds/actor-5/key.pem ]] || fail "no actor-5"
    [[ $(md5sum <"$tmp/creds/permissions.smime") != "$before" ]] || fail "permissions not re-signed"
    grep -q 'CN=actor-5,O=attractor-selection' "$tmp/creds/permissions.xml" || fail "no actor-5 grant"
    openssl smime -verify -in "$tmp/creds/permissions.smime" -CAfile "$tmp/creds/ca.pem" \
      -out /dev/null 2>/dev/null || fail "permissions.smime does not verify against ca.pem"
    openssl verify -CAfile "$tmp/creds/ca.pem" "$tmp/creds/actor-5/cert.pem" >/dev/null ||
      fail "actor-5's certificate does not verify"
    expect_bad_input "'$tmp/creds/actor-5' exists" "$security" add-actor "$tmp/creds" 5
    echo "deploy/security: init, add-actor and their refusals checked"
    ;;

  attacks)
    jump=1000000  # attractor-rogue's --version-jump: rogue versions are >= this
    "$security" init "$tmp/other" --actors 1 >/dev/null
    "$learner" "${common[@]}" "${secured[@]}" --idle-timeout 30 --algo cem --bounds 4 \
      --episodes 1000000 --seed 1 --run-dir "$tmp/run" >"$tmp/learner.out" 2>"$tmp/learner.log" &
    learner_pid=$!
    pids+=("$learner_pid")
    sleep 1  # the learner first, the others a second apart (README "DDS Security")
    "$evaluator" run "${common[@]}" "${secured[@]}" --idle-timeout 30 --eval-rollouts 30 \
      --run-dir "$tmp/run" --no-report >"$tmp/evaluator.out" 2>"$tmp/evaluator.log" &
    evaluator_pid=$!
    pids+=("$evaluator_pid")
    declare -A actor_pid=()
    for k in 0 1; do
      sleep 1
      "$actor" "${common[@]}" "${secured[@]}" --idle-timeout 30 --actor-id $k --envs 15 --seed 1 \
        2>"$tmp/actor$k.log" &
      actor_pid[$k]=$!
      pids+=($!)
    done
    # The run outlasts the attacks (a million episodes) and ends by SIGINT
    # after them: a fixed episode count raced the attacks (4,000 episodes once
    # ended first under load).
    deadline=$((SECONDS + 170))
    # Attack once both actors have a policy (the run is under way).
    for k in 0 1; do
      until grep -q 'first policy' "$tmp/actor$k.log"; do
        kill -0 "$learner_pid" 2>/dev/null || fail "the learner ended before actor $k got a policy"
        ((SECONDS < deadline)) || fail "actor $k got no policy"
        sleep 0.1
      done
    done
    rogue_args=(--run-id "$run_id" --dds-domain "$domain")
    # Trajectories with an actor's identity (the shared 'actor', as deploy/train's
    # actors use it), of the current version: poison and another system.
    "$rogue" "${rogue_args[@]}" "${secured[@]}" --dds-identity actor --kinds reward,system \
      --follow-policy --count 60 --rate 40 --seconds 15 >"$tmp/rogue-trajectories.out" \
      2>"$tmp/rogue-trajectories.log" &
    rogue_pid=$!
    pids+=("$rogue_pid")
    sleep 1  # not in the same instant as the others (README "DDS Security")
    # Without credentials, and as the learner of another CA: the writers exist
    # but no secured reader ever matches them (nothing sent).
    "$rogue" "${rogue_args[@]}" --kinds hijack,final,incarnation,foreign,reward,system \
      --seconds 5 >"$tmp/rogue-none.out" 2>"$tmp/rogue-none.log" &
    none_pid=$!
    "$rogue" "${rogue_args[@]}" --dds-security "$tmp/other" --dds-identity learner \
      --kinds hijack,final,incarnation,foreign --seconds 5 \
      >"$tmp/rogue-other.out" 2>"$tmp/rogue-other.log" &
    other_pid=$!
    "$rogue" "${rogue_args[@]}" --dds-security "$tmp/other" --dds-identity actor \
      --kinds reward,system --seconds 5 >"$tmp/rogue-other-actor.out" \
      2>"$tmp/rogue-other-actor.log" &
    other_actor_pid=$!
    pids+=("$none_pid" "$other_pid" "$other_actor_pid")
    # The Policy attacks with every identity of the run but the learner's:
    # access control refuses the Policy writer, nothing is sent.
    for id in actor-0 client evaluator; do
      rc=0
      timeout 60 "$rogue" "${rogue_args[@]}" "${secured[@]}" --dds-identity "$id" \
        --kinds hijack,final,incarnation,foreign --count 40 --rate 20 --seconds 10 \
        >"$tmp/rogue-$id.out" 2>"$tmp/rogue-$id.log" || rc=$?
      ((rc == 3)) || fail "the Policy attacks as $id: exit $rc, expected 3 (denied)"
      grep -q "attractor-rogue: denied: DDS: cannot create writer on attractor/Policy (identity '$id')" \
        "$tmp/rogue-$id.log" || fail "as $id: $(cat "$tmp/rogue-$id.log")"
      # Fast DDS's access control says why (its log, on stdout).
      grep -q 'attractor/Policy topic not found in allow rule' "$tmp/rogue-$id.out" ||
        fail "as $id: not refused by access control: $(tail -n 3 "$tmp/rogue-$id.out")"
      echo "Policy attacks as $id: $(cat "$tmp/rogue-$id.log") (attractor/Policy topic not found in allow rule)"
    done
    declare -A rogue_rc=([none]=0 [other]=0 [other_actor]=0)
    wait "$none_pid" || rogue_rc[none]=$?
    wait "$other_pid" || rogue_rc[other]=$?
    wait "$other_actor_pid" || rogue_rc[other_actor]=$?
    for who in none other other_actor; do
      ((rogue_rc[$who] == 1)) || fail "the rogue with credentials '$who' exited ${rogue_rc[$who]}, expected 1"
      log=$tmp/rogue-${who/_/-}.log
      grep -q "0 of 1 readers matched.*nothing sent" "$log" ||
        fail "the rogue with credentials '$who': $(tail -n 2 "$log")"
      echo "rogue with credentials '$who': $(grep -o 'error: .*' "$log")"
    done
    rc=0
    wait "$rogue_pid" || rc=$?
    ((rc == 0)) || fail "the trajectory rogue exited $rc"
    kill -0 "$learner_pid" 2>/dev/null || fail "the learner ended before the rogue did"
    cat "$tmp/rogue-trajectories.out"
    sent=$(sed -n 's/.* total=\([0-9]*\).*/\1/p' "$tmp/rogue-trajectories.out")
    ((sent == 60)) || fail "the trajectory rogue sent ${sent:-nothing}, expected 60"
    # Ctrl-C: the learner saves, publishes its final snapshot and exits 130;
    # the evaluator and the actors end on that final.
    kill -INT "$learner_pid"
    wait_rc learner "$learner_pid"
    ((rc == 130)) || fail "the learner exited $rc after SIGINT, expected 130"
    jq -e '.status == "interrupted"' "$tmp/run/summary.json" >/dev/null ||
      fail "summary.json: $(jq -c '{status, reason}' "$tmp/run/summary.json")"
    wait_exit evaluator "$evaluator_pid"
    for k in 0 1; do wait_exit "actor $k" "${actor_pid[$k]}"; done
    # The learner counted every rogue trajectory as rejected by its validator.
    jq -e --argjson n "$sent" '.used > 0 and .rejected == $n and
        .rejected_by_reason["rejected by validator"] == $n' "$tmp/run/dds.json" >/dev/null ||
      fail "dds.json: $(jq -c '{used, rejected, rejected_by_reason}' "$tmp/run/dds.json")"
    echo "learner: $(jq -c '{used, rejected, rejected_by_reason}' "$tmp/run/dds.json")"
    # The first rejection of the peer is logged (no run file names it).
    grep "ignoring samples from peer 'rogue-publisher' on attractor/Trajectory" "$tmp/learner.log" ||
      fail "the learner did not name the rogue"
    ! grep -q "another learner\|resumed learner" "$tmp/learner.log" ||
      fail "the learner saw another learner: $(grep 'another learner\|resumed learner' "$tmp/learner.log")"
    # The actors: the learner's final (a version below any rogue one), and no
    # rogue version ever adopted (their logs: no run file holds what actors took).
    for k in 0 1; do
      final=$(sed -n 's/.*final policy (version \([0-9]*\)).*/\1/p' "$tmp/actor$k.log")
      [[ -n $final ]] && ((final < jump)) || fail "actor $k: final '${final}', expected the learner's"
      last=$(sed -n 's/.*done: .* versions [0-9]*\.\.\([0-9]*\) .*/\1/p' "$tmp/actor$k.log")
      [[ -n $last ]] && ((last < jump)) || fail "actor $k adopted version '${last}'"
      echo "actor $k: $(grep -o 'done: .*' "$tmp/actor$k.log"); final version $final"
    done
    csv_awk "$tmp/run/eval.csv" bound verified_success -- '
      NR > 1 && $bound == 4 && $verified_success > best { best = $verified_success }
      END { printf "best verified success at F = 4, secured and attacked: %.2f\n", best
            exit !(best >= 0.9) }' || fail "verified success < 0.9"
    ;;

  attacks_control)
    jump=1000000
    # A million episodes: the learner must still run when the rogue's
    # incarnation stops it (400 took 2.8 s once rollouts got faster, and the
    # learner ended before the rogue had sent).
    "$learner" "${common[@]}" "${secured[@]}" --idle-timeout 30 --algo cem --bounds 4 \
      --episodes 1000000 --seed 1 --run-dir "$tmp/run" >"$tmp/learner.out" 2>"$tmp/learner.log" &
    learner_pid=$!
    pids+=("$learner_pid")
    sleep 1
    "$actor" "${common[@]}" "${secured[@]}" --idle-timeout 30 --actor-id 0 --envs 15 --seed 1 \
      2>"$tmp/actor0.log" &
    actor0_pid=$!
    pids+=("$actor0_pid")
    deadline=$((SECONDS + 100))
    until grep -q 'first policy' "$tmp/actor0.log"; do
      ((SECONDS < deadline)) && kill -0 "$learner_pid" 2>/dev/null || fail "the actor got no policy"
      sleep 0.1
    done
    rc=0
    "$rogue" --run-id "$run_id" --dds-domain "$domain" "${secured[@]}" --dds-identity learner \
      --kinds hijack,final,incarnation --count 3 --rate 0.25 --seconds 40 >"$tmp/rogue.out" \
      2>"$tmp/rogue.log" || rc=$?
    ((rc == 0)) || fail "the rogue as learner exited $rc"
    cat "$tmp/rogue.out"
    grep -q 'hijack=1 final=1 incarnation=1 total=3' "$tmp/rogue.out" || fail "the rogue did not send all"
    wait_exit actor "$actor0_pid"  # exit 0: it took the rogue's final
    final=$(sed -n 's/.*final policy (version \([0-9]*\)).*/\1/p' "$tmp/actor0.log")
    [[ -n $final ]] && ((final >= jump)) || fail "the actor's final '${final}' is not the rogue's"
    last=$(sed -n 's/.*done: .* versions [0-9]*\.\.\([0-9]*\) .*/\1/p' "$tmp/actor0.log")
    [[ -n $last ]] && ((last >= jump)) || fail "the actor did not adopt the hijack: last version '$last'"
    echo "actor: adopted the hijack (version $last), took the rogue's final (version $final)"
    rc=0
    timeout 60 tail --pid="$learner_pid" -f /dev/null || fail "the learner still runs"
    wait "$learner_pid" || rc=$?
    ((rc == 1)) || fail "the learner exited $rc, expected 1 (stopped by another learner)"
    grep -o "error: another learner.*" "$tmp/learner.log" | head -n 1 ||
      fail "the learner did not name another learner: $(tail -n 2 "$tmp/learner.log")"
    ;;

  *) fail "unknown case '$case'" ;;
esac
echo "PASS: security.$case"
