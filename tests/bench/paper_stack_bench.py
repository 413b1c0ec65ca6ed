#!/usr/bin/python3
"""The paper's software stack against this project, side by side, in one run on
one core (issue #18 item 6). Python side: Debian's python3-scipy odeint,
python3-sklearn SVC and python3-torch with one thread, with the paper's
settings (DESIGN.md §1, §2, §6). C++ side: the matching attractor-bench
benchmarks and one in-process DDPG learner run. Prints each pair and the
ratio Python / C++ (issue targets: >= 250x env step, >= 25x DDPG update). A
benchmark, not a test: nothing is asserted.

    /usr/bin/python3 tests/bench/paper_stack_bench.py --bench build/bin/attractor-bench \
        [--learner build/bin/attractor-learner] [--core 0] [--quick]

Needs the project's Python module (build/python, found next to --bench) only
for setup: the attractors' points (ats.attractors) and the ground-truth labels
the SVC trains on (ats.label: the project's labeler on random points of the
paper's 50^3 grid, as the project's `svm` basin model does). Nothing of the
project runs inside the Python timings.

CPU time: every per-item figure on both sides is CPU time of the one
(single-threaded) process, as Google Benchmark's items_per_second is; wall
time is printed as well for the 100-episode runs. Both sides are pinned to
--core (this process pins itself; the C++ children run under taskset -c).
"""

import os
import sys

# One thread everywhere, and one core, before numpy, scipy or torch start any pool.
for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[var] = "1"


def _pin():
    core = 0
    for i, arg in enumerate(sys.argv):
        if arg == "--core" and i + 1 < len(sys.argv):
            core = int(sys.argv[i + 1])
        elif arg.startswith("--core="):
            core = int(arg.split("=", 1)[1])
    os.sched_setaffinity(0, {core})
    return core


CORE = _pin()

import argparse  # noqa: E402
import csv  # noqa: E402
import json  # noqa: E402
import math  # noqa: E402
import platform  # noqa: E402
import resource  # noqa: E402
import subprocess  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

try:
    import scipy
    import sklearn
    import torch
    from scipy.integrate import odeint
    from sklearn.svm import SVC
except ImportError as e:  # exit 77: ctest's skip code (tests/bench/CMakeLists.txt)
    print(f"paper_stack_bench: {e}; install the paper's stack with deploy/install-deps --bench "
          "(Debian's python3-scipy, python3-sklearn, python3-torch)", file=sys.stderr)
    sys.exit(77)

torch.set_num_threads(1)


def blas_in_use():
    """The BLAS library this process loaded (torch's matrix products go through
    it: Debian's libtorch1.13 is built with BLAS_INFO=generic)."""
    libs = set()
    with open("/proc/self/maps") as f:
        for line in f:
            name = os.path.basename(line.split()[-1])
            if name.startswith(("libblas", "libopenblas", "libblis", "libmkl")):
                libs.add(os.path.realpath(line.split()[-1]))
    return ", ".join(sorted(libs)) or "none found"

# ---- The paper's problem (DESIGN.md §1, §2).
DELTA, ALPHA, BETA, GAMMA, OMEGA = 0.1, 1.0, 0.04, 1.0, 1.4
PERIOD = 2.0 * math.pi / OMEGA
DT, T1, T2, R_END = 0.25, 15.0, 20.0, 100.0
MAX_STEPS = math.ceil(T2 / DT - 1e-9)  # 80
XMAX, VMAX = 10.0, 15.0  # domain x in [-10, 10], v in [-15, 15], phi in [0, 2 pi)
ODEINT_STEP = 0.01  # the paper's odeint output step
# DDPG (DESIGN.md §6): actor 3-128-128-1 (ReLU, tanh out), critic state ->
# 128, [128 + a/F] -> 128 -> 1 (ReLU); Adam 1e-4 / 1e-3; gamma 0.9; tau 0.1;
# minibatch 64; replay 10^6; updates from 64 transitions, one per control step;
# OU noise theta 0.15, sigma 0.3 on a/F; 100 evaluation rollouts per episode.
GAMMA_RL, TAU, MINIBATCH, REPLAY = 0.9, 0.1, 64, 1_000_000
OU_THETA, OU_SIGMA, EVAL_ROLLOUTS = 0.15, 0.3, 100
# The ground-truth labeler (common/labeler.h): capture radius 0.5, 3 captured
# contracting periods, horizon 1000, rtol = atol = 1e-6.
LABEL_RADIUS, LABEL_PERIODS, LABEL_HORIZON, LABEL_TOL = 0.5, 3, 1000.0, 1e-6


