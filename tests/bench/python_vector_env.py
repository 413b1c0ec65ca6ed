"""VectorEnv.step from Python against the same loop in C++ (attractor-bench
BM_VectorEnvStep): 1,024 environments, SA -> LA under F = 4, the Duffing
basin model's reward classifier, next-step autoreset, actions
5 sin(0.37 k + i). Prints both control-step rates and their ratio (target:
Python >= 80% of C++).

    PYTHONPATH=build/python /usr/bin/python3 tests/bench/python_vector_env.py \
        --bench build/bin/attractor-bench [--basins MODEL.pb] [--seconds 3]
"""

import argparse
import json
import os
import subprocess
import tempfile
import time

import numpy as np

import attractor_selection as ats


def python_rate(basins, n, seconds):
    env = ats.VectorEnv("duffing", num_envs=n, bound=4.0, seed=1, basin_model=basins)
    env.reset()
    i = np.arange(n)
    k, steps, start = 0, 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        env.step(5.0 * np.sin(0.37 * k + i))
        k += 1
        steps += n
    return steps / (time.perf_counter() - start), env.basin_model_path


def cpp_rate(bench, basins, seconds):
    env = dict(os.environ)
    if basins:
        env["ATTRACTOR_BENCH_BASINS"] = basins
    with tempfile.NamedTemporaryFile(suffix=".json") as out:
        subprocess.run([bench, "--benchmark_filter=BM_VectorEnvStep/1024",
                        f"--benchmark_min_time={seconds}", f"--benchmark_out={out.name}",
                        "--benchmark_out_format=json"], capture_output=True, check=True, env=env)
        runs = json.load(open(out.name))["benchmarks"]
    if not runs or "error_message" in runs[0]:
        raise SystemExit(f"attractor-bench: {runs[0].get('error_message') if runs else 'no run'}")
    return runs[0]["items_per_second"]


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--bench", required=True, help="attractor-bench executable")
    p.add_argument("--basins", default="", help="basin model (default: the cached one)")
    p.add_argument("--seconds", type=float, default=3.0, help="time per side")
    a = p.parse_args()
    py, path = python_rate(a.basins, 1024, a.seconds)
    cpp = cpp_rate(a.bench, a.basins or path, a.seconds)
    print(f"VectorEnv.step, 1024 envs: Python {py:,.0f} control steps/s, C++ {cpp:,.0f} "
          f"control steps/s, Python/C++ = {py / cpp:.3f} (target >= 0.80)")


if __name__ == "__main__":
    main()
