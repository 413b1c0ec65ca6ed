#!/usr/bin/env python3
"""Classifiers for the 5-d coupled oscillators' basins (issue #14, the 5-d target).

Labels uniform random states of deploy/systems/coupled-duffing.toml with the
project's ground truth (attractor_selection.label; seeds 1 for training, 2 for
testing) and measures, on the test states:
  - nearest neighbour (scikit-learn, 1-NN) on all five coordinates;
  - whether the basins factor: 1-NN of "x1 ends large" on (x1, v1, phi) alone
    and of "x2 ends large" on (x2, v2, phi) alone, against all coordinates;
  - a multilayer perceptron (torch, one thread per core: --threads), inputs
    (x1, v1, x2, v2 scaled to [-1, 1], cos phi, sin phi), --layers hidden
    layers of --width SiLU units, Adam with a one-cycle rate of 3e-3,
    minibatch 512, --epochs passes; train and test accuracy every 10.
It is a benchmark, not a test (the MLP takes ~15 s per epoch per 100,000
labels on this 2-core machine). Usage (from the repository, after a build):
  /usr/bin/python3 tests/bench/basin_5d_classifiers.py [--train 100000]
      [--test 20000] [--width 256] [--layers 3] [--epochs 40]
"""
import argparse
import os
import sys
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(os.path.dirname(HERE))
sys.path.insert(0, os.path.join(REPO, "build", "python"))
import attractor_selection as a  # noqa: E402

SYSTEM = os.path.join(REPO, "deploy", "systems", "coupled-duffing.toml")
LO = np.array([-8.0, -12.0, -8.0, -12.0, 0.0])
HI = np.array([8.0, 12.0, 8.0, 12.0, 2 * np.pi])


def labeled(n, seed):
    x = LO + (HI - LO) * np.random.default_rng(seed).random((n, 5))
    t = time.time()
    y = np.asarray(a.label(x, system=SYSTEM))
    print(f"{n} labels (seed {seed}) in {time.time() - t:.1f} s; per attractor A1..A4:",
          np.bincount(y[y >= 0], minlength=4), flush=True)
    return x, y


def knn(xtr, ytr, xte, yte, cols):
    from sklearn.neighbors import KNeighborsClassifier

    def f(x):
        u = (x - LO) / (HI - LO)
        out = []
        for c in cols:  # the phase as a point on a circle of the box's width
            out += [np.cos(x[:, 4]) / (2 * np.pi), np.sin(x[:, 4]) / (2 * np.pi)] if c == 4 else [u[:, c]]
        return np.stack(out, 1)

    return (KNeighborsClassifier(1).fit(f(xtr), ytr).predict(f(xte)) == yte).mean()


def mlp(xtr, ytr, xte, yte, width, layers, epochs, threads):
    import torch

    torch.set_num_threads(threads)
    torch.manual_seed(1)

    def f(x):
        u = 2 * (x - LO) / (HI - LO) - 1
        return torch.tensor(np.column_stack([u[:, :4], np.cos(x[:, 4]), np.sin(x[:, 4])]),
                            dtype=torch.float32)

    mods, d = [], 6
    for _ in range(layers):
        mods += [torch.nn.Linear(d, width), torch.nn.SiLU()]
        d = width
    net = torch.nn.Sequential(*mods, torch.nn.Linear(d, 4))
    xt, yt, xe, ye = f(xtr), torch.tensor(ytr).long(), f(xte), torch.tensor(yte).long()
    batches = (len(xt) + 511) // 512
    opt = torch.optim.Adam(net.parameters(), 3e-3)
    sched = torch.optim.lr_scheduler.OneCycleLR(opt, 3e-3, total_steps=epochs * batches)
    t = time.time()
    for e in range(epochs):
        p = torch.randperm(len(xt))
        for b in range(0, len(xt), 512):
            i = p[b:b + 512]
            opt.zero_grad()
            torch.nn.functional.cross_entropy(net(xt[i]), yt[i]).backward()
            opt.step()
            sched.step()
        if e % 10 == 9 or e == epochs - 1:
            with torch.no_grad():
                tr = (net(xt).argmax(1) == yt).float().mean().item()
                te = (net(xe).argmax(1) == ye).float().mean().item()
            print(f"  MLP {layers}x{width}, epoch {e + 1}: train {tr:.4f}, test {te:.4f} "
                  f"({time.time() - t:.0f} s)", flush=True)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--train", type=int, default=100000)
    ap.add_argument("--test", type=int, default=20000)
    ap.add_argument("--width", type=int, default=256)
    ap.add_argument("--layers", type=int, default=3)
    ap.add_argument("--epochs", type=int, default=40)
    ap.add_argument("--threads", type=int, default=2)
    o = ap.parse_args()
    xtr, ytr = labeled(o.train, 1)
    xte, yte = labeled(o.test, 2)
    keep_tr, keep_te = ytr >= 0, yte >= 0
    xtr, ytr, xte, yte = xtr[keep_tr], ytr[keep_tr], xte[keep_te], yte[keep_te]
    for n in sorted({min(25000, len(ytr)), len(ytr)}):
        print(f"1-NN, {n} labels, all coordinates: {knn(xtr[:n], ytr[:n], xte, yte, (0, 1, 2, 3, 4)):.4f}")
    big1_tr, big1_te = ytr >= 2, yte >= 2  # A3, A4: x1 ends on its large orbit
    big2_tr, big2_te = ytr % 2 == 1, yte % 2 == 1  # A2, A4: x2 does
    print(f"x1 large, 1-NN on (x1, v1, phi): {knn(xtr, big1_tr, xte, big1_te, (0, 1, 4)):.4f}, "
          f"on all: {knn(xtr, big1_tr, xte, big1_te, (0, 1, 2, 3, 4)):.4f}")
    print(f"x2 large, 1-NN on (x2, v2, phi): {knn(xtr, big2_tr, xte, big2_te, (2, 3, 4)):.4f}, "
          f"on all: {knn(xtr, big2_tr, xte, big2_te, (0, 1, 2, 3, 4)):.4f}")
    mlp(xtr, ytr, xte, yte, o.width, o.layers, o.epochs, o.threads)


if __name__ == "__main__":
    main()
