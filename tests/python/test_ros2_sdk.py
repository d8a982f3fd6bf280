"""The independent client: zenoh-ros2-sdk (PyPI, pinned) drives
`spherebot serve --transport ros2` through paper-fig3 over loopback. It
receives odom, tf, joint_states and clock, publishes effort commands, calls
StepSimulation (1 ms steps, lean0 = π/4 from the serve options), and its
odometry matches the library (`spherebot simulate`) to 1e-9.

    cargo build --release -p spherebot-cli
    .venv/bin/python -m pytest tests/python/test_ros2_sdk.py
"""

import csv
import math
import os
import subprocess
import sys
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
import ros2_sdk_client as rc  # noqa: E402
from test_ros2_node import BIN, free_port, need_bin, stop  # noqa: E402

pytest.importorskip("zenoh_ros2_sdk")

SCENARIO = """name = "sdk-fig3"
duration = 10.0
output_interval = 0.001
[initial]
lean0 = 0.7853981633974483   # pi/4
[inputs]
tau_drive = 1.0
tau_steer = 0.0
"""


def test_sdk_client_drives_paper_fig3(tmp_path):
    scen = tmp_path / "fig3.toml"
    scen.write_text(SCENARIO)
    port = free_port()
    c = rc.PlantClient("sdk1", port)
    p = subprocess.Popen([str(need_bin()), "serve", "--transport", "ros2", "--robot", "sdk1",
                          "--endpoint", f"tcp/127.0.0.1:{port}", "--scenario", str(scen), "--step", "0.001"],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    n = 300
    try:
        # Discovery through the SDK's graph queries (`ros2 service list -t`, `ros2 topic list -t`).
        import time

        import zenoh_ros2_sdk as sdk

        deadline = time.time() + 30
        while time.time() < deadline:
            services = dict(sdk.get_service_names_and_types(router_ip="127.0.0.1", router_port=port))
            if "/sdk1/step_simulation" in services:
                break
            time.sleep(0.2)
        for name, ty in [("step_simulation", "StepSimulation"), ("get_simulation_state", "GetSimulationState"),
                         ("set_simulation_state", "SetSimulationState"), ("reset_simulation", "ResetSimulation"),
                         ("get_simulator_features", "GetSimulatorFeatures")]:
            assert services.get(f"/sdk1/{name}") == [f"simulation_interfaces/srv/{ty}"], services
        topics = dict(sdk.get_topic_names_and_types(router_ip="127.0.0.1", router_port=port))
        for name, ty in [("/sdk1/odom", "nav_msgs/msg/Odometry"), ("/sdk1/tf", "tf2_msgs/msg/TFMessage"),
                         ("/sdk1/joint_states", "sensor_msgs/msg/JointState"), ("/sdk1/imu", "sensor_msgs/msg/Imu"),
                         ("/clock", "rosgraph_msgs/msg/Clock"), ("/sdk1/robot_description", "std_msgs/msg/String"),
                         ("/sdk1/effort_controller/commands", "std_msgs/msg/Float64MultiArray")]:
            assert ty in topics.get(name, []), (name, topics)
        time.sleep(0.5)
        c.command(1.0, 0.0)
        # The command is held: wait until joint_states shows it (one step needed).
        c.drain(0.5)
        odom, seen, efforts = [], set(), []
        for k in range(n):
            assert c.step(1) == 1, k
            for topic, m in c.wait_for("/sdk1/odom"):
                seen.add(topic)
                if topic == "/sdk1/odom":
                    odom.append(m)
                elif topic == "/sdk1/joint_states":
                    efforts.append(list(m.effort))
                elif topic == "/sdk1/tf":
                    assert [t.child_frame_id for t in m.transforms] == [
                        "sdk1/base_link", "sdk1/shell_link", "sdk1/pendulum_link"]
        assert seen == {"/sdk1/odom", "/sdk1/tf", "/sdk1/joint_states", "/clock"}, seen
        assert efforts[0] == [1.0, 0.0] and all(e == [1.0, 0.0] for e in efforts)
    finally:
        err = stop(p)
        c.close()
    assert "error" not in err.lower(), err
    csv_path = tmp_path / "lib.csv"
    subprocess.run([str(BIN), "simulate", "--scenario", str(scen), "--duration", str(n * 0.001),
                    "--out", str(csv_path), "-q"], check=True, timeout=60, capture_output=True)
    rows = list(csv.DictReader(open(csv_path)))
    assert len(odom) == n
    worst = 0.0
    for k, m in enumerate(odom):
        r = rows[k + 1]
        t = m.header.stamp.sec + m.header.stamp.nanosec * 1e-9
        assert abs(t - float(r["t"])) < 1e-9
        for got, want in ((m.pose.pose.position.x, r["x"]), (m.pose.pose.position.y, r["y"])):
            worst = max(worst, abs(got - float(want)))
    print(f"zenoh-ros2-sdk odometry vs library: max |dx|, |dy| = {worst:.3g} m over {n} steps")
    assert worst <= 1e-9, worst
    # the run moved: paper-fig3 rolls forward
    assert math.hypot(odom[-1].pose.pose.position.x, odom[-1].pose.pose.position.y) > 1e-4
