#!/usr/bin/python3
"""Userspace link emulator for the chaos soak (tests/multihost/soak_test.sh).

This machine's kernel has no sch_netem (and no tc classifiers or actions), so
`tc qdisc add ... netem` is impossible; this program emulates what netem
would on one link, on real Ethernet frames:

    actor host eth0 <-veth-> PORT (hub ns, raw AF_PACKET socket)
                               |  this program: loss, delay (reorders)
                             TAP (hub ns, a port of the bridge br0)

It runs in the hub namespace. PORT (the host-side veth end, taken off the
bridge) is read and written with an AF_PACKET socket (frames we send come back
as PACKET_OUTGOING and are ignored); TAP is created here (IFF_TAP, not
persistent: it disappears when this process exits) and put on the bridge by
the caller. Every frame, in each direction independently: lost with
probability --loss, otherwise delivered after a delay drawn uniformly from
[--delay - --jitter, --delay + --jitter] ms (netem's "delay 50ms 20ms" with
its default uniform jitter); frames are released in order of their delivery
time, so a later frame with a shorter delay overtakes: reordering, as netem's
jitter does. Seeded (--seed), bounded (--duration seconds, then it exits by
itself; SIGTERM/SIGINT end it too). On exit it writes its counters as one JSON
line to --stats (and stdout): per direction frames in, dropped, delivered,
reordered (delivered after a frame that arrived later), mean delay.

Python standard library only (Debian's /usr/bin/python3).
"""
import argparse
import array
import fcntl
import heapq
import json
import os
import random
import select
import signal
import socket
import struct
import sys
import time

TUNSETIFF = 0x400454CA
IFF_TAP = 0x0002
IFF_NO_PI = 0x1000
PACKET_OUTGOING = 4
ETH_P_ALL = 0x0003
SOL_PACKET = 263
PACKET_AUXDATA = 8
TP_STATUS_CSUMNOTREADY = 8


def fix_checksum(frame):
    """A frame the host sent with its L4 checksum left to the NIC (veth's
    checksum offload: AF_PACKET says TP_STATUS_CSUMNOTREADY): the IPv4
    UDP/TCP checksum computed here, as the NIC would (written unchanged into
    the TAP, the receiver would drop it as corrupt)."""
    if len(frame) < 34 or frame[12:14] != b"\x08\x00":
        return frame
    ihl = (frame[14] & 0x0F) * 4
    proto = frame[23]
    total = struct.unpack_from("!H", frame, 16)[0]
    if proto not in (6, 17) or struct.unpack_from("!H", frame, 20)[0] & 0x3FFF:
        return frame  # not UDP/TCP, or a fragment (fragmented in software: complete)
    l4 = 14 + ihl
    end = 14 + total
    off = l4 + (6 if proto == 17 else 16)
    buf = bytearray(frame)
    buf[off:off + 2] = b"\0\0"
    seg = bytes(buf[l4:end])
    data = frame[26:34] + struct.pack("!BBH", 0, proto, end - l4) + seg
    if len(data) % 2:
        data += b"\0"
    s = sum(array.array("H", data))  # native order; the folded sum is swapped back below
    while s >> 16:
        s = (s & 0xFFFF) + (s >> 16)
    c = ~s & 0xFFFF
    if sys.byteorder == "little":
        c = ((c & 0xFF) << 8) | (c >> 8)
    if proto == 17 and c == 0:
        c = 0xFFFF
    struct.pack_into("!H", buf, off, c)
    return bytes(buf)


