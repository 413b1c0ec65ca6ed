#!/usr/bin/env bash
# Shell-level tests of `attractor-evaluator robustness`:
# robustness_cli_test.sh EVALUATOR LEARNER MODEL CASE. MODEL is the basin
# model of the tests/learner fixture.
#   duffing   a short real DDPG run (F = 4 then 2), then robustness on it:
#             every file and row (27 conditions per stage: nominal, 5
#             parameters x 4, 3 noise levels, delay, 2 gains), the same rows
#             in CSV and JSON, the PNG; the nominal row repeats the run's own
#             final verified success exactly (same initial states, same
#             rollouts, same policy file); every parameter at factor 1
#             (--param-scales 1: the plant path, its own attractors and
#             labeler) equals the nominal row exactly; a second measurement
#             into the same directory is refused with nothing replaced.
#   bad_input no policy file, --rollouts 0, a missing directory: one line, exit 2,
#             nothing written.
set -u
bin=$1 learner=$2 model=$3 case_name=$4
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
source "$(dirname "${BASH_SOURCE[0]}")/../cli_lib.sh"
run_dir=$tmp/run

is_png() {
  [[ $(head -c 8 "$1" | od -An -tx1 | tr -d ' \n') == 89504e470d0a1a0a ]] || fail "$1 is not a PNG"
}

case $case_name in
  duffing)
    "$learner" --in-process --basin-model "$model" --algo ddpg --bounds 4,2 --episodes 6 \
      --eval-rollouts 30 --seed 2 --run-dir "$run_dir" >"$tmp/out" 2>"$tmp/err" ||
      fail "training failed"
    expect_ok robustness "$run_dir" --basin-model "$model" --rollouts 30
    cat "$tmp/out"
    for f in robustness.csv robustness.json robustness.png; do
      [[ -s $run_dir/$f ]] || fail "no $f"
    done
    is_png "$run_dir/robustness.png"
    header="bound,perturbation,parameter,value,plant_value,rollouts,success,verified_success,\
verified_ci95_lo,verified_ci95_hi,mean_control_time,mean_impulse,note"
    [[ $(head -n 1 "$run_dir/robustness.csv") == "$header" ]] || fail "csv header"
    rows=$(($(wc -l <"$run_dir/robustness.csv") - 1))
    ((rows == 54)) || fail "$rows csv rows, expected 2 stages x 27"
    [[ $(jq '.rows | length' "$run_dir/robustness.json") == 54 ]] || fail "json rows"
    jq -e '.rollouts == 30 and .algo == "ddpg" and .from == "SA" and .to == "LA"' \
      "$run_dir/robustness.json" >/dev/null || fail "json header"
    # Every parameter of Duffing at every factor, for each stage.
    for b in 4 2; do
      for p in delta alpha beta gamma omega; do
        n=$(jq --argjson b $b --arg p $p \
          '[.rows[] | select(.bound == $b and .parameter == $p)] | length' "$run_dir/robustness.json")
        ((n == 4)) || fail "F = $b: $n rows of $p"
      done
      jq -e --argjson b $b '[.rows[] | select(.bound == $b and .perturbation == "parameter"
        and .parameter == "gamma" and .value == 1.2)][0].plant_value == 1.2' \
        "$run_dir/robustness.json" >/dev/null || fail "gamma x1.2 plant value"
    done
    # Fractions in [0, 1] and the interval around the value.
    jq -e '[.rows[] | select(.rollouts == 30 and .success >= 0 and .success <= 1 and
        .verified_ci95_lo <= .verified_success and .verified_success <= .verified_ci95_hi)]
        | length == 54' "$run_dir/robustness.json" >/dev/null || fail "a row out of range"
    # The nominal rows are the run's own final evaluations, exactly.
    for i in 0 1; do
      want=$(jq ".stages[$i].verified_success" "$run_dir/summary.json")
      b=$(jq ".stages[$i].bound" "$run_dir/summary.json")
      got=$(jq --argjson b "$b" '[.rows[] | select(.bound == $b and .perturbation == "nominal")][0]
        .verified_success' "$run_dir/robustness.json")
      [[ $got == "$want" ]] || fail "F = $b: nominal verified $got, the run's final $want"
    done
    # The plant's own path (a fresh system, its attractors found again and
    # matched, its labeler) at factor 1 gives the nominal rows exactly.
    cp -r "$run_dir" "$tmp/same"
    rm "$tmp/same"/robustness.*
    expect_ok robustness "$tmp/same" --basin-model "$model" --rollouts 30 --param-scales 1
    jq -e '[.rows[] | select(.perturbation == "nominal")] as $n |
      [.rows[] | select(.perturbation == "parameter") as $r
       | ($n[] | select(.bound == $r.bound)) as $m
       | select($r.verified_success == $m.verified_success and $r.success == $m.success
                and $r.mean_impulse == $m.mean_impulse and $r.note == "")] | length == 10' \
      "$tmp/same/robustness.json" >/dev/null || fail "a parameter at factor 1 differs from nominal"
    # The printed table has a line per condition.
    grep -q '^obs noise 10%' "$tmp/out" || fail "no obs noise row printed"
    grep -q '^delay 1 step' "$tmp/out" || fail "no delay row printed"
    # A second measurement is refused; the first stays.
    sum=$(md5sum "$run_dir/robustness.csv")
    expect_error "already holds robustness" robustness "$run_dir" --basin-model "$model"
    [[ $(md5sum "$run_dir/robustness.csv") == "$sum" ]] || fail "robustness.csv was replaced"
    ;;
  bad_input)
    mkdir -p "$run_dir"
    expect_error "config.toml" robustness "$run_dir" --basin-model "$model"
    expect_error "does not exist" robustness "$tmp/nowhere" --basin-model "$model"
    expect_error "rollouts" robustness "$run_dir" --basin-model "$model" --rollouts 0
    expect_error "param-scales" robustness "$run_dir" --basin-model "$model" --param-scales 0.9,-1
    printf '[run]\nalgo = "ddpg"\nfrom = "SA"\nto = "LA"\nseed = 1\nepisodes = 1\nbounds = [4]\n' \
      >"$run_dir/config.toml"
    expect_error "no policy file" robustness "$run_dir" --basin-model "$model"
    [[ ! -e $run_dir/robustness.csv && ! -e $run_dir/robustness.json ]] || fail "files written"
    ;;
  *) fail "unknown case" ;;
esac
