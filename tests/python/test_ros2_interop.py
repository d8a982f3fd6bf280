"""ROS 2 interop of spherebot-ros2, checked against rosbags (an independent
implementation of REP 2011 type hashes, CDR and MCAP) and python-xxhash.

    cargo build --release -p spherebot-ros2 --examples
    .venv/bin/python -m pytest tests/python/test_ros2_interop.py
"""

import hashlib
import json
import math
import os
import struct
import subprocess
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
import xxhash
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

import ros2_action_types

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent.parent
EX = Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target")) / "release" / "examples"
IFACES = ROOT / "ros2" / "interfaces"


def need(name):
    p = EX / name
    if not p.exists():
        if os.environ.get("CI"):
            pytest.fail(f"{p} missing (scripts/test.sh builds --all-targets first)")
        pytest.skip(f"{p} missing: cargo build --release -p spherebot-ros2 --examples")
    return p


@pytest.fixture(scope="module")
def fixtures():
    out = subprocess.run([need("ros2_fixtures")], check=True, capture_output=True, text=True, timeout=120).stdout
    return [json.loads(line) for line in out.splitlines()]


@pytest.fixture(scope="module")
def store():
    ts = get_typestore(Stores.ROS2_JAZZY)
    # simulation_interfaces is not in rosbags' store: register its .msg
    # files (as written from the 2.1.0 release) and the service parts.
    add = {}
    for p in sorted((IFACES / "simulation_interfaces" / "msg").glob("*.msg")):
        add.update(get_types_from_msg(p.read_text(), f"simulation_interfaces/msg/{p.stem}"))
    for p in sorted((IFACES / "simulation_interfaces" / "srv").glob("*.srv")):
        req, resp = p.read_text().split("---\n")
        for part, text in (("Request", req), ("Response", resp)):
            if not text.strip():
                text = "uint8 structure_needs_at_least_one_member\n"
            # parsed as a msg of the package (so that `Result` resolves to
            # simulation_interfaces/msg/Result), then named as rosidl names it
            (_, v), = get_types_from_msg(text, f"simulation_interfaces/msg/{p.stem}_{part}").items()
            add[f"simulation_interfaces/srv/{p.stem}_{part}"] = v
    ts.register(add)
    return ros2_action_types.register(ts)


STANDARD = [
    "builtin_interfaces/msg/Time", "std_msgs/msg/Header", "std_msgs/msg/String",
    "std_msgs/msg/Float64MultiArray", "std_msgs/msg/MultiArrayLayout", "std_msgs/msg/MultiArrayDimension",
    "geometry_msgs/msg/Vector3", "geometry_msgs/msg/Quaternion", "geometry_msgs/msg/Point",
    "geometry_msgs/msg/Pose", "geometry_msgs/msg/Twist", "geometry_msgs/msg/Transform",
    "geometry_msgs/msg/TransformStamped", "geometry_msgs/msg/PoseWithCovariance",
    "geometry_msgs/msg/TwistWithCovariance", "tf2_msgs/msg/TFMessage", "nav_msgs/msg/Odometry",
    "sensor_msgs/msg/JointState", "sensor_msgs/msg/Imu", "rosgraph_msgs/msg/Clock",
]
# service_msgs/msg/ServiceEventInfo is not compared with rosbags 0.11.9: rosbags
# numbers the .msg `char` as FIELD_TYPE_CHAR (13), while rosidl_adapter maps
# `char` to uint8 (rosidl_adapter/msg/__init__.py: 'char': 'uint8'), so rosbags
# gives RIHS01_83f8... where ROS gives RIHS01_41bc... (PUBLISHED below).

