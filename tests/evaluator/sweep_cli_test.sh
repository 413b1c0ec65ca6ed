#!/usr/bin/env bash
# Shell-level tests of `attractor-evaluator attractors --sweep`:
# sweep_cli_test.sh BINARY SOURCE_DIR CASE. Error cases check exit status 2
# and a one-line stderr naming the offending input; positive cases check
# exit status 0 and the output (JSON through jq).
set -u
bin=$1
source_dir=$2
case_name=$3
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

source "$(dirname "${BASH_SOURCE[0]}")/../cli_lib.sh"

# jq_ok FILTER MESSAGE: fails with MESSAGE unless FILTER is true of $tmp/out.
jq_ok() { jq -e "$1" "$tmp/out" >/dev/null || fail "$2"; }

is_png() { [[ $(head -c 8 "$1" | od -An -tx1 | tr -d ' \n') == 89504e470d0a1a0a ]]; }

toggle=$source_dir/deploy/systems/toggle-switch.toml

case $case_name in
  duffing_gamma)
    # Four values (0.2, 0.6, 1.0, 1.4), 60 samples each: about 1 s.
    expect_ok attractors --sweep gamma=0.2:1.4:4 --samples 60 --json --figure "$tmp/s.png"
    jq_ok '.parameter == "gamma" and (.values | length) == 4' "not 4 values of gamma"
    jq_ok '[.values[].value] == [0.2, 0.6, 1, 1.4]' "values not 0.2, 0.6, 1, 1.4"
    jq_ok '.values[0].attractors | length == 1' "not one attractor at gamma = 0.2"
    jq_ok '.values[0].attractors[0].name == "SA"' "the one attractor at gamma = 0.2 is not SA"
    jq_ok '.values[2].attractors | map(.name) == ["SA", "LA"]' "not SA and LA at gamma = 1"
    jq_ok '.values[3].attractors | map(.name) == ["SA", "LA"]' "not SA and LA at gamma = 1.4"
    # Stable names: SA stays small and LA large wherever they exist, and the
    # branches are exactly these two.
    jq_ok '[.values[].attractors[] | select(.name == "SA") | .max_abs.x < 3] | all and length == 4' \
      "SA is not the small orbit at every value"
    jq_ok '[.values[].attractors[] | select(.name == "LA") | .max_abs.x > 5] | all and length == 2' \
      "LA is not the large orbit at gamma = 1 and 1.4"
    jq_ok '.branches == [{"name": "SA", "first": 0.2, "last": 1.4}, {"name": "LA", "first": 1, "last": 1.4}]' \
      "branches are not SA 0.2..1.4 and LA 1..1.4"
    # (WilsonInterval's upper bound of 60 out of 60 is 1 - 2e-16.)
    jq_ok '[.values[].attractors[] | .basin_fraction_ci95[0] <= .basin_fraction and
            .basin_fraction <= .basin_fraction_ci95[1] + 1e-12 and .period == 1 and
            (.points | length) == 1] | all' "a fraction outside its interval, or not period 1"
    jq_ok '[.values[] | ([.attractors[].basin_fraction] | add) + .undecided / 60] |
           map(. > 0.999 and . < 1.001) | all' "fractions and undecided do not add up to 1"
    is_png "$tmp/s.png" || fail "the figure is not a PNG"
    [[ $(grep -c '^sweep gamma [1-4]/4: gamma=' "$tmp/err") -eq 4 ]] || fail "not 4 progress lines" ;;
  system_file_text)
    # The toggle switch along alpha1: one state, then both, then the other.
    expect_ok attractors --system "$toggle" --sweep alpha1=1:4:7 --samples 50
    grep -q '^sweep alpha1 from 1 to 4, 7 values, 50 samples each' "$tmp/out" || fail "no sweep line"
    grep -q '^branches: A1 alpha1 1\.\.3\.5, A2 alpha1 3\.\.4$' "$tmp/out" || fail "bad branches line"
    grep -q '^alpha1 = 3 (5/7): 2 attractor(s), 0 undecided$' "$tmp/out" || fail "no table at alpha1 = 3"
    grep -Eq '^name +period +max\|u\| +max\|v\| +basin fraction \[95% CI\]$' "$tmp/out" ||
      fail "no table header"
    grep -Eq '^A2 +0 +3\.86[0-9]+ +0\.18[0-9]+ +1\.000 \[0\.929, 1\.000\]$' "$tmp/out" ||
      fail "no A2 row at alpha1 = 4" ;;
  no_attractors)
    # A system that only drifts: every sample undecided, no branch; the
    # figure is drawn all the same (empty panels).
    printf '[system]\nname = "drift"\nvariables = ["x"]\nparameters = { k = 1 }\n[equations]\nx = "k"\n[domain]\nx = [0, 1]\n' \
      >"$tmp/drift.toml"
    expect_ok attractors --system "$tmp/drift.toml" --sweep k=1:2:2 --samples 10 --json --figure "$tmp/s.png"
    jq_ok '.branches == [] and [.values[] | (.attractors == [] and .undecided == 10)] == [true, true]' \
      "not two values without attractors"
    is_png "$tmp/s.png" || fail "the figure is not a PNG" ;;
  n_one) expect_error "bad sweep 'gamma=0.2:1.6:1': N must be in \[2, 1000\], got 1" \
    attractors --sweep gamma=0.2:1.6:1 ;;
  n_too_many) expect_error "N must be in \[2, 1000\], got 1001" attractors --sweep gamma=0:1:1001 ;;
  n_not_integer) expect_error "N '3.5' is not an integer" attractors --sweep gamma=0:1:3.5 ;;
  lo_not_below_hi) expect_error "LO must be < HI, got LO 1.6, HI 0.2" attractors --sweep gamma=1.6:0.2:3 ;;
  lo_equals_hi) expect_error "LO must be < HI" attractors --sweep gamma=1:1:3 ;;
  not_finite) expect_error "HI 'inf' is not a finite number" attractors --sweep gamma=0:inf:3 ;;
  malformed) expect_error "bad sweep 'gamma=0:1': expected NAME=LO:HI:N" attractors --sweep gamma=0:1 ;;
  unknown_param)
    expect_error "unknown sweep parameter 'gama' of duffing \(known: delta, alpha, beta, gamma, omega\)" \
      attractors --sweep gama=0:1:3 ;;
  unknown_param_system_file)
    expect_error "unknown sweep parameter 'beta' of toggle-switch \(known: alpha1, alpha2\)" \
      attractors --system "$toggle" --sweep beta=0:1:3 ;;
  value_refused)
    expect_error "\-\-sweep omega=0: duffing parameter 'omega' must be > 0" attractors --sweep omega=0:1:3 ;;
  match_tol_zero)
    expect_error "match tolerance must be a finite number > 0, got 0" \
      attractors --sweep gamma=0:1:3 --match-tol 0 ;;
  figure_without_sweep) expect_error "\-\-figure requires \-\-sweep" attractors --figure "$tmp/s.png" ;;
  figure_unwritable)
    expect_error "cannot write to directory '$tmp/missing'" \
      attractors --sweep gamma=0.2:1:2 --figure "$tmp/missing/s.png" ;;
  *) echo "unknown case '$case_name'" >&2; exit 1 ;;
esac
exit 0
