#!/usr/bin/env bash
# `attractor-evaluator serve` without a browser: bad input (one line, exit 2)
# and the JSON endpoints on a real in-process run.
#   serve_cli_test.sh EVALUATOR LEARNER MODEL CASE [ACTOR]
# CASE:
#   no_source        neither RUN_DIR nor --run-id
#   missing_dir      a RUN_DIR that does not exist
#   not_a_dir        a RUN_DIR that is a file
#   bad_listen       --listen without a port, with a host name, with port 70000
#   domain_alone     --dds-domain without --run-id; --dds-security without credentials
#   secured          a secured distributed CEM run (deploy/security): serve
#                    --run-id with its credentials (identity "client") shows
#                    its evaluations from DDS, each one a row of eval.csv;
#                    serve without credentials sees "no data yet"
#   port_in_use      a second server on the first one's port
#   off_loopback     --listen 192.0.2.1:8080 (TEST-NET, not this host's): the
#                    no-authentication warning, then the bind fails (nothing
#                    is ever bound off loopback here)
#   api              a finished in-process CEM run, an empty run directory and a
#                    run id nobody publishes, served on 127.0.0.1: /api/runs,
#                    /eval (equal to eval.csv by column name), /status
#                    (completed, the success table of summary.json), "no data
#                    yet" for the others, answered at once
#   interrupted      a distributed DDPG run whose evaluator is stopped (SIGINT)
#                    mid-run: summary.json without the learner's final policy
#                    (evaluator.json finished: false) is shown "interrupted",
#                    with its success table
set -euo pipefail
evaluator=$1 learner=$2 model=$3 case=$4 actor=${5:-}
# shellcheck source=tests/process_lib.sh
source "$(dirname "${BASH_SOURCE[0]}")/../process_lib.sh"
deadline=$((SECONDS + 50))

# Runs serve with ARGS, expects exit 2 and one line on stderr containing TEXT.
expect_bad() {  # TEXT ARGS...
  local text=$1 rc=0
  shift
  timeout 20 "$evaluator" serve "$@" >"$tmp/out" 2>"$tmp/err" || rc=$?
  ((rc == 2)) || fail "serve $*: exit $rc, expected 2 ($(cat "$tmp/err"))"
  [[ $(wc -l <"$tmp/err") -eq 1 ]] || fail "serve $*: stderr is not one line: $(cat "$tmp/err")"
  grep -qF -- "$text" "$tmp/err" || fail "serve $*: '$(cat "$tmp/err")' does not say '$text'"
  echo "serve $*: $(cat "$tmp/err")"
}

# Starts serve ARGS in the background; sets url (read from its first line).
start_serve() {
  "$evaluator" serve "$@" >"$tmp/serve.out" 2>"$tmp/serve.log" &
  serve_pid=$!
  pids+=("$serve_pid")
  while ! grep -q '^serving http' "$tmp/serve.out" 2>/dev/null; do
    kill -0 "$serve_pid" 2>/dev/null || fail "serve exited: $(cat "$tmp/serve.log")"
    ((SECONDS < deadline)) || fail "serve did not start"
    sleep 0.1
  done
  url=$(sed -n 's/^serving \(http[^ ]*\).*/\1/p' "$tmp/serve.out")
  url=${url%/}
}

get() { curl -sS -m 5 --fail "$url$1"; }

