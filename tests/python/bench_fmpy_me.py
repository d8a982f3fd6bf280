"""Benchmark, not a test: paper-fig3 (10 s) through fmpy's Model Exchange with
CVODE against fmpy's Co-Simulation run of the same FMU, measured in one run
(medians of alternating runs), with the number of fmi2GetDerivatives and
fmi2CompletedIntegratorStep calls CVODE made at each tolerance.

    cargo xtask fmu
    .venv/bin/python tests/python/bench_fmpy_me.py [repeats]

The calls are counted in a separate run with fmpy's call logger (which
slows a run down), never in a timed one. Every path is absolute: fmpy chdirs
while loading.
"""

import math
import os
import statistics
import sys
import time
from collections import Counter
from pathlib import Path

from fmpy import extract, simulate_fmu

ROOT = Path(__file__).resolve().parents[2]
TARGET = Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))
if not TARGET.is_absolute():
    TARGET = ROOT / TARGET
FMU = (TARGET / "fmu" / "SphericalRobot.fmu").resolve()
START = {"lean0": math.pi / 4, "tau_drive": 1.0}


def run(unzipped, fmi_type, rtol=None, logger=None):
    kw = dict(solver="CVode", relative_tolerance=rtol) if fmi_type == "ModelExchange" else {}
    return simulate_fmu(
        unzipped,
        stop_time=10.0,
        output_interval=0.01,
        start_values=START,
        fmi_type=fmi_type,
        fmi_call_logger=logger,
        **kw,
    )


def calls(unzipped, rtol):
    seen = Counter()

    def log(message):
        # fmpy's call logger gets one line per call, "fmi2Name(...) -> status".
        seen[message.split("(", 1)[0].strip()] += 1

    run(unzipped, "ModelExchange", rtol, log)
    return seen["fmi2GetDerivatives"], seen["fmi2CompletedIntegratorStep"]


def main():
    repeats = int(sys.argv[1]) if len(sys.argv) > 1 else 5
    if not FMU.exists():
        sys.exit(f"{FMU} is missing: run `cargo xtask fmu` first")
    unzipped = extract(str(FMU))
    cases = [("CoSimulation", None), ("ModelExchange", 1e-12), ("ModelExchange", 1e-10)]
    times = {c: [] for c in cases}
    for _ in range(repeats):
        for c in cases:
            t0 = time.perf_counter()
            run(unzipped, *c)
            times[c].append(time.perf_counter() - t0)
    cs = statistics.median(times[cases[0]])
    print(f"paper-fig3, 10 s, median of {repeats} alternating runs (fmpy's overhead included):")
    print(f"  fmpy CS (the FMU's own dopri5): {cs * 1e3:.1f} ms")
    for c in cases[1:]:
        ders, steps = calls(unzipped, c[1])
        me = statistics.median(times[c])
        print(
            f"  fmpy ME, CVODE rtol {c[1]:g}: {me * 1e3:.1f} ms, ratio {me / cs:.2f} to CS; "
            f"{ders} fmi2GetDerivatives, {steps} fmi2CompletedIntegratorStep"
        )


if __name__ == "__main__":
    main()