# Published values (rosbags, Jazzy).
PUBLISHED = {
    "geometry_msgs/msg/Twist": "RIHS01_9c45bf16fe0983d80e3cfe750d6835843d265a9a6c46bd2e609fcddde6fb8d2a",
    "nav_msgs/msg/Odometry": "RIHS01_3cc97dc7fb7502f8714462c526d369e35b603cfc34d946e3f2eda2766dfec6e0",
    "tf2_msgs/msg/TFMessage": "RIHS01_e369d0f05a23ae52508854b66f6aa0437f3449d652e8cbf22d5abe85d020f087",
    "rosgraph_msgs/msg/Clock": "RIHS01_692f7a66e93a3c83e71765d033b60349ba68023a8c689a79e48078bcb5c58564",
    "std_msgs/msg/String": "RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18",
    # The values rosidl_generator_c wrote into its generated code
    # (`*__get_type_hash` / `*__EXPECTED_HASH` of builds of these packages,
    # simulation_interfaces with `uint64 steps`, i.e. 2.x).
    "builtin_interfaces/msg/Time": "RIHS01_b106235e25a4c5ed35098aa0a61a3ee9c9b18d197f398b0e4206cea9acf9c197",
    "service_msgs/msg/ServiceEventInfo": "RIHS01_41bcbbe07a75c9b52bc96bfd5c24d7f0fc0a08c0cb7921b3373c5732345a6f45",
    "simulation_interfaces/msg/Result": "RIHS01_cf43a306adff3337a0a47143d8f5689933bc70a30478f13b077dc1fe3bc5ad17",
    "simulation_interfaces/srv/StepSimulation": "RIHS01_913fe0653690ce6bf8f09f316e6a626747012e9fca31e26719910d417aa8565c",
    "simulation_interfaces/srv/StepSimulation_Request": "RIHS01_cda33f6887815f3dce0f90e61fd8efd39bda13ae264ddede15c33fbad890630e",
    "simulation_interfaces/srv/StepSimulation_Response": "RIHS01_5b4acf2d0ce7c3fc125d0bef2acb9b5a81377e80db6b696b81beeffb9824fb5c",
    "simulation_interfaces/srv/StepSimulation_Event": "RIHS01_1796fda54ba381a56d32c10784cabf78e14d6c8a1912a515a47d6597ad431d90",
}


def hashes(fixtures):
    return {f["type"]: f["hash"] for f in fixtures if f["kind"] == "hash"}


def test_standard_hashes_match_rosbags(fixtures, store):
    h = hashes(fixtures)
    for t in STANDARD:
        assert h[t] == store.hash_rihs01(t), t


def test_published_hashes(fixtures):
    h = hashes(fixtures)
    for t, v in PUBLISHED.items():
        assert h[t] == v, t


def test_simulation_interfaces_message_hashes_match_rosbags(fixtures, store):
    h = hashes(fixtures)
    names = [t for t in h if t.startswith("simulation_interfaces/") and not t.endswith("_Event")
             and "/action/" not in t and ("/msg/" in t or t.endswith(("_Request", "_Response")))]
    assert len(names) == 3 + 2 * 5
    for t in names:
        assert h[t] == store.hash_rihs01(t), t


ACTION_MSGS = ["unique_identifier_msgs/msg/UUID", "action_msgs/msg/GoalInfo", "action_msgs/msg/GoalStatus",
               "action_msgs/msg/GoalStatusArray"]


def test_action_msgs_hashes_match_rosbags_own_definitions(fixtures):
    """rosbags' Jazzy store carries its own copies of these four definitions."""
    h = hashes(fixtures)
    ts = get_typestore(Stores.ROS2_JAZZY)
    for t in ACTION_MSGS:
        assert h[t] == ts.hash_rihs01(t), t


def test_action_message_hashes_match_rosbags(fixtures, store):
    """Every message rosidl makes of SimulateSteps.action (field lists from
    ros2_action_types, hashed by rosbags) and CancelGoal's request and response."""
    h = hashes(fixtures)
    names = list(ros2_action_types.parts()) + list(ros2_action_types.generated()) + [
        "action_msgs/srv/CancelGoal_Request", "action_msgs/srv/CancelGoal_Response"]
    assert len(names) == 3 + 5 + 2
    for t in names:
        assert h[t] == store.hash_rihs01(t), t
    # and nothing else was generated under action/ but the two services, their events and the action type
    a = ros2_action_types.ACTION
    assert {t for t in h if "/action/" in t} == set(names[:8]) | {
        f"{a}_SendGoal", f"{a}_GetResult", f"{a}_SendGoal_Event", f"{a}_GetResult_Event", a}


