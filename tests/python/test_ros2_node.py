"""`spherebot serve --transport ros2` against a ROS 2 client the project did
not write: eclipse-zenoh (the session) and rosbags (type hashes and CDR),
with rmw_zenoh's key expressions and the 33-byte attachment written here
from rmw_zenoh's published design (as docs/ros2.md states it), not taken
from the plant's code.

    cargo build --release -p spherebot-cli
    .venv/bin/python -m pytest tests/python/test_ros2_node.py
"""

import csv
import math
import os
import queue
import socket
import struct
import subprocess
import sys
import time
from pathlib import Path

import pytest
import zenoh
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent.parent
BIN = Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target")) / "release" / "spherebot"
IFACES = ROOT / "ros2" / "interfaces"
WATCHDOG = 60.0


def need_bin():
    if not BIN.exists():
        if os.environ.get("CI"):
            pytest.fail(f"{BIN} missing")
        pytest.skip(f"{BIN} missing: cargo build --release -p spherebot-cli")
    return BIN


@pytest.fixture(scope="module")
def store():
    return make_store()


def make_store():
    """rosbags' Jazzy store plus simulation_interfaces 2.1.0 (from ros2/interfaces)."""
    ts = get_typestore(Stores.ROS2_JAZZY)
    add = {}
    for p in sorted((IFACES / "simulation_interfaces" / "msg").glob("*.msg")):
        add.update(get_types_from_msg(p.read_text(), f"simulation_interfaces/msg/{p.stem}"))
    for p in sorted((IFACES / "simulation_interfaces" / "srv").glob("*.srv")):
        req, resp = p.read_text().split("---\n")
        for part, text in (("Request", req), ("Response", resp)):
            if not text.strip():
                text = "uint8 structure_needs_at_least_one_member\n"
            ((_, v),) = get_types_from_msg(text, f"simulation_interfaces/msg/{p.stem}_{part}").items()
            add[f"simulation_interfaces/srv/{p.stem}_{part}"] = v
    ts.register(add)
    return ts


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def dds(t):
    pkg, kind, name = t.split("/")
    return f"{pkg}::{kind}::dds_::{name}_"


def topic_key(store, topic, t):
    # <domain>/<topic without outer slashes>/<pkg>::msg::dds_::<Name>_/<RIHS01 hash>
    return f"0/{topic.strip('/')}/{dds(t)}/{store.hash_rihs01(t)}"


def attachment(seq, gid=b"\x42" * 16):
    return struct.pack("<qqB", seq, time.time_ns(), 16) + gid


class Client:
    """A ROS 2 client over plain Zenoh: listens on a loopback endpoint, the plant connects."""

    def __init__(self, store, port):
        self.store = store
        conf = zenoh.Config()
        conf.insert_json5("mode", '"peer"')
        conf.insert_json5("scouting/multicast/enabled", "false")
        conf.insert_json5("listen/endpoints", f'["tcp/127.0.0.1:{port}"]')
        self.s = zenoh.open(conf)
        self.q = queue.Queue()
        self.subs = []
        self.seq = 0
        self.tokens = set()
        self.lv = self.s.liveliness().declare_subscriber("@ros2_lv/**", self._lv, history=True)

    def _lv(self, sample):
        k = str(sample.key_expr)
        if sample.kind == zenoh.SampleKind.PUT:
            self.tokens.add(k)
        else:
            self.tokens.discard(k)

    def subscribe(self, topic, t):
        key = topic_key(self.store, topic, t)

        def cb(sample, topic=topic, t=t):
            att = sample.attachment
            self.q.put((topic, t, bytes(sample.payload), None if att is None else bytes(att)))

        self.subs.append(self.s.declare_subscriber(key, cb))

    def publish(self, topic, t, payload):
        self.seq += 1
        self.s.put(topic_key(self.store, topic, t), bytes(payload), attachment=attachment(self.seq))

    def service_key(self, robot, name):
        """The service's key expression, from its SS liveliness token (as the graph shows it)."""
        want = f"/%{robot}%{name}/"
        deadline = time.time() + 20
        while time.time() < deadline:
            for tok in list(self.tokens):
                parts = tok.split("/")
                if len(parts) > 12 and parts[5] == "SS" and f"/{parts[9]}/" == want:
                    return f"0/{robot}/{name}/{parts[10]}/{parts[11]}", parts[11]
            time.sleep(0.05)
        raise AssertionError(f"no service token for /{robot}/{name}: {sorted(self.tokens)}")

    def call(self, robot, name, srv, req):
        key, _ = self.service_key(robot, name)
        self.seq += 1
        payload = bytes(self.store.serialize_cdr(req, f"{srv}_Request"))
        replies = list(self.s.get(key, payload=payload, attachment=attachment(self.seq), timeout=30.0))
        assert len(replies) == 1, replies
        r = replies[0]
        assert r.ok is not None, r.err
        att = bytes(r.ok.attachment)
        assert len(att) == 33 and struct.unpack("<q", att[:8])[0] == self.seq and att[17:] == b"\x42" * 16
        return self.store.deserialize_cdr(bytes(r.ok.payload), f"{srv}_Response")

    def drain(self, timeout=0.5):
        out = []
        end = time.time() + timeout
        while True:
            try:
                out.append(self.q.get(timeout=max(0.0, end - time.time())))
            except queue.Empty:
                return out

    def close(self):
        self.s.close()


