"""The SphericalRobot FMU through FMI 2.0 Model Exchange under fmpy (CVODE),
against the library, plus fmpy's validation and fmutool's check.

Run from the repository root:

    .venv/bin/python -m pytest tests/python/test_fmpy_me.py -q

The FMU (cargo xtask fmu) and the CLI (for the library reference runs) are
built on demand, as in test_fmpy.py.
"""

import math
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from conftest import library_run
from fmpy import read_model_description, simulate_fmu
from fmpy.validation import validate_fmu

ROOT = Path(__file__).resolve().parents[2]
TARGET = Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))
if not TARGET.is_absolute():
    TARGET = ROOT / TARGET
FMU = (TARGET / "fmu" / "SphericalRobot.fmu").resolve()
CLI = (TARGET / "release" / "spherebot").resolve()

# CVODE's relative tolerance for the comparisons (fmpy derives the absolute
# tolerance from it and the states' nominals, all 1 here).
RTOL = 1e-12


@pytest.fixture(scope="session")
def fmu():
    subprocess.run(["cargo", "xtask", "fmu"], cwd=ROOT, check=True)
    return str(FMU)




def me_run(fmu, stop_time, tau_drive, **kw):
    return simulate_fmu(
        fmu,
        fmi_type="ModelExchange",
        solver="CVode",
        relative_tolerance=RTOL,
        start_time=0.0,
        stop_time=stop_time,
        output_interval=0.01,
        start_values={"lean0": math.pi / 4, "tau_drive": tau_drive},
        **kw,
    )


def outputs(fmu):
    md = read_model_description(fmu)
    return [v.name for v in md.modelVariables if v.causality == "output"]


def test_model_description_declares_model_exchange(fmu):
    md = read_model_description(fmu, validate=True)
    assert md.modelExchange is not None and md.coSimulation is not None
    assert md.modelExchange.modelIdentifier == md.coSimulation.modelIdentifier == "SphericalRobot"
    assert md.modelExchange.providesDirectionalDerivative
    assert md.numberOfContinuousStates == 13
    assert md.numberOfEventIndicators == 0
    states = [d.variable.derivative.name for d in md.derivatives]
    assert [d.variable.name for d in md.derivatives] == [f"der({s})" for s in states]
    assert states[:2] == ["state_x", "state_y"]
    assert validate_fmu(fmu) == []


def test_paper_fig3_through_model_exchange_matches_the_library(fmu, cli, tmp_path):
    ref = library_run(cli, "paper-fig3", tmp_path)
    res = me_run(fmu, 10.0, 1.0)
    assert len(res) == len(ref)
    assert np.allclose(res["time"], ref["t"], rtol=0, atol=1e-12)
    names = outputs(fmu)
    assert len(names) == 36
    worst, name = max((float(np.max(np.abs(res[n] - ref[n]))), n) for n in names)
    assert worst <= 1e-6, f"largest difference to the library run: {worst} ({name})"


def test_paper_fig4_through_model_exchange_matches_the_library_over_15_s(fmu, cli, tmp_path):
    ref = library_run(cli, "paper-fig4", tmp_path)
    res = me_run(fmu, 15.0, 0.1)
    n = len(res)
    assert n == 1501
    assert np.allclose(res["time"], ref["t"][:n], rtol=0, atol=1e-12)
    worst, name = max((float(np.max(np.abs(res[k] - ref[k][:n]))), k) for k in outputs(fmu))
    assert worst <= 1e-6, f"largest difference to the library run over 15 s: {worst} ({name})"


def test_me_run_counts_derivative_calls(fmu):
    """The FMU's derivatives are evaluated once per call of fmi2GetDerivatives:
    count them through fmpy's call logger (the figure the README reports)."""
    calls = {"fmi2GetDerivatives": 0, "fmi2CompletedIntegratorStep": 0, "fmi2NewDiscreteStates": 0}

    def logger(*args):
        text = args[-1] if args else ""
        for k in calls:
            if text.startswith(k + "("):
                calls[k] += 1

    res = me_run(fmu, 10.0, 1.0, fmi_call_logger=logger)
    assert len(res) == 1001
    assert calls["fmi2GetDerivatives"] > calls["fmi2CompletedIntegratorStep"] > 0
    print(f"\npaper-fig3 ME CVODE rtol {RTOL}: {calls}", file=sys.stderr)


def test_fmutool_check_passes(fmu):
    exe = shutil.which("fmutool") or str(Path(sys.executable).parent / "fmutool")
    if not Path(exe).exists():
        pytest.fail("fmutool not installed: pip install -r tests/python/requirements.txt")
    out = subprocess.run([exe, "-input", fmu, "-check"], capture_output=True, text=True, timeout=300)
    text = out.stdout + out.stderr
    assert out.returncode == 0, text
    assert "compliant with FMI-2.0" in text, text
    assert "No semantic error" in text, text
    assert "ERROR" not in text and "WARNING" not in text, text
