#!/usr/bin/env bash
# Shell-level tests of attractor-evaluator: cli_test.sh BINARY CASE.
# Error cases check the exit status and that stderr is exactly one line naming
# the offending input; positive cases check exit status 0 and the output.
set -u
bin=$1
case_name=$2
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

source "$(dirname "${BASH_SOURCE[0]}")/../cli_lib.sh"

# attractor_count ARGS...: number of attractors in `attractors --json` output.
attractor_count() {
  expect_ok attractors --json "$@"
  jq '.attractors | length' "$tmp/out"
}

case $case_name in
  unknown_param) expect_error "'foo'" attractors --param foo=1 ;;
  non_numeric_param) expect_error "delta|abc" attractors --param delta=abc ;;
  param_without_value) expect_error "gamma" attractors --param gamma ;;
  omega_zero) expect_error "omega" attractors --param omega=0 ;;
  rtol_zero) expect_error "rtol" attractors --rtol 0 ;;
  rtol_negative) expect_error "rtol" attractors --rtol -1 ;;
  episode_bound_zero) expect_error "bound" episode --bound 0 ;;
  episode_bound_negative) expect_error "bound" episode --bound -1 ;;
  episode_dt_zero) expect_error "dt" episode --dt 0 ;;
  episode_same_attractors) expect_error "same" episode --from SA --to SA ;;
  episode_unknown_attractor) expect_error "XX.*SA, LA" episode --from XX ;;
  config_wrong_type)
    printf '[system]\ndelta = "x"\n' >"$tmp/bad.toml"
    expect_error "delta" attractors --config "$tmp/bad.toml" ;;
  config_syntax_error)
    printf '[system\ngamma = 0.1\n' >"$tmp/syntax.toml"
    expect_error "syntax\.toml':1:" attractors --config "$tmp/syntax.toml" ;;
  config_missing) expect_error "missing\.toml" attractors --config "$tmp/missing.toml" ;;
  config_unknown_section)
    printf '[sytem]\ngamma = 0.1\n' >"$tmp/typo.toml"
    expect_error "typo\.toml':1:.*unknown section \\[sytem\\] \\(did you mean \\[system\\]\\?\\)" \
      attractors --config "$tmp/typo.toml"
    printf 'gamma = 0.1\n' >"$tmp/top.toml"
    expect_error "unknown section \\[gamma\\] \\(known: \\[system\\], \\[integrator\\], \\[domain\\]" \
      attractors --config "$tmp/top.toml" ;;
  config_empty)
    : >"$tmp/empty.toml"
    expect_error "empty\.toml' is empty" attractors --config "$tmp/empty.toml" ;;
  config_unknown_integrator_key)
    printf '[integrator]\nfoo = 1\n' >"$tmp/integ.toml"
    expect_error "foo" attractors --config "$tmp/integ.toml" ;;
  label_wrong_count)
    printf '1 2\n' >"$tmp/in"
    expect_error "line 1" label ;;
  label_nan)
    printf '# comment\n\nnan 0 0\n' >"$tmp/in"
    expect_error "line 3" label ;;
  attractors_json)
    expect_ok attractors --json
    jq -e 'any(.attractors[]; .name == "SA")' "$tmp/out" >/dev/null || fail "no attractor SA"
    jq -e 'any(.attractors[]; .name == "LA")' "$tmp/out" >/dev/null || fail "no attractor LA"
    [[ $(jq '.attractors | length' "$tmp/out") -eq 2 ]] || fail "not two attractors" ;;
  label_sa_la)
    printf -- '-1.05 0.22 0\n3.18 6.9 0\n' >"$tmp/in"
    expect_ok label
    [[ $(wc -l <"$tmp/out") -eq 2 ]] || fail "expected two output lines"
    [[ $(sed -n 1p "$tmp/out") == "SA "* ]] || fail "line 1 is not SA"
    [[ $(sed -n 2p "$tmp/out") == "LA "* ]] || fail "line 2 is not LA" ;;
  weak_forcing_one_attractor)
    [[ $(attractor_count --param gamma=0.1) -eq 1 ]] || fail "expected one attractor" ;;
  config_one_attractor)
    printf '[system]\ngamma = 0.1\n' >"$tmp/weak.toml"
    [[ $(attractor_count --config "$tmp/weak.toml") -eq 1 ]] || fail "expected one attractor" ;;
  param_overrides_config)
    printf '[system]\ngamma = 0.1\n' >"$tmp/weak.toml"
    [[ $(attractor_count --config "$tmp/weak.toml" --param gamma=1) -eq 2 ]] ||
      fail "expected two attractors" ;;
  episode_no_action)
    expect_ok episode --action 0
    [[ $(sed -n 1p "$tmp/out") == "step,t,x,v,phi,action,reward" ]] || fail "bad CSV header"
    rows=$(csv_awk "$tmp/out" step -- '$step ~ /^[1-9][0-9]*$/ { n++ } END { print n + 0 }')
    [[ $rows -eq 80 ]] || fail "$rows control-step rows, expected 80"
    tail -n 1 "$tmp/out" | grep -Eq '^# reached=0 steps=80 return=' || fail "bad summary line" ;;
  domain_phase_too_wide)
    # The phase is mod 2 pi: a wider interval would sample the same states twice.
    expect_error "domain interval 'phi' = \[0, 100\] is a phase" attractors --domain phi=0:100
    printf '[domain]\nphi = [0, 100]\n' >"$tmp/phi.toml"
    expect_error "'phi' = \[0, 100\] is a phase" attractors --config "$tmp/phi.toml" ;;
  param_diverges)
    # Negative damping: no bounded attractor. Said at once (not after max_steps
    # of integration), and a basin model is refused naming the parameters.
    expect_ok attractors --param delta=-1
    grep -q "^0 attractor(s) from 200 samples (seed 1), 200 undecided (200 diverged: no bounded attractor" "$tmp/out" ||
      fail "the divergence is not said"
    expect_error "no attractor of 'duffing' found .*200 of 200 samples diverged \(no bounded attractor with the parameters delta=-1, alpha=1" \
      basins build --param delta=-1 --out "$tmp/m.pb" ;;
  rtol_too_tight)
    # SUNDIALS' own cause, in one line naming the settings (not "state diverged").
    run attractors --rtol 1e-300 --atol 1e-300
    [[ $status -ne 0 ]] || fail "rtol = atol = 1e-300 accepted"
    [[ $(wc -l <"$tmp/err") -eq 1 ]] || fail "stderr is not exactly one line"
    grep -q "too much accuracy requested: \[integrator\] rtol = 1e-300, atol = 1e-300" "$tmp/err" ||
      fail "the error does not name the cause and the settings" ;;
  attractors_domain_unknown) expect_error "unknown domain coordinate 'q'.*x, v, phi" attractors --domain q=0:1 ;;
  attractors_domain_used)
    # Samples from a small box around SA (inside its basin): one attractor,
    # the small orbit (named A1, being alone).
    [[ $(attractor_count --domain x=-1.2:-0.9 --domain v=0.1:0.3 --domain phi=0:0.1) -eq 1 ]] ||
      fail "expected one attractor from the box"
    jq -e '.attractors[0].max_abs.x < 2' "$tmp/out" >/dev/null || fail "not the small orbit" ;;
  help_main) expect_ok --help ;;
  help_attractors) expect_ok attractors --help ;;
  help_label) expect_ok label --help ;;
  help_episode) expect_ok episode --help ;;
  help_export)
    expect_ok export --help
    grep -q -- "--format" "$tmp/out" && grep -q "attractor_policy" "$tmp/out" || fail "no --format in export --help" ;;
  *) echo "unknown case '$case_name'" >&2; exit 1 ;;
esac
exit 0
