#!/usr/bin/env bash
# End-to-end in-process training at F = 4 (the Learning-core acceptance test):
#   training_test.sh LEARNER MODEL ALGO FROM TO
# Trains for the paper's 100 episodes with 50 evaluation rollouts per episode
# (the paper uses 100; halved to keep the test short) and requires that some
# evaluation within them reaches >= 95% verified success (ground truth), and
# that the run directory is complete.
set -euo pipefail
# shellcheck source=tests/run_files.sh
source "$(dirname "${BASH_SOURCE[0]}")/../run_files.sh"
learner=$1 model=$2 algo=$3 from=$4 to=$5
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
"$learner" --in-process --algo "$algo" --from "$from" --to "$to" --bounds 4 --episodes 100 \
  --eval-rollouts 50 --seed 1 --basin-model "$model" --run-dir "$tmp/run" >"$tmp/out" 2>"$tmp/err" ||
  { cat "$tmp/err" >&2; exit 1; }
cat "$tmp/out"
for f in eval.csv summary.json config.toml; do
  [[ -s "$tmp/run/$f" ]] || { echo "missing $f" >&2; exit 1; }
done
rows=$(($(wc -l <"$tmp/run/eval.csv") - 1))
[[ $rows -eq 100 ]] || { echo "eval.csv has $rows rows, expected 100" >&2; exit 1; }
csv_awk "$tmp/run/eval.csv" episode verified_success -- '
  NR > 1 { if ($verified_success > best) { best = $verified_success; at = $episode } last = $verified_success }
  END { printf "best verified success %.2f at episode %d, final %.2f\n", best, at, last;
        exit !(best >= 0.95) }'
