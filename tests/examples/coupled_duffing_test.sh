#!/usr/bin/env bash
# Shipped example 2 (issue #13): two coupled Duffing oscillators, actuator on
# oscillator 1 only. coupled_duffing_test.sh LEARNER EVALUATOR SYSTEM_FILE
#
# Builds the basin model (auto grid, 11^5 labels, about 1.5 min on 2 cores)
# into a scratch directory, then trains CEM in-process A2 -> A4 (x2 already
# large: drive oscillator 1 from its small orbit onto the large one, reaching
# both-large) over the curriculum F = 4, 2 with control time T2 = 40 and the
# boundary-truth reward, and asserts verified success >= 0.9 in the final stage
# (F = 2; measured 1.00, 0.99, 0.99 for seeds 1-3, about 35 s of training).
#
# A1 -> A4 (both small -> both large) is not trained here: oscillator 2 only
# feels kappa x1 = 0.05 x1, and at bounds 4-16 with T2 = 20-60 CEM stays at
# the 0.1-0.2 verified success of its first episodes (measured for issue #13).
set -u
learner=$1 evaluator=$2 system=$3
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
export ATTRACTOR_CACHE_DIR="$tmp/cache"  # a fresh machine: nothing cached

fail() {
  echo "FAIL [examples.coupled_duffing]: $*" >&2
  [[ -f $tmp/err ]] && tail -n 30 "$tmp/err" >&2
  exit 1
}

"$evaluator" basins build --system "$system" --no-progress --check-samples 500 \
  --out "$tmp/cd.pb" >"$tmp/out" 2>"$tmp/err" || fail "basins build exit status $?"
attractors=$("$evaluator" attractors --system "$system" 2>"$tmp/err" | awk '$1 ~ /^A[0-9]$/' | wc -l)
[[ $attractors -eq 4 ]] || fail "$attractors attractors, expected 4"

"$learner" --in-process --system "$system" --basin-model "$tmp/cd.pb" --algo cem \
  --from A2 --to A4 --bounds 4,2 --t2 40 --episodes 10 --reward boundary-truth --seed 1 \
  --run-dir "$tmp/run" --json >"$tmp/summary" 2>"$tmp/err" || fail "training exit status $?"
jq -e '.stages | length == 2' "$tmp/summary" >/dev/null || fail "not 2 stages"
verified=$(jq -r '.stages[-1].verified_success' "$tmp/summary")
echo "A2 -> A4, F = 2: verified success $verified (wall $(jq -r .wall_seconds "$tmp/summary") s)"
jq -e '.stages[-1].bound == 2 and .stages[-1].verified_success >= 0.9' "$tmp/summary" \
  >/dev/null || fail "verified success $verified < 0.9 at F = 2"
