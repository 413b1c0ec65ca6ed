#!/usr/bin/env bash
# Shell-level tests of `attractor-evaluator basins`: basins_cli_test.sh BINARY CASE.
# Error cases check exit status 2, a one-line stderr naming the offending input
# and that no model is left under the final name; positive cases check exit
# status 0 and the output; interrupt_resume sends SIGINT to the real process.
set -u
bin=$1
case_name=$2
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

source "$(dirname "${BASH_SOURCE[0]}")/../cli_lib.sh"

no_model() { [[ ! -e "$tmp/m.pb" ]] || fail "a model was left at $tmp/m.pb"; }

build_small() {
  expect_ok basins build --grid 6 --check-samples 20 --no-progress --out "$tmp/m.pb" "$@"
}

# Runs a build of "$@" (out: $tmp/m.pb), interrupts it with SIGINT once its
# progress on stderr matches $progress (bounded at 30 s), and checks that it
# exited 130 with a partial file and no model.
interrupt_build() {
  local progress=$1
  shift
  "$bin" "$@" --out "$tmp/m.pb" >"$tmp/out" 2>"$tmp/err" &
  local pid=$!
  for _ in $(seq 1 300); do
    grep -q "$progress" "$tmp/err" 2>/dev/null && break
    kill -0 "$pid" 2>/dev/null || break
    sleep 0.1
  done
  kill -INT "$pid"
  wait "$pid"
  status=$?
  [[ $status -eq 130 ]] || fail "exit status $status after SIGINT, expected 130 (finished too soon?)"
  grep -q "rerun the same command to resume" "$tmp/err" || fail "no resume hint"
  [[ -f "$tmp/m.pb.partial" ]] || fail "no partial file saved"
  no_model
}

# A build of a 40^3 grid in chunks of 64 points (its grid labeling takes about
# 1.5 s on one core), interrupted once labeling has visibly started.
build_interrupted() {
  interrupt_build "labeling [0-9]" basins build --grid 40 --chunk 64 --check-samples 100 "$@"
}

# A small adaptive build: 3000 labels in batches of 500.
adaptive_args=(basins build --method adaptive --max-labels 3000 --initial-labels 500
               --batch-labels 500 --held-out 300 --check-samples 100 --chunk 64)

