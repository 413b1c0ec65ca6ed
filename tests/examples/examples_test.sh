#!/usr/bin/env bash
# The shipped example systems, trained as README "Bring your own system" says:
#   examples_test.sh REPO BUILD_DIR CASE
# CASE:
#   model                   attractors of deploy/systems/double-well.toml (two, A1 the
#                           left well, A2 the right), then `basins build` of its model
#                           into BUILD_DIR/tests/examples/double-well.pb (the fixture)
#   double_well             in-process CEM A1 -> A2 under F = 0.5 then 0.3 (boundary-truth
#                           reward) on that model: >= 90% verified at F = 0.3
#   toggle_switch           the autonomous toggle switch: two fixed points found; in-process
#                           CEM A1 -> A2 under F = 0.2: >= 90% verified
#   double_well_end_to_end  the file unchanged and nothing else: deploy/train --system FILE
#                           (its own cache: it builds the model), over local DDS with the
#                           real processes; then the run's report and figures, and >= 90%
#                           verified at F = 0.3
#   coupled_duffing         two coupled forced Duffing oscillators (kappa = 0.05), the
#                           actuator on oscillator 1: four attractors found; the auto grid
#                           (11^5 labels) built here; CEM A2 -> A4 (x1 small -> large,
#                           x2 large: both large) over F = 4, 2 with T2 = 40 and the
#                           boundary-truth reward: >= 90% verified at F = 2; then A1 -> A4
#                           (both small -> both large) at F = 300, T2 = 60, success reward
#                           20000, exploration by a drive at the forcing frequency
#                           (--noise forcing, amplitude F): >= 90% verified (README says
#                           why it takes these settings, and that seed 3 does not learn)
#   bad_input               a system file with a misspelt name: one line naming file, line,
#                           equation and column, exit 2; a right-hand side that turns NaN
#                           at run time: one line naming the equation and the state, exit
#                           1, and the file `basins build --out` would have replaced is intact
# Outcomes come from summary.json (jq) and the run's files. The CEM runs pass
# --cem-target clipped: README's table of these systems was measured with the
# clipped fit target, the default before the CEM ablation made unclipped it.
set -euo pipefail
repo=$1 build=$2 case=$3
bin=$build/bin
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
export ATTRACTOR_CACHE_DIR=$tmp/cache
dw=$repo/deploy/systems/double-well.toml
ts=$repo/deploy/systems/toggle-switch.toml
model=$build/tests/examples/double-well.pb

