#!/usr/bin/env bash
# Shell-level tests of attractor-learner (and of `attractor-evaluator report`
# on its run directory): learner_cli_test.sh BINARY MODEL CASE EVALUATOR.
# Error cases check exit status 2 and one stderr line naming the input; MODEL is
# the basin model of the test fixture.
set -u
bin=$1 model=$2 case_name=$3 evaluator=${4:-}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

source "$(dirname "${BASH_SOURCE[0]}")/../cli_lib.sh"
quick=(--in-process --basin-model "$model" --episodes 1 --eval-rollouts 2 --run-dir "$tmp/run")

case $case_name in
  not_in_process) expect_error "in-process" --basin-model "$model" ;;
  bound_zero) expect_error "bound" "${quick[@]}" --bounds 4,0 ;;
  bound_negative) expect_error "bound" "${quick[@]}" --bounds -1 ;;
  bound_not_number) expect_error "'x'" "${quick[@]}" --bounds 4,x ;;
  empty_curriculum) expect_error "empty" "${quick[@]}" --bounds "" ;;
  bound_trailing_comma) expect_error "'' is not a decimal number.*stray comma" "${quick[@]}" --bounds 4, ;;
  bound_hex) expect_error "'0x4' is not a decimal number" "${quick[@]}" --bounds 0x4 ;;
  bound_tiny) expect_error "1e-300 is outside \\[1e-06, 1e\\+06\\]" "${quick[@]}" --bounds 1e-300 ;;
  bound_huge) expect_error "1e300 is outside" "${quick[@]}" --bounds 1e300 ;;
  seed_too_large)
    expect_error "seed.*whole number in \\[0, 18446744073709551615\\].*'99999999999999999999999'" \
      "${quick[@]}" --seed 99999999999999999999999 ;;
  seed_negative) expect_error "seed.*whole number" "${quick[@]}" --seed -1 ;;
  unknown_algo) expect_error "ppo" "${quick[@]}" --algo ppo ;;
  unknown_attractor) expect_error "'XX'.*SA, LA" "${quick[@]}" --to XX ;;
  episodes_zero) expect_error "episodes" "${quick[@]}" --episodes 0 ;;
  size_limits)
    # Upper limits that protect memory and time, each named with its range.
    bare=(--in-process --basin-model "$model" --run-dir "$tmp/run")
    expect_error "^attractor-learner: --episodes \(per bound\) must be in \[1, 1000000\], got 2000000$" \
      "${bare[@]}" --episodes 2000000
    expect_error "^attractor-learner: --eval-rollouts must be in \[1, 100000\], got 100000000$" \
      "${bare[@]}" --eval-rollouts 100000000
    expect_error "^attractor-learner: --eval-rollouts must be in \[1, 100000\], got 0$" \
      "${bare[@]}" --eval-rollouts 0
    expect_error "^attractor-learner: --updates-per-step must be in \(0, 1000\], got 1e\+09$" \
      "${quick[@]}" --updates-per-step 1e9
    expect_error "updates-per-step must be in \\(0, 1000\\], got nan" "${quick[@]}" --updates-per-step nan
    expect_error "cem-trajectories \(per episode\) must be in \[1, 100000\], got 1000000" \
      "${quick[@]}" --algo cem --cem-trajectories 1000000
    [[ ! -e $tmp/run ]] || fail "a refused run made its run directory" ;;
  unknown_noise) expect_error "pink" "${quick[@]}" --noise pink ;;
  unknown_cem_target) expect_error "cem target.*'sign'" "${quick[@]}" --algo cem --cem-target sign ;;
  cem_ablation_flags)
    # The CEM ablation switches: bad values refused by name; --cem-start and
    # --eval-start attractor are in-process only; config.toml carries the
    # switches that are not the default, and only those.
    expect_error "cem elite.*'steps'" "${quick[@]}" --algo cem --cem-elite steps
    expect_error "cem adam.*'reset'" "${quick[@]}" --algo cem --cem-adam reset
    expect_error "cem no_success.*'any'" "${quick[@]}" --algo cem --cem-no-success any
    expect_error "cem start.*'fixed'" "${quick[@]}" --algo cem --cem-start fixed
    expect_error "eval_start.*'fixed'" "${quick[@]}" --algo cem --eval-start fixed
    dds=(--run-id "cli-$$" --dds-domain $(($$ % 200 + 10)) --basin-model "$model" --bounds 4
         --run-dir "$tmp/dds")
    expect_error "cem-start attractor is in-process only" "${dds[@]}" --algo cem --cem-start attractor
    expect_error "eval-start attractor is in-process only" "${dds[@]}" --eval-start attractor
    run "${quick[@]}" --bounds 4 --algo cem --cem-trajectories 4 --cem-start attractor \
      --cem-adam restart --eval-start attractor
    [[ $status -eq 0 ]] || fail "exit status $status"
    grep -qx 'start = "attractor"' "$tmp/run/config.toml" || fail "no start in config.toml"
    grep -qx 'adam = "restart"' "$tmp/run/config.toml" || fail "no adam in config.toml"
    grep -qx 'eval_start = "attractor"' "$tmp/run/config.toml" || fail "no eval_start in config.toml"
    ! grep -qE '^(elite|rho|no_success) =' "$tmp/run/config.toml" || fail "a default switch in config.toml"
    "$bin" --help | grep -q -- '--cem-no-success' || fail "--cem-no-success not in --help" ;;
  model_other_parameters) expect_error "gamma" "${quick[@]}" --param gamma=0.9 ;;
  model_corrupted)
    cp "$model" "$tmp/bad.pb"
    printf 'x' | dd of="$tmp/bad.pb" bs=1 seek=100 conv=notrunc status=none
    expect_error "bad.pb" --in-process --basin-model "$tmp/bad.pb" --run-dir "$tmp/run" ;;
  run_dir_taken)
    run "${quick[@]}" --bounds 4
    [[ $status -eq 0 ]] || fail "first run failed ($status)"
    cp "$tmp/run/summary.json" "$tmp/summary.before"
    expect_error "already holds a run" "${quick[@]}" --bounds 4
    cmp -s "$tmp/run/summary.json" "$tmp/summary.before" || fail "the first run was overwritten" ;;
  check_run_dir)
    # deploy/train's check before it starts anything: the run module's own.
    run --check-run-dir "$tmp/fresh"
    [[ $status -eq 0 ]] || fail "a fresh directory was refused ($status)"
    [[ ! -e $tmp/fresh ]] || fail "the check created the directory"
    mkdir -p "$tmp/taken" && echo x >"$tmp/taken/checkpoint.pb"
    expect_error "already holds a run \(checkpoint.pb\)" --check-run-dir "$tmp/taken"
    rm "$tmp/taken/checkpoint.pb" && echo x >"$tmp/taken/summary.json"
    expect_error "already holds a run \(summary.json\)" --check-run-dir "$tmp/taken" ;;
  unwritable_outputs)
    # Every output is checked before any work (issue #16 item 3): a run
    # directory, the basin-model cache and the figures on a read-only mount.
    # The mount is in a mount namespace of each command's own (unshare), so
    # nothing outside the test sees it.
    [[ $EUID -eq 0 ]] && command -v unshare >/dev/null || { echo "SKIP: needs root and unshare"; exit 77; }
    ro=$tmp/ro
    mkdir -p "$ro/cache"
    learner=$bin
    one=(--in-process --basin-model "$model" --episodes 1 --eval-rollouts 2 --bounds 4)
    run "${one[@]}" --run-dir "$ro/done"  # a finished run, for the evaluator's commands
    [[ $status -eq 0 ]] || fail "the run for the evaluator's cases failed ($status)"
    read_only() {  # BINARY ARGS...: BINARY with $ro read-only
      unshare -m --propagation private bash -c 'mount --bind "$1" "$1" && mount -o remount,bind,ro "$1" && shift && exec "$@"' \
        _ "$ro" "$@"
    }
    ro_learner() { read_only "$learner" "$@"; }
    ro_evaluator() { read_only "$evaluator" "$@"; }
    bin=ro_learner
    not_writable="is not writable: cannot write to directory '.*': Read-only file system"
    expect_error "run directory '$ro/run' $not_writable" "${one[@]}" --run-dir "$ro/run"
    expect_error "run directory '$ro' $not_writable" "${one[@]}" --run-dir "$ro"
    expect_error "run directory '$ro/run' $not_writable" --check-run-dir "$ro/run"
    expect_error "run directory '$ro/run' $not_writable" --run-id "cli-$$" --dds-domain $(($$ % 200 + 10)) \
      --basin-model "$model" --bounds 4 --run-dir "$ro/run"
    # No model in a read-only cache: refused before the build (minutes), not after it.
    ATTRACTOR_CACHE_DIR=$ro/cache expect_error "cannot write to directory '$ro/cache': Read-only" --prepare-basins
    ATTRACTOR_CACHE_DIR=$ro/new expect_error "cannot create cache directory.*Read-only" --prepare-basins
    bin=ro_evaluator
    expect_error "run directory '$ro/done' $not_writable" report "$ro/done" --basin-model "$model"
    expect_error "run directory '$ro/done' $not_writable" robustness "$ro/done" --basin-model "$model" --rollouts 2
    [[ ! -e $ro/run && ! -e $ro/done/report.md && ! -e $ro/done/robustness.csv ]] || fail "a refused command wrote"
    ls "$ro/cache" | grep -q . && fail "the refused build left files in the cache"
    echo "every unwritable output refused before any work" ;;
  preact_negative) expect_error "pre-activation penalty" "${quick[@]}" --ddpg-preact-penalty -1 ;;
  preact_config)
    # The variant's value is in config.toml; the paper's settings leave the file as it was.
    run "${quick[@]}" --bounds 4 --ddpg-preact-penalty 0.01
    [[ $status -eq 0 ]] || fail "exit status $status"
    grep -qx 'ddpg_preact_penalty = 0.01' "$tmp/run/config.toml" || fail "no penalty in config.toml"
    run --in-process --basin-model "$model" --episodes 1 --eval-rollouts 2 --run-dir "$tmp/run2" \
      --bounds 4
    [[ $status -eq 0 ]] || fail "exit status $status (paper's settings)"
    ! grep -q 'preact' "$tmp/run2/config.toml" || fail "the paper's config.toml names the penalty" ;;
  episode_length)
    # --t1/--t2: validated; in config.toml only when not the defaults, read back
    # by the report (ReadRunConfig), which refuses a bad value in the file.
    expect_error "t2" "${quick[@]}" --bounds 4 --t2 0
    expect_error "t2" "${quick[@]}" --bounds 4 --t2 nan
    expect_error "t1" "${quick[@]}" --bounds 4 --t1 -1
    expect_ok "${quick[@]}" --bounds 4 --t2 30 --t1 5
    grep -qx 't2 = 30' "$tmp/run/config.toml" || fail "no t2 in config.toml"
    grep -qx 't1 = 5' "$tmp/run/config.toml" || fail "no t1 in config.toml"
    "$evaluator" report "$tmp/run" --basin-model "$model" >"$tmp/out" 2>"$tmp/err" ||
      fail "report exit status $?"
    sed -i 's/^t2 = 30$/t2 = -1/' "$tmp/run/config.toml"
    "$evaluator" report "$tmp/run" --basin-model "$model" >"$tmp/out" 2>"$tmp/err"
    [[ $? -eq 2 ]] || fail "t2 = -1 in config.toml: exit status not 2"
    grep -q "t2" "$tmp/err" || fail "the report's error does not name t2"
    expect_ok --in-process --basin-model "$model" --episodes 1 --eval-rollouts 2 \
      --run-dir "$tmp/run2" --bounds 4 --t2 20 --t1 15
    ! grep -Eq '^t[12] =' "$tmp/run2/config.toml" || fail "the defaults' config.toml names t1/t2" ;;
  success_reward)
    # --success-reward: validated; in config.toml only when not the paper's
    # 100; it is what a rollout that reaches the target earns: eval.csv's
    # mean return = success * R - mean impulse (no constraints), for R = 100
    # and R = 1000 (LA -> SA at F = 4: some evaluation rollouts succeed).
    expect_error "success-reward" "${quick[@]}" --bounds 4 --success-reward 0
    expect_error "success-reward" "${quick[@]}" --bounds 4 --success-reward nan
    expect_error "success-reward" "${quick[@]}" --bounds 4 --success-reward -5
    for r in 100 1000; do
      expect_ok --in-process --basin-model "$model" --episodes 1 --eval-rollouts 20 --algo ddpg \
        --from LA --to SA --bounds 4 --success-reward $r --run-dir "$tmp/r$r"
      csv_awk "$tmp/r$r/eval.csv" success mean_return mean_impulse -- -v r=$r '
        NR == 2 { d = $success * r - $mean_impulse - $mean_return; if (d < 0) d = -d
          printf "R = %d: success %s, mean return %s, mean impulse %s\n", r, $success, $mean_return, $mean_impulse
          exit !($success > 0 && d < 1e-6 * r) }' || fail "R = $r: mean return is not success * R - impulse"
    done
    grep -qx 'success_reward = 1000' "$tmp/r1000/config.toml" || fail "no success_reward in config.toml"
    ! grep -q 'success_reward' "$tmp/r100/config.toml" || fail "the default's config.toml names it"
    sed -i 's/^success_reward = 1000$/success_reward = -1/' "$tmp/r1000/config.toml"
    "$evaluator" report "$tmp/r1000" --basin-model "$model" >"$tmp/out" 2>"$tmp/err"
    [[ $? -eq 2 ]] || fail "success_reward = -1 in config.toml: exit status not 2"
    grep -q "success_reward" "$tmp/err" || fail "the report's error does not name success_reward" ;;
  json_summary)
    run "${quick[@]}" --bounds 4,2 --json
    [[ $status -eq 0 ]] || fail "exit status $status"
    jq -e '.stages[0].bound == 4 and .stages[1].bound == 2' "$tmp/out" >/dev/null ||
      fail "no stages in the JSON"
    jq -e '.wall_seconds | type == "number"' "$tmp/out" >/dev/null || fail "no wall_seconds" ;;
  report)
    run --in-process --basin-model "$model" --episodes 3 --eval-rollouts 2 --run-dir "$tmp/run" \
      --bounds 4,2
    [[ $status -eq 0 ]] || fail "training exit status $status"
    "$evaluator" report "$tmp/run" --basin-model "$model" >"$tmp/out" 2>"$tmp/err" ||
      fail "report exit status $?"
    for f in report.md learning_curve.png switch.png switch.csv; do
      [[ -s "$tmp/run/$f" ]] || fail "no $f"
    done
    for f in learning_curve.png switch.png; do
      [[ $(head -c 8 "$tmp/run/$f" | od -An -tx1 | tr -d ' \n') == 89504e470d0a1a0a ]] ||
        fail "$f is not a PNG"
    done
    grep -q "| 4 |" "$tmp/run/report.md" || fail "no F=4 row in report.md"
    # Two stages: switch.csv holds both.
    csv_awk "$tmp/run/switch.csv" bound -- 'NR > 1 && $bound == 2 { f = 1 } END { exit !f }' ||
      fail "no F=2 switch"
    "$evaluator" report "$tmp/missing" --basin-model "$model" >"$tmp/out" 2>"$tmp/err"
    [[ $? -eq 2 ]] || fail "missing run directory: exit status not 2" ;;
  resume_in_process) expect_error "resume is for the distributed" "${quick[@]}" --resume ;;
  dds_run_dir)
    # The distributed learner's run directory: config.toml is written at the
    # start (this one fails for lack of actors), a fresh run refuses the
    # directory, --resume needs checkpoint.pb and the same configuration.
    dds=(--run-id "cli-$$" --dds-domain $(($$ % 200 + 10)) --basin-model "$model" --bounds 4
         --run-dir "$tmp/run")
    run "${dds[@]}" --idle-timeout 0.3
    [[ $status -eq 1 ]] || fail "no actors: exit status $status, expected 1"
    grep -q "no trajectory arrived" "$tmp/err" || fail "no 'no trajectory' message"
    [[ -s $tmp/run/config.toml ]] || fail "no config.toml"
    cp "$tmp/run/config.toml" "$tmp/config.before"
    expect_error "no checkpoint.pb" "${dds[@]}" --resume
    expect_error "already holds a run \(config.toml\)" "${dds[@]}"
    printf 'not a checkpoint' >"$tmp/run/checkpoint.pb"
    expect_error "another configuration" "${dds[@]}" --resume --seed 2
    expect_error "checkpoint" "${dds[@]}" --resume
    cmp -s "$tmp/run/config.toml" "$tmp/config.before" || fail "config.toml was overwritten" ;;
  min_actors)
    # --min-actors: a negative count refused by name; with no actor the
    # learner fails after --idle-timeout naming how many joined.
    dds=(--run-id "cli-$$" --dds-domain $(($$ % 200 + 10)) --basin-model "$model" --bounds 4)
    expect_error "min-actors must be >= 0" "${dds[@]}" --run-dir "$tmp/neg" --min-actors -1
    run "${dds[@]}" --run-dir "$tmp/run" --min-actors 2 --idle-timeout 0.5
    [[ $status -eq 1 ]] || fail "no actors: exit status $status, expected 1"
    grep -q "only 0 of 2 actors (--min-actors) joined in 0.5 s" "$tmp/err" ||
      fail "no 'only 0 of 2 actors' message: $(cat "$tmp/err")"
    grep -q "waiting for 2 actors" "$tmp/err" || fail "no 'waiting for 2 actors' line" ;;
  evaluator_bad_input)
    bin=$evaluator
    ev=(run --run-id "cli-$$" --dds-domain $(($$ % 200 + 10)) --basin-model "$model")
    expect_error "run-id" run --run-dir "$tmp/ev" --basin-model "$model"
    expect_error "rollouts" "${ev[@]}" --run-dir "$tmp/ev" --eval-rollouts 0
    expect_error "idle" "${ev[@]}" --run-dir "$tmp/ev" --idle-timeout -1
    mkdir -p "$tmp/ev"
    echo "kept" >"$tmp/ev/eval.csv"
    expect_error "already holds evaluations" "${ev[@]}" --run-dir "$tmp/ev"
    [[ $(cat "$tmp/ev/eval.csv") == kept ]] || fail "eval.csv was overwritten"
    # No learner: a clear error after the idle timeout, what was done is kept.
    run "${ev[@]}" --run-dir "$tmp/ev2" --idle-timeout 0.5
    [[ $status -eq 1 ]] || fail "no learner: exit status $status, expected 1"
    grep -q "no policy from the learner" "$tmp/err" || fail "no 'no policy' message"
    [[ -s $tmp/ev2/evaluator.json ]] || fail "no evaluator.json"
    jq -e '.received == 0 and .evaluated == 0 and .finished == false' "$tmp/ev2/evaluator.json" \
      >/dev/null || fail "evaluator.json: $(cat "$tmp/ev2/evaluator.json")" ;;
  constraint_flags)
    # Each bad constraint: one line naming it, exit 2, before any training.
    while IFS='|' read -r pattern args; do
      read -ra a <<<"$args"
      expect_error "$pattern" "${quick[@]}" "${a[@]}"
      [[ ! -e $tmp/run/config.toml ]] || fail "a refused constraint left a run ($args)"
    done <<'EOF'
