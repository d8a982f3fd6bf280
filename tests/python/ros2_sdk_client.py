"""A ROS 2 client for `spherebot serve --transport ros2` built on
zenoh-ros2-sdk (PyPI, pinned in requirements.txt): an rmw_zenoh
implementation the project did not write (its own key expressions,
liveliness tokens, attachments and type hashes; CDR from rosbags).

Reusable: `open_sdk(port)` opens the SDK's one Zenoh session offline, and
`PlantClient` subscribes to a robot's topics, publishes effort commands and
calls the simulation_interfaces services.

What the SDK needs here that its README does not say:
- a local message-definitions directory: the SDK's registry is created by the
  first `get_registry(dir)` call and otherwise clones ros2/common_interfaces
  etc. from GitHub at run time; we point it at `ros2/interfaces/` (the
  project's pinned definitions, laid out as `<pkg>/msg|srv/<Name>.msg|srv`)
  and make any clone attempt an error;
- its session is a process-wide singleton that always *connects* to
  `tcp/<router_ip>:<router_port>`; with no `rmw_zenohd` here, the plant
  connects to us instead: `ZENOH_CONFIG_OVERRIDE` makes the SDK's session
  listen on a loopback port and connect nowhere;
- a work-around for short type names inside a .srv (see
  `_alias_srv_nested_types`);
- services with an empty request (`GetSimulatorFeatures`) are refused by the
  SDK ("Empty request definition"), so that one is not called through it.
"""

import os
import queue
import threading
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent.parent
IFACES = ROOT / "ros2" / "interfaces"

TOPICS = {
    "odom": "nav_msgs/msg/Odometry",
    "tf": "tf2_msgs/msg/TFMessage",
    "joint_states": "sensor_msgs/msg/JointState",
    "imu": "sensor_msgs/msg/Imu",
}
CLOCK = ("/clock", "rosgraph_msgs/msg/Clock")
COMMAND = ("effort_controller/commands", "std_msgs/msg/Float64MultiArray")

_opened = threading.Lock()


def open_sdk(port, messages_dir=IFACES):
    """Open the SDK's session listening on tcp/127.0.0.1:`port` (multicast
    scouting off, no connect), with message definitions from `messages_dir`
    only (never cloned). Returns the `ZenohSession` singleton."""
    os.environ["ZENOH_CONFIG_OVERRIDE"] = (
        f'listen/endpoints=["tcp/127.0.0.1:{port}"];connect/endpoints=[];scouting/multicast/enabled=false'
    )
    import zenoh_ros2_sdk as sdk
    from zenoh_ros2_sdk import _cache, message_registry

    def no_clone(repo_name, commit=None):
        raise RuntimeError(f"zenoh-ros2-sdk tried to clone {repo_name}: a definition is missing from {messages_dir}")

    _cache.clone_to_cache = no_clone
    message_registry.clone_to_cache = no_clone
    with _opened:
        reg = message_registry.get_registry(str(messages_dir))
        if Path(reg.messages_dir) != Path(messages_dir) and sdk.ZenohSession._instance is None:
            # No session is open: start a registry of `messages_dir` (the
            # SDK keeps one per process; test_ros2_action.py adds files).
            message_registry._registry = None
            reg = message_registry.get_registry(str(messages_dir))
        if Path(reg.messages_dir) != Path(messages_dir):
            raise RuntimeError(f"the SDK's registry already uses {reg.messages_dir}")
        session = sdk.ZenohSession.get_instance("127.0.0.1", port)
    _alias_srv_nested_types(session, Path(messages_dir))
    return session


def _alias_srv_nested_types(session, messages_dir):
    """Work around the SDK (0.1.8) resolving a short type name inside a .srv
    (`Result result` in StepSimulation.srv) to `<pkg>/srv/msg/Result`
    instead of `<pkg>/msg/Result` when it registers the request/response
    with rosbags: the reply then fails to deserialize with
    `KeyError: 'simulation_interfaces/srv/msg/Result'`. Register each
    message of a package that has services under that name too. (The SDK's
    own type-hash code resolves the name correctly, so keys match.)"""
    from rosbags.typesys import get_types_from_msg

    add = {}
    for srv_dir in messages_dir.glob("*/srv"):
        pkg = srv_dir.parent.name
        for m in sorted((srv_dir.parent / "msg").glob("*.msg")):
            name = f"{pkg}/srv/msg/{m.stem}"
            if name not in session.store.types:
                add.update(get_types_from_msg(m.read_text(), name))
    if add:
        session.store.register(add)


class PlantClient:
    """One robot's topics, command and services through zenoh-ros2-sdk.
    Received messages go to `self.q` as (topic, message)."""

    def __init__(self, robot, port, topics=("odom", "tf", "joint_states"), clock=True, node="sdk_controller"):
        import zenoh_ros2_sdk as sdk

        self.sdk = sdk
        self.robot = robot
        self.port = port
        self.session = open_sdk(port)
        self.q = queue.Queue()
        self.entities = []
        kw = dict(router_ip="127.0.0.1", router_port=port, node_name=node, namespace=f"/{robot}")
        self.kw = kw
        for t in topics:
            name = f"/{robot}/{t}"
            self._sub(name, TOPICS[t], kw)
        if clock:
            self._sub(CLOCK[0], CLOCK[1], kw)
        self.cmd = sdk.ROS2Publisher(topic=f"/{robot}/{COMMAND[0]}", msg_type=COMMAND[1], **kw)
        self.entities.append(self.cmd)
        self.clients = {}

    def _sub(self, name, msg_type, kw):
        sub = self.sdk.ROS2Subscriber(topic=name, msg_type=msg_type, callback=lambda m, n=name: self.q.put((n, m)),
                                      **kw)
        self.entities.append(sub)

    def command(self, tau_drive, tau_steer):
        """Publish [tau_drive, tau_steer] in the forward command controller convention."""
        layout = self.session.store.types["std_msgs/msg/MultiArrayLayout"](dim=[], data_offset=0)
        self.cmd.publish(layout=layout, data=np.array([tau_drive, tau_steer], dtype=np.float64))

    def service(self, name, srv_type, timeout=30.0):
        if name not in self.clients:
            c = self.sdk.ROS2ServiceClient(service_name=f"/{self.robot}/{name}", srv_type=srv_type, timeout=timeout,
                                           **self.kw)
            self.clients[name] = c
            self.entities.append(c)
        return self.clients[name]

    def step(self, steps=1):
        """StepSimulation: returns simulation_interfaces/msg/Result's code (1 = OK), or None on timeout."""
        r = self.service("step_simulation", "simulation_interfaces/srv/StepSimulation").call(steps=steps)
        return None if r is None else r.result.result

    def wait_for(self, topic, timeout=10.0):
        """Messages up to and including the next one on `topic`: [(topic, msg), ...]."""
        got = []
        while True:
            n, m = self.q.get(timeout=timeout)
            got.append((n, m))
            if n == topic:
                return got

    def drain(self, timeout=0.3):
        out = []
        while True:
            try:
                out.append(self.q.get(timeout=timeout))
            except queue.Empty:
                return out

    def close(self):
        for e in self.entities:
            e.close()
        self.session.close()
