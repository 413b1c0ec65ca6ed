#!/usr/bin/env bash
# Peak memory (issue #18 item 7, README "Memory"): the peak resident set size
# (VmHWM, "Maximum resident set size" of GNU time -v) of
#   1. the replay buffer alone at the paper's capacity, 10^6 transitions
#      (attractor-bench BM_ReplayBufferFill: VmRSS before, after construction
#      and after 10^6 Add calls),
#   2. the in-process learner (attractor-learner --in-process), DDPG and CEM,
#      F = 4, --episodes episodes (DDPG's replay buffer is preallocated at
#      10^6 transitions when the learner starts, so its RSS holds the full
#      buffer from the start: item 1 shows construction writes every page and
#      a fill adds nothing),
#   3. a distributed DDPG run as deploy/train starts it (the learner, one
#      evaluator, --actors actors over local DDS: the default loopback-only
#      participants, a run id and a DDS domain of this script's own), each
#      process under /usr/bin/time -v.
# Prints one line per process: peak RSS in MB, wall and CPU seconds.
#   tests/bench/memory.sh BUILD_DIR [--basin-model FILE] [--episodes N] [--bounds 4,2,1]
#                         [--actors N] [--out DIR]
set -euo pipefail
build=$1
shift
model="" episodes=100 bounds=4,2,1 actors=2 out=""
while (($#)); do
  case $1 in
    --basin-model) model=$2; shift 2 ;;
    --episodes) episodes=$2; shift 2 ;;
    --bounds) bounds=$2; shift 2 ;;
    --actors) actors=$2; shift 2 ;;
    --out) out=$2; shift 2 ;;
    *) echo "memory.sh: unknown argument '$1'" >&2; exit 2 ;;
  esac
done
bin=$build/bin
[[ -x /usr/bin/time ]] || { echo "memory.sh: needs GNU time (Debian package time)" >&2; exit 77; }
[[ -n $model ]] || model=$("$bin/attractor-learner" --prepare-basins | tail -n 1)
if [[ -z $out ]]; then
  out=$(mktemp -d /tmp/attractor-memory.XXXXXX)
  trap 'rm -rf "$out"' EXIT
fi
mkdir -p "$out"
echo "memory.sh: $(uptime | sed 's/^ *//'); basin model $model; files in $out"

# Peak RSS (MB), wall (s), CPU (s) from a GNU time -v report.
report() {  # NAME FILE
  awk -v name="$1" -F': ' '
    /Maximum resident set size/ {rss = $2 / 1024}
    /User time/ {u = $2} /System time/ {s = $2}
    /Elapsed \(wall clock\)/ {n = split($2, p, ":"); w = 0; for (i = 1; i <= n; ++i) w = w * 60 + p[i]}
    /Exit status/ {rc = $2}
    END {printf "%-44s peak RSS %7.1f MB   wall %6.2f s   CPU %6.2f s%s\n", name, rss, w, u + s,
                (rc != 0 ? "   (exit " rc ")" : "")}' "$2"
}

# 1. The replay buffer alone.
"$bin/attractor-bench" --benchmark_filter='^BM_ReplayBufferFill' \
  --benchmark_out="$out/replay.json" --benchmark_out_format=json >/dev/null 2>&1
jq -r '.benchmarks[0] | "replay buffer, 10^6 transitions (BM_ReplayBufferFill): VmRSS before \(.rss_before_MB | . * 10 | round / 10) MB, after construction \(.rss_built_MB | . * 10 | round / 10) MB, full \(.rss_full_MB | . * 10 | round / 10) MB (\(.row_bytes) bytes per transition)"' \
  "$out/replay.json"

# 2. In-process learners.
for algo in ddpg cem; do
  /usr/bin/time -v -o "$out/inproc-$algo.time" "$bin/attractor-learner" --in-process --algo "$algo" \
    --bounds 4 --episodes "$episodes" --seed 1 --basin-model "$model" \
    --run-dir "$out/inproc-$algo" --json >"$out/inproc-$algo.out" 2>"$out/inproc-$algo.log" || true
  report "in-process learner, $algo, F = 4, $episodes episodes" "$out/inproc-$algo.time"
done

# 3. A distributed DDPG run: learner, evaluator, actors (loopback-only defaults).
run_id="memory.$$" domain=$(($$ % 200 + 10)) run_dir=$out/dist
common=(--run-id "$run_id" --dds-domain "$domain" --basin-model "$model")
mkdir -p "$run_dir"
pids=()
/usr/bin/time -v -o "$out/learner.time" "$bin/attractor-learner" "${common[@]}" --algo ddpg \
  --bounds "$bounds" --episodes "$episodes" --seed 1 --run-dir "$run_dir" \
  >"$out/learner.out" 2>"$out/learner.log" &
pids+=($!)
/usr/bin/time -v -o "$out/evaluator.time" "$bin/attractor-evaluator" run "${common[@]}" \
  --eval-rollouts 100 --run-dir "$run_dir" >"$out/evaluator.out" 2>"$out/evaluator.log" &
pids+=($!)
for ((i = 0; i < actors; ++i)); do
  /usr/bin/time -v -o "$out/actor$i.time" "$bin/attractor-actor" "${common[@]}" --actor-id "$i" \
    --seed 1 >"$out/actor$i.out" 2>"$out/actor$i.log" &
  pids+=($!)
done
# Bounded: 300 s, then the processes this script started (time's children) are stopped.
for _ in $(seq 1 3000); do
  alive=0
  for p in "${pids[@]}"; do kill -0 "$p" 2>/dev/null && alive=1; done
  ((alive)) || break
  sleep 0.1
done
for p in "${pids[@]}"; do
  if kill -0 "$p" 2>/dev/null; then
    echo "memory.sh: process $p still running after 300 s; stopping it" >&2
    pkill -TERM -P "$p" || true
  fi
done
wait || true
report "distributed learner, ddpg, F = $bounds, $episodes ep." "$out/learner.time"
report "evaluator (attractor-evaluator run)" "$out/evaluator.time"
for ((i = 0; i < actors; ++i)); do report "actor $i of $actors (attractor-actor)" "$out/actor$i.time"; done
grep -h -E 'status|success' "$out/learner.out" 2>/dev/null | tail -n 3 || true
