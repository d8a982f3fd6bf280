#!/usr/bin/env python3
"""The reference waypoint controller (waypoint_law.py) as a ROS 2 client of
`spherebot serve --transport ros2` (rmw_zenoh's wire format, Jazzy+), written
with eclipse-zenoh (the session) and rosbags (type hashes and CDR), without
a ROS 2 installation. It uses only the topics and services documented in the
README's "ROS 2" section and ros2/README.md:

- subscribes to `/NAME/imu` (gyroscope = the gimbal's angular velocity in
  gimbal axes; accelerometer, unless its covariance[0] is -1, "no
  estimate"), `/NAME/joint_states` (`drive_joint` velocity = drive_rate,
  `steer_joint` position and velocity = tilt, tilt_rate) and `/NAME/odom`
  (its position only, as the position fix, at --fix-rate);
- publishes `[tau_drive, tau_steer]` on `/NAME/effort_controller/commands`
  (std_msgs/msg/Float64MultiArray);
- resets with `/NAME/reset_simulation` and advances with
  `/NAME/step_simulation` (simulation_interfaces 2.1.0), --period seconds
  at a time (the node's --step must divide it).

The node should start at rest at the origin, heading 0 (e.g. `--scenario
steer-from-rest`, whose initial state is rest; the node holds zero torques
after a reset). Without a router (`rmw_zenohd`), --listen makes this client
listen on the endpoint the node connects to.

    spherebot serve --transport ros2 --robot r1 --scenario steer-from-rest --step 0.01 &
    python examples/python/ros2_waypoints.py --robot r1 --listen --step 0.01 --out run.csv
"""

import argparse
import os
import queue
import random
import struct
import sys
import time
from pathlib import Path

import numpy as np
import zenoh
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

sys.path.insert(0, str(Path(__file__).resolve().parent))
from waypoint_law import FixClock, WaypointController, add_run_arguments, parse_waypoints  # noqa: E402

IMU, JOINTS, ODOM = "sensor_msgs/msg/Imu", "sensor_msgs/msg/JointState", "nav_msgs/msg/Odometry"
EFFORT = "std_msgs/msg/Float64MultiArray"
# The parts of simulation_interfaces 2.1.0 this client sends and reads (CDR
# layout only: the services' key expressions, with their type hashes, are
# read from the node's liveliness tokens).
SIM_TYPES = {
    "simulation_interfaces/msg/Result": "uint8 result\nstring error_message\n",
    "simulation_interfaces/msg/StepSimulation_Request": "uint64 steps\n",
    "simulation_interfaces/msg/StepSimulation_Response": "Result result\n",
    "simulation_interfaces/msg/ResetSimulation_Request": "uint8 scope\n",
    "simulation_interfaces/msg/ResetSimulation_Response": "Result result\n",
}
RESULT_OK = 1


def typestore():
    ts = get_typestore(Stores.ROS2_JAZZY)
    add = {}
    for name, text in SIM_TYPES.items():
        add.update(get_types_from_msg(text, name))
    ts.register(add)
    return ts


def dds(t):
    pkg, kind, name = t.split("/")
    return f"{pkg}::{kind}::dds_::{name}_"


