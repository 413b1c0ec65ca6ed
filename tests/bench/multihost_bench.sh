#!/usr/bin/env bash
# Multi-host scale benchmark (issue 7): N actor processes spread over the two
# actor hosts of tests/multihost/topology.sh (network namespaces, UDPv4 over
# veths through a discovery server), a real attractor-learner in the learner
# host, no evaluator. For each algorithm and N it runs a fixed amount of
# training at F = 4 and prints, from the learner's dds.json and the processes'
# CPU time:
#   env steps/s     produced (all actors' env steps / learner wall time) and used
#   ingest          trajectories received by the learner per second
#   stale           share of received trajectories not learned from; mean
#                   staleness (DDPG: publications behind)
#   cores           CPU seconds / wall seconds of the learner and of all actors
# and the bottleneck: "learner" when the learner uses >= 0.9 of a core,
# "cores" when learner + actors use >= 1.8 of the machine's 2, else "waiting"
# (neither is busy: the actors wait for policies, the learner for
# trajectories; the round trip over DDS and the synchronous steps bound it).
# Writes scale.csv and scale.png (env steps/s against N) into --out.
# dds.json is read through jq; three figures are in no run file and come from
# output: the learner's wall time (its stdout table), each actor's env steps
# (its "done:" line) and that an actor started ("waiting for a policy").
#   multihost_bench.sh REPO LEARNER ACTOR EVALUATOR MODEL [--actors 2,4,8]
#                      [--algos ddpg,cem] [--ddpg-episodes 1000] [--cem-episodes 100] [--out DIR]
#                      [--learner-flag FLAG]...   (repeatable: passed to every learner)
# Needs root and iproute2 (exit 77 otherwise). Bounded: 60 s per run, 600 s in all.
set -euo pipefail
repo=$1 learner=$2 actor=$3 evaluator=$4 model=$5
shift 5
counts=2,4,8 algos=ddpg,cem ddpg_episodes=1000 cem_episodes=100 out=.
extra_learner_flags=()
while (($#)); do
  case $1 in
    --actors) counts=$2; shift 2 ;;
    --algos) algos=$2; shift 2 ;;
    --ddpg-episodes) ddpg_episodes=$2; shift 2 ;;
    --cem-episodes) cem_episodes=$2; shift 2 ;;
    --out) out=$2; shift 2 ;;
    --learner-flag) extra_learner_flags+=("$2"); shift 2 ;;
    *) echo "multihost_bench.sh: unknown argument '$1'" >&2; exit 2 ;;
  esac
done
[[ $counts =~ ^[0-9]+(,[0-9]+)*$ ]] || { echo "multihost_bench.sh: --actors: N[,N...]" >&2; exit 2; }
mkdir -p "$out"
servers=1
budget=600
# shellcheck source=tests/multihost/topology.sh
source "$(dirname "${BASH_SOURCE[0]}")/../multihost/topology.sh"
topology_up
start_ds ds
hz=$(getconf CLK_TCK)

cpu_ticks() {  # PID: utime + stime of a live process ("" once it is gone)
  awk '{ print $14 + $15 }' "/proc/$1/stat" 2>/dev/null || true
}

