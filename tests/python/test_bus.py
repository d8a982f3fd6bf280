"""Python controllers (iceoryx2, Zenoh) against a spawned `spherebot serve`:
the paper-fig3 trajectory they get equals `spherebot simulate`'s.

    cargo build --release -p spherebot-cli
    .venv/bin/python -m pytest tests/python/test_bus.py
"""

import os
import socket
import subprocess
import sys
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent.parent
BIN = Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target")) / "release" / "spherebot"


def read_csv(p):
    lines = Path(p).read_text().split()
    return lines[0].split(","), [[float(v) for v in l.split(",")] for l in lines[1:]]


@pytest.fixture(scope="module")
def simulated(tmp_path_factory):
    # A missing binary is a failure, not a skip: a skipped interop test would
    # let a run pass without checking anything.
    if not BIN.exists():
        pytest.fail(f"{BIN} missing: cargo build --release -p spherebot-cli", pytrace=False)
    out = tmp_path_factory.mktemp("sim") / "simulate.csv"
    subprocess.run([str(BIN), "simulate", "--scenario", "paper-fig3", "-q", "--out", str(out)], check=True, timeout=120)
    return read_csv(out)


def serve(args):
    p = subprocess.Popen([str(BIN), "serve", *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    line = p.stdout.readline()  # "serving <robot> session <hex>"
    assert line.startswith("serving"), line + p.stderr.read()
    return p


def compare(got, want):
    (h1, a), (h2, b) = got, want
    assert h1 == h2
    assert len(a) == len(b) == 1001
    worst = max(abs(x - y) for r, s in zip(a, b) for x, y in zip(r, s))
    assert worst <= 1e-6, worst
    # With the same step sequence and solver settings the numbers are the very
    # same (observed: 0 values differ); reported, not asserted, so that a change
    # of the plant's default settings does not break this interop test.
    differing = sum(x != y for r, s in zip(a, b) for x, y in zip(r, s))
    print(f"max |difference| {worst}, {differing} values not bit-identical")


def run_controller(script, args, tmp_path):
    out = tmp_path / "controller.csv"
    subprocess.run([sys.executable, str(HERE / script), *args, "--out", str(out)], check=True, timeout=120)
    return read_csv(out)


def test_iceoryx2_controller(simulated, tmp_path):
    robot, prefix = f"pyiox-{os.getpid()}", f"sbpy{os.getpid()}_"
    plant = serve(["--transport", "iceoryx2", "--robot", robot, "--iox-prefix", prefix])
    try:
        got = run_controller("doc_controller.py", ["--transport", "iceoryx2", "--robot", robot, "--prefix", prefix], tmp_path)
    finally:
        plant.terminate()  # SIGTERM: the plant removes its iceoryx2 resources
        plant.wait(timeout=20)
    compare(got, simulated)


def test_zenoh_controller(simulated, tmp_path):
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    robot, endpoint = f"pyzenoh-{os.getpid()}", f"tcp/127.0.0.1:{port}"
    plant = serve(["--transport", "zenoh", "--robot", robot, "--endpoint", endpoint])
    try:
        got = run_controller("doc_controller.py", ["--transport", "zenoh", "--robot", robot, "--endpoint", endpoint], tmp_path)
    finally:
        plant.kill()
        plant.wait(timeout=20)
    compare(got, simulated)