case $case_name in
  adaptive_build_info_check)
    expect_ok "${adaptive_args[@]}" --no-progress --out "$tmp/m.pb"
    grep -Eq "^adaptive: 3000 labeled simulations \(300 held out\) and [0-9]+ states on their trajectories" \
      "$tmp/out" || fail "no adaptive summary"
    grep -Eq "^estimated accuracy \(held-out\) 0\.[0-9]+ \([0-9]+/300, 95% CI" "$tmp/out" ||
      fail "no held-out estimate"
    [[ ! -e "$tmp/m.pb.partial" ]] || fail "partial file left behind"
    expect_ok basins info "$tmp/m.pb" --json
    jq -e '.classifier == "adaptive" and .labels_used == 3000 and .dimension == 3 and
           .attractors == ["SA", "LA"] and .estimated_accuracy > 0.9 and .estimated_accuracy <= 1 and
           .estimated_accuracy_ci95[0] <= .estimated_accuracy and
           .estimated_accuracy_ci95[1] >= .estimated_accuracy and (.rounds | length) >= 2' \
      "$tmp/out" >/dev/null || fail "basins info --json: $(cat "$tmp/out")"
    expect_ok basins info "$tmp/m.pb"
    grep -q "labels used 3000" "$tmp/out" || fail "basins info text"
    expect_ok basins check "$tmp/m.pb" --samples 200 --json
    jq -e '.classifier == "adaptive" and .random.accuracy >= 0.9' "$tmp/out" >/dev/null ||
      fail "adaptive model below 0.9 on random states: $(cat "$tmp/out")"
    printf -- '-1.05 0.22 0\n3.18 6.9 0\n' >"$tmp/in"
    expect_ok basins classify "$tmp/m.pb"
    [[ $(cat "$tmp/out") == $'SA\nLA' ]] || fail "adaptive classify did not print SA, LA"
    # A grid model's info: its labels and build-time accuracy.
    build_small
    expect_ok basins info "$tmp/m.pb" --json
    jq -e '.classifier == "fast" and .labels_used >= 216 and .dimension == 3' "$tmp/out" \
      >/dev/null || fail "grid model info: $(cat "$tmp/out")" ;;
  adaptive_interrupt_resume)
    # The same build uninterrupted, then interrupted and resumed: the same model.
    expect_ok "${adaptive_args[@]}" --no-progress --out "$tmp/whole.pb"
    expect_ok basins info "$tmp/whole.pb" --json
    jq -c '.rounds' "$tmp/out" >"$tmp/whole.rounds"
    interrupt_build "^adaptive: [0-9]" "${adaptive_args[@]}"
    expect_ok "${adaptive_args[@]}" --no-progress --out "$tmp/m.pb"
    grep -Eq "resuming from .*: [0-9]+ labels" "$tmp/err" || fail "did not resume"
    expect_ok basins info "$tmp/m.pb" --json
    [[ $(jq -c '.rounds' "$tmp/out") == "$(cat "$tmp/whole.rounds")" ]] ||
      fail "resumed build differs from the uninterrupted one"
    [[ ! -e "$tmp/m.pb.partial" ]] || fail "partial file left behind" ;;
  adaptive_bad_max_labels)
    expect_error "max-labels 100 is below the initial sample plus the held-out states" \
      basins build --method adaptive --max-labels 100 --out "$tmp/m.pb"; no_model ;;
  adaptive_bad_target)
    expect_error "target-accuracy must be in \(0, 1\)" basins build --method adaptive \
      --target-accuracy 1.5 --out "$tmp/m.pb"; no_model
    expect_error "target-accuracy must be in \(0, 1\)" basins build --method adaptive \
      --target-accuracy 0 --out "$tmp/m.pb"; no_model ;;
  adaptive_bad_method)
    expect_error "method" basins build --method octree --out "$tmp/m.pb"; no_model
    expect_error "leave --classifier out" basins build --method adaptive --classifier svm \
      --out "$tmp/m.pb"; no_model ;;
  info_corrupted)
    build_small
    printf '\xff' | dd of="$tmp/m.pb" bs=1 seek=150 conv=notrunc status=none
    expect_error "m\.pb.*corrupted" basins info "$tmp/m.pb" ;;
  grid_one) expect_error "grid size must be >= 2" basins build --grid 1 --out "$tmp/m.pb"; no_model ;;
  grid_zero) expect_error "grid size must be >= 2" basins build --grid 0 --out "$tmp/m.pb"; no_model ;;
  grid_not_number) expect_error "'abc'" basins build --grid abc --out "$tmp/m.pb"; no_model ;;
  grid_too_large)
    expect_error "too large.*[0-9.]+ GiB" basins build --grid 2000 --out "$tmp/m.pb"; no_model ;;
  grid_too_many_labels)
    expect_error "27000000 labels \\(300x300x300\\) is too many to simulate" basins build --grid 300 \
      --out "$tmp/m.pb"; no_model ;;
  grid_wrong_axes) expect_error "2 sizes for 3 axes" basins build --grid 10,10 --out "$tmp/m.pb" ;;
  unknown_classifier)
    expect_error "'knn'.*fast, truth, svm" basins build --classifier knn --out "$tmp/m.pb"; no_model ;;
  refine_bad) expect_error "refine must be in" basins build --refine 9 --out "$tmp/m.pb"; no_model ;;
  svm_bad_gamma)
    expect_error "gamma" basins build --classifier svm --svm-gamma 0 --out "$tmp/m.pb"; no_model ;;
  svm_build_check_classify)
    expect_ok basins build --grid 12 --classifier svm --svm-c 10,100 --svm-gamma 3,10 --svm-train 1296 \
      --svm-validation 432 --check-samples 200 --no-progress --out "$tmp/m.pb"
    grep -Eq "svm: C [0-9.e+]+, gamma [0-9.e+]+, [0-9]+ support vectors from 1296 training" \
      "$tmp/out" || fail "no svm summary"
    grep -Eq "classifier svm: accuracy random 0\.[0-9]+ \(.*/200" "$tmp/out" ||
      fail "no svm accuracy figures"
    expect_ok basins check "$tmp/m.pb" --samples 100 --json
    jq -e '.classifier == "svm"' "$tmp/out" >/dev/null || fail "check did not load an svm model"
    jq -e '.random.accuracy >= 0.75' "$tmp/out" >/dev/null || fail "svm accuracy below 0.75"
    printf -- '-1.05 0.22 0\n3.18 6.9 0\n' >"$tmp/in"
    expect_ok basins classify "$tmp/m.pb"
    [[ $(cat "$tmp/out") == $'SA\nLA' ]] || fail "svm classify did not print SA, LA" ;;
  unwritable_dir)
    expect_error "cannot write.*/nonexistent-dir" basins build --grid 4 --out /nonexistent-dir/m.pb ;;
  out_is_directory) expect_error "is a directory" basins build --grid 4 --out "$tmp" ;;
  domain_unknown)
    expect_error "'q'.*x, v, phi" basins build --grid 4 --domain q=1:2 --out "$tmp/m.pb" ;;
  build_check_classify)
    expect_ok basins build --grid 10 --check-samples 200 --domain x=-8:8 --out "$tmp/m.pb"
    grep -q "labeled 1000 grid points (10x10x10)" "$tmp/out" || fail "no labeling summary"
    grep -Eq "accuracy random 0\.[0-9]+ \(.*/200" "$tmp/out" || fail "no accuracy figures"
    grep -q "labeling 1000/1000 (100.0%)" "$tmp/err" || fail "no progress line"
    [[ ! -e "$tmp/m.pb.partial" ]] || fail "partial grid left behind"
    expect_ok basins check "$tmp/m.pb" --samples 100 --json
    jq -e '.random | (.accuracy | type) == "number" and .accuracy >= 0 and .accuracy <= 1 and
                     (.correct | type) == "number" and .correct >= 0 and .samples == 100' \
      "$tmp/out" >/dev/null || fail "no random accuracy in JSON"
    jq -e '.boundary.accuracy | type == "number"' "$tmp/out" >/dev/null ||
      fail "no boundary accuracy in JSON"
    jq -e '(.latency_ns | type) == "number" and .latency_ns >= 0' "$tmp/out" >/dev/null ||
      fail "no latency in JSON"
    printf -- '-1.05 0.22 0\n# comment\n3.18 6.9 0\n' >"$tmp/in"
    expect_ok basins classify "$tmp/m.pb"
    [[ $(cat "$tmp/out") == $'SA\nLA' ]] || fail "classify did not print SA, LA"
    expect_ok basins build --grid 4 --classifier truth --check-samples 10 --out "$tmp/t.pb"
    expect_ok basins classify "$tmp/t.pb"
    [[ $(cat "$tmp/out") == $'SA\nLA' ]] || fail "truth classify did not print SA, LA" ;;
  interrupt_resume)
    build_interrupted
    expect_ok basins build --grid 40 --chunk 64 --check-samples 100 --out "$tmp/m.pb"
    grep -q "resuming from" "$tmp/err" || fail "did not resume"
    grep -Eq "\([0-9]+ resumed\)" "$tmp/out" || fail "no resumed count"
    [[ -f "$tmp/m.pb" ]] || fail "no model written"
    [[ ! -e "$tmp/m.pb.partial" ]] || fail "partial grid left behind" ;;
  partial_mismatch)
    build_interrupted
    expect_error "partial.*gamma.*delete it" basins build --grid 40 --chunk 64 --param gamma=0.9 \
      --out "$tmp/m.pb"
    expect_error "partial.*another grid" basins build --grid 41 --chunk 64 --out "$tmp/m.pb"
    no_model ;;
  check_other_param)
    build_small
    expect_error "gamma" basins check "$tmp/m.pb" --param gamma=0.9 ;;
  check_corrupted)
    build_small
    printf '\xff' | dd of="$tmp/m.pb" bs=1 seek=150 conv=notrunc status=none
    expect_error "m\.pb.*corrupted" basins check "$tmp/m.pb" ;;
  check_truncated)
    build_small
    head -c 200 "$tmp/m.pb" >"$tmp/cut.pb"
    expect_error "cut\.pb.*truncated" basins check "$tmp/cut.pb" ;;
  check_missing) expect_error "cannot read.*none\.pb" basins check "$tmp/none.pb" ;;
  classify_wrong_count)
    build_small
    printf '1 2\n' >"$tmp/in"
    expect_error "line 1" basins classify "$tmp/m.pb" ;;
  help_basins)
    expect_ok basins --help
    for word in build check classify; do grep -q "$word" "$tmp/out" || fail "no $word"; done
    expect_ok basins build --help
    grep -q -- "--grid" "$tmp/out" || fail "no --grid in build help" ;;
  plot_png)
    build_small
    expect_ok basins plot "$tmp/m.pb" --out "$tmp/b.png" --slices 4 --resolution 60
    [[ -s "$tmp/b.png" ]] || fail "no PNG written"
    [[ $(head -c 8 "$tmp/b.png" | od -An -tx1 | tr -d ' \n') == 89504e470d0a1a0a ]] ||
      fail "not a PNG signature"
    [[ $(head -n 1 "$tmp/b.csv") == phi,x,v,label,name ]] || fail "no CSV header"
    [[ $(wc -l <"$tmp/b.csv") -eq $((4 * 60 * 60 + 1)) ]] || fail "CSV row count"
    ls "$tmp" | grep -q 'tmp\.' && fail "temporary PNG left behind"
    expect_error "gnuplot not found.*gnuplot-nox" basins plot "$tmp/m.pb" --out "$tmp/c.png" \
      --gnuplot /nonexistent/gnuplot
    [[ ! -e "$tmp/c.png" ]] || fail "PNG written without gnuplot" ;;
  *) echo "unknown case $case_name" >&2; exit 1 ;;
esac
exit 0
