"""SphericalRobot-fmi3.fmu (FMI 3.0) under fmpy and fmu-manipulation-toolbox
(both pinned in requirements.txt).

Run from the repository root:

    .venv/bin/python -m pytest tests/python -q

The FMU archives (cargo xtask fmu) and the CLI (for the library reference
runs) are built on demand. Every path is absolute: fmpy chdirs while loading.
"""

import math
import os
import shutil
import subprocess
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import numpy as np
import pytest
from conftest import library_run
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi3 import FMU3Slave
from fmpy.validation import validate_fmu

ROOT = Path(__file__).resolve().parents[2]
TARGET = Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))
if not TARGET.is_absolute():
    TARGET = ROOT / TARGET
FMU3 = (TARGET / "fmu" / "SphericalRobot-fmi3.fmu").resolve()
CLI = (TARGET / "release" / "spherebot").resolve()
FMUTOOL = Path(os.environ.get("FMUTOOL", Path(os.sys.executable).parent / "fmutool"))

# The built-in scenarios (plant/src/scenario.rs): lean0 = pi/4 and a constant drive torque.
SCENARIOS = {"paper-fig3": (1.0, 10.0), "paper-fig4": (0.1, 15.0)}


@pytest.fixture(scope="session")
def fmu():
    subprocess.run(["cargo", "xtask", "fmu"], cwd=ROOT, check=True)
    return str(FMU3)




def outputs_of(fmu):
    md = read_model_description(fmu)
    return [v.name for v in md.modelVariables if v.causality == "output"]


def test_model_description_is_fmi3_with_both_interfaces(fmu):
    md = read_model_description(fmu)
    assert md.fmiVersion == "3.0"
    assert md.coSimulation is not None and md.coSimulation.modelIdentifier == "SphericalRobot"
    independent = [v for v in md.modelVariables if v.causality == "independent"]
    assert [v.name for v in independent] == ["time"]
    vrs = [v.valueReference for v in md.modelVariables]
    assert len(vrs) == len(set(vrs)), "value references are unique over the whole FMU"
    assert len(outputs_of(fmu)) == 36
    assert md.modelExchange is not None and md.modelExchange.modelIdentifier == "SphericalRobot"
    # fmpy 0.3.32 reads FMI 3 interface attributes by its own field names, which
    # spell the XSD's providesDirectionalDerivatives in the singular: read the XML.
    with zipfile.ZipFile(fmu) as z:
        root = ET.fromstring(z.read("modelDescription.xml"))
    for kind in ("ModelExchange", "CoSimulation"):
        el = root.find(kind)
        for attr in ("providesDirectionalDerivatives", "providesAdjointDerivatives",
                     "canGetAndSetFMUState", "canSerializeFMUState"):
            assert el.get(attr) == "true", (kind, attr)
    assert md.modelExchange.needsCompletedIntegratorStep
    assert md.numberOfContinuousStates == 13
    assert md.numberOfEventIndicators == 0


def test_validate_fmu_reports_no_problems(fmu):
    assert validate_fmu(fmu) == []


def test_fmutool_check_passes(fmu):
    out = subprocess.run([str(FMUTOOL), "-input", fmu, "-check"], capture_output=True, text=True, timeout=300)
    text = out.stdout + out.stderr
    assert out.returncode == 0, text
    assert "compliant with FMI-3.0" in text, text
    assert "No semantic error" in text, text
    assert "ERROR" not in text and "WARNING" not in text, text


@pytest.mark.parametrize("scenario", sorted(SCENARIOS))
def test_co_simulation_matches_the_library(fmu, cli, tmp_path, scenario):
    tau, stop = SCENARIOS[scenario]
    ref = library_run(cli, scenario, tmp_path)
    ref = ref[ref["t"] <= stop + 1e-9]
    res = simulate_fmu(
        fmu,
        start_time=0.0,
        stop_time=stop,
        output_interval=0.01,
        start_values={"lean0": math.pi / 4, "tau_drive": tau},
        fmi_type="CoSimulation",
    )
    assert len(res) == len(ref)
    assert np.allclose(res["time"], ref["t"], rtol=0, atol=1e-12)
    # The same plant, the same steps: as for FMI 2, bit-identical up to the CSV's printing.
    worst = max(np.max(np.abs(res[n] - ref[n])) for n in outputs_of(fmu))
    assert worst <= 1e-9, f"largest difference to the library run: {worst}"


