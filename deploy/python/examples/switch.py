"""Train a policy from Python, load it, and watch it switch the Duffing
oscillator from its small attractor (SA) to its large one (LA).

    PYTHONPATH=build/python /usr/bin/python3 deploy/python/examples/switch.py [--out DIR]

Trains CEM in this process under F = 4 (about 10 s), replays one switch with
the trained policy on a VectorEnv of one environment, prints it, and writes
DIR/switch.png (x and the applied force against time) when matplotlib is
installed.
"""

import argparse
import os

import numpy as np

import attractor_selection as ats


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--out", default="example-run", help="run directory to create")
    p.add_argument("--episodes", type=int, default=10, help="CEM episodes under F = 4")
    p.add_argument("--basin-model", default="", help="basin model (default: the cached one)")
    a = p.parse_args()

    # Train: the same as attractor-learner --in-process --algo cem --bounds 4 ...
    summary = ats.train(os.path.join(a.out, "run"), algo="cem", bounds=[4], episodes=a.episodes,
                        eval_rollouts=50, seed=1, basin_model=a.basin_model)
    stage = summary["stages"][0]
    print(f"trained: verified success {stage['verified_success']:.2f} under F = {stage['bound']:g}")

    # Replay one switch with the trained policy.
    policy = ats.Policy.load(os.path.join(a.out, "run", "policy-F4.pb"))
    env = ats.VectorEnv("duffing", num_envs=1, bound=4.0, source="SA", target="LA", seed=7,
                        basin_model=a.basin_model, autoreset="disabled")
    obs, _ = env.reset()
    t, x, force = [0.0], [obs[0, 0]], [0.0]
    for k in range(env.max_control_steps):
        obs, reward, terminated, truncated, info = env.step(policy(obs))
        t.append((k + 1) * env.dt)
        x.append(obs[0, 0])
        force.append(info["applied_action"][0])
        if terminated[0] or truncated[0]:
            break
    reached = bool(info["reached"][0])
    verified = reached and env.verify()[0] == env.attractor_names.index("LA")
    print(f"switch: {'reached LA' if reached else 'did not reach LA'} after {t[-1]:g} time "
          f"units, impulse {info['impulse'][0]:.2f}, verified by free simulation: {verified}")

    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("matplotlib is not installed: no figure")
        return
    fig, (top, bottom) = plt.subplots(2, 1, sharex=True, figsize=(7, 5))
    top.plot(t, x)
    top.set_ylabel("x")
    top.set_title("SA -> LA under F = 4, trained from Python")
    bottom.step(t, force, where="pre")
    bottom.set_ylabel("applied force")
    bottom.set_xlabel("time since control began")
    fig.tight_layout()
    path = os.path.join(a.out, "switch.png")
    fig.savefig(path, dpi=100)
    print(f"figure: {path}")


if __name__ == "__main__":
    main()
