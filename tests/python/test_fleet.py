"""The gymnasium-style fleet environment (examples/python/fleet_env.py, only
the generated message module and the iceoryx2 wheel) against a spawned
`spherebot serve --fleet`: every robot's observations equal `spherebot
simulate`'s rows of its scenario (even robots paper-fig3, odd paper-fig4),
bit for bit.

    cargo build --release -p spherebot-cli
    .venv/bin/python -m pytest tests/python/test_fleet.py
"""

import os
import subprocess
import sys
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent.parent
BIN = Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target")) / "release" / "spherebot"
ENV = ROOT / "examples" / "python" / "fleet_env.py"


def read_csv(p):
    lines = Path(p).read_text().split()
    return lines[0].split(","), [[float(v) for v in l.split(",")] for l in lines[1:]]


def simulate(scenario, tmp_path):
    out = tmp_path / f"{scenario}.csv"
    subprocess.run([str(BIN), "simulate", "--scenario", scenario, "--duration", "1", "--output-interval", "0.01",
                    "-q", "--out", str(out)], check=True, timeout=120)
    return read_csv(out)


def test_fleet_env_matches_simulate(tmp_path):
    if not BIN.exists():
        pytest.fail(f"{BIN} missing: cargo build --release -p spherebot-cli", pytrace=False)
    fleet, prefix = f"pyfleet{os.getpid()}", f"sbpyf{os.getpid()}_"
    p = subprocess.Popen([str(BIN), "serve", "--transport", "iceoryx2", "--robot", fleet, "--fleet",
                          "--iox-prefix", prefix], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        line = p.stdout.readline()  # "serving <fleet> session <hex>"
        assert line.startswith("serving"), line + p.stderr.read()
        out = tmp_path / "fleet.csv"
        robots = 6
        subprocess.run([sys.executable, str(ENV), "--fleet", fleet, "--prefix", prefix, "--robots", str(robots),
                        "--steps", "100", "--dt", "0.01", "--out", str(out)], check=True, timeout=120)
    finally:
        p.terminate()
        p.wait(timeout=30)
    head, rows = read_csv(out)
    assert head[:3] == ["step", "robot", "t"]
    want = {0: simulate("paper-fig3", tmp_path), 1: simulate("paper-fig4", tmp_path)}
    for h, r in want.values():
        assert h[1:] == head[3:], "same output names"
        assert len(r) == 101
    assert len(rows) == 101 * robots
    differing = 0
    for step, robot, t, *obs in rows:
        h, ref = want[int(robot) % 2]
        ref_row = ref[int(step)]
        assert abs(t - ref_row[0]) <= 1e-12, (step, robot)
        differing += sum(a != b for a, b in zip(obs, ref_row[1:]))
    # Same solver settings and step sequence as `simulate`: the very same numbers.
    assert differing == 0, f"{differing} values differ from simulate"
