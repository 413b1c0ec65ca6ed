#!/usr/bin/env bash
# The CEM ablation (README, "CEM ablation"): the paper's CEM in one process
# (attractor-learner --in-process --algo cem, curriculum 4,2,1, 100 episodes
# per bound, 100 evaluation rollouts per episode) with today's behaviour and
# each ablation switch alone, over seeds and both directions, one run at a
# time. Each run's final verified and classifier success per stage go to a CSV;
# --table prints the mean +- std table from it.
#
#   deploy/cem_ablation.sh [--out DIR] [--seeds "1 2 3"] [--dirs "SA:LA LA:SA"]
#                          [--variants "today elite-trajectories ..."]
#                          [--define NAME=FLAGS ...] [--build DIR] [--dry-run]
#   deploy/cem_ablation.sh --table [--wide] [--out DIR | --csv FILE]
#     (--wide: one row per variant and direction, "verified (classifier)"
#     means per bound, the README's table)
#
# Variants (each a set of learner flags; --define adds or replaces one).
# "today" is the behaviour the ablation started from, so it and the four
# switches pass --cem-target clipped (the default then; unclipped is the
# default since, README "CEM ablation"):
#   today                 --cem-target clipped (elite among pairs, Adam
#                         carried, s0 over the basin, no update without a
#                         success)
#   elite-trajectories    --cem-elite trajectories (rho 0)
#   adam-restart          --cem-adam restart
#   start-attractor       --cem-start attractor
#   no-success-fit        --cem-no-success fit
# and, not run unless named in --variants (README):
#   unclipped             --cem-target unclipped (the fit target variant)
#   start-attractor+unclipped
#   today+eval-attractor, start-attractor+eval-attractor,
#   unclipped+eval-attractor   the same, evaluated from the initial
#                         attractor's point (--eval-start attractor)
# Runs go to DIR/runs/<variant>-<from>-<to>-seed<N> (default DIR:
# runs/cem-ablation); a run whose summary.json exists is not rerun, so an
# interrupted ablation continues. Rows go to DIR/ablation.csv (rewritten from
# the run directories at the end of every run). Runs under nice -n 10;
# ATTRACTOR_CACHE_DIR is passed through (the cached basin model).
set -euo pipefail

here=$(cd "$(dirname "$0")/.." && pwd)
out=runs/cem-ablation
seeds="1 2 3"
dirs="SA:LA LA:SA"
variants="today elite-trajectories adam-restart start-attractor no-success-fit"
build=$here/build
table=0
dry=0
csv_file=
wide=0
declare -A flags=(
  [today]="--cem-target clipped"
  [elite-trajectories]="--cem-target clipped --cem-elite trajectories"
  [adam-restart]="--cem-target clipped --cem-adam restart"
  [start-attractor]="--cem-target clipped --cem-start attractor"
  [no-success-fit]="--cem-target clipped --cem-no-success fit"
  [unclipped]="--cem-target unclipped"
  [start-attractor+unclipped]="--cem-start attractor --cem-target unclipped"
  [today+eval-attractor]="--cem-target clipped --eval-start attractor"
  [start-attractor+eval-attractor]="--cem-target clipped --cem-start attractor --eval-start attractor"
  [unclipped+eval-attractor]="--cem-target unclipped --eval-start attractor"
)
while (($#)); do
  case $1 in
    --out) out=$2; shift 2 ;;
    --seeds) seeds=$2; shift 2 ;;
    --dirs) dirs=$2; shift 2 ;;
    --variants) variants=$2; shift 2 ;;
    --define) flags[${2%%=*}]=${2#*=}; shift 2 ;;
    --build) build=$2; shift 2 ;;
    --csv) csv_file=$2; shift 2 ;;
    --table) table=1; shift ;;
    --wide) wide=1; shift ;;
    --dry-run) dry=1; shift ;;
    -h|--help) sed -n '2,/^set -euo/p' "$0" | sed '$d' | sed 's/^# \{0,1\}//'; exit 0 ;;
    *) echo "cem_ablation.sh: unknown argument '$1' (--help)" >&2; exit 2 ;;
  esac
done
csv=${csv_file:-$out/ablation.csv}
# shellcheck source=../tests/run_files.sh
source "$here/tests/run_files.sh"

