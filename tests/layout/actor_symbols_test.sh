#!/usr/bin/env bash
# attractor-actor carries no learner algorithm and no libsvm: no CEM or DDPG
# symbols (nm -C), nothing of the learner's namespace, no libsvm symbol and no
# libsvm in its dynamic dependencies. A learner binary is checked the same way
# as a control: the patterns must find CEM and DDPG there.
set -euo pipefail
actor=$1 learner=$2
pattern='CemLearner|DdpgLearner|attractor::learner::|\bsvm_[a-z_]+\b'
symbols=$(nm -C "$actor")
if grep -E "$pattern" <<<"$symbols" | head -20; then
  echo "FAIL: $actor links learner or libsvm code (symbols above)" >&2
  exit 1
fi
if readelf -d "$actor" | grep -E 'NEEDED.*libsvm'; then
  echo "FAIL: $actor needs libsvm" >&2
  exit 1
fi
# Control: the same patterns find what they look for in the learner.
learner_symbols=$(nm -C "$learner")
for want in CemLearner DdpgLearner svm_train; do
  grep -q "$want" <<<"$learner_symbols" || { echo "FAIL: control: '$want' not in $learner" >&2; exit 1; }
done
echo "attractor-actor: $(wc -l <<<"$symbols") symbols, none of CEM, DDPG, the learner or libsvm"