def open_tap(name):
    fd = os.open("/dev/net/tun", os.O_RDWR | os.O_NONBLOCK)
    fcntl.ioctl(fd, TUNSETIFF, struct.pack("16sH", name.encode(), IFF_TAP | IFF_NO_PI))
    return fd


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--port", required=True, help="the veth end to emulate (hub ns)")
    ap.add_argument("--tap", required=True, help="name of the TAP device to create")
    ap.add_argument("--loss", type=float, default=0.10)
    ap.add_argument("--delay", type=float, default=50.0, help="ms")
    ap.add_argument("--jitter", type=float, default=20.0, help="ms (uniform)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--duration", type=float, required=True, help="seconds, then exit")
    ap.add_argument("--stats", help="JSON counters written here on exit")
    ap.add_argument("--ready", help="file created once the TAP exists")
    a = ap.parse_args()
    if not (0 <= a.loss < 1 and a.delay >= a.jitter >= 0 and 0 < a.duration <= 3600):
        sys.exit("linkem: bad --loss/--delay/--jitter/--duration")

    rng = random.Random(a.seed)
    tap = open_tap(a.tap)
    raw = socket.socket(socket.AF_PACKET, socket.SOCK_RAW, socket.htons(ETH_P_ALL))
    raw.bind((a.port, 0))
    raw.setblocking(False)
    raw.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4 << 20)
    raw.setsockopt(SOL_PACKET, PACKET_AUXDATA, 1)
    if a.ready:
        open(a.ready, "w").close()

    stop = []
    for s in (signal.SIGTERM, signal.SIGINT):
        signal.signal(s, lambda *_: stop.append(1))

    # Direction 0: from the host (PORT) to the bridge (TAP); 1: the reverse.
    names = ("host_to_bridge", "bridge_to_host")
    st = [dict(frames=0, dropped=0, delivered=0, reordered=0, delay_ms_sum=0.0,
               write_errors=0, checksums_fixed=0) for _ in names]
    last_seq = [-1, -1]
    heap = []  # (due, seq, direction, frame)
    seq = 0
    end = time.monotonic() + a.duration
    lo, hi = (a.delay - a.jitter) / 1000.0, (a.delay + a.jitter) / 1000.0
    poll = select.poll()
    poll.register(raw.fileno(), select.POLLIN)
    poll.register(tap, select.POLLIN)

    def take(direction, frame, now):
        nonlocal seq
        s = st[direction]
        s["frames"] += 1
        if rng.random() < a.loss:
            s["dropped"] += 1
            return
        d = rng.uniform(lo, hi)
        s["delay_ms_sum"] += d * 1000.0
        heapq.heappush(heap, (now + d, seq, direction, frame))
        seq += 1

    while not stop:
        now = time.monotonic()
        if now >= end:
            break
        while heap and heap[0][0] <= now:
            _, q, direction, frame = heapq.heappop(heap)
            s = st[direction]
            try:
                if direction == 0:
                    os.write(tap, frame)
                else:
                    raw.send(frame)
                s["delivered"] += 1
            except OSError:
                s["write_errors"] += 1
            if q < last_seq[direction]:
                s["reordered"] += 1
            last_seq[direction] = max(last_seq[direction], q)
        timeout = min(end - now, heap[0][0] - now if heap else 0.2)
        for fd, _ in poll.poll(max(0.0, timeout) * 1000.0):
            now = time.monotonic()
            for _ in range(64):  # drain a burst
                try:
                    if fd == tap:
                        take(1, os.read(tap, 65536), now)
                    else:
                        frame, anc, _, addr = raw.recvmsg(65536, 64)
                        if addr[2] == PACKET_OUTGOING:
                            continue
                        for level, kind, data in anc:
                            if (level == SOL_PACKET and kind == PACKET_AUXDATA and
                                    struct.unpack_from("I", data)[0] & TP_STATUS_CSUMNOTREADY):
                                frame = fix_checksum(frame)
                                st[0]["checksums_fixed"] += 1
                        take(0, frame, now)
                except (BlockingIOError, InterruptedError):
                    break
    out = {"port": a.port, "loss": a.loss, "delay_ms": a.delay, "jitter_ms": a.jitter,
           "seed": a.seed, "undelivered_at_exit": len(heap)}
    for n, s in zip(names, st):
        s["mean_delay_ms"] = round(s.pop("delay_ms_sum") / max(1, s["frames"] - s["dropped"]), 1)
        out[n] = s
    line = json.dumps(out)
    print(line, flush=True)
    if a.stats:
        with open(a.stats, "w") as f:
            f.write(line + "\n")


if __name__ == "__main__":
    main()
