#!/usr/bin/python3
"""Tests of `attractor-evaluator export` with real tools:
  policy_export_test.py EVALUATOR HELPER LEARNER MODEL SOURCE_DIR CASE

Positive cases write policies with policy_export_helper (or train one with
the learner against the basin model MODEL), export them to ONNX (checked by
onnx.checker with full_check, run by OpenCV DNN) and to a C header (compiled
with cc -std=c99 -Wall -Werror with policy_export_main.c) and compare both
on 10,000 random observations with the project's own forward pass
(MlpPolicy::Act times F, clipped): max |difference| <= 1e-5 F. Error cases
check exit status 2, one stderr line naming the input and that nothing was
written.
"""
import atexit
import os
import re
import shutil
import subprocess
import sys
import tempfile

import cv2
import numpy as np
import onnx

evaluator, helper, learner, model_path, source_dir, case = sys.argv[1:]
toggle = os.path.join(source_dir, "deploy/systems/toggle-switch.toml")
c_main = os.path.join(source_dir, "tests/evaluator/policy_export_main.c")
tmp = tempfile.mkdtemp(prefix="policy_export_test.")
atexit.register(shutil.rmtree, tmp, True)
N = 10000


def fail(message, result=None):
    print(f"FAIL [{case}]: {message}", file=sys.stderr)
    if result is not None:
        print("--- stdout:\n" + result.stdout + "--- stderr:\n" + result.stderr, file=sys.stderr)
    sys.exit(1)


def run(*args):
    return subprocess.run([str(a) for a in args], capture_output=True, text=True)


def run_ok(*args):
    r = run(*args)
    if r.returncode != 0:
        fail(f"exit status {r.returncode}: {' '.join(map(str, args))}", r)
    return r


def make_policy(name, sizes, seed=1, directory=tmp):
    path = os.path.join(directory, name)
    run_ok(helper, "make", "--sizes", ",".join(map(str, sizes)), "--seed", seed, "--out", path)
    return path


def export(policy, fmt, out, *flags):
    r = run_ok(evaluator, "export", policy, "--format", fmt, "--out", out, *flags)
    m = re.fullmatch(r"wrote (.+): (onnx|c-header), ([0-9,]+) parameters, obs \[([^]]*)\], "
                     r"F=([0-9.e+-]+), ([0-9.]+) ms\n", r.stdout)
    if not m or m.group(1) != out or m.group(2) != fmt:
        fail("no 'wrote FILE: FORMAT, ...' line", r)
    return {"params": int(m.group(3).replace(",", "")), "obs": m.group(4).split(","),
            "bound": float(m.group(5)), "ms": float(m.group(6))}


def reference(policy, bound, system_flags):
    """The project's observations and actions (policy_export_helper sample)."""
    obs_path, act_path = os.path.join(tmp, "obs.f64"), os.path.join(tmp, "act.f64")
    r = run_ok(helper, "sample", policy, *system_flags, "--bound", bound, "--n", N, "--seed", 7,
               "--obs", obs_path, "--actions", act_path)
    dim = int(r.stdout)
    obs = np.fromfile(obs_path, dtype="<f8").reshape(N, dim)
    actions = np.fromfile(act_path, dtype="<f8").reshape(N, 1)
    return obs_path, obs, actions


def check_close(what, got, want, bound):
    diff = float(np.max(np.abs(got.astype(np.float64) - want)))
    print(f"{case}: {what} max |difference| {diff:.3g} (F = {bound:g}, bound {1e-5 * bound:.3g})")
    if not np.all(np.isfinite(got)) or got.shape != want.shape or diff > 1e-5 * bound:
        fail(f"{what}: max |difference| {diff} > 1e-5 F = {1e-5 * bound}")
    if np.max(np.abs(got)) > bound:
        fail(f"{what}: an action beyond F = {bound}")
    # Not a comparison of saturated outputs only.
    inside = float(np.mean(np.abs(want) < 0.99 * bound))
    if inside < 0.05:
        fail(f"{what}: only {inside:.0%} of the actions inside (-0.99 F, 0.99 F)")


