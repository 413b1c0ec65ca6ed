"""Shared settings of the Python module's tests (tests/python/CMakeLists.txt
sets the environment): the executables' folder and the basin model fixture."""

import os
import subprocess

import pytest


@pytest.fixture(scope="session")
def bin_dir():
    return os.environ["ATTRACTOR_TEST_BIN"]


@pytest.fixture(scope="session")
def source_dir():
    return os.environ["ATTRACTOR_TEST_SOURCE"]


@pytest.fixture(scope="session")
def basins():
    return os.environ["ATTRACTOR_TEST_BASINS"]


def cli_error(argv):
    """Runs a command line that must fail with bad input: (exit status, its
    one stderr line without the program name)."""
    r = subprocess.run(argv, capture_output=True, text=True, timeout=120)
    lines = [line for line in r.stderr.splitlines() if line.strip()]
    assert r.returncode == 2, (r.returncode, r.stderr)
    return lines[-1].split(": ", 1)[1]