csv="$out/scale.csv"
echo "algo,actors,wall_s,env_steps_per_s,used_env_steps_per_s,ingest_per_s,stale_share,mean_staleness,learner_cores,actor_cores,bottleneck" >"$csv"
printf '%-5s %6s %7s %12s %12s %10s %6s %9s %8s %7s  %s\n' algo actors wall "steps/s" "used/s" "ingest/s" stale staleness learner actors bottleneck
run=0
IFS=, read -r -a algo_list <<<"$algos"
IFS=, read -r -a count_list <<<"$counts"
for algo in "${algo_list[@]}"; do
  for n in "${count_list[@]}"; do
    run=$((run + 1))
    run_id="bench-$id-$run"
    role=(--run-id "$run_id" --dds-domain "$domain" --discovery-server "$server_list" --bin "$bin" --dds-insecure)
    rm -rf "$tmp/run"
    actor_pids=()
    for ((a = 0; a < n; a++)); do
      host=actor$((a % 2 + 1))
      actor_envs=1
      [[ $algo == cem ]] && actor_envs=$(((30 + n - 1) / n))  # N = 30 trajectories per episode over all actors
      start_actor "$host" "$a" "bench-$run-$a"
      actor_pids+=($!)
    done
    for ((a = 0; a < n; a++)); do  # started: only its log says
      wait_for 20 grep -qs "waiting for a policy" "$tmp/bench-$run-$a.log" || fail "actor $a did not start"
    done
    episodes=$ddpg_episodes
    [[ $algo == cem ]] && episodes=$cem_episodes
    learner_flags=()
    start_learner "bench-learner-$run" --algo "$algo" --bounds 4 --episodes "$episodes" --seed 1 \
      ${extra_learner_flags[@]+"${extra_learner_flags[@]}"}
    declare -A ticks=()
    limit=$((SECONDS + 60))
    while kill -0 "$learner_pid" 2>/dev/null; do
      ((SECONDS < limit)) || fail "$algo with $n actors: the learner still runs after 60 s"
      for p in "$learner_pid" "${actor_pids[@]}"; do
        t=$(cpu_ticks "$p")
        [[ -n $t ]] && ticks[$p]=$t
      done
      sleep 0.2
    done
    wait "$learner_pid" || fail "$algo with $n actors: the learner failed: $(tail -n 3 "$tmp/bench-learner-$run.log")"
    for ((a = 0; a < n; a++)); do
      wait "${actor_pids[$a]}" || true
    done
    # Not in a run file: the learner's wall time (stdout) and the env steps each actor produced (its log).
    wall=$(sed -n 's/^learner [a-z]* [A-Z]*->[A-Z]*, \([0-9.]*\) s.*/\1/p' "$tmp/bench-learner-$run.out")
    [[ -n $wall ]] || fail "no wall time in the learner's output"
    produced=0
    for ((a = 0; a < n; a++)); do
      s=$(sed -n 's/.*done: [0-9]* trajectories, \([0-9]*\) env steps.*/\1/p' "$tmp/bench-$run-$a.log")
      produced=$((produced + ${s:-0}))
    done
    actor_ticks=0
    for p in "${actor_pids[@]}"; do actor_ticks=$((actor_ticks + ${ticks[$p]:-0})); done
    js=$tmp/run/dds.json
    row=$(jq -r --arg algo "$algo" --argjson n "$n" --argjson wall "$wall" --argjson produced "$produced" \
      --argjson lt "${ticks[$learner_pid]:-0}" --argjson at "$actor_ticks" --argjson hz "$hz" '
      ($lt / $hz / $wall) as $lc | ($at / $hz / $wall) as $ac |
      [$algo, $n, $wall, ($produced / $wall), (.used_env_steps / $wall), (.trajectories / $wall),
       (if .trajectories > 0 then .stale / .trajectories else 0 end), .mean_staleness, $lc, $ac,
       (if $lc >= 0.9 then "learner" elif $lc + $ac >= 1.8 then "cores" else "waiting" end)] | @csv' "$js" | tr -d '"')
    echo "$row" >>"$csv"
    IFS=, read -r a_ n_ w_ sps usps ing st ms lc ac bn <<<"$row"
    printf '%-5s %6s %7.1f %12.0f %12.0f %10.0f %6.2f %9.2f %8.2f %7.2f  %s\n' \
      "$a_" "$n_" "$w_" "$sps" "$usps" "$ing" "$st" "$ms" "$lc" "$ac" "$bn"
  done
done

if command -v gnuplot >/dev/null; then
  gnuplot <<EOF
set terminal pngcairo size 800,500
set output '$out/scale.png'
set datafile separator ','
set title 'Multi-host scale: env steps/s against actor processes (2 cores, network namespaces)'
set xlabel 'actor processes N'
set ylabel 'environment steps / s'
set key top left
set logscale x 2
set xtics (1, 2, 4, 8, 16)
set xrange [1.5:12]
set yrange [0:*]
plot '< grep ^ddpg $csv' using 2:4 with linespoints title 'DDPG produced', \
     '< grep ^ddpg $csv' using 2:5 with linespoints title 'DDPG used', \
     '< grep ^cem $csv' using 2:4 with linespoints title 'CEM produced', \
     '< grep ^cem $csv' using 2:5 with linespoints title 'CEM used'
EOF
  echo "wrote $csv and $out/scale.png"
else
  echo "wrote $csv (no gnuplot: no figure)"
fi
