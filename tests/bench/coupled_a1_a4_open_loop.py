#!/usr/bin/python3
"""Both small -> both large (A1 -> A4) of deploy/systems/coupled-duffing.toml
by an open-loop drive in phase with the forcing, a = F cos(phi + theta), on
the project's own environment (attractor_selection.VectorEnv: Phase 1 from
A1's basin, the episode ends when the reward's classifier says A4, verified
by the ground truth). Not a learned policy: it shows what a policy would have
to find (README "Bring your own system"). Prints per setting the verified
success, the classifier's success and the mean impulse sum |a| dt.

  PYTHONPATH=build/python /usr/bin/python3 tests/bench/coupled_a1_a4_open_loop.py \
      --basin-model T.pb [--reward model|boundary-truth] [--envs 60] [--seed 1]

T.pb: `build/bin/attractor-evaluator basins build --system
deploy/systems/coupled-duffing.toml --classifier truth --out T.pb` (the exact
classifier, ~7 s). About 10 s for the default settings.
"""
import argparse
import os
import sys
import time

import numpy as np

import attractor_selection as ats

SYSTEM = os.path.join(os.path.dirname(__file__), "..", "..", "deploy", "systems",
                      "coupled-duffing.toml")
# (F, T2, shape, theta): the drive's bound, control time, cos or sign (bang-bang), phase
SETTINGS = [(100, 100, "cos", 0.0), (200, 60, "cos", 0.0), (200, 60, "sign", 0.0),
            (250, 60, "cos", 0.0), (300, 30, "cos", 0.0), (300, 60, "cos", 0.0),
            (300, 60, "cos", 0.5), (300, 60, "cos", -0.5), (300, 60, "sign", 0.0),
            (400, 60, "cos", 0.0)]


def run(model, reward, envs, seed, target, bound, t2, shape, theta):
    env = ats.VectorEnv(SYSTEM, num_envs=envs, bound=bound, source="A1", target="A4", seed=seed,
                        basin_model=model, reward=reward, t2=t2, autoreset="disabled")
    obs, _ = env.reset()
    done = np.zeros(envs, bool)
    reached = np.zeros(envs, bool)
    final = np.zeros_like(obs)
    impulse = np.zeros(envs)
    while not done.all():
        c = np.cos(obs[:, -1] + theta)  # obs: x1 v1 x2 v2 phi
        a = bound * c if shape == "cos" else bound * np.sign(c)
        a[done] = 0.0
        obs, _, terminated, truncated, info = env.step(a)
        impulse += np.where(done, 0.0, np.abs(info["applied_action"]) * 0.25)  # dt = 0.25
        ended = (terminated | truncated) & ~done
        final[ended] = obs[ended]
        reached |= terminated & ~done
        done |= terminated | truncated
    truth = ats.label(final, system=SYSTEM)
    return (truth == target).mean(), reached.mean(), impulse.mean()


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--basin-model", required=True)
    p.add_argument("--reward", default="model")
    p.add_argument("--envs", type=int, default=60)
    p.add_argument("--seed", type=int, default=1)
    args = p.parse_args()
    names = [a["name"] for a in ats.attractors(SYSTEM)["attractors"]]
    target = names.index("A4")  # ats.label's index
    print("%5s %4s %5s %6s  %9s %10s %8s" % ("F", "T2", "shape", "theta", "verified",
                                           "classifier", "impulse"))
    for bound, t2, shape, theta in SETTINGS:
        t0 = time.time()
        verified, classified, impulse = run(args.basin_model, args.reward, args.envs, args.seed,
                                            target, bound, t2, shape, theta)
        print("%5g %4g %5s %6.2f  %9.2f %10.2f %8.0f   (%.1f s)" %
              (bound, t2, shape, theta, verified, classified, impulse, time.time() - t0),
              flush=True)


if __name__ == "__main__":
    sys.exit(main())
