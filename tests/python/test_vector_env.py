"""VectorEnv: shapes, autoreset, seeds, constraints, bad input, the GIL, and
rollouts equal to the C++ rollout worker's bit for bit."""

import os
import subprocess
import threading
import time

import numpy as np
import pytest

import attractor_selection as ats
from conftest import cli_error


def make(basins, **kw):
    kw.setdefault("num_envs", 8)
    kw.setdefault("seed", 5)
    return ats.VectorEnv("duffing", basin_model=basins, **kw)


def test_shapes_and_spaces(basins):
    env = make(basins)
    obs, info = env.reset()
    assert obs.shape == (8, 3) and obs.dtype == np.float64
    assert env.single_observation_space.shape == (3,)
    assert env.single_action_space.low.tolist() == [-4.0]
    assert env.single_action_space.high.tolist() == [4.0]
    assert env.observation_names == ["x", "v", "phi"]
    assert env.attractor_names == ["SA", "LA"]
    obs, reward, terminated, truncated, info = env.step(np.zeros((8, 1)))
    assert obs.shape == (8, 3) and reward.shape == (8,)
    assert terminated.dtype == np.bool_ and truncated.dtype == np.bool_
    assert set(info) >= {"episode_seed", "applied_action", "impulse", "reached", "control_steps"}
    assert np.all(info["control_steps"] == 1)
    assert np.all(reward <= 0.0 + 100.0)


def run_until_end(env, action):
    """Steps with a constant action until some environment's episode ends;
    returns (step index, the ended envs' mask, their seeds)."""
    for k in range(env.max_control_steps):
        obs, reward, terminated, truncated, info = env.step(np.full(env.num_envs, action))
        ended = terminated | truncated
        if ended.any():
            return obs, reward, ended, info
    raise AssertionError("no episode ended")


def test_next_step_autoreset(basins):
    env = make(basins)
    _, info0 = env.reset()
    obs, reward, ended, info = run_until_end(env, 4.0)
    seeds = info["episode_seed"].copy()
    assert np.array_equal(seeds, info0["episode_seed"])
    obs2, reward2, term2, trunc2, info2 = env.step(np.full(8, 4.0))
    # The ended environments were reset: new seed, reward 0, not ended, step 0.
    assert np.all(reward2[ended] == 0.0)
    assert not term2[ended].any() and not trunc2[ended].any()
    assert np.all(info2["episode_seed"][ended] != seeds[ended])
    assert np.all(info2["control_steps"][ended] == 0)
    assert np.all(info2["episode_seed"][~ended] == seeds[~ended])


def test_disabled_autoreset_and_reset_seed(basins):
    env = make(basins, autoreset="disabled")
    obs0, info0 = env.reset(seed=11)
    obs, reward, ended, info = run_until_end(env, 4.0)
    frozen = obs[ended].copy()
    obs2, reward2, term2, trunc2, _ = env.step(np.full(8, 4.0))
    assert np.array_equal(obs2[ended], frozen) and np.all(reward2[ended] == 0.0)
    assert not (term2[ended] | trunc2[ended]).any()
    # reset(seed) restarts the seed streams: the same first episodes.
    again, info_again = env.reset(seed=11)
    assert np.array_equal(again, obs0)
    assert np.array_equal(info_again["episode_seed"], info0["episode_seed"])


def test_constraints_hold(basins):
    env = make(basins, slew_limit=0.5, impulse_budget=3.0, bound=4.0)
    env.reset()
    previous = np.zeros(8)
    rng = np.random.default_rng(1)
    for _ in range(40):
        _, _, term, trunc, info = env.step(rng.uniform(-4, 4, 8))
        a = info["applied_action"]
        live = info["control_steps"] > 0
        assert np.all(np.abs(a[live] - previous[live]) <= 0.5 + 1e-12)
        assert np.all(info["impulse"] <= 3.0 + 1e-12)
        previous = np.where(info["control_steps"] > 0, a, 0.0)


def test_bad_input(basins, bin_dir):
    env = make(basins)
    with pytest.raises(ValueError, match=r"step before reset: call reset\(\) first"):
        env.step(np.zeros(8))
    env.reset()
    with pytest.raises(ValueError, match=r"actions: expected shape \(8,\), got \(3,\)"):
        env.step(np.zeros(3))
    with pytest.raises(ValueError, match="dtype"):
        env.step(np.array(["a"] * 8))
    with pytest.raises(ValueError, match="action of environment 2 is not finite"):
        a = np.zeros(8)
        a[2] = np.nan
        env.step(a)
    # The learner's checks, with the learner's messages.
    learner = f"{bin_dir}/attractor-learner"
    for kw, flags in [
        ({"state_limits": ["y=0:1"]}, ["--state-limit", "y=0:1"]),
        ({"slew_limit": -1.0}, ["--slew-limit", "-1"]),
        ({"bound_schedule": "5:4,1:2"}, ["--bound-schedule", "5:4,1:2"]),
        ({"target": "XX"}, ["--to", "XX"]),
    ]:
        with pytest.raises(ValueError) as e:
            make(basins, **kw)
        expected = cli_error([learner, "--in-process", "--basin-model", basins, "--run-dir",
                              "/nonexistent/never", *flags])
        assert str(e.value).split(" (known")[0] == expected.split(" (known")[0]


