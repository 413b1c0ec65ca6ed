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
# Every process started here is killed on exit; each case is bounded (100 s).
set -euo pipefail
# shellcheck source=tests/run_files.sh
source "$(dirname "${BASH_SOURCE[0]}")/../run_files.sh"
security=$1 learner=$2 actor=$3 evaluator=$4 model=$5 case=$6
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

  *) fail "unknown case '$case'" ;;
esac
echo "PASS: security.$case"
