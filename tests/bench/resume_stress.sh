#!/usr/bin/env bash
# Resume stress (DESIGN.md §4 "No shared memory"): two actors on local DDS, a
# DDPG learner SIGKILLed at a random moment (0.3-1.1 s after it starts) and
# started again with --resume, ROUNDS times. A resume counts as bad when the
# new learner uses no trajectory within 15 s. Prints one line per bad resume
# and "resumes ok=N bad=M". Loopback only (the default participants); every
# process is killed on exit; bounded by ROUNDS * ~17 s.
#   resume_stress.sh LEARNER ACTOR MODEL [ROUNDS (40)] [ENVS per actor (8)]
set -u
learner=$1 actor=$2 model=$3 rounds=${4:-40} envs=${5:-8}
domain=$((RANDOM % 150 + 20))
tmp=$(mktemp -d)
common=(--run-id "resume-stress-$$" --dds-domain "$domain" --basin-model "$model" --idle-timeout 30)
pids=()
trap 'kill -KILL "${pids[@]}" 2>/dev/null; wait 2>/dev/null; rm -rf "$tmp"' EXIT
for a in 0 1; do
  "$actor" "${common[@]}" --actor-id "$a" --envs "$envs" --seed 1 2>"$tmp/actor$a.log" &
  pids+=($!)
done
start_learner() {
  "$learner" "${common[@]}" --algo ddpg --bounds 4 --episodes 100000 --seed 1 \
    --run-dir "$tmp/run" --checkpoint-every 2 "$@" >/dev/null 2>"$tmp/learner.log" &
  learner_pid=$!
  pids+=("$learner_pid")
}
start_learner
ok=0 bad=0
for ((k = 1; k <= rounds; k++)); do
  sleep "0.$((RANDOM % 9 + 3))"
  [[ -s $tmp/run/checkpoint.pb ]] || sleep 1
  kill -KILL "$learner_pid"
  wait "$learner_pid" 2>/dev/null
  start_learner --resume
  used=0
  for ((i = 0; i < 150; i++)); do
    grep -q "first trajectory used" "$tmp/learner.log" && { used=1; break; }
    kill -0 "$learner_pid" 2>/dev/null || break
    sleep 0.1
  done
  if ((used)); then
    ok=$((ok + 1))
  else
    bad=$((bad + 1))
    echo "resume $k: no trajectory used in 15 s ($(tail -n 1 "$tmp/learner.log"))"
  fi
done
echo "resumes ok=$ok bad=$bad (domain $domain, $envs envs per actor)"