class Node:
    """Just enough of an rmw_zenoh client: topic keys, the attachment, service calls."""

    def __init__(self, store, endpoint, listen, domain):
        self.store, self.domain = store, domain
        conf = zenoh.Config()
        conf.insert_json5("mode", '"peer"')
        conf.insert_json5("scouting/multicast/enabled", "false")
        if listen:
            conf.insert_json5("listen/endpoints", f'["{endpoint}"]')
            conf.insert_json5("connect/endpoints", "[]")
        else:
            conf.insert_json5("listen/endpoints", "[]")
            conf.insert_json5("connect/endpoints", f'["{endpoint}"]')
        self.s = zenoh.open(conf)
        self.gid = random.getrandbits(128).to_bytes(16, "little")
        self.seq = 0
        self.tokens = set()
        self.q = queue.Queue()
        self.subs = []
        self.lv = self.s.liveliness().declare_subscriber("@ros2_lv/**", self._token, history=True)

    def _token(self, sample):
        (self.tokens.add if sample.kind == zenoh.SampleKind.PUT else self.tokens.discard)(str(sample.key_expr))

    def key(self, topic, t):
        return f"{self.domain}/{topic.strip('/')}/{dds(t)}/{self.store.hash_rihs01(t)}"

    def attachment(self):
        self.seq += 1
        return struct.pack("<qqB", self.seq, time.time_ns(), 16) + self.gid

    def subscribe(self, topic, t):
        self.subs.append(self.s.declare_subscriber(
            self.key(topic, t), lambda sample, t=t: self.q.put((t, bytes(sample.payload)))))

    def publish(self, topic, t, msg):
        self.s.put(self.key(topic, t), bytes(self.store.serialize_cdr(msg, t)), attachment=self.attachment())

    def service_key(self, robot, name, timeout):
        """The service's key expression from its SS liveliness token."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            for tok in list(self.tokens):
                p = tok.split("/")
                if len(p) > 12 and p[5] == "SS" and p[9] == f"%{robot}%{name}":
                    return f"{self.domain}/{robot}/{name}/{p[10]}/{p[11]}"
            time.sleep(0.05)
        raise TimeoutError(f"no service /{robot}/{name} (is `spherebot serve --transport ros2` connected?)")

    def call(self, key, srv, req, timeout):
        payload = bytes(self.store.serialize_cdr(req, f"simulation_interfaces/msg/{srv}_Request"))
        for r in self.s.get(key, payload=payload, attachment=self.attachment(), timeout=timeout):
            if r.ok is not None:
                return self.store.deserialize_cdr(bytes(r.ok.payload), f"simulation_interfaces/msg/{srv}_Response")
        raise TimeoutError(f"no reply from {key}")


def stamp_ns(msg):
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--robot", required=True)
    add_run_arguments(ap, "longest wait for the node or a reply, wall-clock s")
    ap.add_argument("--listen", action="store_true", help="listen on --endpoint (no router): the node connects")
    ap.add_argument("--step", type=float, default=0.001, help="the node's --step, s")
    ap.add_argument("--period", type=float, default=0.01, help="control period, s (a multiple of --step)")
    ap.add_argument("--out", required=True, help="CSV: t, odom x, y, the torques in force (joint_states effort)")
    a = ap.parse_args()
    steps = round(a.period / a.step)
    if steps < 1 or abs(steps * a.step - a.period) > 1e-9 * a.period:
        sys.exit(f"--period {a.period} is not a multiple of --step {a.step}")

    store = typestore()
    node = Node(store, a.endpoint, a.listen, int(os.environ.get("ROS_DOMAIN_ID") or 0))
    ns = f"/{a.robot}"
    for topic, t in ((f"{ns}/imu", IMU), (f"{ns}/joint_states", JOINTS), (f"{ns}/odom", ODOM)):
        node.subscribe(topic, t)
    step_key = node.service_key(a.robot, "step_simulation", a.timeout)
    reset_key = node.service_key(a.robot, "reset_simulation", a.timeout)
    Float64MultiArray, Layout = store.types[EFFORT], store.types["std_msgs/msg/MultiArrayLayout"]
    StepReq = store.types["simulation_interfaces/msg/StepSimulation_Request"]
    ResetReq = store.types["simulation_interfaces/msg/ResetSimulation_Request"]
    time.sleep(0.3)  # let the subscriptions reach the node

    latest = {}

    def wait_for(t_ns):
        """Every subscribed topic stamped t_ns (to 1 µs; odom comes last of a step)."""
        deadline = time.monotonic() + a.timeout
        while not all(t in latest and abs(stamp_ns(latest[t]) - t_ns) <= 1000 for t in (IMU, JOINTS, ODOM)):
            try:
                t, payload = node.q.get(timeout=max(0.0, deadline - time.monotonic()))
            except queue.Empty:
                raise TimeoutError(f"no topics stamped {t_ns} ns") from None
            latest[t] = store.deserialize_cdr(payload, t)

    # Back to the node's initial state (at rest, zero torques); it publishes the topics at t = 0.
    r = node.call(reset_key, "ResetSimulation", ResetReq(scope=255), a.timeout)
    assert r.result.result == RESULT_OK, r.result.error_message
    wait_for(0)
    law = WaypointController(parse_waypoints(a.waypoints))
    fixes = FixClock(a.fix_rate)
    rows = []
    k, stop_at = 0, None
    while True:
        t = k * a.period
        imu, js, odom = latest[IMU], latest[JOINTS], latest[ODOM]
        w, acc = imu.angular_velocity, imu.linear_acceleration
        accel = None if imu.linear_acceleration_covariance[0] == -1.0 else (acc.x, acc.y, acc.z)
        j = {n: i for i, n in enumerate(js.name)}
        d, s = j["drive_joint"], j["steer_joint"]
        p = odom.pose.pose.position
        fix = (p.x, p.y) if fixes.due(t) else None
        tau = law.update(t, (w.x, w.y, w.z), accel, js.velocity[d], js.position[s], js.velocity[s], fix)
        rows.append((t, p.x, p.y, js.effort[d], js.effort[s]))  # the torques in force until now
        if law.done() and stop_at is None:
            stop_at = t + 1.0  # one more second, braking
        if t > a.duration or (stop_at is not None and t >= stop_at):
            break
        node.publish(f"{ns}/effort_controller/commands", EFFORT,
                     Float64MultiArray(layout=Layout(dim=[], data_offset=0), data=np.array(tau, dtype=np.float64)))
        r = node.call(step_key, "StepSimulation", StepReq(steps=steps), a.timeout)
        assert r.result.result == RESULT_OK, r.result.error_message
        k += 1
        wait_for(round(k * steps * a.step * 1e9))
        got = latest[JOINTS].effort
        assert (got[d], got[s]) == tau, f"the node stepped with {list(got)}, not {tau}"
    node.s.close()
    with open(a.out, "w") as f:
        f.write("t,x,y,tau_drive,tau_steer\n")
        for row in rows:
            f.write(",".join(repr(float(v)) for v in row) + "\n")
    print("arrivals (by the estimate): " + ", ".join(f"{t:.2f}" for t in law.arrivals), file=sys.stderr)
    if not law.done():
        sys.exit(f"only {len(law.arrivals)} of {len(law.waypoints)} waypoints reached within {a.duration} s")


if __name__ == "__main__":
    main()
