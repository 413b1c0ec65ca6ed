#!/usr/bin/env bash
# Training with two basin models, the same seed: CEM and DDPG in process with
# the paper's settings (F = 4, 2, 1), once per model, and per stage the mean
# verified and classifier success over the stage's last 20 episodes (2,000
# evaluation rollouts). README "Adaptive basins".
#   basin_training_compare.sh LEARNER MODEL_A MODEL_B [OUT_DIR] [SEED]
set -euo pipefail
learner=$1 a=$2 b=$3 out=${4:-basin-compare} seed=${5:-1}
mkdir -p "$out"
printf '%-5s %-28s %s\n' algo model "per stage F: verified / success (mean of the last 20 episodes)"
for algo in cem ddpg; do
  for model in "$a" "$b"; do
    dir=$out/$algo-$(basename "$model" .pb)-seed$seed
    rm -rf "$dir"
    "$learner" --in-process --algo "$algo" --seed "$seed" --basin-model "$model" --run-dir "$dir" \
      >"$dir.log" 2>&1 || { cat "$dir.log"; exit 1; }
    awk -F, -v algo="$algo" -v model="$(basename "$model")" '
      NR == 1 { for (i = 1; i <= NF; ++i) col[$i] = i; next }
      { s = $col["stage"]; n[s]++; bound[s] = $col["bound"]
        v[s, n[s]] = $col["verified_success"]; c[s, n[s]] = $col["success"]
        if (!(s in seen)) { seen[s] = 1; order[++stages] = s } }
      END {
        line = sprintf("%-5s %-28s", algo, model)
        for (k = 1; k <= stages; ++k) {
          s = order[k]; sv = 0; sc = 0; m = 0
          for (i = n[s] - 19; i <= n[s]; ++i) if (i >= 1) { sv += v[s, i]; sc += c[s, i]; ++m }
          line = line sprintf("  F=%s %.3f / %.3f", bound[s], sv / m, sc / m)
        }
        print line
      }' "$dir/eval.csv"
  done
done
