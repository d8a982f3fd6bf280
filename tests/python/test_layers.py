"""The crates' layers, as `cargo metadata` shows them: the protocol has no
transport, thread pool or async runtime; the bus sits on the protocol and
knows nothing of ROS 2; the ROS 2 node sits on the bus; the plant depends on no
crate of the project.

    .venv/bin/python -m pytest tests/python/test_layers.py
"""

import json
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def normal_deps():
    meta = json.loads(subprocess.run(["cargo", "metadata", "--format-version", "1", "--no-deps", "--offline"],
                                     cwd=ROOT, check=True, capture_output=True, text=True).stdout)
    return {p["name"]: {d["name"] for d in p["dependencies"] if d["kind"] is None} for p in meta["packages"]}


def test_layers():
    deps = normal_deps()
    project = set(deps)
    assert not deps["spherebot-proto"] & {"zenoh", "iceoryx2", "tokio", "rayon"}, deps["spherebot-proto"]
    assert "spherebot-proto" in deps["spherebot-bus"]
    assert "spherebot-ros2" not in deps["spherebot-bus"], "the bus must not depend on ROS 2"
    assert "spherebot-bus" in deps["spherebot-ros2"], "the ROS 2 node runs on the bus (and through it, the protocol)"
    assert not deps["spherebot-plant"] & project, deps["spherebot-plant"] & project