attractor-learner: --impulse-budget must be a finite number > 0 \(got 0\)|--impulse-budget 0
attractor-learner: --impulse-budget must be a finite number > 0 \(got -2\)|--impulse-budget -2
attractor-learner: --impulse-budget must be a finite number > 0 \(got inf\)|--impulse-budget inf
attractor-learner: --slew-limit must be a finite number > 0 \(got 0\)|--slew-limit 0
attractor-learner: --slew-limit must be a finite number > 0 \(got nan\)|--slew-limit nan
attractor-learner: --limit-penalty must be a finite number >= 0 \(got -1\)|--limit-penalty -1 --state-limit x=-9:9
attractor-learner: --state-limit: unknown variable 'y' \(known: x, v\)|--state-limit y=0:1
attractor-learner: --state-limit x: LO must be < HI \(got 2:1\)|--state-limit x=2:1
attractor-learner: --state-limit x: LO must be < HI \(got 1:1\)|--state-limit x=1:1
attractor-learner: --state-limit 'x=1': expected NAME=LO:HI|--state-limit x=1
attractor-learner: --state-limit 'x=a:1': 'a' is not a number|--state-limit x=a:1
attractor-learner: --state-limit 'v=-inf:1': '-inf' is not a finite number|--state-limit v=-inf:1
attractor-learner: --state-limit: variable 'x' limited twice|--state-limit x=-1:1 --state-limit x=-2:2
attractor-learner: --bound-schedule must start at time 0 \(starts at 1\)|--bound-schedule 1:4
attractor-learner: --bound-schedule times must be strictly increasing \(2 after 3\)|--bound-schedule 0:4,3:2,2:1
attractor-learner: --bound-schedule bound at t=2 must be a finite number > 0 \(got 0\)|--bound-schedule 0:4,2:0
attractor-learner: --bound-schedule '0:4,x': 'x' is not T:F|--bound-schedule 0:4,x
attractor-learner: --bound-schedule '0:4,2:nan': 'nan' is not a finite number|--bound-schedule 0:4,2:nan
attractor-learner: --bound-schedule drops from 4 to 1 at t=5, more than --slew-limit 1 allows|--bound-schedule 0:4,5:1 --slew-limit 1
EOF
    ;;
  randomize_flags)
    # Each bad --randomize: one line naming it, exit 2, before any training
    # (the attractors' persistence after the basin model is loaded, still
    # before the run directory exists).
    while IFS='|' read -r pattern args; do
      read -ra a <<<"$args"
      expect_error "$pattern" "${quick[@]}" "${a[@]}"
      [[ ! -e $tmp/run ]] || fail "a refused --randomize left a run directory ($args)"
    done <<'EOF'
