#!/usr/bin/env python3
"""The energy picture of the Duffing switch (README "The smallest bound").

deploy/energy_barrier.py --model FILE [--build DIR] [--points N] [--csv FILE]

With the built-in Duffing's default parameters (P below, as
common/duffing.cc; its attractors from `attractor-evaluator attractors
--json`), this prints:
  * the unforced energy H = v^2/2 + alpha x^2/2 + beta x^4/4 along SA's and
    LA's orbits (min, mean, max over one forcing period), the damping power
    delta <v^2> on each (which the forcing supplies on average), and the
    barrier between them (LA's mean minus SA's mean, LA's min minus SA's
    max);
  * the smallest single kick: the least |dv| (an instantaneous impulse, the
    integral of |a| dt of a control that acts in no time) that puts a state
    of the initial orbit into the other attractor's basin, over N points of
    the orbit (by the basin model's classifier, the best candidates
    confirmed by the ground-truth labeler), for SA -> LA and LA -> SA;
  * the control-only work estimate of the control time a bound F needs to
    supply the barrier (below, at the end of main) for the ladder's bounds.
Pure Python (no numpy): a fixed-step RK4 over one period. Needs the build
(attractor-evaluator) and the nominal basin model (--model).
"""
import argparse
import json
import math
import os
import subprocess
import sys

# The built-in Duffing (common/duffing.cc): x'' + delta x' + alpha x + beta x^3 = gamma cos(omega t) + a.
P = dict(delta=0.1, alpha=1.0, beta=0.04, gamma=1.0, omega=1.4)


def rhs(x, v, t, a=0.0):
    return v, -P["delta"] * v - P["alpha"] * x - P["beta"] * x ** 3 + P["gamma"] * math.cos(P["omega"] * t) + a


def orbit(x0, v0, n):
    """n states along one forcing period from (x0, v0) at phi = 0: (x, v, phi)."""
    T = 2 * math.pi / P["omega"]
    sub = 50
    h = T / (n * sub)
    x, v, t = x0, v0, 0.0
    out = []
    for _ in range(n):
        out.append((x, v, (P["omega"] * t) % (2 * math.pi)))
        for _ in range(sub):
            k1 = rhs(x, v, t)
            k2 = rhs(x + h / 2 * k1[0], v + h / 2 * k1[1], t + h / 2)
            k3 = rhs(x + h / 2 * k2[0], v + h / 2 * k2[1], t + h / 2)
            k4 = rhs(x + h * k3[0], v + h * k3[1], t + h)
            x += h / 6 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
            v += h / 6 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
            t += h
    return out


def energy(x, v):
    return v * v / 2 + P["alpha"] * x * x / 2 + P["beta"] * x ** 4 / 4


