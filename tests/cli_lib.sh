# Helpers of the shell-level tests (sourced). The caller sets bin (the binary
# under test), case_name and tmp (a scratch directory it removes).
# run ARGS...          runs "$bin" ARGS with stdin from $tmp/in (empty unless
#                      written), stdout to $tmp/out, stderr to $tmp/err; sets status
# expect_error PATTERN ARGS...   exit status 2 and exactly one stderr line
#                      matching PATTERN (ERE)
# expect_ok ARGS...    exit status 0
# fail MESSAGE         prints the message, the output and the errors; exits 1
# csv_col, csv_awk     read CSV files by column name (tests/run_files.sh); JSON
#                      (run files, --json output) is read with jq
# shellcheck source=tests/run_files.sh
source "$(dirname "${BASH_SOURCE[0]}")/run_files.sh"

fail() {
  echo "FAIL [$case_name]: $*" >&2
  echo "--- stdout:" >&2; head -n 20 "$tmp/out" >&2
  echo "--- stderr:" >&2; cat "$tmp/err" >&2
  exit 1
}

run() {
  [[ -f "$tmp/in" ]] || : >"$tmp/in"
  "$bin" "$@" <"$tmp/in" >"$tmp/out" 2>"$tmp/err"
  status=$?
}

expect_error() {
  local pattern=$1
  shift
  run "$@"
  [[ $status -eq 2 ]] || fail "exit status $status, expected 2"
  [[ $(wc -l <"$tmp/err") -eq 1 ]] || fail "stderr is not exactly one line"
  grep -Eq "$pattern" "$tmp/err" || fail "stderr does not match '$pattern'"
}

expect_ok() {
  run "$@"
  [[ $status -eq 0 ]] || fail "exit status $status, expected 0"
}
