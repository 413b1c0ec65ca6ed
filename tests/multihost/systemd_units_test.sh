#!/usr/bin/env bash
# The systemd unit templates (deploy/systemd) and their secured drop-ins
# (deploy/systemd/secured/<unit>.d/secured.conf), as systemd would combine
# them: the Environment= lines of the unit, then of the drop-in (a later
# assignment wins, an empty one clears), %i the instance, ExecStartPre= and
# ExecStart= with the checkout path /opt/attractor-selection replaced by this
# repository. Each unit's ExecStart (a deploy/ role script) runs with
# ATTRACTOR_BIN pointing at stubs that print their arguments, so no DDS
# participant exists; the test checks the command the unit would run:
#   unsecured (the templates as shipped): --dds-discovery-server,
#     --dds-insecure, no --dds-security
#   secured (with the drop-in): --dds-peers, --dds-security <credentials
#     folder>, no discovery server, no --dds-insecure; the evaluator and the
#     actors wait 1 s before they start (ExecStartPre)
#   ATTRACTOR_SECURITY that is neither 'insecure' nor a folder: exit 2, one line
#   flags given to the role script win over ATTRACTOR_SECURITY
# Also `systemd-analyze verify` on each combined unit when it can run here.
#   systemd_units_test.sh REPO
set -euo pipefail
repo=$1
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }
mkdir -p "$tmp/bin" "$tmp/credentials"
for p in attractor-learner attractor-actor attractor-evaluator; do
  printf '#!/bin/sh\necho "%s $*"\n' "$p" >"$tmp/bin/$p"
  chmod +x "$tmp/bin/$p"
done

# KEY=VALUE lines of UNIT's [Service] Environment= (then the drop-in's), in order.
unit_env() {  # UNIT INSTANCE SECURED
  local files=("$repo/deploy/systemd/$1")
  (($3)) && files+=("$repo/deploy/systemd/secured/$1.d/secured.conf")
  local f
  for f in "${files[@]}"; do
    [[ -f $f ]] || fail "$f is missing"
    sed -n 's/^Environment=//p' "$f" | sed 's/^"\(.*\)"$/\1/; s/%i/'"$2"'/g'
  done
}
unit_key() {  # UNIT SECURED KEY: the last KEY= line (ExecStart, ExecStartPre)
  local files=("$repo/deploy/systemd/$1")
  (($2)) && files+=("$repo/deploy/systemd/secured/$1.d/secured.conf")
  cat "${files[@]}" | sed -n "s|^$3=||p" | tail -n 1 | sed "s|/opt/attractor-selection|$repo|g"
}

