#!/usr/bin/python3
"""UDP echo for the link emulator's self-test (bounded in count and time).
  udp_echo.py serve ADDR PORT SECONDS
  udp_echo.py probe ADDR PORT COUNT INTERVAL_MS  -> one JSON line: sent,
      received, loss, rtt_ms min/median/max, reordered (replies of lower
      sequence after a higher one)"""
import json, socket, struct, sys, time

if sys.argv[1] == "serve":
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind((sys.argv[2], int(sys.argv[3])))
    end = time.monotonic() + float(sys.argv[4])
    while time.monotonic() < end:
        s.settimeout(max(0.01, end - time.monotonic()))
        try:
            d, peer = s.recvfrom(2048)
        except socket.timeout:
            continue
        s.sendto(d, peer)
else:
    addr, port, count, interval = sys.argv[2], int(sys.argv[3]), int(sys.argv[4]), float(sys.argv[5]) / 1000
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.setblocking(False)
    rtt, order, sent = {}, [], 0
    start = time.monotonic()
    deadline = start + count * interval + 2.0
    while time.monotonic() < deadline:
        now = time.monotonic()
        if sent < count and now >= start + sent * interval:
            s.sendto(struct.pack("!Id", sent, now) + b"x" * 100, (addr, port))
            sent += 1
        try:
            d = s.recv(2048)
            q, t = struct.unpack("!Id", d[:12])
            if q not in rtt:
                rtt[q] = (time.monotonic() - t) * 1000
                order.append(q)
        except BlockingIOError:
            time.sleep(0.0005)
    r = sorted(rtt.values())
    reordered = sum(1 for i in range(1, len(order)) if order[i] < max(order[:i]))
    print(json.dumps({"sent": sent, "received": len(r), "loss": round(1 - len(r) / sent, 3),
                      "rtt_ms": {"min": round(r[0], 1), "median": round(r[len(r) // 2], 1),
                                 "max": round(r[-1], 1)} if r else None,
                      "reordered": reordered}))
