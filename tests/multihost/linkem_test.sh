#!/usr/bin/env bash
# Self-test of the link emulator (tests/multihost/linkem.py) in the multi-host
# topology's namespaces: a UDP echo from actor1 (emulated link: 10% loss and
# 50 +- 20 ms each way) and from actor2 (plain link) to the learner host, 400
# probes 10 ms apart each. Checks that the emulated path really loses (round
# trip ~19%: 10% each way), delays (RTT ~100 ms, within 60..140 ms plus
# scheduling) and reorders, that the plain one does not, and that the
# emulator's own counters agree. Prints the figures.
#   linkem_test.sh REPO LEARNER ACTOR EVALUATOR MODEL
set -euo pipefail
repo=$1 learner=$2 actor=$3 evaluator=$4 model=$5
servers=1
budget=60
# shellcheck source=tests/multihost/topology.sh
source "$(dirname "${BASH_SOURCE[0]}")/topology.sh"
echo_py="$(dirname "${BASH_SOURCE[0]}")/udp_echo.py"
topology_up
emulate_link actor1 7 30
in_ns learner /usr/bin/python3 "$echo_py" serve "${addr[learner]}" 9999 20 &
pids+=($!)
sleep 0.5
plain=$(in_ns actor2 /usr/bin/python3 "$echo_py" probe "${addr[learner]}" 9999 400 10)
emul=$(in_ns actor1 /usr/bin/python3 "$echo_py" probe "${addr[learner]}" 9999 400 10)
stop_links
echo "plain link (actor2):    $plain"
echo "emulated link (actor1): $emul"
echo "emulator counters:      $(cat "$tmp/linkem-actor1.json")"
jq -e '.loss < 0.02 and .rtt_ms.median < 20' <<<"$plain" >/dev/null || fail "the plain link is not clean: $plain"
jq -e '.loss > 0.08 and .loss < 0.32' <<<"$emul" >/dev/null || fail "emulated loss out of 8..32%: $emul"
jq -e '.rtt_ms.min >= 58 and .rtt_ms.median > 80 and .rtt_ms.median < 130' <<<"$emul" >/dev/null ||
  fail "emulated RTT not ~100 ms (min >= 60): $emul"
jq -e '.reordered > 0' <<<"$emul" >/dev/null || fail "no reordering on the emulated link: $emul"
jq -e '.host_to_bridge.dropped > 0 and .bridge_to_host.dropped > 0 and .host_to_bridge.reordered > 0' \
  "$tmp/linkem-actor1.json" >/dev/null || fail "emulator counters: $(cat "$tmp/linkem-actor1.json")"
echo "PASS"
