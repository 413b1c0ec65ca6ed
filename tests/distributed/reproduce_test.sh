#!/usr/bin/env bash
# A reduced reproduction end to end through the README's command:
#   reproduce_test.sh REPO BUILD_DIR MODEL
# deploy/train --reproduce with F = 4 only, both algorithms, SA -> LA, one
# seed, 30 episodes and 30 evaluation rollouts, over local DDS with the real
# processes; then the report's table.csv must be well formed (19 columns,
# read by name; finite numbers in range) and each algorithm must reach >= 90% verified
# success at F = 4. With --jobs 2 the two runs go at once: the second starts
# before the first ends. Setup (install, build) is skipped: CTest built it.
set -euo pipefail
# shellcheck source=tests/run_files.sh
source "$(dirname "${BASH_SOURCE[0]}")/../run_files.sh"
repo=$1 build=$2 model=$3
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

fail() {
  echo "FAIL: $*" >&2
  for f in "$tmp"/repro/*.log; do [[ -e $f ]] && { echo "--- $f" >&2; tail -n 15 "$f" >&2; }; done
  exit 1
}

ATTRACTOR_TRAIN_SET_UP=1 ATTRACTOR_BUILD_DIR="$build" timeout 300 "$repo/deploy/train" --reproduce \
  --seeds 1 --algos cem,ddpg --directions SA-LA --bounds 4 --episodes 30 --eval-rollouts 30 --jobs 2 \
  --basin-model "$model" --run-dir "$tmp/repro" >"$tmp/out" 2>&1 || { cat "$tmp/out"; fail "deploy/train --reproduce failed"; }
grep -E '^\[reproduce|done in|reproduction:' "$tmp/out"
order=$(grep -E '^\[reproduce 2/2\]|done in' "$tmp/out" | head -n 1)
[[ $order == "[reproduce 2/2]"* ]] || fail "with --jobs 2 the second run started only after the first ended"

for f in table.csv report.md learning_curves.png learning_curves_samples.png switch_cem.png \
  switch_ddpg.png basins.png; do
  [[ -s $tmp/repro/$f ]] || fail "no $f"
done
for f in "$tmp"/repro/*.png; do
  [[ $(head -c 8 "$f" | od -An -tx1 | tr -d ' \n') == 89504e470d0a1a0a ]] || fail "$f is not a PNG"
done
cat "$tmp/repro/table.csv"
# By column name; every column but variant, algo, from and to is a number.
csv_awk "$tmp/repro/table.csv" variant algo from to bound seeds success_mean verified_mean -- '
  NR == 1 {
    if (NF != 19) { print "bad header"; exit 1 }
    for (i = 1; i <= NF; ++i) text[i] = (i == variant || i == algo || i == from || i == to)
    next
  }
  {
    rows++
    if (NF != 19) { print "row " NR ": " NF " columns"; exit 1 }
    for (i = 1; i <= NF; ++i)
      if (!text[i] && $i !~ /^-?[0-9]+(\.[0-9]+)?([eE][-+]?[0-9]+)?$/) { print "row " NR " column " i ": " $i; exit 1 }
    if ($bound != 4 || $seeds != 1) { print "row " NR ": bound " $bound ", seeds " $seeds; exit 1 }
    if ($success_mean < 0 || $success_mean > 1 || $verified_mean < 0 || $verified_mean > 1) {
      print "row " NR ": success out of [0, 1]"; exit 1
    }
    if ($verified_mean < 0.9) { print $algo " " $from "->" $to ": verified " $verified_mean " < 0.9"; exit 1 }
    seen[$algo]++
  }
  END { if (rows != 2 || !seen["cem"] || !seen["ddpg"]) { print "expected a cem and a ddpg row"; exit 1 } }
' || fail "table.csv"
# The reproduction runs the paper's exact settings (deploy/train --paper).
for c in "$tmp"/repro/*/config.toml; do
  grep -qx 'reward = ""' "$c" && ! grep -q '^ddpg_preact_penalty' "$c" ||
    fail "$c is not the paper's settings: $(grep -E '^(reward|ddpg_)' "$c")"
done
grep -q '| paper | cem | SA->LA | 4 |' "$tmp/repro/report.md" || fail "no cem row in report.md"
grep -q '| paper | ddpg | SA->LA | 4 |' "$tmp/repro/report.md" || fail "no ddpg row in report.md"
echo "reduced reproduction: ok"
