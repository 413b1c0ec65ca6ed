#!/usr/bin/env bash
# Shell-level tests of `attractor-evaluator reproduction`:
# reproduction_cli_test.sh EVALUATOR LEARNER MODEL CASE.
# one_algorithm: only DDPG runs (the CEM panels are empty, not an error), in
# two variants (each gets its figures).
# end_to_end trains five real tiny runs (cem and ddpg, both directions, bounds
# 4 and 2, ddpg SA->LA with two seeds) with the learner and checks every
# output of the report; the error cases check exit status 2, one stderr line
# naming the bad input and that no table.csv was written. MODEL is the basin
# model of the tests/learner fixture.
set -u
bin=$1 learner=$2 model=$3 case_name=$4
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

source "$(dirname "${BASH_SOURCE[0]}")/../cli_lib.sh"
repro=$tmp/repro

# train ALGO FROM TO SEED [EXTRA...]: one tiny in-process run into $repro.
train() {
  local algo=$1 from=$2 to=$3 seed=$4
  shift 4
  "$learner" --in-process --basin-model "$model" --episodes 3 --eval-rollouts 4 --bounds 4,2 \
    --algo "$algo" --from "$from" --to "$to" --seed "$seed" \
    --run-dir "$repro/$algo-$from-$to-seed$seed" "$@" >"$tmp/out" 2>"$tmp/err" ||
    fail "training $algo $from->$to seed $seed failed"
}

is_png() {
  [[ $(head -c 8 "$1" | od -An -tx1 | tr -d ' \n') == 89504e470d0a1a0a ]] || fail "$1 is not a PNG"
}

no_table() { [[ ! -e "$repro/table.csv" ]] || fail "table.csv was written"; }

header="variant,algo,from,to,bound,seeds,success_mean,success_std,verified_mean,verified_std,\
verified_min,episodes_to_90_mean,episodes_to_90_std,never_90,samples_to_90_mean,\
samples_to_90_std,control_time_mean,impulse_mean,wall_seconds_mean"

