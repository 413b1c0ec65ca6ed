#!/usr/bin/env bash
# A reduced reproduction end to end through the README's command:
#   reproduce_test.sh REPO BUILD_DIR MODEL
# deploy/train --reproduce with F = 4 only, both algorithms, SA -> LA, one
# seed, 30 episodes and 30 evaluation rollouts, over local DDS with the real
# processes; then the report's table.csv must be well formed (19 columns,
# finite numbers in range) and each algorithm must reach >= 90% verified
# success at F = 4. Setup (install, build) is skipped: CTest built it.
set -euo pipefail
repo=$1 build=$2 model=$3
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

fail() {
  echo "FAIL: $*" >&2
  for f in "$tmp"/repro/*.log; do [[ -e $f ]] && { echo "--- $f" >&2; tail -n 15 "$f" >&2; }; done
  exit 1
}

ATTRACTOR_TRAIN_SET_UP=1 ATTRACTOR_BUILD_DIR="$build" timeout 300 "$repo/deploy/train" --reproduce \
  --seeds 1 --algos cem,ddpg --directions SA-LA --bounds 4 --episodes 30 --eval-rollouts 30 \
  --basin-model "$model" --run-dir "$tmp/repro" >"$tmp/out" 2>&1 || { cat "$tmp/out"; fail "deploy/train --reproduce failed"; }
grep -E '^\[reproduce|done in|reproduction:' "$tmp/out"

for f in table.csv report.md learning_curves.png learning_curves_samples.png switch_cem.png \
  switch_ddpg.png basins.png; do
  [[ -s $tmp/repro/$f ]] || fail "no $f"
done
for f in "$tmp"/repro/*.png; do
  [[ $(head -c 8 "$f" | od -An -tx1 | tr -d ' \n') == 89504e470d0a1a0a ]] || fail "$f is not a PNG"
done
cat "$tmp/repro/table.csv"
awk -F, '
  NR == 1 { if (NF != 19 || $1 != "variant" || $9 != "verified_mean") { print "bad header"; exit 1 } next }
  {
    rows++
    if (NF != 19) { print "row " NR ": " NF " columns"; exit 1 }
    for (i = 5; i <= 19; ++i)
      if ($i !~ /^-?[0-9]+(\.[0-9]+)?([eE][-+]?[0-9]+)?$/) { print "row " NR " column " i ": " $i; exit 1 }
    if ($5 != 4 || $6 != 1) { print "row " NR ": bound " $5 ", seeds " $6; exit 1 }
    if ($7 < 0 || $7 > 1 || $9 < 0 || $9 > 1) { print "row " NR ": success out of [0, 1]"; exit 1 }
    if ($9 < 0.9) { print $2 " " $3 "->" $4 ": verified " $9 " < 0.9"; exit 1 }
    seen[$2]++
  }
  END { if (rows != 2 || !seen["cem"] || !seen["ddpg"]) { print "expected a cem and a ddpg row"; exit 1 } }
' "$tmp/repro/table.csv" || fail "table.csv"
grep -q '| paper | cem | SA->LA | 4 |' "$tmp/repro/report.md" || fail "no cem row in report.md"
grep -q '| paper | ddpg | SA->LA | 4 |' "$tmp/repro/report.md" || fail "no ddpg row in report.md"
echo "reduced reproduction: ok"
