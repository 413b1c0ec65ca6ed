"""Attractor selection from Python: the project's C++ environments, basin
models, policies and training (README "Python").

    import attractor_selection as ats
    env = ats.VectorEnv("duffing", num_envs=1024, bound=4.0, source="SA", target="LA", seed=1)
    obs, info = env.reset()
    obs, reward, terminated, truncated, info = env.step(np.zeros(env.num_envs))

Everything runs in C++ (pybind11); long calls release the GIL. Bad arguments
raise ValueError with the message the command-line tools print.
"""

import json
import math
import os

import numpy as np

from . import _core

__all__ = ["Box", "VectorEnv", "BasinModel", "Policy", "attractors", "label", "train"]


class Box:
    """A box of float64 vectors, shaped like gymnasium.spaces.Box: low, high,
    shape, dtype, contains(x), sample(rng)."""

    def __init__(self, low, high):
        self.low = np.asarray(low, dtype=np.float64)
        self.high = np.asarray(high, dtype=np.float64)
        self.shape = self.low.shape
        self.dtype = np.dtype(np.float64)

    def contains(self, x):
        x = np.asarray(x, dtype=np.float64)
        return x.shape == self.shape and bool(np.all(x >= self.low) and np.all(x <= self.high))

    def sample(self, rng=None):
        """A uniform sample (finite bounds), from rng (numpy Generator) or a fresh one."""
        rng = rng if rng is not None else np.random.default_rng()
        return rng.uniform(self.low, self.high)

    def __repr__(self):
        return f"Box(low={self.low.tolist()}, high={self.high.tolist()})"


def _params(params):
    return {str(k): float(v) for k, v in (params or {}).items()}


class VectorEnv:
    """num_envs environments of the paper's episode, integrated together in C++.

    Each episode: Phase 1 runs the system without control for t1 + U(0, T)
    (T the forcing period, or the sampling period of an autonomous system)
    from a random state in the basin of `source`; Phase 2 applies the action,
    a force in [-bound, bound] held for dt, until the target basin is reached
    (terminated, reward +100 on that step), a state limit is left (terminated,
    a failure) or t2 runs out (truncated). Reward per step: -|a| dt (+100 on
    reaching the target, - limit_penalty on leaving a limit). The applied
    action is the given one projected onto what the bound and every
    constraint allow (info["applied_action"]).

    Shapes (Gymnasium's vector API): obs (num_envs, obs_dim) float64 with
    obs = [x..., phi] for a forced system, [x...] for an autonomous one;
    actions (num_envs,) or (num_envs, 1); reward (num_envs,) float64;
    terminated, truncated (num_envs,) bool.

    Autoreset: autoreset="next-step" (Gymnasium's NEXT_STEP mode, the
    default): the step after an environment's episode ended resets it, its
    action is ignored, it returns the new episode's first observation with
    reward 0 and terminated = truncated = False. autoreset="disabled": an
    ended environment stays ended (action ignored, reward 0) until reset().

    Seeds: environment i draws its episodes' seeds from a stream seeded by
    seed * 1000003 + i, exactly as the project's rollout workers and its
    evaluator do; info["episode_seed"] gives each current episode's seed
    (`attractor-evaluator episode --seed` replays one alone). The reward's
    basin test is the system's cached basin model (built on first use, as
    attractor-learner does), another model file (basin_model=PATH) or a reward
    setting (reward="truth", "boundary-truth"). Constraints as the learner's
    flags: impulse_budget, state_limits=["x=-3:3", ...], limit_penalty,
    slew_limit, bound_schedule="0:4,10:2".

    info: episode_seed (uint64), applied_action, impulse (sum |a| dt so far),
    reached, limit_violated, control_steps, one value per environment.
    """

    metadata = {"autoreset_mode": "next-step"}

    def __init__(self, system="duffing", num_envs=1, bound=4.0, source="SA", target="LA", seed=0,
                 *, params=None, reward="model", basin_model="", dt=0.25, t1=15.0, t2=20.0,
                 impulse_budget=None, state_limits=(), limit_penalty=100.0, slew_limit=None,
                 bound_schedule="", autoreset="next-step"):
        self._env = _core.VectorEnv(
            str(system), _params(params), int(num_envs), float(bound), str(source), str(target),
            int(seed), str(reward), str(basin_model), float(dt), float(t1), float(t2),
            impulse_budget, [str(s) for s in state_limits], float(limit_penalty), slew_limit,
            str(bound_schedule), str(autoreset))
        self.metadata = {"autoreset_mode": autoreset}
        self.num_envs = self._env.num_envs
        self.attractor_names = list(self._env.attractor_names)
        self.observation_names = list(self._env.observation_names)
        self.bound = self._env.bound
        self.dt = self._env.dt
        self.max_control_steps = self._env.max_control_steps
        forced = self.observation_names[-1:] == ["phi"] and len(self.observation_names) > 1
        low = [-math.inf] * self._env.obs_dim
        high = [math.inf] * self._env.obs_dim
        if forced:
            low[-1], high[-1] = 0.0, 2.0 * math.pi
        self.single_observation_space = Box(low, high)
        self.single_action_space = Box([-self.bound], [self.bound])
        self.observation_space = Box(np.tile(low, (self.num_envs, 1)),
                                     np.tile(high, (self.num_envs, 1)))
        self.action_space = Box(np.full(self.num_envs, -self.bound), np.full(self.num_envs, self.bound))
        # Where initial states are sampled (the system's domain, per observation).
        self.domain = [tuple(iv) for iv in self._env.domain]
        self.basin_model_path = self._env.basin_model_path

    def reset(self, seed=None, options=None):
        """Starts an episode in every environment; returns (obs, info). With a
        seed the episode seed streams restart from it."""
        if options:
            raise ValueError(f"reset: options are not supported, got {sorted(options)}")
        return self._env.reset(None if seed is None else int(seed))

    def step(self, actions):
        """One control step; returns (obs, reward, terminated, truncated, info)."""
        return self._env.step(np.asarray(actions))

    def verify(self):
        """Ground-truth attractor index (-1: undecided) of each current
        observation: free simulation until it settles (the evaluator's
        "verified" test; slow, for final states)."""
        return self._env.verify()

    def close(self):
        pass