def check_onnx(policy, bound, obs_names, system_flags=(), bound_flags=()):
    out = os.path.join(tmp, os.path.basename(policy) + ".onnx")
    info = export(policy, "onnx", out, *system_flags, *bound_flags)
    if info["obs"] != obs_names or info["bound"] != bound:
        fail(f"wrote obs {info['obs']} F={info['bound']}, expected {obs_names} F={bound}")
    model = onnx.load(out)
    onnx.checker.check_model(model, full_check=True)
    if [(o.domain, o.version) for o in model.opset_import] != [("", 10)]:
        fail("opset is not 10")
    inp, outp = model.graph.input[0], model.graph.output[0]
    in_dims = [d.dim_param or d.dim_value for d in inp.type.tensor_type.shape.dim]
    out_dims = [d.dim_param or d.dim_value for d in outp.type.tensor_type.shape.dim]
    if inp.name != "obs" or in_dims != ["N", len(obs_names)]:
        fail(f"input {inp.name} {in_dims}, expected obs [N, {len(obs_names)}]")
    if outp.name != "action" or out_dims != ["N", 1]:
        fail(f"output {outp.name} {out_dims}, expected action [N, 1]")
    meta = {p.key: p.value for p in model.metadata_props}
    if meta.get("bound") != f"{bound:g}" or meta.get("observations") != ",".join(obs_names) \
            or meta.get("source") != policy or not meta.get("system"):
        fail(f"metadata_props {meta}")
    if model.producer_name != "attractor-evaluator" or not model.doc_string:
        fail("no producer_name or doc_string")
    _, obs, want = reference(policy, bound, system_flags)
    net = cv2.dnn.readNetFromONNX(out)
    net.setInput(obs.astype(np.float32))
    got = net.forward()
    check_close("onnx (OpenCV DNN)", got.reshape(-1, 1), want, bound)
    return info


def check_c_header(policy, bound, obs_names, system_flags=(), bound_flags=()):
    directory = os.path.join(tmp, os.path.basename(policy) + ".c")
    os.makedirs(directory)
    header = os.path.join(directory, "attractor_policy.h")
    info = export(policy, "c-header", header, *system_flags, *bound_flags)
    if info["obs"] != obs_names or info["bound"] != bound:
        fail(f"wrote obs {info['obs']} F={info['bound']}, expected {obs_names} F={bound}")
    text = open(header).read()
    if f"Observations:  {','.join(obs_names)} (" not in text or \
            "void attractor_policy(const float obs[], float* action)" not in text:
        fail("the header's comment lacks the observation order or the function")
    exe = os.path.join(directory, "policy_main")
    run_ok("cc", "-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-O2", "-I", directory,
           c_main, "-o", exe, "-lm")
    obs_path, _, want = reference(policy, bound, system_flags)
    act_path = os.path.join(directory, "act.f64")
    run_ok(exe, obs_path, act_path)
    got = np.fromfile(act_path, dtype="<f8").reshape(-1, 1)
    check_close("c-header", got, want, bound)
    return info


def expect_error(pattern, *args, out=None):
    r = run(evaluator, "export", *args)
    if r.returncode != 2:
        fail(f"exit status {r.returncode}, expected 2", r)
    lines = r.stderr.splitlines()
    if len(lines) != 1 or not re.search(pattern, lines[0]):
        fail(f"stderr is not one line matching '{pattern}'", r)
    if out is not None and os.path.exists(out):
        fail(f"{out} was written", r)


duffing_obs = ["x", "v", "phi"]

if case == "ddpg":
    # The project's DDPG actor shape (learner/ddpg_update.h: 128-128).
    p = make_policy("policy-F4.pb", [3, 128, 128, 1])
    info = check_onnx(p, 4.0, duffing_obs)
    if info["params"] != 3 * 128 + 128 + 128 * 128 + 128 + 128 + 1:
        fail(f"{info['params']} parameters")
    check_c_header(p, 4.0, duffing_obs)
elif case == "ddpg_400_300":
    # The DDPG paper's actor (400-300), the largest one: export time <= 1 s.
    p = make_policy("policy-F2.pb", [3, 400, 300, 1], seed=3)
    for info in (check_onnx(p, 2.0, duffing_obs), check_c_header(p, 2.0, duffing_obs)):
        print(f"{case}: export took {info['ms']} ms")
        if info["ms"] > 1000:
            fail(f"export took {info['ms']} ms > 1 s")
elif case == "cem":
    # CEM's shape (learner/cem_fit.h: 64-64); the bound from --bound, not the name.
    p = make_policy("policy-F0.5.pb", [3, 64, 64, 1], seed=2)
    info = check_onnx(p, 0.5, duffing_obs)
    if info["params"] != 4481:
        fail(f"{info['params']} parameters, expected 4481")
    check_c_header(p, 0.5, duffing_obs)
    q = make_policy("cem.pb", [3, 64, 64, 1], seed=2)
    check_onnx(q, 1.5, duffing_obs, bound_flags=("--bound", "1.5"))
    check_c_header(q, 1.5, duffing_obs, bound_flags=("--bound", "1.5"))
