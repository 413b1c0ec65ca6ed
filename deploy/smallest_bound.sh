#!/usr/bin/env bash
# The smallest bound that switches (README "The smallest bound"; issue #17
# item 5): the curriculum continued past the paper's F = 1 down a finer
# ladder, both directions, two control horizons, in one process, one run at
# a time. Each stage's final evaluation (verified and classifier success,
# control time, impulse) goes to a CSV; --table prints it, --figure draws
# verified success and impulse against F.
#
#   deploy/smallest_bound.sh [--out DIR] [--algos "ddpg cem"] [--seeds "1"]
#                            [--dirs "SA:LA LA:SA"] [--t2s "20 40"]
#                            [--bounds 4,2,1,0.75,0.5,0.35,0.25] [--episodes 100]
#                            [--eval-rollouts 100] [--build DIR] [--dry-run]
#   deploy/smallest_bound.sh --table [--out DIR | --csv FILE] [--figure PNG]
#
# Runs go to DIR/runs/<algo>-<from>-<to>-t2<T2>-seed<N> (default DIR:
# runs/smallest-bound); a run whose summary.json exists is not rerun, an
# unfinished one is moved aside (never deleted), so an interrupted experiment
# continues. Runs under nice -n 10; ATTRACTOR_CACHE_DIR is passed through.
set -euo pipefail

here=$(cd "$(dirname "$0")/.." && pwd)
out=runs/smallest-bound
algos="ddpg cem"
seeds="1"
dirs="SA:LA LA:SA"
t2s="20 40"
bounds=4,2,1,0.75,0.5,0.35,0.25
episodes=100
eval_rollouts=100
build=$here/build
table=0 dry=0 csv_file= figure=
while (($#)); do
  case $1 in
    --out) out=$2; shift 2 ;;
    --algos) algos=$2; shift 2 ;;
    --seeds) seeds=$2; shift 2 ;;
    --dirs) dirs=$2; shift 2 ;;
    --t2s) t2s=$2; shift 2 ;;
    --bounds) bounds=$2; shift 2 ;;
    --episodes) episodes=$2; shift 2 ;;
    --eval-rollouts) eval_rollouts=$2; shift 2 ;;
    --build) build=$2; shift 2 ;;
    --csv) csv_file=$2; shift 2 ;;
    --figure) figure=$2; shift 2 ;;
    --table) table=1; shift ;;
    --dry-run) dry=1; shift ;;
    -h|--help) sed -n '2,/^set -euo/p' "$0" | sed '$d' | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) echo "smallest_bound.sh: unknown argument '$1' (--help)" >&2; exit 2 ;;
  esac
done
csv=${csv_file:-$out/smallest_bound.csv}