fail() {
  echo "FAIL: $*" >&2
  for f in "$tmp"/*.log "$tmp"/run/*.log; do [[ -e $f ]] && { echo "--- $f" >&2; tail -n 15 "$f" >&2; }; done
  exit 1
}

# ATTRACTORS_JSON NAME EXPECTED_COUNT: the names, and the count.
check_attractors() {
  local json=$1 n=$2
  [[ $(jq '.attractors | length' "$json") == "$n" ]] || fail "expected $n attractors: $(cat "$json")"
  [[ $(jq -r '[.attractors[].name] | join(",")' "$json") == "A1,A2" ]] || fail "names: $(cat "$json")"
}

# SUMMARY BOUND: the final stage's bound and verified success >= 0.9.
check_verified() {
  local summary=$1 bound=$2
  jq -e --argjson b "$bound" '.stages[-1].bound == $b' "$summary" >/dev/null ||
    fail "last stage is not F = $bound: $(jq -c '.stages' "$summary")"
  local v
  v=$(jq '.stages[-1].verified_success' "$summary")
  echo "verified success at F = $bound: $v"
  awk -v v="$v" 'BEGIN { exit !(v >= 0.9) }' || fail "verified success $v < 0.9"
}

case $case in
  model)
    "$bin/attractor-evaluator" attractors --system "$dw" --json >"$tmp/att.json"
    check_attractors "$tmp/att.json" 2
    # A1 is the left well, A2 the right one (same amplitude: the centroid decides).
    jq -e '.attractors[0].points[0][0] < 0 and .attractors[1].points[0][0] > 0' "$tmp/att.json" \
      >/dev/null || fail "A1 is not the left well: $(cat "$tmp/att.json")"
    mkdir -p "$(dirname "$model")"
    rm -f "$model"
    "$bin/attractor-evaluator" basins build --system "$dw" --out "$model" --no-progress |
      tee "$tmp/build.log"
    [[ -s $model ]] || fail "no model"
    ;;
  double_well)
    "$bin/attractor-learner" --in-process --system "$dw" --algo cem --from A1 --to A2 \
      --bounds 0.5,0.3 --episodes 25 --reward boundary-truth --cem-target clipped --basin-model "$model" \
      --run-dir "$tmp/run" >"$tmp/learner.out" 2>"$tmp/learner.log" || fail "learner failed"
    cat "$tmp/learner.out"
    check_verified "$tmp/run/summary.json" 0.3
    ;;
  toggle_switch)
    "$bin/attractor-evaluator" attractors --system "$ts" --json >"$tmp/att.json"
    check_attractors "$tmp/att.json" 2
    # Two stable fixed points (period 0): u low / v high first, then u high.
    jq -e '[.attractors[].period] == [0, 0] and .attractors[0].points[0][0] < 1 and
           .attractors[1].points[0][0] > 2' "$tmp/att.json" >/dev/null ||
      fail "not the two fixed points: $(cat "$tmp/att.json")"
    "$bin/attractor-evaluator" basins build --system "$ts" --out "$tmp/ts.pb" --no-progress
    "$bin/attractor-learner" --in-process --system "$ts" --algo cem --from A1 --to A2 \
      --bounds 0.2 --episodes 30 --cem-target clipped --basin-model "$tmp/ts.pb" --run-dir "$tmp/run" \
      >"$tmp/learner.out" 2>"$tmp/learner.log" || fail "learner failed"
    cat "$tmp/learner.out"
    check_verified "$tmp/run/summary.json" 0.2
    ;;
  double_well_end_to_end)
    ATTRACTOR_TRAIN_SET_UP=1 ATTRACTOR_BUILD_DIR="$build" timeout 800 "$repo/deploy/train" \
      --system "$dw" --algo cem --from A1 --to A2 --bounds 0.5,0.3 --episodes 25 \
      --learner-flag --reward=boundary-truth --learner-flag --cem-target=clipped \
      --run-dir "$tmp/run" >"$tmp/train.log" 2>&1 ||
      { tail -n 30 "$tmp/train.log"; fail "deploy/train failed"; }
    tail -n 12 "$tmp/train.log"
    for f in report.md learning_curve.png switch.png summary.json eval.csv policy-F0.3.pb; do
      [[ -s $tmp/run/$f ]] || fail "no $f in the run directory"
    done
    for f in "$tmp"/run/*.png; do
      [[ $(head -c 8 "$f" | od -An -tx1 | tr -d ' \n') == 89504e470d0a1a0a ]] || fail "$f is not a PNG"
    done
    grep -q "A1 -> A2" "$tmp/run/report.md" || fail "report.md does not name the attractors"
    ls "$ATTRACTOR_CACHE_DIR"/basins-double-well-*.pb >/dev/null || fail "no cached model built"
    check_verified "$tmp/run/summary.json" 0.3
    ;;
  coupled_duffing)
    cd_system=$repo/deploy/systems/coupled-duffing.toml
    "$bin/attractor-evaluator" attractors --system "$cd_system" --json >"$tmp/att.json"
    [[ $(jq -r '[.attractors[].name] | join(",")' "$tmp/att.json") == "A1,A2,A3,A4" ]] ||
      fail "not four attractors: $(cat "$tmp/att.json")"
    # A1 both small, A4 both large (max |x| of each oscillator).
    jq -e '.attractors[0].max_abs.x1 < 2 and .attractors[0].max_abs.x2 < 2 and
           .attractors[3].max_abs.x1 > 5 and .attractors[3].max_abs.x2 > 5 and
           .attractors[1].max_abs.x1 < 2 and .attractors[1].max_abs.x2 > 5' "$tmp/att.json" \
      >/dev/null || fail "not small/large as documented: $(cat "$tmp/att.json")"
    "$bin/attractor-evaluator" basins build --system "$cd_system" --no-progress \
      --check-samples 500 --out "$tmp/cd.pb"
    "$bin/attractor-learner" --in-process --system "$cd_system" --basin-model "$tmp/cd.pb" \
      --algo cem --from A2 --to A4 --bounds 4,2 --t2 40 --episodes 10 --reward boundary-truth \
      --cem-target clipped \
      --seed 1 --run-dir "$tmp/run" >"$tmp/learner.out" 2>"$tmp/learner.log" || fail "learner failed"
    cat "$tmp/learner.out"
    check_verified "$tmp/run/summary.json" 2
    "$bin/attractor-learner" --in-process --system "$cd_system" --basin-model "$tmp/cd.pb" \
      --algo cem --from A1 --to A4 --bounds 300 --t2 60 --episodes 20 --success-reward 20000 \
      --noise forcing --noise-sigma 1 --cem-trajectories 60 --cem-target clipped \
      --eval-rollouts 30 --reward boundary-truth --seed 1 --run-dir "$tmp/run14" \
      >"$tmp/learner14.out" 2>"$tmp/learner14.log" || fail "learner A1 -> A4 failed"
    cat "$tmp/learner14.out"
    check_verified "$tmp/run14/summary.json" 300
    ;;
  bad_input)
    sed 's/gamma\*cos/gama*cos/' "$dw" >"$tmp/typo.toml"
    rc=0
    "$bin/attractor-learner" --in-process --system "$tmp/typo.toml" --run-dir "$tmp/r" \
      2>"$tmp/err" || rc=$?
    cat "$tmp/err"
    [[ $rc == 2 && $(wc -l <"$tmp/err") == 1 ]] || fail "typo: exit $rc, $(wc -l <"$tmp/err") lines"
    grep -q "typo.toml':10: equation v, column 22: unknown name 'gama'" "$tmp/err" || fail "message"
    [[ ! -e $tmp/r ]] || fail "a run directory was created"
    printf '[system]\nname = "nan"\nvariables = ["x"]\n[equations]\nx = "log(x) + a"\n[domain]\nx = [-1, 1]\n' \
      >"$tmp/nan.toml"
    echo keep >"$tmp/m.pb"
    rc=0
    "$bin/attractor-evaluator" basins build --system "$tmp/nan.toml" --out "$tmp/m.pb" \
      --no-progress 2>"$tmp/err" || rc=$?
    cat "$tmp/err"
    [[ $rc == 1 && $(wc -l <"$tmp/err") == 1 ]] || fail "nan: exit $rc, $(wc -l <"$tmp/err") lines"
    grep -q "equation x = 'log(x) + a' is nan at x=-" "$tmp/err" || fail "message"
    [[ $(cat "$tmp/m.pb") == keep ]] || fail "the existing file was changed"
    ;;
  *) echo "unknown case $case" >&2; exit 2 ;;
esac
echo PASS
