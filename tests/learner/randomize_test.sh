#!/usr/bin/env bash
# Domain randomization end to end (README "Domain randomization"): a short
# in-process run with --randomize records the ranges in config.toml, every
# recorded trajectory carries its drawn parameters (inside the ranges, the
# draw of its seed, several distinct draws: randomize_check), the same seed
# repeats the run exactly (trajectories.pb bit for bit), and a run without
# it has no [randomize] table.
# randomize_test.sh LEARNER MODEL CHECK ALGO
set -u
bin=$1 model=$2 check=$3 algo=$4
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }

args=(--in-process --basin-model "$model" --algo "$algo" --bounds 4 --episodes 2 --eval-rollouts 5
      --cem-trajectories 6 --seed 3 --record-trajectories
      --randomize 'gamma=*0.9:1.1' --randomize delta=0.09:0.11)
"$bin" "${args[@]}" --run-dir "$tmp/a" >"$tmp/a.out" 2>"$tmp/a.err" || { cat "$tmp/a.err" >&2; fail "run a"; }
grep -qx '\[randomize\]' "$tmp/a/config.toml" || fail "no [randomize] in config.toml"
grep -qx 'ranges = \["gamma=0.9:1.1", "delta=0.09:0.11"\]' "$tmp/a/config.toml" ||
  { cat "$tmp/a/config.toml" >&2; fail "config.toml's ranges"; }
"$check" "$tmp/a" || fail "randomize_check"
"$bin" "${args[@]}" --run-dir "$tmp/b" >"$tmp/b.out" 2>"$tmp/b.err" || fail "run b"
cmp -s "$tmp/a/trajectories.pb" "$tmp/b/trajectories.pb" || fail "the same seed gave other trajectories"
# Without --randomize: no table, and randomize_check refuses the run.
"$bin" --in-process --basin-model "$model" --algo "$algo" --bounds 4 --episodes 1 --eval-rollouts 2 \
  --cem-trajectories 3 --record-trajectories --run-dir "$tmp/c" >/dev/null 2>&1 || fail "run c"
! grep -q 'randomize' "$tmp/c/config.toml" || fail "a [randomize] table without --randomize"
! "$check" "$tmp/c" >/dev/null 2>&1 || fail "randomize_check accepted a nominal run"
echo "ok"