attractor-learner: --randomize 'gama=\*0.9:1.1': unknown parameter 'gama' \(did you mean 'gamma'\?\)$|--randomize gama=*0.9:1.1
attractor-learner: --randomize 'gamma=1.2:0.8': LO > HI$|--randomize gamma=1.2:0.8
attractor-learner: --randomize 'gamma=\*1.1:0.9': LO > HI$|--randomize gamma=*1.1:0.9
attractor-learner: --randomize 'gamma=nan:1': 'nan' is not a finite number$|--randomize gamma=nan:1
attractor-learner: --randomize 'delta=0:inf': 'inf' is not a finite number$|--randomize delta=0:inf
attractor-learner: --randomize 'gamma=x:1': 'x' is not a number$|--randomize gamma=x:1
attractor-learner: --randomize 'gamma': expected NAME=LO:HI|--randomize gamma
attractor-learner: --randomize 'gamma=1': expected NAME=LO:HI|--randomize gamma=1
attractor-learner: --randomize 'gamma=1:1.1': 'gamma' given twice$|--randomize gamma=*0.9:1.1 --randomize gamma=1:1.1
attractor-learner: --randomize 'omega=\*-1:1': the system refuses omega=-1.4: |--randomize omega=*-1:1
attractor-learner: --randomize: at omega=.* do not persist as two|--randomize omega=*0.9:1.2
attractor-learner: --randomize: the reward is the drawn system's ground truth; --reward boundary-truth does not apply$|--randomize gamma=*0.9:1.1 --reward boundary-truth
EOF
    expect_error "attractor-learner: --randomize: an empty item \(expected NAME=LO:HI\)$" \
      "${quick[@]}" --randomize ""
    [[ ! -e $tmp/run ]] || fail "an empty --randomize left a run directory"
    "$bin" --help | grep -q -- '--randomize' || fail "--randomize not in --help" ;;
  record_trajectories)
    # trajectories.pb: one record per training trajectory; a second run never
    # overwrites it.
    run "${quick[@]}" --bounds 4 --algo cem --cem-trajectories 5 --record-trajectories
    [[ $status -eq 0 ]] || fail "exit status $status"
    [[ -s $tmp/run/trajectories.pb ]] || fail "no trajectories.pb"
    rm "$tmp/run/config.toml" "$tmp/run/eval.csv" "$tmp/run/summary.json"
    expect_error "already holds a run \(trajectories.pb\)" "${quick[@]}" --bounds 4 \
      --record-trajectories ;;
  init_policy)
    # --init-policy / --init-critic: bad or mismatched files are one line and
    # exit 2 before any run directory exists; a fitting policy starts the run
    # and config.toml records it (the networks themselves: learner.Checkpoint.WarmStart*).
    run --in-process --basin-model "$model" --episodes 2 --eval-rollouts 20 --bounds 4 --algo cem \
      --seed 3 --run-dir "$tmp/src"
    [[ $status -eq 0 ]] || fail "source run: exit status $status"
    p=$tmp/src/policy-F4.pb
    expect_error "learner: --init-policy '$tmp/missing.pb'.*cannot read" "${quick[@]}" --init-policy "$tmp/missing.pb"
    [[ ! -e $tmp/run ]] || fail "a run directory was created"
    printf 'not a policy' >"$tmp/junk.pb"
    expect_error "learner: --init-policy '$tmp/junk.pb'" "${quick[@]}" --algo cem --init-policy "$tmp/junk.pb"
    expect_error "learner: --init-policy '$p'.*" "${quick[@]}" --algo ddpg --init-policy "$p"
    [[ ! -e $tmp/run ]] || fail "a run directory was created"
    expect_error "learner: --init-critic is for ddpg" "${quick[@]}" --algo cem --init-critic "$p"
    expect_error "learner: --init-critic '$p'" "${quick[@]}" --algo ddpg --init-critic "$p"
    [[ ! -e $tmp/run ]] || fail "a run directory was created"
    run --in-process --basin-model "$model" --episodes 1 --eval-rollouts 20 --bounds 4 --algo cem \
      --seed 3 --init-policy "$p" --run-dir "$tmp/run"
    [[ $status -eq 0 ]] || fail "warm-started run: exit status $status"
    grep -qF "init_policy = \"$p\"" "$tmp/run/config.toml" || fail "config.toml lacks init_policy"
    # --save-checkpoint: an in-process DDPG run leaves checkpoint.pb, whose
    # critic --init-critic takes (with its actor as --init-policy).
    run --in-process --basin-model "$model" --episodes 2 --eval-rollouts 4 --bounds 4 --algo ddpg \
      --seed 3 --save-checkpoint --run-dir "$tmp/ddpg"
    [[ $status -eq 0 ]] || fail "ddpg --save-checkpoint: exit status $status"
    for f in checkpoint.pb summary.json eval.csv config.toml policy-F4.pb; do
      [[ -s $tmp/ddpg/$f ]] || fail "--save-checkpoint run lacks $f"
    done
    run --in-process --basin-model "$model" --episodes 1 --eval-rollouts 4 --bounds 4 --algo ddpg \
      --seed 3 --init-policy "$tmp/ddpg/policy-F4.pb" --init-critic "$tmp/ddpg/checkpoint.pb" \
      --run-dir "$tmp/warm"
    [[ $status -eq 0 ]] || fail "ddpg warm start with a critic: exit status $status"
    grep -qF "init_critic = \"$tmp/ddpg/checkpoint.pb\"" "$tmp/warm/config.toml" ||
      fail "config.toml lacks init_critic"
    ;;
  help) run --help; [[ $status -eq 0 ]] || fail "--help exit $status" ;;
  *) echo "unknown case $case_name" >&2; exit 1 ;;
esac
