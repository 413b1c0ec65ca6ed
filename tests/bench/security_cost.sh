#!/usr/bin/env bash
# The cost of DDS Security on the default run: N default `deploy/train` runs
# with --secure and N without, interleaved, each
# into its own run directory under a temporary folder; prints each wall time,
# the means and the ratio (README "DDS Security"). A benchmark, not a test.
#   tests/bench/security_cost.sh [N] [deploy/train flags...]
set -euo pipefail
repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
n=${1:-3}
shift || true
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
export ATTRACTOR_TRAIN_SET_UP=1  # built already
secured=() insecure=()
for ((i = 1; i <= n; ++i)); do
  for mode in secured insecure; do
    flags=()
    [[ $mode == secured ]] && flags=(--secure)
    start=$(date +%s.%N)
    "$repo/deploy/train" --run-dir "$tmp/$mode-$i" "${flags[@]}" "$@" >"$tmp/$mode-$i.log" 2>&1 ||
      { echo "deploy/train ($mode, run $i) failed:" >&2; tail -n 5 "$tmp/$mode-$i.log" >&2; exit 1; }
    wall=$(awk -v a="$start" -v b="$(date +%s.%N)" 'BEGIN { printf "%.3f", b - a }')
    verified=$(jq -r '[.stages[].verified_success] | map(tostring) | join("/")' "$tmp/$mode-$i/summary.json")
    printf '%-8s run %d: %6.2f s wall, verified %s\n' "$mode" "$i" "$wall" "$verified"
    if [[ $mode == secured ]]; then secured+=("$wall"); else insecure+=("$wall"); fi
  done
done
mean() { printf '%s\n' "$@" | awk '{ s += $1 } END { printf "%.2f", s / NR }'; }
s=$(mean "${secured[@]}") u=$(mean "${insecure[@]}")
echo "mean wall: secured $s s, insecure $u s, secured/insecure = $(awk -v s="$s" -v u="$u" 'BEGIN { printf "%.3f", s / u }') (README: within 1.10)"
