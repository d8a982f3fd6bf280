"""Benchmark, not a test: fmpy.simulate_fmu of paper-fig3 from the packaged
.fmu (fmpy unzips it on every call) against the same FMU already extracted
to a directory, measured in one run. Prints both medians and their ratio.

    cargo xtask fmu
    .venv/bin/python tests/python/bench_fmpy_unzip.py [repeats]

Every path is absolute: fmpy chdirs while loading.
"""

import math
import os
import statistics
import sys
import tempfile
import time
import zipfile
from pathlib import Path

from fmpy import simulate_fmu

ROOT = Path(__file__).resolve().parents[2]
TARGET = Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))
if not TARGET.is_absolute():
    TARGET = ROOT / TARGET
FMU = (TARGET / "fmu" / "SphericalRobot.fmu").resolve()


def fig3(path):
    return simulate_fmu(
        str(path),
        start_time=0.0,
        stop_time=10.0,
        output_interval=0.01,
        start_values={"lean0": math.pi / 4, "tau_drive": 1.0},
        fmi_type="CoSimulation",
    )


def timed(path):
    t0 = time.perf_counter()
    fig3(path)
    return time.perf_counter() - t0


def main():
    repeats = int(sys.argv[1]) if len(sys.argv) > 1 else 20
    if not FMU.exists():
        sys.exit(f"{FMU} is missing: run `cargo xtask fmu` first")
    with zipfile.ZipFile(FMU) as z:
        unzipped = sum(i.file_size for i in z.infolist())
        so = z.getinfo("binaries/linux64/SphericalRobot.so").file_size
    with tempfile.TemporaryDirectory() as d:
        extracted = Path(d).resolve() / "SphericalRobot"
        with zipfile.ZipFile(FMU) as z:
            z.extractall(extracted)
        # Warm up both (page cache, imports), then interleave so drift hits both alike.
        fig3(FMU)
        fig3(extracted)
        from_fmu, from_dir = [], []
        for _ in range(repeats):
            from_fmu.append(timed(FMU))
            from_dir.append(timed(extracted))
    a, b = statistics.median(from_fmu), statistics.median(from_dir)
    print(f"archive: {FMU.stat().st_size} bytes, {unzipped} bytes unzipped; SphericalRobot.so {so} bytes")
    print(f"simulate_fmu paper-fig3, median of {repeats}: from .fmu {a * 1e3:.1f} ms, "
          f"from extracted directory {b * 1e3:.1f} ms, ratio {a / b:.2f}")


if __name__ == "__main__":
    main()
