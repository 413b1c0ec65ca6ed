#!/usr/bin/env bash
# Distributed DDPG against the in-process trainer (issue 18's "2 actors >= 90%
# of the in-process rate"), on loopback (the default participants: UDPv4
# 127.0.0.1 only). Each pair: one in-process run (attractor-learner
# --in-process), then one distributed run (a learner with --min-actors 2 and
# two actors with one environment each); both DDPG, F = 4, 1000 episodes
# (DDPG_EPISODES), seed 1, one evaluation rollout per episode. Prints per pair the training
# wall time (the learner's table header), env steps and steps/s of each, and
# the ratio; then the median ratio. Extra arguments go to the distributed
# learner.
#   ddpg_dds_vs_in_process.sh BIN_DIR MODEL PAIRS [LEARNER FLAGS...]
# Bounded: 120 s per run.
set -euo pipefail
bin=$1 model=$2 pairs=$3
shift 3
tmp=$(mktemp -d)
pids=()
trap 'kill "${pids[@]}" 2>/dev/null || true; rm -rf "$tmp"' EXIT
common=(--algo ddpg --bounds 4 --episodes "${DDPG_EPISODES:-1000}" --seed 1 --eval-rollouts 1 --basin-model "$model")
# Both print "... T s" first (the training wall time); the in-process stage
# table row "4 success verified episodes env_steps ..." has the env steps.
ratios=()
for ((k = 1; k <= pairs; k++)); do
  rm -rf "$tmp/ip"
  timeout 120 "$bin/attractor-learner" --in-process "${common[@]}" --run-dir "$tmp/ip" >"$tmp/ip.out" 2>/dev/null
  ip_t=$(awk 'NR == 1 { print $(NF - 1) }' "$tmp/ip.out")
  ip_s=$(awk '$1 == "4" && NF > 5 { print $5 }' "$tmp/ip.out")
  run_id="vs-$$-$k" domain=$((($$ + k) % 200 + 20))
  rm -rf "$tmp/d"
  timeout 120 "$bin/attractor-learner" --run-id "$run_id" --dds-domain "$domain" "${common[@]}" \
    --min-actors 2 --run-dir "$tmp/d" "$@" >"$tmp/d.out" 2>"$tmp/d.log" &
  learner=$!
  pids=("$learner")
  for a in 0 1; do
    timeout 120 "$bin/attractor-actor" --run-id "$run_id" --dds-domain "$domain" --basin-model "$model" \
      --actor-id "$a" --envs 1 --seed 1 --idle-timeout 10 2>"$tmp/actor$a.log" &
    pids+=($!)
  done
  wait "$learner" || { echo "pair $k: the distributed learner failed: $(tail -n 2 "$tmp/d.log")" >&2; exit 1; }
  wait "${pids[@]:1}" || true
  d_t=$(awk 'NR == 1 { print $(NF - 1) }' "$tmp/d.out")
  d_s=$(jq .used_env_steps "$tmp/d/dds.json")
  r=$(awk -v a="$ip_s" -v b="$ip_t" -v c="$d_s" -v d="$d_t" 'BEGIN { printf "%.2f", (c / d) / (a / b) }')
  ratios+=("$r")
  awk -v k="$k" -v a="$ip_s" -v b="$ip_t" -v c="$d_s" -v d="$d_t" -v r="$r" 'BEGIN {
    printf "pair %d: in-process %d steps in %s s, %.0f/s | 2 actors over DDS %d steps in %s s, %.0f/s | ratio %s\n",
      k, a, b, a / b, c, d, c / d, r }'
done
printf '%s\n' "${ratios[@]}" | sort -n | awk '{ v[NR] = $1 } END {
  m = (NR % 2) ? v[(NR + 1) / 2] : (v[NR / 2] + v[NR / 2 + 1]) / 2
  printf "median ratio %.3f over %d pairs (min %s, max %s)\n", m, NR, v[1], v[NR] }'
