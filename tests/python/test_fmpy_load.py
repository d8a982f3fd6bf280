"""Both archives, all four interfaces, load and run in fmpy with no warning
of any kind: no Python warning (turned into errors here) from reading,
validating, instantiating or simulating, and no FMU log message at warning
status or above, with the FMU's debug logging on (every call traced)."""

import math
import subprocess
import warnings
from pathlib import Path

import pytest
from fmpy import read_model_description, simulate_fmu
from fmpy.validation import validate_fmu

from conftest import ROOT, TARGET

ARCHIVES = {
    "2.0": (TARGET / "fmu" / "SphericalRobot.fmu").resolve(),
    "3.0": (TARGET / "fmu" / "SphericalRobot-fmi3.fmu").resolve(),
}
# fmi2OK / fmi3OK is 0, warning 1; status values below 1 are fine.
WARNING = 1


@pytest.fixture(scope="module")
def archives():
    subprocess.run(["cargo", "xtask", "fmu"], cwd=ROOT, check=True)
    return {v: str(p) for v, p in ARCHIVES.items()}


@pytest.mark.parametrize("version", ["2.0", "3.0"])
@pytest.mark.parametrize("fmi_type", ["CoSimulation", "ModelExchange"])
def test_loads_and_runs_without_a_warning(archives, version, fmi_type):
    fmu = archives[version]
    messages = []

    def logger(*args):
        # FMI 2: (env, instance name, status, category, message);
        # FMI 3: (env, status, category, message).
        status, category, message = args[-3:]
        messages.append((status, category, message))

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        md = read_model_description(fmu, validate=True)
        assert md.fmiVersion == version
        assert validate_fmu(fmu) == []
        res = simulate_fmu(
            fmu,
            fmi_type=fmi_type,
            stop_time=1.0,
            output_interval=0.01,
            start_values={"lean0": math.pi / 4, "tau_drive": 1.0},
            debug_logging=True,
            logger=logger,
        )
    assert len(res) == 101 and math.isfinite(res[-1]["x"])
    # The trace is on, so the logger did hear from the FMU: a silent
    # logger would make the next check vacuous.
    assert messages, "the FMU logged nothing with debug logging on"
    bad = [m for m in messages if m[0] >= WARNING]
    assert not bad, bad
