# shellcheck shell=bash disable=SC2154
# Sourced (not run) by the multi-host role scripts deploy/actor, deploy/learner,
# deploy/evaluator (and, for need, deploy/discovery-server),
# which document their flags and environment variables. The caller sets me (its
# name in messages, e.g. deploy/actor) and runs under set -euo pipefail.
#
#   need FLAG ARGS...        exit 2 unless FLAG has a value (ARGS: "$@" of the parse loop)
#   role_parse PROGRAM ARGS...   the shared flags and environment of a DDS role:
#                            --run-id/ATTRACTOR_RUN_ID, --dds-domain/ATTRACTOR_DDS_DOMAIN (0),
#                            --discovery-server/ATTRACTOR_DISCOVERY_SERVER or
#                            --peers/ATTRACTOR_PEERS (ADDR[,ADDR...]: no server,
#                            for secured runs), --interface/ATTRACTOR_INTERFACE,
#                            --bin/ATTRACTOR_BIN (<repo>/build/bin); checks them and
#                            that bin/PROGRAM exists (exit 2 otherwise). Sets run_id,
#                            domain, servers, peers, iface, bin, exe, args (every
#                            other argument, in order: --dds-security DIR or
#                            --dds-insecure among them) and extra (ATTRACTOR_FLAGS
#                            split on spaces, then what ATTRACTOR_SECURITY and
#                            ATTRACTOR_DDS_IDENTITY say, unless the arguments
#                            or ATTRACTOR_FLAGS already choose: ATTRACTOR_SECURITY
#                            "insecure" adds --dds-insecure, a folder adds
#                            --dds-security DIR (deploy/security init);
#                            ATTRACTOR_DDS_IDENTITY adds --dds-identity NAME).
#   role_given FLAG          FLAG is among args or extra
#   role_exec [SUBCOMMAND...]    prints and execs exe [SUBCOMMAND] with the shared
#                            DDS flags, then extra, then args
#   role_print_exec CMD...   prints "$me: CMD..." to stderr, then execs CMD

need() { [[ $# -ge 2 ]] || { echo "$me: $1 needs a value" >&2; exit 2; }; }

role_parse() {
  local program=$1
  shift
  repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
  run_id=${ATTRACTOR_RUN_ID:-}
  domain=${ATTRACTOR_DDS_DOMAIN:-0}
  servers=${ATTRACTOR_DISCOVERY_SERVER:-}
  peers=${ATTRACTOR_PEERS:-}
  iface=${ATTRACTOR_INTERFACE:-}
  bin=${ATTRACTOR_BIN:-$repo/build/bin}
  args=()
  while (($#)); do
    case $1 in
      --run-id) need "$@"; run_id=$2; shift 2 ;;
      --dds-domain) need "$@"; domain=$2; shift 2 ;;
      --discovery-server) need "$@"; servers=$2; shift 2 ;;
      --peers) need "$@"; peers=$2; shift 2 ;;
      --interface) need "$@"; iface=$2; shift 2 ;;
      --bin) need "$@"; bin=$2; shift 2 ;;
      *) args+=("$1"); shift ;;
    esac
  done
  [[ -n $run_id ]] || { echo "$me: give --run-id ID (or ATTRACTOR_RUN_ID)" >&2; exit 2; }
  [[ -n $servers || -n $peers ]] ||
    { echo "$me: give --discovery-server ADDR:PORT (or ATTRACTOR_DISCOVERY_SERVER), or --peers ADDR,... (or ATTRACTOR_PEERS)" >&2; exit 2; }
  [[ -z $servers || -z $peers ]] || { echo "$me: give either --discovery-server or --peers, not both" >&2; exit 2; }
  [[ -n $iface ]] || { echo "$me: give --interface ADDR, this host's address (or ATTRACTOR_INTERFACE)" >&2; exit 2; }
  exe=$bin/$program
  [[ -x $exe ]] || { echo "$me: $exe not found; build first (deploy/test, or cmake --build build)" >&2; exit 2; }
  extra=()
  if [[ -n ${ATTRACTOR_FLAGS:-} ]]; then
    # shellcheck disable=SC2206
    extra+=(${ATTRACTOR_FLAGS})
  fi
  # The security choice of the systemd units (deploy/systemd): flags win.
  local security=${ATTRACTOR_SECURITY:-}
  if [[ -n $security ]] && ! role_given --dds-security && ! role_given --dds-insecure; then
    if [[ $security == insecure ]]; then
      extra+=(--dds-insecure)
    else
      [[ -d $security ]] ||
        { echo "$me: ATTRACTOR_SECURITY: '$security' is neither 'insecure' nor a credentials folder" >&2; exit 2; }
      extra+=(--dds-security "$security")
    fi
  fi
  if [[ -n ${ATTRACTOR_DDS_IDENTITY:-} ]] && ! role_given --dds-identity; then
    extra+=(--dds-identity "$ATTRACTOR_DDS_IDENTITY")
  fi
}

role_given() { [[ " ${args[*]} ${extra[*]} " == *" $1"* ]]; }

role_print_exec() {
  echo "$me: $*" >&2
  exec "$@"
}

# shellcheck disable=SC2120
role_exec() {
  local discovery=(--dds-discovery-server "$servers")
  [[ -n $peers ]] && discovery=(--dds-peers "$peers")
  role_print_exec "$exe" "$@" --run-id "$run_id" --dds-domain "$domain" "${discovery[@]}" \
    --dds-interface "$iface" "${extra[@]}" "${args[@]}"
}
