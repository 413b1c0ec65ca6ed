"""train(), attractors(), label() and BasinModel: results as the CLI gives
them, bad options with the CLI's messages."""

import json
import subprocess

import numpy as np
import pytest

import attractor_selection as ats
from conftest import cli_error


def test_train_returns_the_summary(basins, tmp_path):
    summary = ats.train(tmp_path / "run", algo="cem", bounds=[4], episodes=3, eval_rollouts=20,
                        seed=2, basin_model=basins)
    on_disk = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert summary == on_disk
    assert summary["algo"] == "cem" and summary["stages"][0]["bound"] == 4.0
    assert (tmp_path / "run" / "policy-F4.pb").exists()
    # The same run again refuses the run directory, with the CLI's message.
    with pytest.raises(ValueError, match="already holds a run"):
        ats.train(tmp_path / "run", algo="cem", bounds=[4], episodes=3, basin_model=basins)


@pytest.mark.parametrize("options,flags", [
    ({"bounds": "4,"}, ["--bounds", "4,"]),
    ({"bounds": [0]}, ["--bounds", "0"]),
    ({"algo": "ppo"}, ["--algo", "ppo"]),
    ({"seed": -1}, ["--seed", "-1"]),
    ({"episodes": 0}, ["--episodes", "0"]),
    ({"to": "XX"}, ["--to", "XX"]),
    ({"no_such_option": 1}, ["--no-such-option", "1"]),
])
def test_bad_options_raise_the_cli_message(basins, bin_dir, tmp_path, options, flags):
    with pytest.raises(ValueError) as e:
        ats.train(tmp_path / "run", basin_model=basins, **options)
    expected = cli_error([f"{bin_dir}/attractor-learner", "--in-process", "--run-dir",
                          str(tmp_path / "cli"), "--basin-model", basins, *flags])
    assert str(e.value) == expected
    assert not (tmp_path / "run").exists()


def test_attractors_match_the_cli(bin_dir):
    found = ats.attractors(samples=50, seed=3)
    cli = json.loads(subprocess.run([f"{bin_dir}/attractor-evaluator", "attractors", "--json",
                                     "--samples", "50", "--seed", "3"], capture_output=True,
                                    text=True, check=True, timeout=120).stdout)
    found.pop("wall_seconds"), cli.pop("wall_seconds")
    assert found == cli
    assert [a["name"] for a in found["attractors"]] == ["SA", "LA"]


def test_basin_model_and_label_agree(basins):
    model = ats.BasinModel.load(basins)
    assert model.attractor_names == ["SA", "LA"] and model.dimension == 3
    rng = np.random.default_rng(4)
    states = np.column_stack([rng.uniform(-4, 4, 200), rng.uniform(-4, 4, 200),
                              rng.uniform(0, 2 * np.pi, 200)])
    predicted = model.classify(states)
    truth = ats.label(states)
    assert predicted.shape == (200,) and set(np.unique(truth)) <= {-1, 0, 1}
    decided = truth >= 0
    assert np.mean(predicted[decided] == truth[decided]) >= 0.95
    with pytest.raises(ValueError, match=r"states: expected shape \(n, 3\)"):
        model.classify(np.zeros((4, 2)))


def test_bad_files(tmp_path, basins):
    bad = tmp_path / "bad.pb"
    bad.write_bytes(b"not a model")
    with pytest.raises(ValueError, match="bad.pb"):
        ats.BasinModel.load(bad)
    with pytest.raises(ValueError, match="no bound in the file name"):
        ats.Policy.load(bad)
    with pytest.raises(ValueError, match="bad.pb"):
        ats.Policy.load(bad, bound=4)


def test_ctrl_c_raises_keyboard_interrupt_and_keeps_the_run(basins, tmp_path):
    # A Python process training a long run gets SIGINT once episodes are
    # under way: train() raises KeyboardInterrupt, the run directory holds
    # the episodes done.
    import signal
    import sys
    run = tmp_path / "run"
    code = ("import attractor_selection as ats\n"
            "try:\n"
            f"    ats.train({str(run)!r}, algo='ddpg', bounds=[4], episodes=100000,\n"
            f"              eval_rollouts=10, basin_model={basins!r})\n"
            "except KeyboardInterrupt as e:\n"
            "    print('KeyboardInterrupt:', e)\n")
    p = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True)
    # The learner's handlers are installed once episodes run: wait for the
    # fifth progress line on stderr.
    lines = []
    for line in p.stderr:
        lines.append(line)
        if line.startswith("[F=4 episode 5]"):
            break
    p.send_signal(signal.SIGINT)
    out, rest = p.communicate(timeout=120)
    err = "".join(lines) + rest
    assert "KeyboardInterrupt: interrupted; the run directory holds the episodes done" in out, err
    for name in ("eval.csv", "summary.json", "policy-F4.pb"):
        assert (run / name).exists(), name
    assert len((run / "eval.csv").read_text().splitlines()) >= 2