case $case_name in
  one_algorithm)
    # Only DDPG runs: the CEM panels say so, every figure is still drawn;
    # a second variant gets figures of its own.
    train ddpg SA LA 1
    "$learner" --in-process --basin-model "$model" --episodes 3 --eval-rollouts 4 --bounds 4,2 \
      --algo ddpg --seed 1 --variant v2 --run-dir "$repro/ddpg-SA-LA-seed1-v2" >"$tmp/out" 2>"$tmp/err" ||
      fail "training the v2 run failed"
    expect_ok reproduction "$repro" --basin-model "$model"
    for f in learning_curves.png learning_curves_samples.png switch_ddpg.png basins.png \
      learning_curves-v2.png learning_curves_samples-v2.png switch_ddpg-v2.png; do
      is_png "$repro/$f"
    done
    grep -q "(switch_ddpg-v2.png)" "$repro/report.md" || fail "report.md lacks the v2 figures"
    [[ ! -e $repro/switch_cem.png ]] || fail "switch_cem.png without CEM runs"
    [[ $(tail -n +2 "$repro/table.csv" | wc -l) -eq 4 ]] || fail "table.csv has not 4 rows"
    ;;
  end_to_end)
    for algo in cem ddpg; do
      train "$algo" SA LA 1
      train "$algo" LA SA 1
    done
    train ddpg SA LA 2
    mkdir -p "$repro/not-a-run"  # ignored: no eval.csv, config.toml
    expect_ok reproduction "$repro" --basin-model "$model"
    [[ $(wc -l <"$tmp/out") -eq 1 ]] || fail "stdout is not one line"
    grep -q "^wrote .*table.csv.*report.md in .*(5 runs, 8 table rows)" "$tmp/out" ||
      fail "no 'wrote' line"
    for f in table.csv report.md learning_curves.png learning_curves_samples.png switch_cem.png \
      switch_ddpg.png basins.png switch_cem.csv switch_ddpg.csv; do
      [[ -s $repro/$f ]] || fail "no $f"
    done
    for f in learning_curves.png learning_curves_samples.png switch_cem.png switch_ddpg.png \
      basins.png; do
      is_png "$repro/$f"
    done
    [[ $(head -n 1 "$repro/table.csv") == "$header" ]] || fail "table.csv header"
    [[ $(tail -n +2 "$repro/table.csv" | wc -l) -eq 8 ]] || fail "table.csv has not 8 rows"
    # Every row: 19 columns, finite numbers in range (read by column name; every
    # column but variant, algo, from and to is a number).
    csv_awk "$repro/table.csv" variant algo from to bound seeds success_mean success_std verified_mean \
      verified_std verified_min episodes_to_90_mean episodes_to_90_std never_90 samples_to_90_mean \
      samples_to_90_std control_time_mean impulse_mean wall_seconds_mean -- '
      function num(i) { return $i ~ /^-?[0-9]+(\.[0-9]+)?(e[-+]?[0-9]+)?$/ }
      function unit(i) { return num(i) && $i >= 0 && $i <= 1 }
      NR == 1 { for (i = 1; i <= NF; ++i) text[i] = (i == variant || i == algo || i == from || i == to); next }
      NF != 19 { print "row " NR ": " NF " columns"; bad = 1; next }
      {
        for (i = 1; i <= NF; ++i) if (!text[i] && !num(i)) { print "row " NR " column " i ": " $i; bad = 1 }
        if ($variant != "paper" || ($algo != "cem" && $algo != "ddpg")) { print "row " NR ": names"; bad = 1 }
        if ($bound != 4 && $bound != 2) { print "row " NR ": bound " $bound; bad = 1 }
        want = ($algo == "ddpg" && $from == "SA") ? 2 : 1
        if ($seeds != want) { print "row " NR ": seeds " $seeds ", expected " want; bad = 1 }
        if (!unit(success_mean) || !unit(verified_mean) || !unit(verified_min) || $success_std < 0 ||
            $verified_std < 0 || $verified_min > $verified_mean + 1e-9) {
          print "row " NR ": success out of range"; bad = 1
        }
        if ($never_90 < 0 || $never_90 > $seeds) { print "row " NR ": never_90 " $never_90; bad = 1 }
        if ($never_90 == $seeds && ($episodes_to_90_mean != -1 || $samples_to_90_mean != -1)) {
          print "row " NR ": never but to_90"; bad = 1
        }
        if ($never_90 < $seeds && ($episodes_to_90_mean < 1 || $episodes_to_90_mean > 3 ||
            $episodes_to_90_std < 0 || $samples_to_90_mean < 1 || $samples_to_90_std < 0)) {
          print "row " NR ": to_90 out of range"; bad = 1
        }
        if ($control_time_mean < 0 || $control_time_mean > 20 || $impulse_mean < 0 || $wall_seconds_mean <= 0) {
          print "row " NR ": time, impulse, wall"; bad = 1
        }
      }
      END { exit bad }' >"$tmp/bad" || { cat "$tmp/bad" >&2; fail "table.csv rows out of range"; }
    for algo in cem ddpg; do
      for dir in "SA->LA" "LA->SA"; do
        for b in 4 2; do
          grep -qF "| paper | $algo | $dir | $b |" "$repro/report.md" ||
            fail "report.md has no row $algo $dir F=$b"
        done
      done
    done
    grep -qF "| paper | ddpg | SA->LA | 4 | 2 |" "$repro/report.md" || fail "report.md: 2 seeds"
    grep -q "^Covers 5 runs" "$repro/report.md" || fail "report.md has no coverage line"
    for f in learning_curves.png learning_curves_samples.png switch_cem.png switch_ddpg.png \
      basins.png; do
      grep -qF "]($f)" "$repro/report.md" || fail "report.md does not embed $f"
    done
    # The switches: both bounds, both directions, a control phase in each.
    for b in 4 2; do
      for dir in "SA->LA" "LA->SA"; do
        csv_awk "$repro/switch_cem.csv" bound segment phase label -- -v b="$b" -v d="$dir" '
          NR > 1 && $bound == b && $segment == d && $phase == 2 && $label ~ /^[A-Za-z]*$/ { f = 1 }
          END { exit !f }' || fail "switch_cem.csv: no control of $dir at F=$b"
      done
    done
    ls "$repro" | grep -q "\.tmp\." && fail "a temporary file was left" ;;
  missing_dir)
    expect_error "reproduction directory '.*/missing' not found" \
      reproduction "$tmp/missing" --basin-model "$model" ;;
  empty_dir)
    mkdir -p "$repro/not-a-run"
    expect_error "'.*/repro' holds no runs" reproduction "$repro" --basin-model "$model"
    no_table ;;
  truncated_eval)
    train cem SA LA 1
    csv=$repro/cem-SA-LA-seed1/eval.csv
    head -c $(($(wc -c <"$csv") - 15)) "$csv" >"$tmp/cut" && cp "$tmp/cut" "$csv"
    expect_error "'.*/cem-SA-LA-seed1/eval.csv' line 7: truncated" \
      reproduction "$repro" --basin-model "$model"
    no_table ;;
  bad_config)
    train ddpg LA SA 1
    printf '[run]\nalgo = "ddpg"\nfrom = "LA"\nto = "SA"\nseed = 1\n' \
      >"$repro/ddpg-LA-SA-seed1/config.toml"
    expect_error "'.*/ddpg-LA-SA-seed1/config.toml': \[run\] episodes missing" \
      reproduction "$repro" --basin-model "$model"
    printf '[run\n' >"$repro/ddpg-LA-SA-seed1/config.toml"
    expect_error "'.*/ddpg-LA-SA-seed1/config.toml' line 1" \
      reproduction "$repro" --basin-model "$model"
    no_table ;;
  *) fail "unknown case" ;;
esac
exit 0
