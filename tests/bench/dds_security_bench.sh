#!/usr/bin/env bash
# DDS Security's cost on the transport (issue #15; README "DDS Security"):
# attractor-dds-bench N times unsecured and N times with --dds-security,
# interleaved, with credentials made here by deploy/security (a temporary
# folder). Prints each run's figures and the means side by side: trajectory
# ingest from 2 actors (1 and 15 environments each), policy broadcast latency
# (p50, p99), and the start-up of the actors (spawn -> first trajectory taken
# by the bench, an upper bound of its first policy after start: one DDPG
# episode later; the actor's own first policy after joining). A benchmark, not
# a test: nothing is asserted but that every bench run succeeds (none lost).
#   tests/bench/dds_security_bench.sh BENCH ACTOR MODEL [N] [attractor-dds-bench flags...]
# e.g. tests/bench/dds_security_bench.sh build/bin/attractor-dds-bench \
#        build/bin/attractor-actor "$ATTRACTOR_CACHE_DIR"/basins-*.pb 3
set -euo pipefail
repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
bench=$1 actor=$2 model=$3 n=${4:-3}
shift $(($# < 4 ? $# : 4))
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
"$repo/deploy/security" init "$tmp/creds" --actors 2 >/dev/null
summary='[.runs[] | select(.actors == 2) | {envs, t: .trajectories_per_second}] as $ingest
  | [.runs[] | .first_trajectory_after_spawn[]] as $spawn
  | [.runs[] | .first_policy_after_joining[]] as $join
  | [($ingest[] | .t), .latency.p50_us, .latency.p99_us, .latency.match_seconds,
     ($spawn | max), ($join | max), ($spawn | add / length)] | @tsv'
printf '%-9s %3s %14s %14s %9s %9s %8s %13s %13s\n' mode run "ingest e1 t/s" "ingest e15 t/s" \
  "p50 us" "p99 us" "match s" "spawn->1st s" "join->policy s"
for ((i = 1; i <= n; ++i)); do
  for mode in unsecured secured; do
    flags=()
    [[ $mode == secured ]] && flags=(--dds-security "$tmp/creds")
    "$bench" --actor "$actor" --basin-model "$model" --envs 1,15 --json "${flags[@]}" "$@" \
      >"$tmp/$mode-$i.json" 2>"$tmp/$mode-$i.log" ||
      { echo "attractor-dds-bench ($mode, run $i) failed:" >&2; tail -n 20 "$tmp/$mode-$i.log" >&2; exit 1; }
    jq -r "$summary" "$tmp/$mode-$i.json" >"$tmp/$mode-$i.tsv"
    read -r e1 e15 p50 p99 match spawn join _ <"$tmp/$mode-$i.tsv"
    printf '%-9s %3d %14.0f %14.0f %9.0f %9.0f %8.2f %13.2f %13.3f\n' "$mode" "$i" "$e1" "$e15" \
      "$p50" "$p99" "$match" "$spawn" "$join"
  done
done
echo "means over $n runs (spawn->1st s and join->policy s: the worst actor of each run):"
for mode in unsecured secured; do
  cat "$tmp/$mode"-*.tsv | awk -v mode="$mode" '
    { for (c = 1; c <= 7; ++c) s[c] += $c; n++ }
    END { printf "%-9s     %14.0f %14.0f %9.0f %9.0f %8.2f %13.2f %13.3f\n",
          mode, s[1]/n, s[2]/n, s[3]/n, s[4]/n, s[5]/n, s[6]/n, s[7]/n }'
done
echo "start-up of every actor started (6 per run: 1 + 2 actors, 2 layouts), min / median / max:"
for mode in unsecured secured; do
  for what in first_trajectory_after_spawn first_policy_after_joining; do
    cat "$tmp/$mode"-*.json | jq -r ".runs[].${what}[]" | sort -g | awk -v mode="$mode" -v what="$what" '
      { v[NR] = $1 } END { printf "%-9s %-29s %.2f / %.2f / %.2f s (%d actors)\n", mode, what, v[1],
        (NR % 2 ? v[(NR + 1) / 2] : (v[NR / 2] + v[NR / 2 + 1]) / 2), v[NR], NR }'
  done
done