# The hashes in the key expressions rmw_zenoh_cpp (Jazzy) declares for an
# example_interfaces/action/Fibonacci server, as a third-party rmw_zenoh
# client's tests record them (the status one is also rosbags'). Fibonacci.action
# (ros2/example_interfaces): goal `int32 order`, result and feedback `int32[] sequence`.
FIBONACCI = {
    "_SendGoal": "RIHS01_d1a57fb2a4afe8c21e34fb10db206f16ce6729b28531141472df92277c55b557",
    "_GetResult": "RIHS01_1b0de0d5d29dc955d92f546706568428632771db13ec84c15ec1c1a59f424a57",
    "_FeedbackMessage": "RIHS01_c1de71afd52e49a89c53d8262366884185bc0a02f78ce051c4e46b0a7fe59bb2",
    "action_msgs/srv/CancelGoal": "RIHS01_573d8b0a534451d7bc2ac8c5ffde8ac14b8593b7001175d0cd6516dcbeb8689a",
}


def test_the_action_expansion_rule_gives_the_published_fibonacci_hashes(store):
    """ros2_action_types' expansion (which the SimulateSteps checks above
    rest on) and _srv_hash give rmw_zenoh's values for Fibonacci."""
    a = "example_interfaces/action/Fibonacci"
    add = {}
    texts = {f"{a}_Goal": "int32 order\n", f"{a}_Result": "int32[] sequence\n", f"{a}_Feedback": "int32[] sequence\n"}
    for t, text in {**texts, **ros2_action_types.generated(a)}.items():
        add.update(get_types_from_msg(text, t))
    store.register(add)
    assert _srv_hash(store, f"{a}_SendGoal") == FIBONACCI["_SendGoal"]
    assert _srv_hash(store, f"{a}_GetResult") == FIBONACCI["_GetResult"]
    assert store.hash_rihs01(f"{a}_FeedbackMessage") == FIBONACCI["_FeedbackMessage"]
    assert _srv_hash(store, "action_msgs/srv/CancelGoal") == FIBONACCI["action_msgs/srv/CancelGoal"]


def _field(name, type_id, capacity=0, nested=""):
    return {"name": name, "type": {"type_id": type_id, "capacity": capacity, "string_capacity": 0,
                                   "nested_type_name": nested}}


def _td_of(store, t):
    """An individual type description built from rosbags' parsed fields (an
    independent parse of the same definitions), REP 2011 numbering."""
    ids = {"int8": 2, "uint8": 3, "char": 3, "int16": 4, "uint16": 5, "int32": 6, "uint32": 7, "int64": 8,
           "uint64": 9, "float32": 10, "float64": 11, "bool": 15, "byte": 16, "octet": 16, "string": 17}
    fields = []
    _, fdefs = store.fielddefs[t]
    for name, desc in fdefs:
        kind, rest = desc
        cap, inc = 0, 0
        if kind.name in ("ARRAY", "SEQUENCE"):
            (kind, rest), n = rest
            inc = 48 if desc[0].name == "ARRAY" else (96 if n else 144)
            cap = n
        if kind.name == "NAME":
            fields.append(_field(name, 1 + inc, cap, rest))
        else:
            base = rest[0] if isinstance(rest, tuple) else rest
            fields.append(_field(name, ids[base] + inc, cap))
    return {"type_name": t, "fields": fields}


def _srv_hash(store, srv):
    """REP 2011 hash of a service, assembled here by the rule of
    rosidl_generator_type_description (service = request_message,
    response_message, event_message; event = info, request[<=1], response[<=1])."""
    rq, rs, ev = srv + "_Request", srv + "_Response", srv + "_Event"
    tds = {
        srv: {"type_name": srv, "fields": [_field("request_message", 1, 0, rq), _field("response_message", 1, 0, rs),
                                           _field("event_message", 1, 0, ev)]},
        ev: {"type_name": ev, "fields": [_field("info", 1, 0, "service_msgs/msg/ServiceEventInfo"),
                                         _field("request", 97, 1, rq), _field("response", 97, 1, rs)]},
    }

    def refs(t, seen):
        td = tds.get(t) or _td_of(store, t)
        tds[t] = td
        for f in td["fields"]:
            n = f["type"]["nested_type_name"]
            if n and n not in seen:
                seen.add(n)
                refs(n, seen)
        return seen

    r = refs(srv, set())
    doc = {"type_description": tds[srv], "referenced_type_descriptions": [tds[n] for n in sorted(r)]}
    text = json.dumps(doc, ensure_ascii=True, separators=(", ", ": "), sort_keys=False)
    return "RIHS01_" + hashlib.sha256(text.encode()).hexdigest()


