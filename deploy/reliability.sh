#!/usr/bin/env bash
# How reliable the default run is (README "Reliability of the default run";
# issue #16 item 8): deploy/train with no flags, and with --paper, once per
# seed, then per settings and stage the final verified success's mean, min and
# the count of runs >= 0.95.
#
#   deploy/reliability.sh [--out DIR] [--seeds 10] [--settings default,paper]
#                         [--build DIR] [-- DEPLOY_TRAIN_FLAGS...]
#   deploy/reliability.sh --table [--out DIR]
#
# Runs one at a time (each over local DDS, as deploy/train does), into
# DIR/<settings>-seed<K>; a run whose summary.json says completed is not rerun,
# so an interrupted experiment continues; a run that did not complete is
# reported and moved aside to DIR/<name>.failed-<time>. Flags after -- go to
# every deploy/train run. The table: DIR/reliability.csv (settings, seed, bound,
# success, verified_success), DIR/reliability.md (per settings and stage: runs,
# mean, min, runs >= 0.95, runs >= 0.90) and DIR/reliability.png.
# ATTRACTOR_CACHE_DIR and ATTRACTOR_BUILD_DIR are passed through.
set -euo pipefail

here=$(cd "$(dirname "$0")/.." && pwd)
out=runs/reliability seeds=10 settings=default,paper table=0
build=${ATTRACTOR_BUILD_DIR:-$here/build}
train_flags=()
die() { echo "reliability.sh: $*" >&2; exit 2; }
while (($#)); do
  case $1 in
    --out|--seeds|--settings|--build)
      (($# >= 2)) || die "$1 needs a value"
      case $1 in
        --out) out=$2 ;;
        --seeds) seeds=$2 ;;
        --settings) settings=$2 ;;
        --build) build=$2 ;;
      esac
      shift 2
      ;;
    --table) table=1; shift ;;
    --) shift; train_flags=("$@"); break ;;
    -h|--help) sed -n '2,/^set -euo/p' "$0" | sed '$d' | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) die "unknown argument '$1' (--help)" ;;
  esac
done
[[ $seeds =~ ^[1-9][0-9]*$ ]] || die "--seeds must be a positive integer, not '$seeds'"
IFS=, read -ra setting_list <<<"$settings"
for s in "${setting_list[@]}"; do
  [[ $s == default || $s == paper ]] || die "--settings: '$s' is neither default nor paper"
done
mkdir -p "$out"

if ((!table)); then
  # deploy/train's setup (install, build) once, not per run (none with
  # ATTRACTOR_TRAIN_SET_UP set, as for deploy/train).
  if [[ -z ${ATTRACTOR_TRAIN_SET_UP:-} ]]; then
    "$here/deploy/install-deps" >/dev/null
    [[ -f $build/CMakeCache.txt ]] || cmake -S "$here" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo >/dev/null
    cmake --build "$build" -j2 --target attractor-learner attractor-actor attractor-evaluator >/dev/null
  fi
  total=$((${#setting_list[@]} * seeds)) k=0 start=$SECONDS
  for ((seed = 1; seed <= seeds; ++seed)); do
    for s in "${setting_list[@]}"; do
      k=$((k + 1))
      run=$out/$s-seed$seed
      if [[ $(jq -r .status "$run/summary.json" 2>/dev/null) == completed ]]; then
        echo "[$k/$total] $s seed $seed: done before"
        continue
      fi
      [[ -e $run ]] && mv "$run" "$run.failed-$(date +%Y%m%d-%H%M%S)"
      flags=(--seed "$seed" --run-dir "$run")
      [[ $s == paper ]] && flags+=(--paper)
      t0=$SECONDS
      rc=0
      ATTRACTOR_TRAIN_SET_UP=1 ATTRACTOR_BUILD_DIR="$build" "$here/deploy/train" "${flags[@]}" "${train_flags[@]}" \
        >"$out/$s-seed$seed.log" 2>&1 || rc=$?
      if ((rc == 130)); then
        echo "reliability.sh: interrupted in $s seed $seed; rerun to continue" >&2
        exit 130
      fi
      if ((rc != 0)); then
        echo "[$k/$total] $s seed $seed: deploy/train failed (exit $rc); see $out/$s-seed$seed.log" >&2
        continue
      fi
      echo "[$k/$total] $s seed $seed: verified $(jq -r '[.stages[] | "F=\(.bound) \(.verified_success)"] | join(", ")' "$run/summary.json") ($((SECONDS - t0)) s; $((SECONDS - start)) s so far)"
    done
  done
fi

# The table, from every completed run's summary.json.
csv=$out/reliability.csv
echo "settings,seed,bound,success,verified_success" >"$csv"
for s in "${setting_list[@]}"; do
  for ((seed = 1; seed <= seeds; ++seed)); do
    f=$out/$s-seed$seed/summary.json
    [[ $(jq -r .status "$f" 2>/dev/null) == completed ]] || continue
    jq -r --arg s "$s" --argjson seed "$seed" \
      '.stages[] | [$s, $seed, .bound, .success, .verified_success] | @csv' "$f" | tr -d '"' >>"$csv"
  done
done
(($(wc -l <"$csv") > 1)) || die "no completed run in $out"
{
  echo "| settings | F | runs | verified mean | min | runs >= 0.95 | runs >= 0.90 |"
  echo "|---|---|---|---|---|---|---|"
  awk -F, 'NR > 1 {
      k = $1 SUBSEP $3
      if (!(k in n)) { order[++m] = k; min[k] = 2 }
      n[k]++; sum[k] += $5
      if ($5 < min[k]) min[k] = $5
      if ($5 >= 0.95) ok95[k]++
      if ($5 >= 0.90) ok90[k]++
    }
    END {
      for (i = 1; i <= m; ++i) {
        split(order[i], p, SUBSEP)
        printf "| %s | %g | %d | %.3f | %.2f | %d | %d |\n", p[1], p[2], n[order[i]], sum[order[i]] / n[order[i]],
          min[order[i]], ok95[order[i]], ok90[order[i]]
      }
    }' "$csv"
} >"$out/reliability.md"
cat "$out/reliability.md"

# The figure: each run's final verified success per stage, both settings side by side.
if command -v gnuplot >/dev/null; then
  awk -F, 'NR > 1 { x = ($3 == 4 ? 0 : $3 == 2 ? 1 : $3 == 1 ? 2 : 3) + ($1 == "paper" ? 0.15 : -0.15)
                    print x, $5 > "'"$out"'/reliability-" $1 ".xy" }' "$csv"
  plots=()
  for s in "${setting_list[@]}"; do
    [[ -s $out/reliability-$s.xy ]] && plots+=("'$out/reliability-$s.xy' using 1:2 with points pt 7 ps 1.2 title '$s'")
  done
  lo=$(awk -F, 'NR > 1 && (m == "" || $5 < m) { m = $5 } END { v = m - 0.05; print (v < 0.8 ? (v < 0 ? 0 : v) : 0.8) }' "$csv")
  gnuplot <<EOF
set terminal pngcairo size 800,480
set output '$out/reliability.png'
set title 'deploy/train, one run per seed: final verified success per stage'
set xtics ('F = 4' 0, 'F = 2' 1, 'F = 1' 2)
set xrange [-0.6:2.6]
set yrange [$lo:1.02]
set ylabel 'verified success'
set grid ytics
set arrow from -0.6,0.95 to 2.6,0.95 nohead dashtype 2 lc rgb 'gray40'
set key bottom right
plot $(IFS=,; echo "${plots[*]}")
EOF
  rm -f "$out"/reliability-*.xy
  echo "figure: $out/reliability.png"
fi