def rhs(y, t, a, phi0):
    x, v = y
    return [v, -DELTA * v - ALPHA * x - BETA * x * x * x + GAMMA * math.cos(OMEGA * t + phi0) + a]


def wrap(phi):
    return phi % (2.0 * math.pi)


def features(x, v, phi):
    """The SVM's features (common/basins/svm_classifier.h): x, v scaled to
    [-1, 1], the phase as (cos, sin)."""
    return [x / XMAX, v / VMAX, math.cos(phi), math.sin(phi)]


def features_batch(states):
    s = np.asarray(states, dtype=np.float64)
    return np.column_stack([s[:, 0] / XMAX, s[:, 1] / VMAX, np.cos(s[:, 2]), np.sin(s[:, 2])])


def scaled_obs(x, v, phi):
    """The networks' input: the observation scaled to [-1, 1] by the domain."""
    return [x / XMAX, v / VMAX, phi / math.pi - 1.0]


def advance(x, v, phi, a, duration, rtol=None, atol=None):
    """odeint over duration from phase phi with the action a held, output every
    ODEINT_STEP as the paper did; returns the end state."""
    n = max(1, round(duration / ODEINT_STEP))
    t = np.linspace(0.0, duration, n + 1)
    kw = {} if rtol is None else {"rtol": rtol, "atol": atol}
    y = odeint(rhs, [x, v], t, args=(a, phi), **kw)[-1]
    return float(y[0]), float(y[1]), wrap(phi + OMEGA * duration)


# ---- Networks (torch, float32, one thread).
class Actor(torch.nn.Module):
    def __init__(self):
        super().__init__()
        self.net = torch.nn.Sequential(torch.nn.Linear(3, 128), torch.nn.ReLU(),
                                       torch.nn.Linear(128, 128), torch.nn.ReLU(),
                                       torch.nn.Linear(128, 1), torch.nn.Tanh())

    def forward(self, s):
        return self.net(s)


class Critic(torch.nn.Module):
    def __init__(self):
        super().__init__()
        self.l1 = torch.nn.Linear(3, 128)
        self.l2 = torch.nn.Linear(128 + 1, 128)
        self.l3 = torch.nn.Linear(128, 1)

    def forward(self, s, a):
        h = torch.relu(self.l1(s))
        return self.l3(torch.relu(self.l2(torch.cat([h, a], dim=1))))


class Ddpg:
    def __init__(self, seed=1):
        torch.manual_seed(seed)
        self.actor, self.critic = Actor(), Critic()
        self.actor_t, self.critic_t = Actor(), Critic()
        self.actor_t.load_state_dict(self.actor.state_dict())
        self.critic_t.load_state_dict(self.critic.state_dict())
        self.opt_a = torch.optim.Adam(self.actor.parameters(), lr=1e-4)
        self.opt_c = torch.optim.Adam(self.critic.parameters(), lr=1e-3)
        self.pairs = list(zip(self.actor.parameters(), self.actor_t.parameters())) + \
            list(zip(self.critic.parameters(), self.critic_t.parameters()))

    def act(self, obs):
        with torch.no_grad():
            return float(self.actor(torch.tensor([obs], dtype=torch.float32))[0, 0])

    def update(self, s, a, r, s2, done):
        with torch.no_grad():
            y = r + GAMMA_RL * (1.0 - done) * self.critic_t(s2, self.actor_t(s2))
        critic_loss = torch.nn.functional.mse_loss(self.critic(s, a), y)
        self.opt_c.zero_grad()
        critic_loss.backward()
        self.opt_c.step()
        actor_loss = -self.critic(s, self.actor(s)).mean()
        self.opt_a.zero_grad()
        actor_loss.backward()
        self.opt_a.step()
        with torch.no_grad():
            for p, pt in self.pairs:
                pt.mul_(1.0 - TAU).add_(p, alpha=TAU)
        return float(critic_loss)


