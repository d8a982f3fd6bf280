"""Shared fixtures of the Python interop tests: the release CLI that gives
the plant library's own runs, which the FMU tests compare against."""

import os
import subprocess
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]
TARGET = Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))
CLI = (TARGET / "release" / "spherebot").resolve()


@pytest.fixture(scope="session")
def cli():
    """The `spherebot` binary, built (the whole workspace, so no feature set differs) if missing."""
    if not CLI.exists():
        subprocess.run(["cargo", "build", "--release", "--workspace"], cwd=ROOT, check=True)
    return str(CLI)


def library_run(cli, scenario, tmp_path):
    """The plant library's own run of a built-in scenario (CSV from `spherebot simulate`)."""
    ref_csv = (tmp_path / f"{scenario}.csv").resolve()
    subprocess.run([cli, "simulate", "--scenario", scenario, "--out", str(ref_csv), "-q"], check=True)
    return np.genfromtxt(ref_csv, delimiter=",", names=True)
