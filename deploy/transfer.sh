#!/usr/bin/env bash
# Transfer to a changed system (README "Transfer"; issue #17 item 4): the
# environment steps a learner needs to reach 95% verified success on a
# changed Duffing oscillator, from scratch against starting from the policy
# trained on the nominal one (attractor-learner --init-policy), over seeds.
#
#   deploy/transfer.sh [--out DIR] [--seeds "1 2 3"] [--systems "omega=1.3 gamma=1.5 gamma=0.9"]
#                      [--algo ddpg] [--from SA --to LA] [--source-bounds 4,2] [--bound 2]
#                      [--episodes 100] [--eval-rollouts 100] [--build DIR] [--dry-run]
#   deploy/transfer.sh --table [--out DIR | --csv FILE] [--figure PNG]
#
# For each seed: a source run on the nominal system (the curriculum
# --source-bounds, 100 episodes per bound) into DIR/runs/nominal-seed<N>;
# then for each changed system P (NAME=VALUE, passed as --param) two runs at
# the single bound --bound for --episodes episodes, evaluated after every
# episode: DIR/runs/<P>-scratch-seed<N> (fresh networks) and
# DIR/runs/<P>-init-seed<N> (--init-policy the source's policy-F<bound>.pb)
# and, for DDPG, DIR/runs/<P>-critic-seed<N> (also --init-critic the
# source's critic: the source run repeated with --save-checkpoint into
# DIR/runs/nominal-checkpoint-seed<N>, its policy checked bit for bit).
# Samples to 95%: the training environment steps (control steps) at the
# first evaluation with verified success >= 0.95 (-1: never). A run whose
# summary.json exists is not rerun, so an interrupted experiment continues;
# one run at a time under nice -n 10. Rows go to DIR/transfer.csv (rewritten
# after every run). ATTRACTOR_CACHE_DIR is passed through (the basin model
# of each changed system is built on its first run and cached).
set -euo pipefail

here=$(cd "$(dirname "$0")/.." && pwd)
out=runs/transfer
seeds="1 2 3"
systems="omega=1.3 gamma=1.5 gamma=0.9"
algo=ddpg from=SA to=LA
source_bounds=4,2
bound=2
episodes=100
eval_rollouts=100
build=$here/build
table=0 dry=0 csv_file= figure=
while (($#)); do
  case $1 in
    --out) out=$2; shift 2 ;;
    --seeds) seeds=$2; shift 2 ;;
    --systems) systems=$2; shift 2 ;;
    --algo) algo=$2; shift 2 ;;
    --from) from=$2; shift 2 ;;
    --to) to=$2; shift 2 ;;
    --source-bounds) source_bounds=$2; shift 2 ;;
    --bound) bound=$2; shift 2 ;;
    --episodes) episodes=$2; shift 2 ;;
    --eval-rollouts) eval_rollouts=$2; shift 2 ;;
    --build) build=$2; shift 2 ;;
    --csv) csv_file=$2; shift 2 ;;
    --figure) figure=$2; shift 2 ;;
    --table) table=1; shift ;;
    --dry-run) dry=1; shift ;;
    -h|--help) sed -n '2,/^set -euo/p' "$0" | sed '$d' | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) echo "transfer.sh: unknown argument '$1' (--help)" >&2; exit 2 ;;
  esac
done
csv=${csv_file:-$out/transfer.csv}
# shellcheck source=../tests/run_files.sh
source "$here/tests/run_files.sh"