class Replay:
    def __init__(self, capacity):
        self.s = np.zeros((capacity, 3), np.float32)
        self.a = np.zeros((capacity, 1), np.float32)
        self.r = np.zeros((capacity, 1), np.float32)
        self.s2 = np.zeros((capacity, 3), np.float32)
        self.d = np.zeros((capacity, 1), np.float32)
        self.capacity, self.size, self.next = capacity, 0, 0

    def add(self, s, a, r, s2, d):
        i = self.next
        self.s[i], self.a[i, 0], self.r[i, 0], self.s2[i], self.d[i, 0] = s, a, r, s2, d
        self.next = (i + 1) % self.capacity
        self.size = min(self.size + 1, self.capacity)

    def sample(self, rng, n):
        k = rng.integers(0, self.size, n)
        return tuple(torch.from_numpy(m[k]) for m in (self.s, self.a, self.r, self.s2, self.d))


# ---- Environment: the paper's episode with SVC reward, one environment.
class Env:
    def __init__(self, svc, source, target, bound, rng):
        self.svc, self.source, self.target, self.bound, self.rng = svc, source, target, bound, rng

    def classify(self, x, v, phi):
        return int(self.svc.predict([features(x, v, phi)])[0])

    def reset(self):
        """s0 uniform in the domain until the classifier says `source`, then
        Phase 1: T1 + U(0, 2 pi / omega) without control."""
        while True:
            x, v, phi = (self.rng.uniform(-XMAX, XMAX), self.rng.uniform(-VMAX, VMAX),
                         self.rng.uniform(0.0, 2.0 * math.pi))
            if self.classify(x, v, phi) == self.source:
                break
        self.state = advance(x, v, phi, 0.0, T1 + self.rng.uniform(0.0, PERIOD))
        self.steps = 0
        return self.state

    def step(self, action):
        a = min(max(action, -self.bound), self.bound)
        self.state = advance(*self.state, a, DT)
        self.steps += 1
        reached = self.classify(*self.state) == self.target
        reward = -abs(a) * DT + (R_END if reached else 0.0)
        return self.state, reward, reached, reached or self.steps >= MAX_STEPS, a


# ---- (b) the ground-truth labeler, the project's method (common/labeler.cc)
# with odeint: to phase 0, then period by period on the stroboscopic map until
# the point has stayed within the capture radius of one attractor's point and
# moved closer for 3 periods; odeint runs `chunk` periods per call (LSODA keeps
# its state across the outputs within a call).
def label_state(x, v, phi, points, radius, chunk=4):
    p = wrap(phi)
    t0 = 0.0 if p == 0.0 else (2.0 * math.pi - p) / OMEGA
    y = [x, v]
    if t0 > 0.0:
        y = list(odeint(rhs, y, [0.0, t0], args=(0.0, phi), rtol=LABEL_TOL, atol=LABEL_TOL)[-1])
    cand, captured, last = -1, 0, 0.0
    t = 0.0

    def check(y):
        nonlocal cand, captured, last
        near, dist = -1, 0.0
        for k, pts in enumerate(points):
            for q in pts:
                dist = math.hypot(y[0] - q[0], y[1] - q[1])
                if dist < radius:
                    near = k
                    break
            if near >= 0:
                break
        if near >= 0 and near == cand and (dist < last or dist < 1e-6):
            captured += 1
        else:
            cand, captured = near, (0 if near < 0 else 1)
        last = dist
        return captured >= LABEL_PERIODS

    if check(y):
        return cand, t0
    while t + PERIOD <= LABEL_HORIZON + 1e-9:
        k = min(chunk, int((LABEL_HORIZON + 1e-9 - t) / PERIOD))
        ys = odeint(rhs, y, PERIOD * np.arange(k + 1), args=(0.0, 0.0),
                    rtol=LABEL_TOL, atol=LABEL_TOL)
        for yy in ys[1:]:
            t += PERIOD
            if check(yy):
                return cand, t0 + t
        y = list(ys[-1])
    return -1, t0 + t


