#!/usr/bin/env bash
# Network safety, defence in depth (DESIGN.md §4): default DDS participants send
# nothing off loopback. The test makes a network namespace whose only exit
# (its default route, IPv4 and multicast) is a veth pair into a sink namespace,
# runs real DDS traffic inside it (the dds_test binary: discovery, policies,
# 1000 trajectories, and default participants created while a stock
# multicast profile sits in FASTRTPS_DEFAULT_PROFILES_FILE), and asserts that
# the sink received zero packets. A
# positive control first sends one UDP multicast datagram from the same
# namespace and checks that the sink counts it, so a zero is a real zero.
# Everything is created here and removed on exit, also on failure.
#   zero_packets_test.sh DDS_TEST_BINARY
#   zero_packets_test.sh -- COMMAND [ARGS...]   the DDS traffic of COMMAND instead
#                                               (e.g. a whole local run with a client)
set -euo pipefail
if [[ $1 == -- ]]; then
  shift
  traffic=("$@")
else
  traffic=("$1" --gtest_filter='Topics.PolicyReachesReaderAndLateJoinerGetsLatest:Topics.ThousandTrajectoriesInOrderNoneLost:Participant.DefaultAnnouncesLoopbackAndShmOnly')
  # In a process of its own: Fast DDS reads the hostile profile only there
  # (before any other participant), and the test asserts that it did.
  profile_traffic=("$1" --gtest_filter='Participant.ProfilesEnvironmentDoesNotChangeDefault')
fi
[[ $EUID -eq 0 ]] || { echo "SKIP: needs root for ip netns"; exit 77; }
command -v ip >/dev/null || { echo "SKIP: needs iproute2"; exit 77; }

id=$$
ns=attr-src-$id sink=attr-sink-$id
va=attr-a-$id vb=attr-b-$id
cleanup() {
  ip netns del "$ns" 2>/dev/null || true
  ip netns del "$sink" 2>/dev/null || true
}
trap cleanup EXIT INT TERM

ip netns add "$ns"
ip netns add "$sink"
ip link add "$va" type veth peer name "$vb"
ip link set "$va" netns "$ns"
ip link set "$vb" netns "$sink"
for n in "$ns" "$sink"; do
  ip netns exec "$n" sysctl -qw net.ipv6.conf.all.disable_ipv6=1
  ip netns exec "$n" sysctl -qw net.ipv6.conf.default.disable_ipv6=1
  ip netns exec "$n" ip link set lo up
done
# Test addresses of our own, on the veth pair only.
ip netns exec "$ns" ip addr add 10.213.0.1/30 dev "$va"
ip netns exec "$sink" ip addr add 10.213.0.2/30 dev "$vb"
ip netns exec "$ns" ip link set "$va" up
ip netns exec "$sink" ip link set "$vb" up
ip netns exec "$ns" ip route add default via 10.213.0.2 dev "$va"
ip netns exec "$ns" ip route add 224.0.0.0/4 dev "$va"

rx() { ip netns exec "$sink" cat "/sys/class/net/$vb/statistics/rx_packets"; }
settle() { sleep 0.5; }

settle
base=$(rx)
# Positive control: one multicast datagram (any group; it can only reach the sink).
ip netns exec "$ns" bash -c 'echo probe >/dev/udp/239.1.1.1/7400' || true
settle
control=$(rx)
((control > base)) || { echo "FAIL: the sink did not see the control packet ($base -> $control)"; exit 1; }

before=$(rx)
ip netns exec "$ns" timeout 120 "${traffic[@]}"
[[ -z ${profile_traffic+x} ]] || ip netns exec "$ns" timeout 120 "${profile_traffic[@]}"
settle
after=$(rx)
echo "sink packets: control +$((control - base)), during DDS traffic +$((after - before))"
((after == before)) || { echo "FAIL: the participants sent $((after - before)) packets off loopback"; exit 1; }