def run(cmd, stdin=None):
    r = subprocess.run(cmd, input=stdin, capture_output=True, text=True)
    if r.returncode != 0:
        sys.exit("energy_barrier.py: %s failed: %s" % (" ".join(cmd[:3]), r.stderr.strip()))
    return r.stdout


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    here = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    ap.add_argument("--build", default=os.path.join(here, "build"))
    ap.add_argument("--model", required=True,
                    help="the nominal Duffing basin model (e.g. the cached one, "
                         "$ATTRACTOR_CACHE_DIR/basins-duffing-<hash>.pb, or `basins build --out`)")
    ap.add_argument("--points", type=int, default=120, help="orbit points per attractor")
    ap.add_argument("--kick-step", type=float, default=0.02)
    ap.add_argument("--kick-max", type=float, default=12.0)
    ap.add_argument("--csv", default="", help="write the per-point smallest kicks here")
    args = ap.parse_args()
    ev = os.path.join(args.build, "bin", "attractor-evaluator")
    att = json.loads(run([ev, "attractors", "--json"]))
    pts = {a["name"]: a["points"][0] for a in att["attractors"]}
    orbits = {n: orbit(p[0], p[1], args.points) for n, p in pts.items()}
    H = {}
    for n, o in orbits.items():
        e = [energy(x, v) for x, v, _ in o]
        H[n] = (min(e), sum(e) / len(e), max(e))
        damping = P["delta"] * sum(v * v for _, v, _ in o) / len(o)
        print("%s: H on its orbit min %.3f mean %.3f max %.3f; max|x| %.3f, max|v| %.3f; "
              "damping power delta <v^2> %.3f (what the forcing supplies on average)" % (
                  n, *H[n], max(abs(x) for x, _, _ in o), max(abs(v) for _, v, _ in o), damping))
    print("energy barrier SA -> LA: mean H(LA) - mean H(SA) = %.3f; min H(LA) - max H(SA) = %.3f" % (
        H["LA"][1] - H["SA"][1], H["LA"][0] - H["SA"][2]))

    classify = [ev, "basins", "classify", args.model]
    kicks = [k * args.kick_step for k in range(1, int(args.kick_max / args.kick_step) + 1)]
    rows = []
    for src, dst in (("SA", "LA"), ("LA", "SA")):
        o = orbits[src]
        lines, index = [], []
        for i, (x, v, phi) in enumerate(o):
            for s in (1, -1):
                for k in kicks:
                    lines.append("%.9g %.9g %.9g" % (x, v + s * k, phi))
                    index.append((i, s * k))
        labels = run(classify, "\n".join(lines) + "\n").split()
        best = {}
        for (i, dv), lab in zip(index, labels):
            if lab == dst and (i not in best or abs(dv) < abs(best[i])):
                best[i] = dv
        # Confirm the smallest candidates by the ground truth (the classifier
        # errs near the boundary): walk up from each candidate until the
        # labeler agrees.
        order = sorted(best, key=lambda i: abs(best[i]))[:8]
        confirmed = []
        for i in order:
            x, v, phi = o[i]
            dv = best[i]
            sign = 1 if dv > 0 else -1
            tries = ["%.9g %.9g %.9g" % (x, v + dv + sign * j * args.kick_step, phi) for j in range(0, 40)]
            got = run([ev, "label"], "\n".join(tries) + "\n").split("\n")
            for j, line in enumerate(got):
                if line.split()[:1] == [dst]:
                    confirmed.append((abs(dv) + j * args.kick_step, i, x, v, phi, sign))
                    break
        if not confirmed:
            print("%s -> %s: no kick up to %.1f switches" % (src, dst, args.kick_max))
            continue
        k, i, x, v, phi, sign = min(confirmed)
        e0, e1 = energy(x, v), energy(x, v + sign * k)
        print("%s -> %s: smallest single kick |dv| = %.2f (ground truth), at x = %.2f, v = %.2f, "
              "phi = %.2f; H %.2f -> %.2f" % (src, dst, k, x, v, phi, e0, e1))
        for j in sorted(best):
            rows.append("%s,%s,%d,%.6f,%.6f,%.6f,%.4f" % (src, dst, j, *o[j], best[j]))
    # The control alone changes H at the rate v a <= |v| F <= sqrt(2 H) F, so
    # d sqrt(H) / dt <= F / sqrt(2): it needs at least sqrt(2) (sqrt(H_LA) -
    # sqrt(H_SA)) / F time units to supply the barrier (the forcing's and the
    # damping's work, of either sign, left out: an estimate, not a bound).
    gap = math.sqrt(2) * (math.sqrt(H["LA"][1]) - math.sqrt(H["SA"][1]))
    for F in (4, 2, 1, 0.75, 0.5, 0.35, 0.25):
        print("F = %-5g: control-only work estimate of the SA -> LA control time "
              "sqrt(2) (sqrt(H_LA) - sqrt(H_SA)) / F = %.1f time units" % (F, gap / F))
    if args.csv:
        with open(args.csv + ".tmp", "w") as f:
            f.write("from,to,point,x,v,phi,smallest_kick_by_classifier\n" + "\n".join(rows) + "\n")
        os.replace(args.csv + ".tmp", args.csv)


if __name__ == "__main__":
    main()