case "$case" in
  no_source) expect_bad "needs a RUN_DIR or --run-id" ;;
  missing_dir) expect_bad "does not exist" "$tmp/nowhere" ;;
  not_a_dir)
    touch "$tmp/file"
    expect_bad "is not a directory" "$tmp/file"
    ;;
  bad_listen)
    mkdir "$tmp/run"
    expect_bad "no port" "$tmp/run" --listen 127.0.0.1
    expect_bad "not a dotted IPv4 address" "$tmp/run" --listen example.com:80
    expect_bad "[0, 65535]" "$tmp/run" --listen 127.0.0.1:70000
    ;;
  domain_alone)
    mkdir "$tmp/run"
    expect_bad "--dds-domain needs --run-id" "$tmp/run" --dds-domain 3
    expect_bad "is missing" "$tmp/run" --run-id r --dds-security "$tmp/no-credentials"
    ;;
  port_in_use)
    mkdir "$tmp/run"
    start_serve "$tmp/run" --listen 127.0.0.1:0
    port=${url##*:}
    port=${port%/}
    expect_bad "Address already in use" "$tmp/run" --listen "127.0.0.1:$port"
    get /api/runs >/dev/null || fail "the first server stopped answering"
    ;;
  off_loopback)
    mkdir "$tmp/run"
    rc=0
    timeout 20 "$evaluator" serve "$tmp/run" --listen 192.0.2.1:8080 >"$tmp/out" 2>"$tmp/err" || rc=$?
    cat "$tmp/err"
    ((rc == 2)) || fail "exit $rc, expected 2"
    grep -q "WARNING: listening on 192.0.2.1, not loopback: the page has no authentication" \
      "$tmp/err" || fail "no warning"
    grep -q "cannot listen on 192.0.2.1:8080" "$tmp/err" || fail "no bind error"
    [[ $(wc -l <"$tmp/err") -eq 2 ]] || fail "expected the warning and one error line"
    ;;
  api)
    "$learner" --in-process --algo cem --bounds 4,2 --episodes 3 --eval-rollouts 10 \
      --basin-model "$model" --run-dir "$tmp/done" >"$tmp/learner.out" 2>"$tmp/learner.log" ||
      fail "the learner failed"
    mkdir "$tmp/empty"
    start_serve "$tmp/done" "$tmp/empty" --run-id "nobody-$$" --dds-domain $(($$ % 200 + 10)) \
      --listen 127.0.0.1:0
    grep -q WARNING "$tmp/serve.log" && fail "a loopback server warned"
    get /api/runs >"$tmp/runs.json"
    jq -c . "$tmp/runs.json"
    [[ $(jq -r '[.[].name] | join(",")' "$tmp/runs.json") == "done,empty,nobody-$$" ]] ||
      fail "runs: $(cat "$tmp/runs.json")"
    # Every row and column of eval.csv, by name, equals /eval's.
    get /api/runs/done/eval >"$tmp/eval.json"
    /usr/bin/python3 - "$tmp/done/eval.csv" "$tmp/eval.json" <<'EOF' || fail "eval differs"
import csv, json, sys
rows = list(csv.DictReader(open(sys.argv[1])))
got = json.load(open(sys.argv[2]))
cols = got["columns"]
assert len(rows) == len(got["rows"]) == 6, (len(rows), len(got["rows"]))
for want, have in zip(rows, got["rows"]):
    for name, value in zip(cols, have):
        assert abs(float(want[name]) - value) <= 1e-9 * max(1, abs(value)), (name, want[name], value)
print(f"/eval equals eval.csv: {len(rows)} rows x {len(cols)} columns")
EOF
    get "/api/runs/done/eval?from=4" | jq -e '.from == 4 and (.rows | length) == 2' >/dev/null ||
      fail "eval?from=4"
    get /api/runs/done/status >"$tmp/status.json"
    jq -e '.state == "completed"' "$tmp/status.json" >/dev/null || fail "status: $(cat "$tmp/status.json")"
    jq -e --slurpfile s "$tmp/done/summary.json" \
      '[.summary.stages[] | [.bound, .verified_success, .episodes]] ==
       [$s[0].stages[] | [.bound, .verified_success, .episodes]]' "$tmp/status.json" >/dev/null ||
      fail "success table differs from summary.json"
    for run in empty "nobody-$$"; do
      get "/api/runs/$run/status" | jq -e '.state == "no data yet" and .points == 0' >/dev/null ||
        fail "$run: not 'no data yet'"
      get "/api/runs/$run/eval" | jq -e '.rows == []' >/dev/null || fail "$run: rows"
    done
    curl -sS -m 5 -o /dev/null -w '%{http_code}' "$url/api/runs/missing/status" | grep -q 404 ||
      fail "an unknown run is not 404"
    # (Into files: a reader that stops early would fail curl under pipefail.)
    get / >"$tmp/page.html"
    grep -q '<script src="/vendor/uPlot.iife.min.js">' "$tmp/page.html" || fail "no page"
    get /vendor/uPlot.iife.min.js >"$tmp/uplot.js"
    cmp -s "$tmp/uplot.js" "$(dirname "${BASH_SOURCE[0]}")/../../evaluator/web/vendor/uPlot.iife.min.js" ||
      fail "/vendor/uPlot.iife.min.js is not the vendored file"
    # The first SSE bytes arrive at once.
    curl -sS -m 3 -N "$url/api/events" >"$tmp/sse.txt" 2>/dev/null || true
    grep -q '^retry: 1000' "$tmp/sse.txt" || fail "no SSE stream"
    kill -INT "$serve_pid"
    rc=0
    wait "$serve_pid" || rc=$?
    ((rc == 0 || rc == 130)) || fail "serve exited $rc on SIGINT"
    echo "api: ok"
    ;;
  secured)
    domain=$(($$ % 200 + 10))
    run_id="secured-$$"
    "$(dirname "${BASH_SOURCE[0]}")/../../deploy/security" init "$tmp/creds" --actors 1 >/dev/null
    common=(--run-id "$run_id" --dds-domain "$domain" --basin-model "$model" --idle-timeout 20
      --dds-security "$tmp/creds")
    # With credentials (identity "client"), and without.
    start_serve --run-id "$run_id" --dds-domain "$domain" --dds-security "$tmp/creds" --listen 127.0.0.1:0
    secured_url=$url
    mv "$tmp/serve.out" "$tmp/serve-secured.out"
    start_serve --run-id "$run_id" --dds-domain "$domain" --listen 127.0.0.1:0
    open_url=$url
    # Secured participants start a second apart (README "DDS Security").
    sleep 1
    "$learner" "${common[@]}" --algo cem --bounds 4 --episodes 10 --seed 1 --run-dir "$tmp/run" \
      >"$tmp/learner.out" 2>"$tmp/learner.log" &
    learner_pid=$!
    pids+=("$learner_pid")
    sleep 1
    "$evaluator" run "${common[@]}" --eval-rollouts 10 --run-dir "$tmp/run" \
      >"$tmp/evaluator.out" 2>"$tmp/evaluator.log" &
    evaluator_pid=$!
    pids+=("$evaluator_pid")
    sleep 1
    "$actor" "${common[@]}" --actor-id 0 --envs 15 --seed 1 2>"$tmp/actor0.log" &
    pids+=($!)
    wait_exit learner "$learner_pid"
    wait_exit evaluator "$evaluator_pid"
    sleep 2
    url=$secured_url
    get "/api/runs/$run_id/eval" >"$tmp/secured.json"
    url=$open_url
    get "/api/runs/$run_id/status" >"$tmp/open.json"
    /usr/bin/python3 - "$tmp/run/eval.csv" "$tmp/secured.json" <<'EOF' || fail "the secured dashboard's curve"