def test_step_releases_the_gil(basins):
    env = make(basins, num_envs=2048)
    env.reset()
    counts = []
    done = threading.Event()

    def count():
        n = 0
        while not done.is_set():
            n += 1
        counts.append(n)

    steps = threading.Thread(target=lambda: [env.step(np.full(2048, 4.0)) for _ in range(20)])
    t = threading.Thread(target=count)
    t.start()
    time.sleep(0.05)
    begin = time.perf_counter()
    steps.start()
    steps.join()
    took = time.perf_counter() - begin
    done.set()
    t.join()
    # A counting thread ran while the steps held no GIL (it would stall
    # for their whole duration otherwise): at least 1,000 counts per 0.1 s.
    assert counts[0] > 10000 * took, (counts, took)


def read_reference(text):
    """attractor-reference output -> per env: (obs list, actions, rewards, final, reached)."""
    envs = {}
    for line in text.splitlines():
        f = line.split(",")
        e, k = int(f[0]), int(f[1])
        d = envs.setdefault(e, {"obs": [], "action": [], "reward": []})
        values = [float(v) for v in f[2:]]
        if k >= 0:
            d["obs"].append(values[:3])
            d["action"].append(values[3])
            d["reward"].append(values[4])
        else:
            d["final"], d["reached"] = values[:3], bool(values[3])
    return envs


def python_rollout(env, act):
    """One episode per environment (autoreset disabled), recorded as the
    rollout worker records: per env the observations before each step, the
    applied actions, the rewards, the final observation. Like the worker,
    the policy acts on the live environments only (a network's output for a
    row can differ in the last bits with the number of rows)."""
    obs, _ = env.reset()
    n = env.num_envs
    rec = {e: {"obs": [], "action": [], "reward": []} for e in range(n)}
    live = np.ones(n, dtype=bool)
    while live.any():
        before = obs
        actions = np.zeros(n)
        actions[live] = act(obs[live])
        obs, reward, terminated, truncated, info = env.step(actions)
        for e in np.flatnonzero(live):
            rec[e]["obs"].append(before[e].tolist())
            rec[e]["action"].append(info["applied_action"][e])
            rec[e]["reward"].append(reward[e])
            if terminated[e] or truncated[e]:
                rec[e]["final"], rec[e]["reached"] = obs[e].tolist(), bool(info["reached"][e])
                live[e] = False
    return rec


@pytest.mark.parametrize("what", ["constant", "policy"])
def test_rollout_equals_cpp_bit_for_bit(basins, bin_dir, tmp_path, what):
    seed, n, bound = 7, 16, 4.0
    if what == "constant":
        arg, act = "2", lambda obs: np.full(len(obs), 2.0)
    else:
        run = tmp_path / "run"
        ats.train(run, algo="cem", bounds=[4], episodes=2, eval_rollouts=10, seed=3,
                  basin_model=basins)
        policy = ats.Policy.load(run / "policy-F4.pb")
        assert policy.bound == 4.0 and policy.obs_dim == 3
        arg, act = str(run / "policy-F4.pb"), policy
    out = subprocess.run([f"{bin_dir}/attractor-rollout-reference", basins, str(seed), str(n),
                          str(bound), arg], capture_output=True, text=True, check=True,
                         timeout=120).stdout
    cpp = read_reference(out)
    py = python_rollout(make(basins, num_envs=n, seed=seed, bound=bound, autoreset="disabled"), act)
    assert sorted(cpp) == list(range(n))
    for e in range(n):
        for key in ("obs", "action", "reward", "final", "reached"):
            assert py[e][key] == cpp[e][key], (e, key)


def test_system_file(source_dir):
    system = f"{source_dir}/deploy/systems/double-well.toml"
    model = os.environ["ATTRACTOR_TEST_DOUBLE_WELL"]
    env = ats.VectorEnv(system, num_envs=4, bound=0.5, source="A1", target="A2", seed=2,
                        basin_model=model)
    assert env.attractor_names == ["A1", "A2"] and env.observation_names == ["x", "v", "phi"]
    obs, _ = env.reset()
    assert obs.shape == (4, 3)
    obs, reward, *_ = env.step(np.full(4, 0.5))
    assert np.all(reward <= 0.0)
    # The model was made for gamma = 0.2: refused for another value, naming it.
    with pytest.raises(ValueError, match="gamma"):
        ats.VectorEnv(system, num_envs=1, bound=0.5, source="A1", target="A2",
                      params={"gamma": 0.25}, basin_model=model)