def test_service_hashes(fixtures, store):
    h = hashes(fixtures)
    for s in ["StepSimulation", "GetSimulatorFeatures", "GetSimulationState", "SetSimulationState", "ResetSimulation"]:
        t = f"simulation_interfaces/srv/{s}"
        assert h[t] == _srv_hash(store, t), t
    # The action's services are services like any .srv (REP 2011).
    a = ros2_action_types.ACTION
    for t in ["action_msgs/srv/CancelGoal", f"{a}_SendGoal", f"{a}_GetResult"]:
        assert h[t] == _srv_hash(store, t), t


def _msgs(store):
    """The values of examples/ros2_fixtures.rs, built with rosbags' classes."""
    m = store.types
    T = m["builtin_interfaces/msg/Time"]
    H = m["std_msgs/msg/Header"]
    V = m["geometry_msgs/msg/Vector3"]
    Q = m["geometry_msgs/msg/Quaternion"]
    stamp = T(sec=12, nanosec=345678901)
    ts = m["geometry_msgs/msg/TransformStamped"](
        header=H(stamp=stamp, frame_id="odom"), child_frame_id="robot1/base_link",
        transform=m["geometry_msgs/msg/Transform"](translation=V(x=1.5, y=-2.25, z=0.2),
                                                  rotation=Q(x=0.1, y=0.2, z=0.3, w=0.9273618495495703)))
    cov = np.arange(36, dtype=np.float64) * 0.5
    R = m["simulation_interfaces/msg/Result"]
    return [
        m["std_msgs/msg/String"](data="hello"),
        m["std_msgs/msg/String"](data=""),
        m["geometry_msgs/msg/Twist"](linear=V(x=1.0, y=2.0, z=3.0), angular=V(x=-1.0, y=0.5, z=1e-300)),
        m["tf2_msgs/msg/TFMessage"](transforms=[ts, ts]),
        m["nav_msgs/msg/Odometry"](
            header=H(stamp=stamp, frame_id="odom"), child_frame_id="robot1/base_link",
            pose=m["geometry_msgs/msg/PoseWithCovariance"](
                pose=m["geometry_msgs/msg/Pose"](position=m["geometry_msgs/msg/Point"](x=1.0, y=2.0, z=0.2),
                                                 orientation=Q(x=0.0, y=0.0, z=0.0, w=1.0)), covariance=cov),
            twist=m["geometry_msgs/msg/TwistWithCovariance"](
                twist=m["geometry_msgs/msg/Twist"](linear=V(x=0.1, y=0.0, z=0.0), angular=V(x=0.0, y=0.0, z=0.3)),
                covariance=cov)),
        m["sensor_msgs/msg/JointState"](
            header=H(stamp=stamp, frame_id="robot1/base_link"), name=["drive_joint", "steer_joint"],
            position=np.array([0.5, -0.25]), velocity=np.array([1.0, 2.0]), effort=np.array([1.0, 0.0])),
        m["sensor_msgs/msg/Imu"](
            header=H(stamp=stamp, frame_id="robot1/imu_link"), orientation=Q(x=0.0, y=0.0, z=0.0, w=1.0),
            orientation_covariance=np.zeros(9), angular_velocity=V(x=0.1, y=0.2, z=0.3),
            angular_velocity_covariance=np.zeros(9), linear_acceleration=V(x=0.0, y=0.0, z=9.81),
            linear_acceleration_covariance=np.array([-1.0] + [0.0] * 8)),
        m["rosgraph_msgs/msg/Clock"](clock=stamp),
        m["std_msgs/msg/Float64MultiArray"](
            layout=m["std_msgs/msg/MultiArrayLayout"](
                dim=[m["std_msgs/msg/MultiArrayDimension"](label="x", size=2, stride=2)], data_offset=0),
            data=np.array([1.0, 0.0])),
        m["simulation_interfaces/srv/StepSimulation_Request"](steps=7),
        m["simulation_interfaces/srv/StepSimulation_Response"](result=R(result=1, error_message="ok")),
        m["simulation_interfaces/srv/GetSimulatorFeatures_Response"](
            features=m["simulation_interfaces/msg/SimulatorFeatures"](
                features=np.array([31, 32, 24], dtype=np.uint16), spawn_formats=[], custom_info="spherebot")),
        m["simulation_interfaces/srv/GetSimulationState_Response"](
            state=m["simulation_interfaces/msg/SimulationState"](state=2), result=R(result=1, error_message="")),
        m["simulation_interfaces/srv/ResetSimulation_Request"](scope=255),
    ] + _action_msgs(store, stamp)