import csv, json, sys
rows = list(csv.DictReader(open(sys.argv[1])))
got = json.load(open(sys.argv[2]))
cols = got["columns"]
assert got["rows"], "no evaluation from DDS"
want = [(float(r["bound"]), float(r["verified_success"]), float(r["mean_return"])) for r in rows]
for have in got["rows"]:
    h = dict(zip(cols, have))
    key = (h["bound"], h["verified_success"], h["mean_return"])
    assert any(abs(key[0] - w[0]) < 1e-9 and abs(key[1] - w[1]) < 1e-9 and
               abs(key[2] - w[2]) <= 1e-6 * max(1, abs(w[2])) for w in want), key
print(f"secured dashboard: {len(got['rows'])} evaluations from DDS, each a row of eval.csv ({len(rows)} rows)")
EOF
    jq -e '.state == "no data yet" and .points == 0' "$tmp/open.json" >/dev/null ||
      fail "a dashboard without credentials saw the secured run: $(jq -c '{state, points}' "$tmp/open.json")"
    echo "without credentials: $(jq -c '{state, points}' "$tmp/open.json")"
    ;;
  interrupted)
    domain=$(($$ % 200 + 10))
    dds=(--run-id "interrupted-$$" --dds-domain "$domain" --basin-model "$model" --idle-timeout 20)
    "$evaluator" run "${dds[@]}" --eval-rollouts 10 --no-report --run-dir "$tmp/run" \
      >"$tmp/evaluator.out" 2>"$tmp/evaluator.log" &
    evaluator_pid=$!
    pids+=("$evaluator_pid")
    "$learner" "${dds[@]}" --algo ddpg --bounds 4 --episodes 2000 --run-dir "$tmp/run" \
      >"$tmp/learner.out" 2>"$tmp/learner.log" &
    pids+=($!)
    "$actor" "${dds[@]}" --actor-id 0 --envs 1 2>"$tmp/actor0.log" &
    pids+=($!)
    until [[ -s $tmp/run/eval.csv && $(wc -l <"$tmp/run/eval.csv") -ge 4 ]]; do
      ((SECONDS < deadline)) || fail "no evaluations"
      sleep 0.1
    done
    kill -INT "$evaluator_pid"
    rc=0
    wait "$evaluator_pid" || rc=$?
    echo "evaluator stopped mid-run (exit $rc)"
    jq -e '.finished == false' "$tmp/run/evaluator.json" >/dev/null || fail "evaluator.json finished"
    start_serve "$tmp/run" --listen 127.0.0.1:0
    get /api/runs/run/status >"$tmp/status.json"
    jq -c '{state, reason, stages: [.summary.stages[] | {bound, verified_success}]}' "$tmp/status.json"
    jq -e '.state == "interrupted" and (.summary.stages | length) == 1' "$tmp/status.json" \
      >/dev/null || fail "not interrupted: $(cat "$tmp/status.json")"
    ;;
  *) fail "unknown case $case" ;;
esac