# One CSV row per stage of every finished run in DIR/runs.
collect() {
  local tmp=$csv.tmp run cfg variant from to seed
  local -A seen=()
  echo "variant,from,to,seed,bound,success,verified_success,episodes_to_90,env_steps,updates,skipped,mean_control_time,mean_impulse,wall_seconds" >"$tmp"
  # today's runs first, then the others by name
  for run in "$out"/runs/today-*/ "$out"/runs/*/; do
    [[ -f $run/summary.json && ! -v seen[$run] ]] || continue
    seen[$run]=1
    cfg=$(basename "$run")
    variant=${cfg%-*-*-seed*}
    # updates per stage: the policy version at the stage's last row minus
    # the previous stage's (CEM's version grows with every fit).
    csv_awk "$run/eval.csv" stage policy_version -- \
      'NR > 1 { v[$stage] = $policy_version; if ($stage > n) n = $stage }
       END { p = 0; for (s = 0; s <= n; ++s) { print s, v[s] - p; p = v[s] } }' >"$run/.updates"
    jq -r --arg variant "$variant" --slurpfile u <(awk '{ print $2 }' "$run/.updates" | jq -s .) '
      . as $s | range(0; .stages | length) as $i | .stages[$i] |
      [$variant, $s.from, $s.to, $s.seed, .bound, .success, .verified_success, .episodes_to_90,
       .env_steps, $u[0][$i], (.episodes - $u[0][$i]), .mean_control_time, .mean_impulse,
       $s.wall_seconds] | @csv' \
      "$run/summary.json" | tr -d '"' >>"$tmp"
    rm -f "$run/.updates"
  done
  mv "$tmp" "$csv"
}

# mean +- std (sample std) of verified and classifier success per variant,
# direction and bound, and the number of seeds.
print_table() {
  [[ -f $csv ]] || { echo "cem_ablation.sh: no $csv" >&2; exit 2; }
  echo "| variant | direction | F | verified (mean ± std) | classifier (mean ± std) | seeds | per seed verified | skipped updates |"
  echo "|---|---|---|---|---|---|---|---|"
  csv_awk "$csv" variant from to bound success verified_success skipped -- '
    NR > 1 {
      k = $variant SUBSEP $from "→" $to SUBSEP $bound
      if (!(k in n)) order[++m] = k
      n[k]++; v[k] += $verified_success; vv[k] += $verified_success ^ 2
      c[k] += $success; cc[k] += $success ^ 2; sk[k] += $skipped
      per[k] = per[k] (per[k] == "" ? "" : " ") sprintf("%.2f", $verified_success)
    }
    function sd(s, ss, k) { return n[k] > 1 ? sqrt((ss - s * s / n[k]) / (n[k] - 1) + 0) : 0 }
    END {
      for (i = 1; i <= m; ++i) {
        k = order[i]; split(k, f, SUBSEP)
        printf "| %s | %s | %s | %.2f ± %.2f | %.2f ± %.2f | %d | %s | %d |\n", f[1], f[2], f[3],
          v[k] / n[k], sd(v[k], vv[k], k), c[k] / n[k], sd(c[k], cc[k], k), n[k], per[k], sk[k]
      }
    }'
}

# One row per variant and direction: mean verified (classifier) per bound.
print_wide() {
  [[ -f $csv ]] || { echo "cem_ablation.sh: no $csv" >&2; exit 2; }
  csv_awk "$csv" variant from to bound success verified_success -- '
    NR > 1 {
      r = $variant SUBSEP $from "→" $to
      if (!(r in seen)) { seen[r] = 1; rows[++m] = r }
      if (!($bound in isb)) { isb[$bound] = 1; bounds[++nb] = $bound }
      k = r SUBSEP $bound; n[k]++; v[k] += $verified_success; c[k] += $success
    }
    END {
      printf "| variant | direction |"; for (j = 1; j <= nb; ++j) printf " F = %s |", bounds[j]
      printf " seeds |\n|---|---|"; for (j = 1; j <= nb; ++j) printf "---|"; print "---|"
      for (i = 1; i <= m; ++i) {
        split(rows[i], f, SUBSEP); printf "| %s | %s |", f[1], f[2]
        for (j = 1; j <= nb; ++j) {
          k = rows[i] SUBSEP bounds[j]
          if (n[k]) printf " %.2f (%.2f) |", v[k] / n[k], c[k] / n[k]; else printf " |"
        }
        printf " %d |\n", n[rows[i] SUBSEP bounds[1]]
      }
    }'
}

if ((table && wide)); then
  print_wide
  exit 0
fi
if ((table)); then
  print_table
  exit 0
fi

bin=$build/bin/attractor-learner
[[ -x $bin ]] || { echo "cem_ablation.sh: no $bin (build attractor-learner first)" >&2; exit 2; }
mkdir -p "$out/runs"
for dir in $dirs; do
  from=${dir%%:*} to=${dir#*:}
  for variant in $variants; do
    [[ -v flags[$variant] ]] || { echo "cem_ablation.sh: unknown variant '$variant'" >&2; exit 2; }
    for seed in $seeds; do
      run=$out/runs/$variant-$from-$to-seed$seed
      [[ -f $run/summary.json ]] && continue
      rm -rf "$run"  # an interrupted run: start it again
      # shellcheck disable=SC2054,SC2206  # 4,2,1 is one word; the flags are words
      cmd=(nice -n 10 "$bin" --in-process --algo cem --from "$from" --to "$to" --seed "$seed"
           --bounds 4,2,1 --episodes 100 --eval-rollouts 100 --variant "$variant"
           --run-dir "$run" ${flags[$variant]})
      echo "${cmd[*]}"
      ((dry)) && continue
      t0=$(date +%s)
      "${cmd[@]}" >"$run.out" 2>"$run.log" || {
        echo "cem_ablation.sh: run failed, see $run.log" >&2
        exit 1
      }
      mv "$run.out" "$run/table.txt"
      mv "$run.log" "$run/learner.log"
      echo "  $(($(date +%s) - t0)) s: $(jq -r '[.stages[] | "F=\(.bound) \(.verified_success)"] | join(", ")' "$run/summary.json")"
      collect
    done
  done
done
((dry)) && exit 0
collect
print_table