collect() {
  local tmp=$csv.tmp run name t2
  echo "algo,from,to,t2,seed,bound,success,verified_success,episodes_to_90,env_steps,mean_control_time,mean_impulse,max_impulse,wall_seconds" >"$tmp"
  for run in "$out"/runs/*/; do
    [[ -f $run/summary.json ]] || continue
    name=$(basename "$run")
    t2=${name##*-t2}; t2=${t2%-seed*}
    jq -r --arg t2 "$t2" '. as $s | .stages[] |
      [$s.algo, $s.from, $s.to, $t2, $s.seed, .bound, .success, .verified_success, .episodes_to_90,
       .env_steps, .mean_control_time, .mean_impulse, .max_impulse, $s.wall_seconds] | @csv' \
      "$run/summary.json" | tr -d '"' >>"$tmp"
  done
  mv "$tmp" "$csv"
}

print_table() {
  [[ -f $csv ]] || { echo "smallest_bound.sh: no $csv" >&2; exit 2; }
  # One row per algorithm, direction and T2: "verified (impulse)" per bound.
  awk -F, 'NR == 1 { for (i = 1; i <= NF; ++i) c[$i] = i; next }
    {
      r = $c["algo"] SUBSEP $c["from"] "→" $c["to"] SUBSEP $c["t2"]
      if (!(r in seen)) { seen[r] = 1; rows[++m] = r }
      b = $c["bound"]; if (!(b in isb)) { isb[b] = 1; bs[++nb] = b }
      k = r SUBSEP b; n[k]++; v[k] += $c["verified_success"]; im[k] += $c["mean_impulse"]
      ct[k] += $c["mean_control_time"]
    }
    END {
      printf "| algo | direction | T2 |"; for (j = 1; j <= nb; ++j) printf " F = %s |", bs[j]; print ""
      printf "|---|---|---|"; for (j = 1; j <= nb; ++j) printf "---|"; print ""
      for (i = 1; i <= m; ++i) {
        split(rows[i], f, SUBSEP); printf "| %s | %s | %s |", f[1], f[2], f[3]
        for (j = 1; j <= nb; ++j) {
          k = rows[i] SUBSEP bs[j]
          if (n[k]) printf " %.2f (%.1f, %.1f) |", v[k] / n[k], im[k] / n[k], ct[k] / n[k]; else printf " |"
        }
        print ""
      }
      print ""
      print "verified success (mean impulse, mean control time) of each stage'"'"'s final evaluation, mean over seeds"
    }' "$csv"
}

draw() {
  local png=$1 gp plots_v=() plots_i=() a d t2 key color dt pt
  for a in $algos; do
    for d in $dirs; do
      for t2 in $t2s; do
        key="$a-${d%%:*}-${d##*:}-t2$t2"
        awk -F, -v a="$a" -v f="${d%%:*}" -v t="${d##*:}" -v t2="$t2" '
          NR == 1 { for (i = 1; i <= NF; ++i) c[$i] = i; next }
          $c["algo"] == a && $c["from"] == f && $c["to"] == t && $c["t2"] == t2 {
            k = $c["bound"]; if (!(k in n)) o[++m] = k; n[k]++; v[k] += $c["verified_success"]
            im[k] += $c["mean_impulse"]
          }
          END { for (i = 1; i <= m; ++i) print o[i], v[o[i]] / n[o[i]], im[o[i]] / n[o[i]] }' \
          "$csv" | sort -g >"$out/.$key.dat"
        [[ -s $out/.$key.dat ]] || continue
        color='#4477aa'; [[ $a == cem ]] && color='#ee6677'
        dt=1; [[ $t2 == 40 ]] || dt=2
        pt=7; [[ ${d%%:*} == SA ]] || pt=9
        plots_v+=("'$out/.$key.dat' using 1:2 with linespoints lw 1.5 dt $dt pt $pt lc rgb '$color' title '$a ${d%%:*}->${d##*:} T2=$t2'")
        plots_i+=("'$out/.$key.dat' using 1:3 with linespoints lw 1.5 dt $dt pt $pt lc rgb '$color' title '$a ${d%%:*}->${d##*:} T2=$t2'")
      done
    done
  done
  gp="set terminal pngcairo size 1100,800 font 'sans,10'
set output '$png.tmp.png'
set multiplot layout 2,1 title 'The smallest bound: each stage of the curriculum $bounds (final evaluation)'
set grid
set logscale x
set xrange [0.2:5]
set xtics (0.25, 0.35, 0.5, 0.75, 1, 2, 4)
set key outside right
set ylabel 'verified success'
set yrange [0:1.05]
plot $(IFS=,; echo "${plots_v[*]}")
set ylabel 'mean impulse (integral of |a| dt, all rollouts)'
set xlabel 'action bound F'
set autoscale y
plot $(IFS=,; echo "${plots_i[*]}")
unset multiplot
set output
"
  gnuplot <<<"$gp"
  mv "$png.tmp.png" "$png"
  rm -f "$out"/.*.dat
}

if ((table)); then
  print_table
  [[ -z $figure ]] || draw "$figure"
  exit 0
fi

learner=$build/bin/attractor-learner
[[ -x $learner ]] || { echo "smallest_bound.sh: no $learner (build first)" >&2; exit 2; }
mkdir -p "$out/runs"
for seed in $seeds; do
  for a in $algos; do
    for d in $dirs; do
      for t2 in $t2s; do
        dir=$out/runs/$a-${d%%:*}-${d##*:}-t2$t2-seed$seed
        if [[ -f $dir/summary.json ]]; then echo "[smallest-bound] $(basename "$dir"): done before"; continue; fi
        if [[ -e $dir ]]; then
          echo "[smallest-bound] $(basename "$dir"): unfinished, moved to $dir.unfinished-$$" >&2
          mv "$dir" "$dir.unfinished-$$"
        fi
        echo "[smallest-bound] $(basename "$dir")"
        ((dry)) && continue
        t0=$SECONDS
        nice -n 10 "$learner" --in-process --algo "$a" --from "${d%%:*}" --to "${d##*:}" \
          --bounds "$bounds" --episodes "$episodes" --t2 "$t2" --eval-rollouts "$eval_rollouts" \
          --seed "$seed" --run-dir "$dir" >"$dir.log" 2>&1 ||
          { tail -n 5 "$dir.log" >&2; echo "smallest_bound.sh: run $dir failed (log: $dir.log)" >&2; exit 1; }
        mv "$dir.log" "$dir/learner.log"
        echo "[smallest-bound] $(basename "$dir"): $((SECONDS - t0)) s, verified $(jq -c '[.stages[].verified_success]' "$dir/summary.json")"
        collect
      done
    done
  done
done
((dry)) || { collect; print_table; }
