#!/usr/bin/env bash
# The constraints' acceptance test (issue #13): a policy trained with
# --impulse-budget, --state-limit, --slew-limit (and --bound-schedule) never
# exceeds them in any recorded trajectory.
#   constraints_test.sh LEARNER MODEL CONSTRAINT_CHECK ALGO
# Trains in-process at F = 4 (cem: 10 episodes of 30 trajectories; ddpg: 60
# episodes) on the built-in Duffing with constraints that bind (a budget
# below what an unconstrained switch spends, a slew limit of 1 = 2F / 8, a
# velocity box the controlled motion reaches, a schedule 4 -> 3.5 at t = 4),
# with --record-trajectories; constraint_check then reads every trajectory and
# checks every step, and requires each constraint to have bound at least once.
# Also: the evaluation columns in eval.csv and summary.json, and that the
# checker finds the violations of a run trained without the constraints.
set -euo pipefail
# shellcheck source=tests/run_files.sh
source "$(dirname "${BASH_SOURCE[0]}")/../run_files.sh"
learner=$1 model=$2 check=$3 algo=$4
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
episodes=10
[[ $algo == ddpg ]] && episodes=60
"$learner" --in-process --algo "$algo" --bounds 4 --episodes "$episodes" --eval-rollouts 20 \
  --seed 1 --basin-model "$model" --run-dir "$tmp/run" --record-trajectories \
  --impulse-budget 6 --slew-limit 1 --state-limit v=-7:7 --bound-schedule 0:4,4:3.5 \
  >"$tmp/out" 2>"$tmp/err" || { cat "$tmp/err" >&2; exit 1; }
cat "$tmp/out"
"$check" "$tmp/run" --require-binding
# The evaluation's constraint columns, by name, within their constraints.
csv_awk "$tmp/run/eval.csv" max_impulse mean_impulse limit_violation_fraction max_abs_v -- '
  NR > 1 { n++; if ($max_impulse > 6 * (1 + 1e-9) || $mean_impulse > $max_impulse ||
                    $limit_violation_fraction < 0 || $limit_violation_fraction > 1 ||
                    $max_abs_v <= 0) bad++ }
  END { exit !(n > 0 && !bad) }' || { echo "eval.csv constraint columns out of range" >&2; exit 1; }
jq -e '.stages[0] | (.max_impulse <= 6.000000001) and (.limit_violation_fraction >= 0)
       and (.max_abs.v > 0)' "$tmp/run/summary.json" >/dev/null ||
  { echo "summary.json: no constraint figures: $(cat "$tmp/run/summary.json")" >&2; exit 1; }
grep -qx 'impulse_budget = 6' "$tmp/run/config.toml" &&
  grep -qx 'state_limits = \["v=-7:7"\]' "$tmp/run/config.toml" &&
  grep -qx 'bound_schedule = "0:4,4:3.5"' "$tmp/run/config.toml" ||
  { echo "config.toml lacks the constraints" >&2; cat "$tmp/run/config.toml" >&2; exit 1; }
# The same check on trajectories trained without the constraints finds them exceeded.
"$learner" --in-process --algo cem --bounds 4 --episodes 1 --eval-rollouts 2 --seed 1 \
  --basin-model "$model" --run-dir "$tmp/free" --record-trajectories >/dev/null 2>&1
# (with a box the free motion leaves)
sed 's/v=-7:7/v=-1:1/' "$tmp/run/config.toml" >"$tmp/free/config.toml"
if "$check" "$tmp/free" --against-config >"$tmp/free.out"; then
  echo "the checker passed an unconstrained run" >&2; exit 1
fi
for what in "above the budget" "above the slew limit" "above the effective bound" "outside a state limit"; do
  grep -q "$what" "$tmp/free.out" || { echo "the checker did not report '$what'" >&2; cat "$tmp/free.out" >&2; exit 1; }
done