# Runs UNIT's ExecStart as systemd would (environment from nothing but the
# unit), plus EXTRA environment, and prints the command the stub received.
run_unit() {  # UNIT INSTANCE SECURED [VAR=VALUE...] [-- ARGS...]
  local unit=$1 instance=$2 secured=$3 exec
  shift 3
  local vars=() args=()
  while (($#)); do
    if [[ $1 == -- ]]; then shift; args=("$@"); break; fi
    vars+=("$1"); shift
  done
  exec=$(unit_key "$unit" "$secured" ExecStart)
  [[ -x $exec ]] || fail "$unit: ExecStart '$exec' is not executable"
  mapfile -t env_lines < <(unit_env "$unit" "$instance" "$secured")
  (cd "$tmp" && env -i PATH="$PATH" "${env_lines[@]}" ATTRACTOR_BIN="$tmp/bin" "${vars[@]}" \
    "$exec" "${args[@]}")
}

check() {  # TEXT PATTERN... (a leading ! negates)
  local text=$1 p
  shift
  for p in "$@"; do
    if [[ $p == '!'* ]]; then
      ! grep -qE -- "${p#!}" <<<"$text" || fail "'${p#!}' in: $text"
    else
      grep -qE -- "$p" <<<"$text" || fail "no '$p' in: $text"
    fi
  done
}

for unit in attractor-learner.service attractor-evaluator.service attractor-actor@.service; do
  # As shipped: a discovery-server run, --dds-insecure.
  out=$(run_unit "$unit" 3 0 2>/dev/null) || fail "$unit (unsecured) failed"
  check "$out" "--dds-discovery-server 10.0.0.1:11811" "--dds-insecure" "!--dds-security" "!--dds-peers"
  echo "$unit: $out"
  # With the secured drop-in, its credentials folder made to exist here.
  out=$(run_unit "$unit" 3 1 ATTRACTOR_SECURITY="$tmp/credentials" 2>/dev/null) ||
    fail "$unit (secured) failed"
  check "$out" "--dds-peers 10.0.0.2,10.0.0.3" "--dds-security $tmp/credentials" \
    "!--dds-insecure" "!--dds-discovery-server"
  echo "$unit + secured.conf: $out"
  # The drop-in's own folder, unchanged: the role script names it when missing.
  rc=0
  run_unit "$unit" 3 1 >/dev/null 2>"$tmp/err" || rc=$?
  security=$(unit_env "$unit" 3 1 | sed -n 's/^ATTRACTOR_SECURITY=//p' | tail -n 1)
  if [[ -d $security ]]; then
    ((rc == 0)) || fail "$unit: exit $rc with $security present"
  else
    ((rc == 2)) && (($(wc -l <"$tmp/err") == 1)) && grep -q "'$security' is neither" "$tmp/err" ||
      fail "$unit with a missing credentials folder: exit $rc, $(cat "$tmp/err")"
    echo "$unit + secured.conf, no $security here: $(cat "$tmp/err")"
  fi
  # Flags win over the environment.
  out=$(run_unit "$unit" 3 1 ATTRACTOR_SECURITY="$tmp/credentials" -- --dds-security /elsewhere 2>/dev/null) ||
    fail "$unit (flags) failed"
  check "$out" "--dds-security /elsewhere" "!--dds-security $tmp/credentials"
done
out=$(run_unit attractor-actor@.service 5 0 2>/dev/null)
check "$out" "--actor-id 5"
for unit in attractor-evaluator.service attractor-actor@.service; do
  [[ $(unit_key "$unit" 1 ExecStartPre) == "/bin/sleep 1" ]] ||
    fail "$unit + secured.conf: no 'ExecStartPre=/bin/sleep 1'"
done
[[ -z $(unit_key attractor-learner.service 1 ExecStartPre) ]] || fail "the learner waits before it starts"

# systemd's own check of the combined units (skipped when it cannot run here).
if command -v systemd-analyze >/dev/null; then
  mkdir -p "$tmp/units"
  for unit in attractor-learner.service attractor-evaluator.service attractor-actor@.service \
    attractor-discovery-server.service; do
    sed "s|/opt/attractor-selection|$repo|g" "$repo/deploy/systemd/$unit" >"$tmp/units/$unit"
    if [[ -f $repo/deploy/systemd/secured/$unit.d/secured.conf ]]; then
      mkdir -p "$tmp/units/$unit.d"
      cp "$repo/deploy/systemd/secured/$unit.d/secured.conf" "$tmp/units/$unit.d/"
    fi
  done
  verify=("$tmp/units/attractor-learner.service" "$tmp/units/attractor-evaluator.service"
    "$tmp/units/attractor-actor@3.service" "$tmp/units/attractor-discovery-server.service")
  cp "$tmp/units/attractor-actor@.service" "$tmp/units/attractor-actor@3.service"
  if SYSTEMD_UNIT_PATH="$tmp/units:" systemd-analyze verify --man=no "${verify[@]}" >"$tmp/verify" 2>&1; then
    echo "systemd-analyze verify: no complaint"
  elif grep -qiE "failed to (connect|initialize)|no such file or directory.*bus|not been booted" "$tmp/verify"; then
    echo "systemd-analyze verify cannot run here: $(head -n 1 "$tmp/verify")"
  else
    cat "$tmp/verify" >&2
    fail "systemd-analyze verify complained"
  fi
fi
echo "PASS: systemd units"