# One row per finished transfer run: samples and episodes to 95%, the first
# and the final verified success.
collect() {
  local tmp=$csv.tmp run name system start seed
  echo "plant,start,seed,bound,episodes,samples_to_95,episodes_to_95,first_verified,final_verified,env_steps" >"$tmp"
  for run in "$out"/runs/*-scratch-seed*/ "$out"/runs/*-init-seed*/ "$out"/runs/*-critic-seed*/; do
    [[ -f $run/summary.json ]] || continue
    name=$(basename "$run")
    seed=${name##*-seed}
    name=${name%-seed*}
    start=${name##*-}
    system=${name%-*}
    csv_awk "$run/eval.csv" episode env_steps verified_success -- \
      -v sys="$system" -v start="$start" -v seed="$seed" -v b="$bound" '
      NR == 2 { first = $verified_success }
      NR > 1 { if (at < 0 && $verified_success >= 0.95) { at = $env_steps; ep = $episode }
               last = $verified_success; steps = $env_steps; n = $episode }
      BEGIN { at = -1; ep = -1 }
      END { printf "%s,%s,%s,%s,%d,%d,%d,%s,%s,%d\n", sys, start, seed, b, n, at, ep, first, last, steps }' >>"$tmp"
  done
  mv "$tmp" "$csv"
}

# mean +- std of samples to 95% (over the seeds that reached it) per system
# and start, the seeds that never did, and the first and final verified.
print_table() {
  [[ -f $csv ]] || { echo "transfer.sh: no $csv" >&2; exit 2; }
  echo "| changed system | start | seeds | reached 95% | samples to 95% (mean ± std) | per seed | episodes to 95% per seed | verified after episode 1 (mean) | final verified (mean) |"
  echo "|---|---|---|---|---|---|---|---|---|"
  csv_awk "$csv" plant start seed samples_to_95 episodes_to_95 first_verified final_verified -- '
    NR > 1 {
      k = $plant SUBSEP $start
      if (!(k in n)) order[++m] = k
      n[k]++; f[k] += $first_verified; l[k] += $final_verified
      per[k] = per[k] (per[k] == "" ? "" : " ") ($samples_to_95 < 0 ? "never" : $samples_to_95)
      pe[k] = pe[k] (pe[k] == "" ? "" : " ") ($episodes_to_95 < 0 ? "never" : $episodes_to_95)
      if ($samples_to_95 >= 0) { r[k]++; s[k] += $samples_to_95; ss[k] += $samples_to_95 ^ 2 }
    }
    END {
      for (i = 1; i <= m; ++i) {
        k = order[i]; split(k, g, SUBSEP)
        mean = r[k] ? s[k] / r[k] : 0
        sd = r[k] > 1 ? sqrt((ss[k] - s[k] * s[k] / r[k]) / (r[k] - 1) + 0) : 0
        printf "| %s | %s | %d | %d | %s | %s | %s | %.2f | %.2f |\n", g[1], g[2], n[k], r[k],
          r[k] ? sprintf("%.0f ± %.0f", mean, sd) : "never", per[k], pe[k], f[k] / n[k], l[k] / n[k]
      }
    }'
}

# The figure: verified success against training samples, every run (from
# scratch solid, from the nominal policy dashed), one panel per system.
draw() {
  local png=$1 gp sys k=0 n panels
  panels=$(echo "$systems" | wc -w)
  gp="set terminal pngcairo size 1100,$((300 * panels)) font 'sans,10'
set output '$png.tmp.png'
set multiplot layout $panels,1 title 'Transfer: $algo $from -> $to at F = $bound, verified success against training samples'
set grid
set yrange [0:1.05]
set logscale x
set xrange [1:*]
set xlabel 'training samples (control steps) on the changed system (log scale)'
set ylabel 'verified success'
set key outside right
"
  for sys in $systems; do
    local plots=() run seed color
    for run in "$out"/runs/"$sys"-scratch-seed*/ "$out"/runs/"$sys"-init-seed*/ \
      "$out"/runs/"$sys"-critic-seed*/; do
      [[ -f $run/eval.csv ]] || continue
      seed=${run%/}; seed=${seed##*-seed}
      csv_awk "$run/eval.csv" env_steps verified_success -- 'NR > 1 { print $env_steps, $verified_success }' >"$run/.curve"
      if [[ $run == *-init-* ]]; then color="#ee6677"; dt=2; label="nominal policy, seed $seed"
      elif [[ $run == *-critic-* ]]; then color="#228833"; dt=4; label="nominal policy + critic, seed $seed"
      else color="#4477aa"; dt=1; label="from scratch, seed $seed"; fi
      plots+=("'$run/.curve' using 1:2 with lines lw 1.5 dt $dt lc rgb '$color' title '$label'")
    done
    ((${#plots[@]})) || continue
    gp+="set title '$sys'
plot 0.95 with lines lc rgb '#888888' dt 3 title '95%', $(IFS=,; echo "${plots[*]}")
"
    k=$((k + 1))
  done
  gp+="unset multiplot
set output
"
  gnuplot <<<"$gp"
  mv "$png.tmp.png" "$png"
  rm -f "$out"/runs/*/.curve
}

if ((table)); then
  print_table
  [[ -z $figure ]] || draw "$figure"
  exit 0
fi

learner=$build/bin/attractor-learner
[[ -x $learner ]] || { echo "transfer.sh: no $learner (build first)" >&2; exit 2; }
mkdir -p "$out/runs"
# run DIR ARGS...: one in-process run unless DIR has its summary.json.
run() {
  local dir=$1
  shift
  if [[ -f $dir/summary.json ]]; then echo "[transfer] $(basename "$dir"): done before"; return; fi
  if [[ -e $dir ]]; then
    echo "[transfer] $(basename "$dir"): unfinished, moved to $dir.unfinished-$$" >&2
    mv "$dir" "$dir.unfinished-$$"
  fi
  echo "[transfer] $(basename "$dir"): $*"
  ((dry)) && return
  local t0=$SECONDS
  nice -n 10 "$learner" --in-process --algo "$algo" --from "$from" --to "$to" \
    --eval-rollouts "$eval_rollouts" --run-dir "$dir" "$@" >"$dir.log" 2>&1 ||
    { tail -n 5 "$dir.log" >&2; echo "transfer.sh: run $dir failed (log: $dir.log)" >&2; exit 1; }
  mv "$dir.log" "$dir/learner.log"
  echo "[transfer] $(basename "$dir"): $((SECONDS - t0)) s, final verified $(jq -c '[.stages[].verified_success]' "$dir/summary.json")"
  collect
}

for seed in $seeds; do
  src=$out/runs/nominal-seed$seed
  run "$src" --bounds "$source_bounds" --seed "$seed"
  policy=$src/$(printf 'policy-F%s.pb' "$bound")
  ((dry)) || [[ -f $policy ]] || { echo "transfer.sh: the source run has no $policy" >&2; exit 2; }
  # DDPG: the same source run again with its checkpoint (the only file with
  # the critic); saving it changes nothing else, so its policy must be the
  # source's, bit for bit.
  if [[ $algo == ddpg ]]; then
    ckpt_src=$out/runs/nominal-checkpoint-seed$seed
    run "$ckpt_src" --bounds "$source_bounds" --seed "$seed" --save-checkpoint
    ((dry)) || cmp -s "$policy" "$ckpt_src/$(basename "$policy")" ||
      { echo "transfer.sh: $ckpt_src's policy differs from $src's" >&2; exit 1; }
  fi
  for sys in $systems; do
    run "$out/runs/$sys-scratch-seed$seed" --param "$sys" --bounds "$bound" --episodes "$episodes" --seed "$seed"
    run "$out/runs/$sys-init-seed$seed" --param "$sys" --bounds "$bound" --episodes "$episodes" --seed "$seed" \
      --init-policy "$policy"
    if [[ $algo == ddpg ]]; then
      run "$out/runs/$sys-critic-seed$seed" --param "$sys" --bounds "$bound" --episodes "$episodes" \
        --seed "$seed" --init-policy "$policy" --init-critic "$ckpt_src/checkpoint.pb"
    fi
  done
done
((dry)) || { collect; print_table; }
