#!/usr/bin/env bash
# The layering rule (README "Layout"): actor/, learner/ and evaluator/ include
# and link only common/** and themselves; common/ includes no role folder.
#   include_rule_test.sh SOURCE_DIR          check the tree
#   include_rule_test.sh --self-test         the check finds planted violations
set -euo pipefail

roles=(actor learner evaluator)

# Prints the violations in tree $1; exit status 1 if there are any.
check() {
  local src=$1 bad=0 role other
  for role in "${roles[@]}"; do
    [[ -d $src/$role ]] || continue
    for other in "${roles[@]}"; do
      [[ $other == "$role" ]] && continue
      # Includes of another role's headers.
      if grep -rnE "^\s*#\s*include\s+\"$other/" "$src/$role" --include='*.h' --include='*.cc'; then
        bad=1
      fi
      # Links to another role's libraries (attractor_<other>..., attractor_report is the evaluator's).
      local targets="attractor_${other}[a-z_]*"
      [[ $other == evaluator ]] && targets="attractor_(evaluator|report)[a-z_]*"
      if [[ -f $src/$role/CMakeLists.txt ]] &&
        grep -nE "target_link_libraries\(|^\s+(PUBLIC|PRIVATE|INTERFACE)?\s*attractor_" "$src/$role/CMakeLists.txt" |
        grep -E "\b${targets}\b" | sed "s|^|$role/CMakeLists.txt:|"; then
        bad=1
      fi
    done
  done
  # common/ depends on no role folder.
  if grep -rnE '^\s*#\s*include\s+"(actor|learner|evaluator)/' "$src/common" --include='*.h' --include='*.cc'; then
    bad=1
  fi
  return $bad
}

if [[ ${1:-} == --self-test ]]; then
  tmp=$(mktemp -d)
  trap 'rm -rf "$tmp"' EXIT
  mkdir -p "$tmp/actor" "$tmp/learner" "$tmp/evaluator" "$tmp/common"
  echo '#include "common/x.h"' >"$tmp/actor/ok.cc"
  echo 'target_link_libraries(attractor_actor_process PUBLIC attractor_rollout)' >"$tmp/actor/CMakeLists.txt"
  check "$tmp" >/dev/null || { echo "self-test: a clean tree was refused" >&2; exit 1; }
  for plant in 'actor/a.cc:#include "learner/cem.h"' 'evaluator/b.h:#include "actor/actor_process.h"' \
    'common/c.cc:#include "evaluator/commands.h"' \
    'learner/CMakeLists.txt:target_link_libraries(attractor_learner PUBLIC attractor_evaluator)'; do
    file=${plant%%:*} text=${plant#*:}
    cp -r "$tmp" "$tmp.case"
    echo "$text" >>"$tmp.case/$file"
    if check "$tmp.case" >/dev/null; then
      echo "self-test: not found: '$text' in $file" >&2
      rm -rf "$tmp.case"
      exit 1
    fi
    rm -rf "$tmp.case"
  done
  echo "self-test: all 4 planted violations found"
  exit 0
fi

src=${1:?usage: include_rule_test.sh SOURCE_DIR | --self-test}
if ! check "$src"; then
  echo "FAIL: role folders must include and link only common/** and themselves (README Layout)" >&2
  exit 1
fi
echo "include rule holds: actor/, learner/, evaluator/ use only common/ and themselves"