# CVODE's relative tolerance for the Model Exchange runs (fmpy derives the
# absolute tolerance from it and the states' nominals, all 1), as for FMI 2 ME.
ME_RTOL = 1e-12


@pytest.mark.parametrize("scenario", sorted(SCENARIOS))
def test_model_exchange_with_cvode_matches_the_library(fmu, cli, tmp_path, scenario):
    """fmpy integrates FMI 3 Model Exchange with its bundled CVODE: fig3 over
    its 10 s, fig4 over its first 15 s, every output within 1e-6 of the library."""
    tau, stop = SCENARIOS[scenario]
    ref = library_run(cli, scenario, tmp_path)
    res = simulate_fmu(
        fmu,
        fmi_type="ModelExchange",
        solver="CVode",
        relative_tolerance=ME_RTOL,
        start_time=0.0,
        stop_time=stop,
        output_interval=0.01,
        start_values={"lean0": math.pi / 4, "tau_drive": tau},
    )
    n = len(res)
    assert n == round(stop / 0.01) + 1
    assert np.allclose(res["time"], ref["t"][:n], rtol=0, atol=1e-12)
    worst, name = max((float(np.max(np.abs(res[k] - ref[k][:n]))), k) for k in outputs_of(fmu))
    assert worst <= 1e-6, f"largest difference to the library run over {stop} s: {worst} ({name})"


def _slave(fmu_dir, md, name):
    s = FMU3Slave(
        guid=md.guid,
        unzipDirectory=fmu_dir,
        modelIdentifier=md.coSimulation.modelIdentifier,
        instanceName=name,
    )
    s.instantiate()
    return s


def test_manual_loop_two_instances_state_save_restore_serialize(fmu, tmp_path):
    fmu_dir = str((tmp_path / "unzipped").resolve())
    extract(fmu, fmu_dir)
    md = read_model_description(fmu_dir)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    outs = [vr[v.name] for v in md.modelVariables if v.causality == "output"]
    a, b = _slave(fmu_dir, md, "a"), _slave(fmu_dir, md, "b")
    for s in (a, b):
        s.setFloat64([vr["lean0"]], [math.pi / 4])
        s.enterInitializationMode(startTime=0.0)
        s.exitInitializationMode()

    def torques(k):
        return [1.0 + 0.1 * math.sin(0.3 * k), 0.05 * math.cos(0.7 * k)]

    h, t = 0.01, 0.0
    for k in range(60):
        for s in (a, b):
            s.setFloat64([vr["tau_drive"], vr["tau_steer"]], torques(k))
            event, terminate, early, last = s.doStep(t, h)
            assert (event, terminate, early) == (False, False, False)
            assert last == pytest.approx(t + h, abs=1e-12)
        t += h
        assert a.getFloat64(outs) == b.getFloat64(outs)

    state = a.getFMUState()
    blob = a.serializeFMUState(state)
    assert bytes(blob[:4]) == b"SBFU"

    def run(s, t0, n=25):
        rows, tt = [], t0
        for k in range(n):
            s.setFloat64([vr["tau_drive"], vr["tau_steer"]], torques(100 + k))
            s.doStep(tt, 0.007)
            tt += 0.007
            rows.append(s.getFloat64(outs))
        return rows

    first = run(a, t)
    a.setFMUState(state)
    assert run(a, t) == first, "restore + step again must be bit-identical"
    state_b = b.deserializeFMUState(blob)
    b.setFMUState(state_b)
    assert run(b, t) == first
    a.freeFMUState(state)
    b.freeFMUState(state_b)
    for s in (a, b):
        s.terminate()
        s.freeInstance()
    shutil.rmtree(fmu_dir, ignore_errors=True)