def start_plant(port, robot, *extra):
    p = subprocess.Popen(
        [str(need_bin()), "serve", "--transport", "ros2", "--robot", robot,
         "--endpoint", f"tcp/127.0.0.1:{port}", *extra],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    return p


def stop(p):
    p.terminate()
    try:
        _, err = p.communicate(timeout=10)
    except subprocess.TimeoutExpired:
        p.kill()
        _, err = p.communicate()
    return err


def wait_node(c, robot):
    deadline = time.time() + 20
    while time.time() < deadline:
        if any(t.split("/")[5:6] == ["NN"] and t.endswith(f"/%{robot}/spherebot_plant") for t in c.tokens):
            return
        time.sleep(0.05)
    raise AssertionError(f"node of {robot} never appeared: {sorted(c.tokens)}")


def msgs_of(store):
    Float64MultiArray = store.types["std_msgs/msg/Float64MultiArray"]
    Layout = store.types["std_msgs/msg/MultiArrayLayout"]
    return lambda data: bytes(store.serialize_cdr(
        Float64MultiArray(layout=Layout(dim=[], data_offset=0), data=__import__("numpy").array(data, dtype="float64")),
        "std_msgs/msg/Float64MultiArray"))


def step(c, store, robot, n=1):
    Req = store.types["simulation_interfaces/srv/StepSimulation_Request"]
    return c.call(robot, "step_simulation", "simulation_interfaces/srv/StepSimulation", Req(steps=n)).result


def test_paper_fig3_lockstep(store, tmp_path):
    port = free_port()
    c = Client(store, port)
    p = start_plant(port, "r1", "--scenario", "paper-fig3", "--step", "0.001")
    try:
        wait_node(c, "r1")
        # Graph: tokens for the node, each publisher, the subscription and the services.
        for kind, topic, t in [
            ("MP", "/r1/odom", "nav_msgs/msg/Odometry"), ("MP", "/r1/tf", "tf2_msgs/msg/TFMessage"),
            ("MP", "/r1/joint_states", "sensor_msgs/msg/JointState"), ("MP", "/clock", "rosgraph_msgs/msg/Clock"),
            ("MP", "/r1/imu", "sensor_msgs/msg/Imu"),
            ("MS", "/r1/effort_controller/commands", "std_msgs/msg/Float64MultiArray"),
        ]:
            mangled = topic.replace("/", "%")
            hit = [tk for tk in c.tokens
                   if tk.split("/")[5] == kind and f"/{mangled}/{dds(t)}/{store.hash_rihs01(t)}/" in tk]
            assert hit, (kind, topic, sorted(c.tokens))
        for topic, t in [("/r1/odom", "nav_msgs/msg/Odometry"), ("/r1/tf", "tf2_msgs/msg/TFMessage"),
                         ("/r1/joint_states", "sensor_msgs/msg/JointState"), ("/clock", "rosgraph_msgs/msg/Clock")]:
            c.subscribe(topic, t)
        Feat = store.types["simulation_interfaces/srv/GetSimulatorFeatures_Request"]
        f = c.call("r1", "get_simulator_features", "simulation_interfaces/srv/GetSimulatorFeatures",
                   Feat(structure_needs_at_least_one_member=0))
        assert 31 in list(f.features.features) and 32 in list(f.features.features)
        cmd = msgs_of(store)
        time.sleep(0.5)
        c.publish("/r1/effort_controller/commands", "std_msgs/msg/Float64MultiArray", cmd([1.0, 0.0]))
        time.sleep(0.5)
        c.drain(0.2)
        n = 300
        odom = []
        got = set()
        for k in range(n):
            assert step(c, store, "r1").result == 1
            # The reply comes after the step's topics were published; odom is the last.
            while True:
                topic, t, payload, att = c.q.get(timeout=10)
                assert att is not None and len(att) == 33 and att[16] == 16
                m = store.deserialize_cdr(payload, t)
                got.add(topic)
                if topic == "/r1/joint_states":
                    assert list(m.effort) == [1.0, 0.0]
                if topic == "/r1/odom":
                    odom.append(m)
                    break
        assert got == {"/r1/odom", "/r1/tf", "/r1/joint_states", "/clock"}
        # The library: `simulate` with the same 1 ms steps.
        csv_path = tmp_path / "lib.csv"
        subprocess.run([str(BIN), "simulate", "--scenario", "paper-fig3", "--duration", str(n * 0.001),
                        "--output-interval", "0.001", "--out", str(csv_path), "-q"],
                       check=True, timeout=60, capture_output=True)
        rows = list(csv.DictReader(open(csv_path)))
        for k, m in enumerate(odom):
            r = rows[k + 1]
            tt = m.header.stamp.sec + m.header.stamp.nanosec * 1e-9
            assert abs(tt - float(r["t"])) < 1e-9
            assert abs(m.pose.pose.position.x - float(r["x"])) < 1e-9, (k, m.pose.pose.position.x, r["x"])
            assert abs(m.pose.pose.position.y - float(r["y"])) < 1e-9
        # Faults: malformed CDR is logged and ignored, a wrong length refused; the held torque stays.
        c.publish("/r1/effort_controller/commands", "std_msgs/msg/Float64MultiArray", b"\x00\x01\x00\x00\xff\xff")
        c.publish("/r1/effort_controller/commands", "std_msgs/msg/Float64MultiArray", cmd([1.0, 2.0, 3.0]))
        time.sleep(0.5)
        c.drain(0.1)
        assert step(c, store, "r1").result == 1
        js = [store.deserialize_cdr(pl, t) for tp, t, pl, _ in c.drain(1.0) if tp == "/r1/joint_states"]
        assert js and list(js[-1].effort) == [1.0, 0.0]
        # A vanished controller: another process publishes a torque and is killed; the plant still steps.
        code = (
            "import zenoh,struct,time,sys\n"
            "c=zenoh.Config();c.insert_json5('mode','\"peer\"');c.insert_json5('scouting/multicast/enabled','false')\n"
            f"c.insert_json5('connect/endpoints','[\"tcp/127.0.0.1:{port}\"]');c.insert_json5('listen/endpoints','[]')\n"
            "s=zenoh.open(c);time.sleep(1.0)\n"
            f"s.put(sys.argv[1],bytes.fromhex(sys.argv[2]),attachment=struct.pack('<qqB',1,time.time_ns(),16)+b'\\x07'*16)\n"
            "print('sent',flush=True);time.sleep(60)\n")
        key = topic_key(store, "/r1/effort_controller/commands", "std_msgs/msg/Float64MultiArray")
        ctl = subprocess.Popen([sys.executable, "-c", code, key, cmd([0.5, 0.0]).hex()],
                               stdout=subprocess.PIPE, text=True)
        assert ctl.stdout.readline().strip() == "sent"
        time.sleep(0.3)
        ctl.kill()
        ctl.wait(10)
        assert step(c, store, "r1", 5).result == 1
        js = [store.deserialize_cdr(pl, t) for tp, t, pl, _ in c.drain(1.0) if tp == "/r1/joint_states"]
        assert len(js) == 5 and list(js[-1].effort) == [0.5, 0.0]
        assert p.poll() is None
        # Not paused → StepSimulation refused with RESULT_INCORRECT_STATE.
        SS = store.types["simulation_interfaces/srv/SetSimulationState_Request"]
        St = store.types["simulation_interfaces/msg/SimulationState"]
        r = c.call("r1", "set_simulation_state", "simulation_interfaces/srv/SetSimulationState", SS(state=St(state=1)))
        assert r.result.result == 1
        assert step(c, store, "r1").result == 3
        r = c.call("r1", "set_simulation_state", "simulation_interfaces/srv/SetSimulationState", SS(state=St(state=2)))
        assert r.result.result == 1
        # Reset: back to the scenario's initial conditions (t = 0).
        RS = store.types["simulation_interfaces/srv/ResetSimulation_Request"]
        c.drain(0.1)
        assert c.call("r1", "reset_simulation", "simulation_interfaces/srv/ResetSimulation",
                      RS(scope=255)).result.result == 1
        assert step(c, store, "r1").result == 1
        od = [store.deserialize_cdr(pl, t) for tp, t, pl, _ in c.drain(1.0) if tp == "/r1/odom"]
        assert od[-1].header.stamp.sec == 0 and od[-1].header.stamp.nanosec == 1_000_000
    finally:
        err = stop(p)
        c.close()
    assert "malformed effort command ignored" in err, err
    assert "effort command refused: effort command has 3 values" in err, err


def test_two_robots_stay_apart(store):
    port = free_port()
    c = Client(store, port)
    p1 = start_plant(port, "ra")
    p2 = start_plant(port, "rb")
    try:
        wait_node(c, "ra")
        wait_node(c, "rb")
        c.subscribe("/ra/odom", "nav_msgs/msg/Odometry")
        c.subscribe("/rb/odom", "nav_msgs/msg/Odometry")
        time.sleep(0.5)
        c.drain(0.2)
        for _ in range(3):
            assert step(c, store, "ra").result == 1
        got = c.drain(1.0)
        assert [tp for tp, *_ in got] == ["/ra/odom"] * 3
        assert all(store.deserialize_cdr(pl, t).child_frame_id == "ra/base_link" for _, t, pl, _ in got)
        assert step(c, store, "rb").result == 1
        got = c.drain(1.0)
        assert [tp for tp, *_ in got] == ["/rb/odom"]
        assert store.deserialize_cdr(got[0][2], got[0][1]).header.stamp.nanosec == 1_000_000
        # A command to ra reaches ra only: rb's joints keep zero effort.
        c.subscribe("/ra/joint_states", "sensor_msgs/msg/JointState")
        c.subscribe("/rb/joint_states", "sensor_msgs/msg/JointState")
        time.sleep(0.5)
        c.publish("/ra/effort_controller/commands", "std_msgs/msg/Float64MultiArray", msgs_of(store)([2.0, -0.5]))
        time.sleep(0.5)
        c.drain(0.2)
        assert step(c, store, "ra").result == 1 and step(c, store, "rb").result == 1
        js = {tp: store.deserialize_cdr(pl, t) for tp, t, pl, _ in c.drain(1.0) if tp.endswith("joint_states")}
        assert list(js["/ra/joint_states"].effort) == [2.0, -0.5]
        assert list(js["/rb/joint_states"].effort) == [0.0, 0.0]
    finally:
        stop(p1)
        stop(p2)
        c.close()


def qmul(a, b):
    """Hamilton product of (w, x, y, z) quaternions."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (aw * bw - ax * bx - ay * by - az * bz, aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx, aw * bz + ax * by - ay * bx + az * bw)


def check_recording(mcap_path, csv_path, robot):
    """rosbags opens the recording and deserializes every message; every
    topic carries one message per CSV row, stamped with the row's time; odom
    and tf positions equal the CSV's x, y to the last bit; the orientations
    equal R_G = R_S·Ry(−drive_angle) computed here from the CSV's q_* and
    drive_angle (to rounding); joints and IMU equal the CSV's columns."""
    from rosbags.highlevel import AnyReader

    rows = list(csv.DictReader(open(csv_path)))
    assert len(rows) > 10
    seen = {}
    per_topic = {}
    with AnyReader([Path(mcap_path)]) as reader:
        assert {c.topic for c in reader.connections} == {
            f"/{robot}/{t}" for t in ("tf", "tf_static", "odom", "joint_states", "imu", "robot_description")
        } | {"/clock"}
        for conn, ts, raw in reader.messages():
            m = reader.deserialize(raw, conn.msgtype)
            seen[conn.topic] = seen.get(conn.topic, 0) + 1
            per_topic.setdefault(conn.topic, []).append((ts, m))
    for topic in (f"/{robot}/tf", f"/{robot}/odom", f"/{robot}/joint_states", f"/{robot}/imu", "/clock"):
        assert seen[topic] == len(rows), (topic, seen, len(rows))
    assert seen[f"/{robot}/robot_description"] == 1 and seen[f"/{robot}/tf_static"] == 1
    urdf = per_topic[f"/{robot}/robot_description"][0][1].data
    assert f'<link name="{robot}/base_link"' in urdf
    streams = zip(rows, per_topic[f"/{robot}/odom"], per_topic[f"/{robot}/tf"],
                  per_topic[f"/{robot}/joint_states"], per_topic[f"/{robot}/imu"], per_topic["/clock"])
    f = float
    for r, (ts, od), (_, tf), (_, js), (_, imu), (_, ck) in streams:
        t = f(r["t"])
        assert ts == round(t * 1e9), (ts, t)
        assert ck.clock.sec * 1_000_000_000 + ck.clock.nanosec == ts
        p = od.pose.pose.position
        assert (p.x, p.y) == (f(r["x"]), f(r["y"]))
        assert od.header.frame_id == "odom" and od.child_frame_id == f"{robot}/base_link"
        d = f(r["drive_angle"])
        qs = (f(r["q_w"]), f(r["q_x"]), f(r["q_y"]), f(r["q_z"]))
        qg = qmul(qs, (math.cos(-d / 2), 0.0, math.sin(-d / 2), 0.0))
        o = od.pose.pose.orientation
        assert max(abs(a - b) for a, b in zip((o.w, o.x, o.y, o.z), qg)) < 4e-16 * 4, ((o.w, o.x, o.y, o.z), qg)
        base, shell, pend = tf.transforms
        assert (base.header.frame_id, base.child_frame_id) == ("odom", f"{robot}/base_link")
        assert (base.transform.translation.x, base.transform.translation.y) == (p.x, p.y)
        assert base.transform.rotation == o
        assert (shell.header.frame_id, shell.child_frame_id) == (f"{robot}/base_link", f"{robot}/shell_link")
        sq = shell.transform.rotation
        assert abs(sq.w - math.cos(d / 2)) < 1e-15 and abs(sq.y - math.sin(d / 2)) < 1e-15 and sq.x == sq.z == 0
        b = f(r["tilt"])
        pq = pend.transform.rotation
        assert pend.child_frame_id == f"{robot}/pendulum_link"
        assert abs(pq.w - math.cos(b / 2)) < 1e-15 and abs(pq.x - math.sin(b / 2)) < 1e-15 and pq.y == pq.z == 0
        assert list(js.name) == ["drive_joint", "steer_joint"]
        assert list(js.position) == [d, b]
        assert list(js.velocity) == [f(r["drive_rate"]), f(r["tilt_rate"])]
        assert list(js.effort) == [f(r["tau_drive"]), f(r["tau_steer"])]
        w, a = imu.angular_velocity, imu.linear_acceleration
        assert (w.x, w.y, w.z) == (f(r["imu_wx"]), f(r["imu_wy"]), f(r["imu_wz"]))
        assert (a.x, a.y, a.z) == (f(r["imu_ax"]), f(r["imu_ay"]), f(r["imu_az"]))
        assert imu.orientation == o and imu.header.frame_id == f"{robot}/imu_link"
        assert od.twist.twist.angular == w


def test_simulate_record_mcap(tmp_path):
    mcap_path, csv_path = tmp_path / "run.mcap", tmp_path / "run.csv"
    subprocess.run([str(need_bin()), "simulate", "--scenario", "paper-fig3", "--duration", "1",
                    "--out", str(csv_path), "--record", str(mcap_path), "--record-robot", "r1", "-q"],
                   check=True, timeout=120, capture_output=True)
    check_recording(mcap_path, csv_path, "r1")


def test_drive_record_mcap(tmp_path):
    """`drive --record` over the Zenoh transport: the same recording from the bus's rows."""
    port = free_port()
    robot = f"rec{os.getpid()}"
    endpoint = f"tcp/127.0.0.1:{port}"
    plant = subprocess.Popen([str(need_bin()), "serve", "--transport", "zenoh", "--robot", robot,
                              "--endpoint", endpoint, "-q"], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        mcap_path, csv_path = tmp_path / "drive.mcap", tmp_path / "drive.csv"
        subprocess.run([str(BIN), "drive", "--transport", "zenoh", "--robot", robot, "--endpoint", endpoint,
                        "--scenario", "paper-fig3", "--duration", "0.5", "--out", str(csv_path),
                        "--record", str(mcap_path), "--record-robot", "d1", "-q"],
                       check=True, timeout=120, capture_output=True)
        check_recording(mcap_path, csv_path, "d1")
    finally:
        stop(plant)


def test_cosim_record_mcap(tmp_path):
    """`cosim --record` through the FMU (built by `cargo xtask fmu`, as test_fmpy.py does)."""
    fmu = Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target")) / "fmu" / "SphericalRobot.fmu"
    subprocess.run(["cargo", "xtask", "fmu"], cwd=ROOT, check=True, timeout=1800, capture_output=True)
    mcap_path, csv_path = tmp_path / "cosim.mcap", tmp_path / "cosim.csv"
    subprocess.run([str(need_bin()), "cosim", "--fmu", str(fmu), "--scenario", "paper-fig3", "--duration", "0.5",
                    "--out", str(csv_path), "--record", str(mcap_path), "--record-robot", "c1", "-q"],
                   check=True, timeout=120, capture_output=True)
    check_recording(mcap_path, csv_path, "c1")