def _action_msgs(store, stamp):
    m = store.types
    a = ros2_action_types.ACTION
    U, GI, GS = m["unique_identifier_msgs/msg/UUID"], m["action_msgs/msg/GoalInfo"], m["action_msgs/msg/GoalStatus"]
    T = m["builtin_interfaces/msg/Time"]
    gid = U(uuid=np.array([(i * 17) % 256 for i in range(16)], dtype=np.uint8))
    R = m["simulation_interfaces/msg/Result"]
    return [
        m["action_msgs/msg/GoalStatusArray"](status_list=[
            GS(goal_info=GI(goal_id=gid, stamp=stamp), status=2),
            GS(goal_info=GI(goal_id=U(uuid=np.full(16, 0xee, dtype=np.uint8)), stamp=T(sec=1, nanosec=2)), status=6)]),
        m["action_msgs/srv/CancelGoal_Response"](return_code=3, goals_canceling=[GI(goal_id=gid, stamp=stamp)]),
        m[f"{a}_SendGoal_Request"](goal_id=gid, goal=m[f"{a}_Goal"](steps=2**63)),
        m[f"{a}_SendGoal_Response"](accepted=True, stamp=stamp),
        m[f"{a}_GetResult_Response"](status=5, result=m[f"{a}_Result"](
            result=R(result=4, error_message="canceled after 5 of 9 steps"))),
        m[f"{a}_FeedbackMessage"](goal_id=gid, feedback=m[f"{a}_Feedback"](completed_steps=5, remaining_steps=4)),
    ]


def test_cdr_bytes_match_rosbags(fixtures, store):
    cdr = [f for f in fixtures if f["kind"] == "cdr"]
    msgs = _msgs(store)
    assert len(cdr) == len(msgs)
    for f, m in zip(cdr, msgs):
        ours = bytes.fromhex(f["cdr"])
        theirs = bytes(store.serialize_cdr(m, f["type"]))
        assert ours == theirs, f["type"]
        # and rosbags reads ours back
        back = store.deserialize_cdr(ours, f["type"])
        assert bytes(store.serialize_cdr(back, f["type"])) == ours
    twist = next(f for f in cdr if f["type"] == "geometry_msgs/msg/Twist")
    assert len(bytes.fromhex(twist["cdr"])) == 52


def test_liveliness_token_gid_attachment(fixtures):
    tok = next(f for f in fixtures if f["kind"] == "token")
    # A token of rmw_zenoh's published design example, written out by hand.
    string_hash = "RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18"
    assert tok["token"] == ("@ros2_lv/0/8b20917502ee955ac4476e0266340d5c/0/10/MP/%/%/talker/%chatter/"
                            "std_msgs::msg::dds_::String_/" + string_hash + "/::,7:,:,:,,")
    # GID: XXH3-128 (python-xxhash, the C library), low 64 bits then high, little endian.
    h = xxhash.xxh3_128_intdigest(tok["token"].encode())
    gid = struct.pack("<QQ", h & (2**64 - 1), h >> 64)
    assert tok["gid"] == gid.hex()
    att = next(f for f in fixtures if f["kind"] == "attachment")
    expect = struct.pack("<qq", 1, 1_700_000_000_123_456_789) + bytes([16]) + gid
    assert bytes.fromhex(att["bytes"]) == expect
    assert len(expect) == 33


