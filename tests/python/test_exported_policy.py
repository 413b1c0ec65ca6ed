"""A policy exported to ONNX and run by an independent runtime (OpenCV's DNN
module) from Python, on VectorEnv, gives the verified success the trainer's
evaluator reported for it; the project's own forward pass (Policy) replays
the evaluation exactly."""

import json
import subprocess

import cv2
import numpy as np
import pytest

import attractor_selection as ats

EVAL_SEED = 424242  # the evaluator's (common/rollout/evaluation.h)


def evaluate(act, basins, rollouts, bound):
    """The evaluator's evaluation, in Python: one episode per environment from
    the evaluator's seeds; success = target basin reached (reward classifier),
    verified = and the ground truth agrees."""
    env = ats.VectorEnv("duffing", num_envs=rollouts, bound=bound, seed=EVAL_SEED,
                        basin_model=basins, autoreset="disabled")
    obs, _ = env.reset()
    reached = np.zeros(rollouts, dtype=bool)
    live = np.ones(rollouts, dtype=bool)
    while live.any():
        obs, _, terminated, truncated, info = env.step(act(obs))
        reached |= live & info["reached"]
        live &= ~(terminated | truncated)
    truth = env.verify()
    target = env.attractor_names.index("LA")
    return reached.mean(), (reached & (truth == target)).mean()


@pytest.fixture(scope="module")
def trained(basins, tmp_path_factory):
    run = tmp_path_factory.mktemp("exported") / "run"
    summary = ats.train(run, algo="ddpg", bounds=[4], episodes=4, eval_rollouts=60, seed=5,
                        basin_model=basins)
    return run, summary["stages"][0]


def test_own_policy_replays_the_evaluation(trained, basins):
    run, stage = trained
    policy = ats.Policy.load(run / "policy-F4.pb")
    success, verified = evaluate(policy, basins, 60, 4.0)
    assert (success, verified) == (stage["success"], stage["verified_success"])


def test_onnx_policy_gives_the_evaluators_verified_success(trained, basins, bin_dir):
    run, stage = trained
    onnx_path = run / "policy-F4.onnx"
    subprocess.run([f"{bin_dir}/attractor-evaluator", "export", str(run / "policy-F4.pb"),
                    "--format", "onnx", "--out", str(onnx_path)], check=True, timeout=60)
    net = cv2.dnn.readNetFromONNX(str(onnx_path))

    def act(obs):
        net.setInput(obs.astype(np.float32))
        return net.forward().reshape(-1).astype(np.float64)

    success, verified = evaluate(act, basins, 60, 4.0)
    assert verified == stage["verified_success"], (verified, stage)
    assert success == stage["success"]


def test_policy_of_another_system_is_refused(trained, source_dir):
    run, _ = trained
    with pytest.raises(ValueError, match="toggle-switch"):
        ats.Policy.load(run / "policy-F4.pb", system=f"{source_dir}/deploy/systems/toggle-switch.toml")