elif case == "toggle":
    # An autonomous system file: observations [u, v], no phase.
    p = make_policy("policy-F0.3.pb", [2, 64, 64, 1], seed=4)
    flags = ("--system", toggle)
    check_onnx(p, 0.3, ["u", "v"], flags)
    check_c_header(p, 0.3, ["u", "v"], flags)
elif case == "trained":
    # A real policy of a short in-process DDPG run (config.toml beside it).
    run_dir = os.path.join(tmp, "run")
    run_ok(learner, "--in-process", "--basin-model", model_path, "--episodes", 3,
           "--eval-rollouts", 4, "--bounds", 4, "--algo", "ddpg", "--run-dir", run_dir)
    p = os.path.join(run_dir, "policy-F4.pb")
    info = check_onnx(p, 4.0, duffing_obs)
    print(f"{case}: export of a trained DDPG policy took {info['ms']} ms")
    if info["ms"] > 1000:
        fail(f"export took {info['ms']} ms > 1 s")
    check_c_header(p, 4.0, duffing_obs)
elif case == "bad_format":
    p = make_policy("policy-F4.pb", [3, 8, 1])
    out = os.path.join(tmp, "p.tflite")
    expect_error(r"--format.*tflite", p, "--format", "tflite", "--out", out, out=out)
elif case == "other_system":
    # A duffing policy (3 inputs) for the toggle switch (2 observations).
    p = make_policy("policy-F4.pb", [3, 8, 1])
    out = os.path.join(tmp, "p.onnx")
    expect_error(rf"policy file '{re.escape(p)}' takes 3 observations, system 'toggle-switch' "
                 r"has 2 \(u,v\)", p, "--system", toggle, "--format", "onnx", "--out", out,
                 out=out)
elif case == "config_mismatch":
    # A run directory whose config.toml names the toggle switch; exported for duffing.
    run_dir = os.path.join(tmp, "run")
    os.makedirs(run_dir)
    with open(os.path.join(run_dir, "config.toml"), "w") as f:
        f.write('[run]\nalgo = "cem"\nfrom = "A1"\nto = "A2"\nseed = 1\nepisodes = 5\n'
                f'bounds = [4.0]\n\n[system]\nname = "{toggle}"\n')
    p = make_policy("policy-F4.pb", [3, 8, 1], directory=run_dir)
    out = os.path.join(tmp, "p.h")
    expect_error(rf"policy file '{re.escape(p)}' was trained on system '{re.escape(toggle)}' "
                 r"\(its run's config\.toml\), not 'duffing'", p, "--format", "c-header",
                 "--out", out, out=out)
    # The same policy exported for that system passes the config check (and
    # fails on its width).
    expect_error(r"takes 3 observations, system 'toggle-switch' has 2", p, "--system", toggle,
                 "--format", "onnx", "--out", out, out=out)
elif case == "exists":
    p = make_policy("policy-F4.pb", [3, 8, 1])
    out = os.path.join(tmp, "p.onnx")
    with open(out, "w") as f:
        f.write("keep me\n")
    expect_error(rf"'{re.escape(out)}' exists; pass --force", p, "--format", "onnx", "--out", out)
    if open(out).read() != "keep me\n":
        fail("the existing --out file was changed")
    export(p, "onnx", out, "--force")
    onnx.checker.check_model(onnx.load(out), full_check=True)
elif case == "missing":
    p = os.path.join(tmp, "policy-F4.pb")
    out = os.path.join(tmp, "p.onnx")
    expect_error(rf"cannot read '{re.escape(p)}'", p, "--format", "onnx", "--out", out, out=out)
elif case == "unparsable":
    p = os.path.join(tmp, "policy-F4.pb")
    with open(p, "wb") as f:
        f.write(b"\xff\xff\xff not a protobuf")
    out = os.path.join(tmp, "p.onnx")
    expect_error(rf"'{re.escape(p)}'", p, "--format", "onnx", "--out", out, out=out)
elif case == "bad_bound":
    p = make_policy("policy.pb", [3, 8, 1])
    out = os.path.join(tmp, "p.onnx")
    expect_error(rf"no --bound given and policy file '{re.escape(p)}' is not named "
                 r"policy-F<bound>\.pb", p, "--format", "onnx", "--out", out, out=out)
    for bad in ("0", "-1", "inf", "nan"):
        expect_error(rf"export bound must be finite and > 0, got {bad}$", p, "--bound", bad,
                     "--format", "onnx", "--out", out, out=out)
else:
    fail(f"unknown case {case}")