def _qmul(a, b):
    return (a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
            a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
            a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1],
            a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0])


def test_recording_opens_in_rosbags(tmp_path):
    exe = need("record_run")
    mcap, csv = tmp_path / "run.mcap", tmp_path / "run.csv"
    subprocess.run([exe, mcap, csv, "0.5"], check=True, timeout=300)
    rows = []
    for line in csv.read_text().splitlines()[1:]:
        rows.append([struct.unpack("<d", int(v, 16).to_bytes(8, "little"))[0] for v in line.split(",")])
    assert len(rows) == 51
    counts = {}
    odoms = []
    tfs = []
    with AnyReader([mcap]) as reader:
        assert {c.topic for c in reader.connections} == {
            "/robot1/tf", "/robot1/tf_static", "/robot1/odom", "/robot1/joint_states", "/robot1/imu",
            "/robot1/robot_description", "/clock"}
        for conn, t, raw in reader.messages():
            msg = reader.deserialize(raw, conn.msgtype)
            counts[conn.topic] = counts.get(conn.topic, 0) + 1
            if conn.topic == "/robot1/odom":
                odoms.append((t, msg))
            if conn.topic == "/robot1/robot_description":
                robot = ET.fromstring(msg.data)
                assert robot.tag == "robot"
                assert {j.get("name"): j.get("type") for j in robot.iter("joint")} == {
                    "drive_joint": "continuous", "steer_joint": "continuous", "imu_joint": "fixed"}
            if conn.topic == "/robot1/tf":
                tfs.append(msg)
    assert counts["/robot1/odom"] == 51 and counts["/clock"] == 51 and counts["/robot1/tf"] == 51
    assert counts["/robot1/robot_description"] == 1
    for (t, od), row in zip(odoms, rows):
        tt, x, y, qw, qx, qy, qz, drive = row
        assert t == round(tt * 1e9)
        p = od.pose.pose.position
        assert p.x == x and p.y == y  # to the last bit
        # R_G = R_S * Ry(-drive_angle), computed here from the CSV.
        qg = _qmul((qw, qx, qy, qz), (math.cos(-drive / 2), 0.0, math.sin(-drive / 2), 0.0))
        o = od.pose.pose.orientation
        assert max(abs(o.w - qg[0]), abs(o.x - qg[1]), abs(o.y - qg[2]), abs(o.z - qg[3])) < 1e-15
        assert od.header.frame_id == "odom" and od.child_frame_id == "robot1/base_link"
    for tf, (_, od) in zip(tfs, odoms):
        base = tf.transforms[0]
        assert base.child_frame_id == "robot1/base_link"
        assert base.transform.translation.x == od.pose.pose.position.x
        assert base.transform.rotation.w == od.pose.pose.orientation.w


def test_recording_summary_with_the_mcap_reader(tmp_path):
    """The official MCAP reader (as Foxglove tools use it) sees the ros2
    profile, cdr channels with ros2msg schemas, and an indexed summary."""
    from mcap.reader import make_reader

    exe = need("record_run")
    mcap, csv = tmp_path / "run.mcap", tmp_path / "run.csv"
    subprocess.run([exe, mcap, csv, "0.1"], check=True, timeout=300)
    with open(mcap, "rb") as f:
        reader = make_reader(f)
        assert reader.get_header().profile == "ros2"
        summary = reader.get_summary()
        assert summary is not None and summary.chunk_indexes
        assert summary.statistics.message_count == 5 * 11 + 2
        for ch in summary.channels.values():
            assert ch.message_encoding == "cdr"
            schema = summary.schemas[ch.schema_id]
            assert schema.encoding == "ros2msg" and "/msg/" in schema.name
            assert ch.metadata["topic_type_hash"].startswith("RIHS01_")
            assert "offered_qos_profiles" in ch.metadata
