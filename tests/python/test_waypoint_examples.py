"""The example waypoint controllers of examples/python against a spawned
plant: over Zenoh (`zenoh_waypoints.py`, the bus's own messages) and as a
ROS 2 client (`ros2_waypoints.py`, eclipse-zenoh + rosbags speaking
rmw_zenoh to `spherebot serve --transport ros2`). Each must steer the robot,
from rest at the origin, heading 0, through the square (3,0) (3,3) (0,3)
(0,0) within 90 s: judged here on the plant's own positions (the CSV's x, y),
in order, within 0.2 m, with |torques| <= 3 N·m; over Zenoh also contact_fz
> 0 and no slip (friction coefficient 1) at every row.

    cargo build --release -p spherebot-cli
    .venv/bin/python -m pytest tests/python/test_waypoint_examples.py
"""

import csv
import os
import socket
import subprocess
import sys
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent.parent
EXAMPLES = ROOT / "examples" / "python"
BIN = Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target")) / "release" / "spherebot"
SQUARE = [(3.0, 0.0), (3.0, 3.0), (0.0, 3.0), (0.0, 0.0)]
WATCHDOG = 240  # s, wall clock, for one controller run


def need_bin():
    # A missing binary is a failure, not a skip.
    if not BIN.exists():
        pytest.fail(f"{BIN} missing: cargo build --release -p spherebot-cli", pytrace=False)
    return BIN


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def judge(rows, bound=90.0, radius=0.2, max_torque=3.0, contact=True):
    """Arrival times of the square, judged on the true positions."""
    arrivals = []
    for r in rows:
        t = float(r["t"])
        while len(arrivals) < len(SQUARE):
            wx, wy = SQUARE[len(arrivals)]
            if ((float(r["x"]) - wx) ** 2 + (float(r["y"]) - wy) ** 2) ** 0.5 <= radius:
                arrivals.append(t)
            else:
                break
        assert abs(float(r["tau_drive"])) <= max_torque and abs(float(r["tau_steer"])) <= max_torque, r
        if contact:
            fz = float(r["contact_fz"])
            assert fz > 0, f"lift-off at t = {t}"
            assert (float(r["contact_fx"]) ** 2 + float(r["contact_fy"]) ** 2) ** 0.5 <= fz, f"slip at t = {t}"
    assert len(arrivals) == len(SQUARE), f"reached only {arrivals}"
    assert arrivals[-1] <= bound, arrivals
    return arrivals


def stop(p):
    p.terminate()
    try:
        p.communicate(timeout=10)
    except subprocess.TimeoutExpired:
        p.kill()
        p.communicate()


def test_zenoh_example_reaches_the_square(tmp_path):
    port = free_port()
    robot, endpoint = f"pywp-{os.getpid()}", f"tcp/127.0.0.1:{port}"
    plant = subprocess.Popen([str(need_bin()), "serve", "--transport", "zenoh", "--robot", robot, "--endpoint",
                              endpoint, "-q"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert plant.stdout.readline().startswith("serving")
        out = tmp_path / "square.csv"
        subprocess.run([sys.executable, str(EXAMPLES / "zenoh_waypoints.py"), "--robot", robot, "--endpoint",
                        endpoint, "--waypoints", "3,0 3,3 0,3 0,0", "--duration", "90", "--out", str(out)],
                       check=True, timeout=WATCHDOG)
    finally:
        stop(plant)
    rows = list(csv.DictReader(open(out)))
    arrivals = judge(rows)
    print(f"zenoh example: arrivals {arrivals}")


def test_ros2_example_reaches_the_square(tmp_path):
    port = free_port()
    robot, endpoint = f"pyros{os.getpid()}", f"tcp/127.0.0.1:{port}"
    out = tmp_path / "square.csv"
    # The client listens (there is no rmw_zenohd here); the node connects to it.
    ctl = subprocess.Popen([sys.executable, str(EXAMPLES / "ros2_waypoints.py"), "--robot", robot, "--listen",
                            "--endpoint", endpoint, "--step", "0.01", "--duration", "90", "--out", str(out)])
    node = subprocess.Popen([str(need_bin()), "serve", "--transport", "ros2", "--robot", robot, "--endpoint",
                             endpoint, "--scenario", "steer-from-rest", "--step", "0.01", "-q"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert ctl.wait(timeout=WATCHDOG) == 0
    finally:
        if ctl.poll() is None:
            ctl.kill()
        stop(node)
    rows = list(csv.DictReader(open(out)))
    # Over ROS 2 the contact force is not published: positions (odom) and torques (joint_states effort) only.
    arrivals = judge(rows, contact=False)
    print(f"ros2 example: arrivals {arrivals}")