# ---- Helpers.
def cpu():
    return time.process_time()


def fmt_time(sec):
    for unit, f in (("s", 1.0), ("ms", 1e3), ("us", 1e6), ("ns", 1e9)):
        if sec * f >= 1.0 or unit == "ns":
            return f"{sec * f:.3g} {unit}"


def random_states(rng, n):
    return np.column_stack([rng.uniform(-XMAX, XMAX, n), rng.uniform(-VMAX, VMAX, n),
                            rng.uniform(0.0, 2.0 * math.pi, n)])


def grid_states(rng, n, size=50):
    """n distinct random points of the paper's size^3 grid (x, v end points
    included; phi over [0, 2 pi) without its end point)."""
    idx = rng.choice(size ** 3, n, replace=False)
    i, j, k = idx // (size * size), (idx // size) % size, idx % size
    return np.column_stack([-XMAX + 2 * XMAX * i / (size - 1), -VMAX + 2 * VMAX * j / (size - 1),
                            2.0 * math.pi * k / size])


def run_cpp(cmd):
    """Runs cmd pinned with taskset; returns (stdout, wall s, child CPU s)."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t = time.perf_counter()
    out = subprocess.run(["taskset", "-c", str(CORE)] + cmd, capture_output=True, text=True)
    wall = time.perf_counter() - t
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if out.returncode != 0:
        sys.exit(f"{' '.join(cmd)}: exit {out.returncode}\n{out.stderr[-2000:]}")
    child_cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return out.stdout, wall, child_cpu


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--bench", required=True, help="build/bin/attractor-bench")
    p.add_argument("--learner", help="build/bin/attractor-learner (default: next to --bench)")
    p.add_argument("--basin-model", default="", help="the C++ learner's basin model (default: cached)")
    p.add_argument("--core", type=int, default=0, help="the one core both sides run on")
    p.add_argument("--seconds", type=float, default=3.0, help="time per Python micro-benchmark")
    p.add_argument("--label-states", type=int, default=500, help="states the Python labeler labels")
    p.add_argument("--svc-train", type=int, default=40000,
                   help="grid points the SVC trains on (the project's svm model: 40,000)")
    p.add_argument("--ddpg-seconds", type=float, default=180.0,
                   help="CPU-time budget of the Python 100-episode DDPG run; beyond it, extrapolated")
    p.add_argument("--episodes", type=int, default=100, help="episodes of the DDPG run at F = 4")
    p.add_argument("--quick", action="store_true", help="smoke mode: tiny sizes, figures meaningless")
    p.add_argument("--json", help="also write every figure to this JSON file")
    a = p.parse_args()
    if a.quick:
        a.seconds, a.label_states, a.svc_train, a.ddpg_seconds, a.episodes = 0.2, 4, 2000, 2.0, 2
    bindir = os.path.dirname(os.path.abspath(a.bench))
    learner = a.learner or os.path.join(bindir, "attractor-learner")
    sys.path.insert(0, os.path.join(os.path.dirname(bindir), "python"))
    import attractor_selection as ats

    with open("/proc/loadavg") as f:
        load = f.read().split()[:3]
    print(f"paper_stack_bench: core {CORE}, load average {' '.join(load)} (before), "
          f"Python {platform.python_version()} ({sys.executable}), scipy {scipy.__version__}, "
          f"sklearn {sklearn.__version__}, torch {torch.__version__} "
          f"({torch.get_num_threads()} thread), numpy {np.__version__}"
          + (" [--quick: figures meaningless]" if a.quick else ""))
    blas = blas_in_use()
    print(f"BLAS: {blas}")
    if "openblas" not in blas and "blis" not in blas and "mkl" not in blas:
        print("  (the reference BLAS: torch's matrix products are ~10x slower than with OpenBLAS,"
              " which libtorch1.13 recommends; deploy/install-deps --bench installs"
              " libopenblas0-pthread)")
    res = {"core": CORE, "load_before": load, "quick": a.quick, "blas": blas}
    rng = np.random.default_rng(1)

    # ---- Setup (untimed): attractors, the SVC's training set.
    att = ats.attractors()
    names = [x["name"] for x in att["attractors"]]
    points = [x["points"] for x in att["attractors"]]
    SA, LA = names.index("SA"), names.index("LA")
    radius = LABEL_RADIUS
    for i in range(len(points)):
        for j in range(i + 1, len(points)):
            for pa in points[i]:
                for pb in points[j]:
                    radius = min(radius, 0.1 * math.hypot(pa[0] - pb[0], pa[1] - pb[1]))
    train = grid_states(rng, a.svc_train)
    labels = np.asarray(ats.label(train))
    keep = labels >= 0
    t = time.perf_counter()
    svc = SVC(C=10.0, gamma=10.0, kernel="rbf", cache_size=200).fit(features_batch(train[keep]),
                                                                    labels[keep])
    svc_fit = time.perf_counter() - t
    test = random_states(rng, 2000 if not a.quick else 200)
    test_labels = np.asarray(ats.label(test))
    accuracy = float(np.mean(svc.predict(features_batch(test)) == test_labels))
    n_sv = int(svc.n_support_.sum())
    print(f"SVC: RBF, C = 10, gamma = 10 (the project's svm model's choice) on {int(keep.sum())} "
          f"ground-truth-labeled points of the 50^3 grid: {n_sv} support vectors, fit {svc_fit:.1f} s, "
          f"accuracy {accuracy:.4f} on {len(test)} random states (project's svm model: 4,210 "
          f"support vectors, 98.32%)")
    res["svc"] = {"train_points": int(keep.sum()), "support_vectors": n_sv, "fit_s": svc_fit,
                  "accuracy": accuracy}

    # ---- (a) one env control step: odeint over dt + SVC prediction + actor forward.
    ddpg = Ddpg(seed=1)
    env = Env(svc, SA, LA, 4.0, np.random.default_rng(2))
    obs = env.reset()
    t_ode = t_svc = t_pol = 0.0
    steps = 0
    start = cpu()
    while cpu() - start < a.seconds:
        c0 = cpu()
        u = 4.0 * ddpg.act(scaled_obs(*obs))
        c1 = cpu()
        obs = advance(*obs, min(max(u, -4.0), 4.0), DT)
        c2 = cpu()
        reached = env.classify(*obs) == LA
        c3 = cpu()
        t_pol, t_ode, t_svc = t_pol + c1 - c0, t_ode + c2 - c1, t_svc + c3 - c2
        steps += 1
        env.steps += 1
        if reached or env.steps >= MAX_STEPS:
            obs = env.reset()  # not timed, as BM_EnvStep pauses for its resets
    py_step = (t_ode + t_svc + t_pol) / steps
    res["py_env_step"] = {"steps": steps, "total_s": py_step, "odeint_s": t_ode / steps,
                          "svc_s": t_svc / steps, "actor_s": t_pol / steps}

    # ---- (b) ground-truth labels.
    states = random_states(np.random.default_rng(3), a.label_states)
    start = cpu()
    py_labels, sim = [], 0.0
    for s in states:
        lab, tt = label_state(*s, points, radius)
        py_labels.append(lab)
        sim += tt
    py_label = (cpu() - start) / len(states)
    cpp_labels = np.asarray(ats.label(states))
    agree = int(np.sum(np.asarray(py_labels) == cpp_labels))
    res["py_label"] = {"states": len(states), "per_state_s": py_label,
                       "mean_sim_time": sim / len(states), "agree_with_project": agree}

    # ---- (c) one classifier query: SVC.predict of one state, and per state of a batch.
    qs = random_states(np.random.default_rng(4), 4096)
    qf = features_batch(qs)
    n, start = 0, cpu()
    while cpu() - start < a.seconds:
        svc.predict(qf[n % 4096: n % 4096 + 1])
        n += 1
    py_query = (cpu() - start) / n
    start = cpu()
    svc.predict(qf)
    py_query_batch = (cpu() - start) / len(qf)
    res["py_query"] = {"single_s": py_query, "batch4096_per_state_s": py_query_batch}

    # ---- (d) one DDPG update: 16 prepared minibatches of 64, as BM_DdpgUpdate.
    upd = Ddpg(seed=1)
    g = torch.Generator().manual_seed(1)
    batches = []
    for _ in range(16):
        s = torch.rand(MINIBATCH, 3, generator=g) * 2 - 1
        s2 = torch.rand(MINIBATCH, 3, generator=g) * 2 - 1
        act = torch.rand(MINIBATCH, 1, generator=g) * 2 - 1
        batches.append((s, act, -act.abs(), s2, torch.zeros(MINIBATCH, 1)))
    for b in batches:  # warm-up
        upd.update(*b)
    n, start = 0, cpu()
    while cpu() - start < a.seconds:
        upd.update(*batches[n % 16])
        n += 1
    py_update = (cpu() - start) / n
    res["py_update"] = {"updates": n, "per_update_s": py_update}

    # ---- (e) the DDPG run at F = 4, paper's settings, within a CPU budget.
    py_run = ddpg_run(a, svc, SA, LA)
    res["py_run"] = py_run

    # ---- C++ side: the benchmarks and the in-process learner, same core.
    with tempfile.TemporaryDirectory() as tmp:
        out = os.path.join(tmp, "bench.json")
        flt = "^(BM_EnvStep/1|BM_GroundTruthLabel|BM_FastClassify/50|BM_DdpgUpdate<float>|" \
              "BM_ActorInference<float>/1)$"
        cmd = [a.bench, f"--benchmark_filter={flt}", f"--benchmark_out={out}",
               "--benchmark_out_format=json"]
        if a.quick:
            cmd.append("--benchmark_min_time=0.01")
        run_cpp(cmd)
        with open(out) as f:
            bj = json.load(f)
        cpp = {b["name"]: b for b in bj["benchmarks"]}
        for name, b in cpp.items():
            if "error_message" in b:
                sys.exit(f"attractor-bench {name}: {b['error_message']}")
        run_dir = os.path.join(tmp, "run")
        lcmd = [learner, "--in-process", "--algo", "ddpg", "--bounds", "4", "--episodes",
                str(a.episodes), "--seed", "1", "--run-dir", run_dir, "--json"]
        if a.basin_model:
            lcmd += ["--basin-model", a.basin_model]
        lout, lwall, lcpu = run_cpp(lcmd)
        summary = json.loads(lout.strip().splitlines()[-1])
        with open(os.path.join(run_dir, "eval.csv")) as f:
            rows = list(csv.DictReader(f))
    ctx = bj["context"]
    train_steps = int(rows[-1]["env_steps"])
    eval_steps = sum(EVAL_ROLLOUTS * float(r["mean_control_time"]) / DT for r in rows)
    cpp_run = {"wall_s": lwall, "cpu_s": lcpu, "train_wall_s": summary["wall_seconds"],
               "episodes": len(rows), "train_steps": train_steps, "eval_steps": eval_steps,
               "success": summary["stages"][0]["success"],
               "verified": summary["stages"][0]["verified_success"]}
    res["cpp_run"] = cpp_run

    def cpu_s(name):  # seconds of CPU per iteration
        b = cpp[name]
        return b["cpu_time"] * {"ns": 1e-9, "us": 1e-6, "ms": 1e-3, "s": 1.0}[b["time_unit"]]

    c_env = cpu_s("BM_EnvStep/1")
    c_query = cpp["BM_FastClassify/50"]["time_per_query"]
    c_actor = cpu_s("BM_ActorInference<float>/1")
    c_label = cpp["BM_GroundTruthLabel"]["time_per_state"]
    c_update = cpu_s("BM_DdpgUpdate<float>")
    res["cpp"] = {"env_step_s": c_env, "fast_query_s": c_query, "actor_s": c_actor,
                  "label_s": c_label, "update_s": c_update, "context": ctx}

    # Python's 100-episode time for the C++ run's workload: per-unit costs of the
    # Python run x the C++ run's counts (training steps, updates, evaluation
    # steps, episode starts).
    u = py_run["unit_s"]
    updates = max(0, train_steps - (MINIBATCH - 1))
    resets = len(rows) * (1 + EVAL_ROLLOUTS)
    py_matched = (train_steps * u["train_step"] + updates * u["update"] + eval_steps * u["eval_step"]
                  + resets * u["reset"])
    res["py_run"]["matched_extrapolated_cpu_s"] = py_matched

    with open("/proc/loadavg") as f:
        load_after = f.read().split()[:3]
    res["load_after"] = load_after
    isa = ctx.get("isa") or ctx.get("arch") or ""
    print(f"C++: {ctx.get('executable')}, {ctx.get('num_cpus')} CPUs at {ctx.get('mhz_per_cpu')} MHz"
          f"{', ISA ' + isa if isa else ''}; load average after: {' '.join(load_after)}")
    print()
    rows_out = []

    def row(what, py, cpp_v, unit_fmt=fmt_time, note=""):
        ratio = py / cpp_v if cpp_v > 0 else float("nan")
        rows_out.append((what, unit_fmt(py), unit_fmt(cpp_v), f"{ratio:,.0f}x" if ratio >= 10 else
                         f"{ratio:.2f}x", note))

    c_full = c_env + c_query + c_actor
    row("env control step: odeint + SVC + actor (C++: BM_EnvStep/1 + BM_FastClassify/50 + "
        "BM_ActorInference<float>/1)", py_step, c_full, note="target >= 250x")
    row("  integration only: odeint over dt (C++: BM_EnvStep/1, fake classifier, no policy)",
        t_ode / steps, c_env)
    row("  classifier query in the step: SVC.predict of 1 state (C++: BM_FastClassify/50)",
        t_svc / steps, c_query)
    row("  policy forward, 1 state (C++: BM_ActorInference<float>/1)", t_pol / steps, c_actor)
    row("ground-truth label per state (C++: BM_GroundTruthLabel, batched)", py_label, c_label,
        note=f"{agree}/{len(states)} labels agree")
    row(f"classifier query: SVC ({n_sv} SVs) 1 state (C++: BM_FastClassify/50)", py_query, c_query)
    row("  SVC per state of a 4096 batch (C++: BM_FastClassify/50)", py_query_batch, c_query)
    row("DDPG update, minibatch 64 (C++: BM_DdpgUpdate<float>)", py_update, c_update,
        note="target >= 25x")
    if py_run["episodes"] >= a.episodes:
        row(f"DDPG run, {a.episodes} episodes at F = 4, CPU (measured both sides)",
            py_run["cpu_s"], lcpu)
    else:
        row(f"DDPG run, {a.episodes} episodes at F = 4, CPU: Python EXTRAPOLATED (C++ run's workload"
            f" x Python unit costs of {py_run['episodes']} episodes)", py_matched, lcpu)
        row(f"  EXTRAPOLATED naively: Python CPU/episode of its first {py_run['episodes']} x "
            f"{a.episodes}", py_run["cpu_s"] / max(1, py_run["episodes"]) * a.episodes, lcpu)
    w = max(len(r[0]) for r in rows_out)
    print(f"{'figure':<{w}}  {'Python (paper stack)':>20}  {'C++ (this project)':>18}  "
          f"{'Python/C++':>10}")
    for what, pv, cv, ratio, note in rows_out:
        print(f"{what:<{w}}  {pv:>20}  {cv:>18}  {ratio:>10}  {note}")
    print()
    print(f"Python env step breakdown: odeint {fmt_time(t_ode / steps)}, SVC {fmt_time(t_svc / steps)},"
          f" actor {fmt_time(t_pol / steps)} ({steps} steps). Labeler: mean simulated time "
          f"{sim / len(states):.1f} (C++ {cpp['BM_GroundTruthLabel']['mean_sim_time']:.1f}).")
    print(f"C++ learner run: {lwall:.2f} s wall ({lcpu:.2f} s CPU, {summary['wall_seconds']:.2f} s "
          f"training wall), {train_steps} training steps, {eval_steps:.0f} evaluation steps, success "
          f"{cpp_run['success']} verified {cpp_run['verified']}.")
    print(f"Python run: {py_run['episodes']} of {a.episodes} episodes in {py_run['cpu_s']:.1f} s CPU "
          f"({py_run['wall_s']:.1f} s wall), {py_run['train_steps']} training steps, "
          f"{py_run['updates']} updates, {py_run['eval_steps']} evaluation steps, last evaluation "
          f"success {py_run['last_success']:.2f}; unit costs: training step "
          f"{fmt_time(u['train_step'])}, update {fmt_time(u['update'])}, evaluation step "
          f"{fmt_time(u['eval_step'])}, episode start {fmt_time(u['reset'])}.")
    if a.json:
        with open(a.json, "w") as f:
            json.dump(res, f, indent=1)


def ddpg_run(a, svc, SA, LA):
    """The paper's DDPG at F = 4 in Python: per episode one training episode
    (OU noise, one update per control step from 64 transitions) and 100
    deterministic evaluation rollouts from one fixed seed, one environment at a
    time. Stops after a.episodes or when a.ddpg_seconds of CPU are spent."""
    bound = 4.0
    rng = np.random.default_rng(5)
    ddpg, replay = Ddpg(seed=1), Replay(REPLAY)
    env = Env(svc, SA, LA, bound, np.random.default_rng(6))
    t = {"train_step": 0.0, "update": 0.0, "eval_step": 0.0, "reset": 0.0}
    c = {"train_step": 0, "update": 0, "eval_step": 0, "reset": 0}
    start, wall0 = cpu(), time.perf_counter()
    episodes, success = 0, 0.0
    while episodes < a.episodes and cpu() - start < a.ddpg_seconds:
        c0 = cpu()
        obs = env.reset()
        noise = 0.0
        t["reset"] += cpu() - c0
        c["reset"] += 1
        done = False
        while not done:
            c0 = cpu()
            so = scaled_obs(*obs)
            noise += -OU_THETA * noise + OU_SIGMA * rng.standard_normal()
            obs2, r, reached, done, applied = env.step(bound * (ddpg.act(so) + noise))
            replay.add(so, applied / bound, r, scaled_obs(*obs2), float(reached))
            obs = obs2
            c1 = cpu()
            t["train_step"] += c1 - c0
            c["train_step"] += 1
            if replay.size >= MINIBATCH:
                ddpg.update(*replay.sample(rng, MINIBATCH))
                t["update"] += cpu() - c1
                c["update"] += 1
        eval_env = Env(svc, SA, LA, bound, np.random.default_rng(12345))
        hits = 0
        for _ in range(EVAL_ROLLOUTS):
            c0 = cpu()
            obs = eval_env.reset()
            t["reset"] += cpu() - c0
            c["reset"] += 1
            done = False
            while not done:
                c0 = cpu()
                obs, r, reached, done, _ = eval_env.step(bound * ddpg.act(scaled_obs(*obs)))
                t["eval_step"] += cpu() - c0
                c["eval_step"] += 1
            hits += reached
        success = hits / EVAL_ROLLOUTS
        episodes += 1
    return {"episodes": episodes, "cpu_s": cpu() - start, "wall_s": time.perf_counter() - wall0,
            "train_steps": c["train_step"], "updates": c["update"], "eval_steps": c["eval_step"],
            "resets": c["reset"], "last_success": success,
            "unit_s": {k: t[k] / max(1, c[k]) for k in t}}


if __name__ == "__main__":
    main()
