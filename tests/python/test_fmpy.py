"""The SphericalRobot FMU under fmpy (pinned in requirements.txt).

Run from the repository root:

    .venv/bin/python -m pytest tests/python -q

The FMU (cargo xtask fmu) and the CLI (for the library reference run) are
built on demand. Every path is absolute: fmpy chdirs while loading.
"""

import math
import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi2 import FMU2Slave
from fmpy.validation import validate_fmu

ROOT = Path(__file__).resolve().parents[2]
TARGET = Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))
if not TARGET.is_absolute():
    TARGET = ROOT / TARGET
FMU = (TARGET / "fmu" / "SphericalRobot.fmu").resolve()
CLI = (TARGET / "release" / "spherebot").resolve()


@pytest.fixture(scope="session")
def fmu():
    subprocess.run(["cargo", "xtask", "fmu"], cwd=ROOT, check=True)
    return str(FMU)


@pytest.fixture(scope="session")
def cli():
    # The test command builds the whole workspace first; build here only when
    # the binary is missing (building one package alone unifies other
    # features and would rebuild half the dependency tree).
    if not CLI.exists():
        subprocess.run(["cargo", "build", "--release", "-p", "spherebot-cli"], cwd=ROOT, check=True)
    return str(CLI)


def test_validate_fmu_reports_no_problems(fmu):
    assert validate_fmu(fmu) == []


def test_simulate_fmu_paper_fig3_matches_the_library(fmu, cli, tmp_path):
    ref_csv = (tmp_path / "fig3.csv").resolve()
    subprocess.run([cli, "simulate", "--scenario", "paper-fig3", "--out", str(ref_csv), "-q"], check=True)
    ref = np.genfromtxt(ref_csv, delimiter=",", names=True)
    res = simulate_fmu(
        fmu,
        start_time=0.0,
        stop_time=10.0,
        output_interval=0.01,
        start_values={"lean0": math.pi / 4, "tau_drive": 1.0},
        fmi_type="CoSimulation",
    )
    assert len(res) == len(ref)
    assert np.allclose(res["time"], ref["t"], rtol=0, atol=1e-12)
    md = read_model_description(fmu)
    outputs = [v.name for v in md.modelVariables if v.causality == "output"]
    assert len(outputs) == 36
    worst = max(np.max(np.abs(res[n] - ref[n])) for n in outputs)
    assert worst <= 1e-9, f"largest difference to the library run: {worst}"


def _slave(fmu_dir, md, name):
    s = FMU2Slave(
        guid=md.guid,
        unzipDirectory=fmu_dir,
        modelIdentifier=md.coSimulation.modelIdentifier,
        instanceName=name,
    )
    s.instantiate()
    s.setupExperiment(startTime=0.0)
    return s


def test_manual_loop_two_instances_state_save_restore_serialize(fmu, tmp_path):
    fmu_dir = str((tmp_path / "unzipped").resolve())
    extract(fmu, fmu_dir)
    md = read_model_description(fmu_dir)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    outs = [vr[v.name] for v in md.modelVariables if v.causality == "output"]
    a, b = _slave(fmu_dir, md, "a"), _slave(fmu_dir, md, "b")
    for s in (a, b):
        s.setReal([vr["lean0"]], [math.pi / 4])
        s.enterInitializationMode()
        s.exitInitializationMode()

    def torques(k):
        return [1.0 + 0.1 * math.sin(0.3 * k), 0.05 * math.cos(0.7 * k)]

    h, t = 0.01, 0.0
    for k in range(60):
        for s in (a, b):
            s.setReal([vr["tau_drive"], vr["tau_steer"]], torques(k))
            s.doStep(t, h)  # fmpy raises on fmi2Error or fmi2Discard
        t += h
        assert a.getReal(outs) == b.getReal(outs)

    state = a.getFMUState()
    blob = a.serializeFMUState(state)
    assert bytes(blob[:4]) == b"SBFU"

    def run(s, t0, n=25):
        rows, tt = [], t0
        for k in range(n):
            s.setReal([vr["tau_drive"], vr["tau_steer"]], torques(100 + k))
            s.doStep(tt, 0.007)
            tt += 0.007
            rows.append(s.getReal(outs))
        return rows

    first = run(a, t)
    a.setFMUState(state)
    assert run(a, t) == first, "restore + step again must be bit-identical"
    # Serialized in a, restored in b: b continues exactly as a did.
    state_b = b.deSerializeFMUstate(blob)
    b.setFMUState(state_b)
    assert run(b, t) == first
    a.freeFMUState(state)
    b.freeFMUState(state_b)
    for s in (a, b):
        s.terminate()
        s.freeInstance()
    shutil.rmtree(fmu_dir, ignore_errors=True)