class BasinModel:
    """A basin model file (`attractor-evaluator basins build`)."""

    def __init__(self, core):
        self._model = core
        self.attractor_names = list(core.attractor_names)
        self.dimension = core.dimension
        self.system = core.system

    @classmethod
    def load(cls, path):
        """Reads and checks a model file (ValueError if corrupted or unreadable)."""
        return cls(_core.BasinModel(os.fspath(path)))

    def classify(self, states):
        """Attractor index (-1: undecided) of each state, states (n, dimension)."""
        return self._model.classify(np.asarray(states))


class Policy:
    """A trained policy (policy-F<bound>.pb of a run directory) as the
    deployed map: action = clip(bound * network(scaled obs), -bound, bound),
    the same forward pass as training and evaluation."""

    def __init__(self, core):
        self._policy = core
        self.bound = core.bound
        self.obs_dim = core.obs_dim
        self.layer_sizes = list(core.layer_sizes)

    @classmethod
    def load(cls, path, system="duffing", params=None, bound=None):
        """Reads a policy file for system (name or file) and params; bound
        defaults to the one in the file name (policy-F4.pb: 4). ValueError if
        the file is unreadable or made for another system."""
        path = os.fspath(path)
        if bound is None:
            bound = _core.policy_file_bound(path)
        return cls(_core.Policy(path, str(system), _params(params), float(bound)))

    def __call__(self, obs):
        """Actions (n,) for observations (n, obs_dim)."""
        return self._policy(np.asarray(obs))


def label(states, system="duffing", params=None):
    """Ground-truth attractor index (-1: undecided) of each state (n, obs_dim):
    free simulation until it settles on one of the discovered attractors."""
    return _core.label(str(system), _params(params), np.asarray(states))


def attractors(system="duffing", params=None, samples=200, seed=1):
    """The attractors of the uncontrolled system, as `attractor-evaluator
    attractors --json` prints them: a dict with "attractors" (each: name,
    period, points, max_abs, basin_fraction with its 95% interval) and the
    discovery counts."""
    return json.loads(_core.attractors_json(str(system), _params(params), int(samples), int(seed)))


def _flags(options):
    """Keyword arguments as attractor-learner flags: bounds=[4, 2] ->
    --bounds 4,2; record_trajectories=True -> --record-trajectories; False
    and None are left out; a list repeats the flag; params={k: v} ->
    --param k=v ..."""
    args = []
    for key, value in options.items():
        flag = "--" + key.replace("_", "-")
        if value is None or value is False:
            continue
        if value is True:
            args.append(flag)
        elif key == "params":
            for k, v in value.items():
                args += ["--param", f"{k}={v!r}"]
        elif key == "bounds" and not isinstance(value, str):
            args += [flag, ",".join(repr(float(b)) for b in value)]
        elif isinstance(value, (list, tuple)):
            for v in value:
                args += [flag, str(v)]
        else:
            args += [flag, str(value)]
    return args


def train(run_dir, **options):
    """Trains in this process, as `attractor-learner --in-process --run-dir
    RUN_DIR ...` with the options as flags (algo="cem", bounds=[4, 2],
    episodes=50, seed=3, system="file.toml", source/target as from_/to or
    **{"from": "SA", "to": "LA"}, ...; README lists them), and returns the
    run's summary.json as a dict. Progress goes to stderr as it comes.
    Raises ValueError (bad options, the CLI's message), KeyboardInterrupt
    (Ctrl-C: the run directory keeps the episodes done) or RuntimeError."""
    if "from_" in options:
        options["from"] = options.pop("from_")
    args = ["--in-process", "--json", "--run-dir", os.fspath(run_dir)] + _flags(options)
    status, out, last_error = _core.run_learner(args)
    message = last_error.split(": ", 1)[1] if ": " in last_error else last_error
    if status == 2:
        raise ValueError(message)
    if status == 130:
        raise KeyboardInterrupt(message)
    if status != 0:
        raise RuntimeError(message or f"attractor-learner exited {status}")
    return json.loads(out)
