"""The `SimulateSteps` action of `spherebot serve --transport ros2`, driven
through zenoh-ros2-sdk (PyPI, pinned; the project did not write it). The SDK
has no action client, so the test uses its service clients on
`/NAME/simulate_steps/_action/send_goal`, `get_result` and `cancel_goal` and
its subscribers on `…/feedback` and `…/status`.

Who computes which key expression (docs/ros2.md):
- `cancel_goal` (action_msgs/srv/CancelGoal), `status`
  (action_msgs/msg/GoalStatusArray), `feedback`
  (SimulateSteps_FeedbackMessage), `/clock` and the simulation_interfaces
  services: the SDK, type hash included, from definition files (for
  feedback, the generated messages of ros2_action_types written into the
  SDK's definitions directory);
- `send_goal` and `get_result`: the SDK cannot hash a service whose type is
  not `pkg/srv/…` (its compute_service_type_hash names the request
  `<pkg>/srv/<Name>_Request` whatever the type's middle part), so their
  hashes are given to it, computed here by REP 2011's rule
  (test_ros2_interop's `_srv_hash` over rosbags' parse of
  ros2_action_types), not by the plant's code. The SDK makes the key
  expression, the attachment and the CDR.

    cargo build --release -p spherebot-cli
    .venv/bin/python -m pytest tests/python/test_ros2_action.py -s
"""

import queue
import shutil
import sys
import threading
import time
import uuid
from pathlib import Path

import numpy as np
import pytest

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
import ros2_action_types as at  # noqa: E402
import ros2_sdk_client as rc  # noqa: E402
from test_ros2_interop import _srv_hash  # noqa: E402
from test_ros2_node import free_port, make_store, start_plant, stop  # noqa: E402

pytest.importorskip("zenoh_ros2_sdk")

A = at.ACTION
ROBOT = "act1"
NS = f"/{ROBOT}/simulate_steps/_action"
STEP_NS = 1_000_000  # --step 0.001
SI = "simulation_interfaces/srv"
UNKNOWN, ACCEPTED, EXECUTING, CANCELING, SUCCEEDED, CANCELED, ABORTED = range(7)
OK, NOT_FOUND, INCORRECT_STATE, OPERATION_FAILED = 1, 2, 3, 4
PAUSED, STOPPED, PLAYING = 2, 0, 1
ERROR_NONE, ERROR_REJECTED, ERROR_UNKNOWN_GOAL_ID, ERROR_GOAL_TERMINATED = range(4)


def srv_parts(name):
    req, resp = (rc.IFACES / "simulation_interfaces" / "srv" / f"{name}.srv").read_text().split("---\n")
    return req.strip() or "uint8 structure_needs_at_least_one_member", resp.strip()


class ActionClient:
    def __init__(self, port, messages_dir):
        import zenoh_ros2_sdk as sdk
        from zenoh_ros2_sdk.message_registry import get_registry

        self.sdk = sdk
        self.session = rc.open_sdk(port, messages_dir)
        reg = get_registry()
        # CDR classes of the generated types in the SDK's store (rosbags); the
        # hashes below do not come from these registrations.
        for t in ["unique_identifier_msgs/msg/UUID", "builtin_interfaces/msg/Time", "simulation_interfaces/msg/Result"]:
            assert reg.load_message_type(t), t
        at.register(self.session.store, cancel_goal=False)
        self.T = self.session.store.types
        kw = dict(router_ip="127.0.0.1", router_port=port, node_name="sdk_action_client", namespace=f"/{ROBOT}")
        self.kw = kw
        self.entities = []
        self.make_clients()
        self.feedback, self.status = queue.Queue(), queue.Queue()
        for topic, t, q in ((f"{NS}/feedback", f"{A}_FeedbackMessage", self.feedback),
                            (f"{NS}/status", "action_msgs/msg/GoalStatusArray", self.status)):
            self.entities.append(self.subscribe(topic, t, q))

    def make_clients(self):
        """The service clients (again for a new plant process: an SDK querier
        declared before did not reach a plant that connected later)."""
        sdk, kw = self.sdk, self.kw
        hstore = at.register(make_store())
        gen = at.generated()

        def client(name, srv_type, timeout=30.0, **extra):
            c = sdk.ROS2ServiceClient(service_name=name, srv_type=srv_type, timeout=timeout, **kw, **extra)
            self.entities.append(c)
            return c

        self.send_goal = client(f"{NS}/send_goal", f"{A}_SendGoal",
                                request_definition=gen[f"{A}_SendGoal_Request"],
                                response_definition=gen[f"{A}_SendGoal_Response"],
                                type_hash=_srv_hash(hstore, f"{A}_SendGoal"))
        self.get_result = client(f"{NS}/get_result", f"{A}_GetResult", timeout=60.0,
                                 request_definition=gen[f"{A}_GetResult_Request"],
                                 response_definition=gen[f"{A}_GetResult_Response"],
                                 type_hash=_srv_hash(hstore, f"{A}_GetResult"))
        # The SDK hashes these itself.
        self.cancel = client(f"{NS}/cancel_goal", "action_msgs/srv/CancelGoal")
        self.set_state = client(f"/{ROBOT}/set_simulation_state", f"{SI}/SetSimulationState")
        self.reset = client(f"/{ROBOT}/reset_simulation", f"{SI}/ResetSimulation")
        self.step = client(f"/{ROBOT}/step_simulation", f"{SI}/StepSimulation")
        # Empty requests: the SDK refuses an empty request definition, so it
        # is given as rosidl sees it (the one uint8 member), and hashes that.
        for attr, name in (("get_state", "GetSimulationState"), ("features", "GetSimulatorFeatures")):
            req, resp = srv_parts(name)
            snake = "".join("_" + c.lower() if c.isupper() else c for c in name).lstrip("_")
            setattr(self, attr, client(f"/{ROBOT}/{snake}", f"{SI}/{name}", request_definition=req,
                                       response_definition=resp))

    def subscribe(self, topic, t, q):
        return self.sdk.ROS2Subscriber(topic=topic, msg_type=t, **self.kw,
                                       callback=lambda m: q.put((time.monotonic(), m)))

    def uuid(self):
        return self.T["unique_identifier_msgs/msg/UUID"](uuid=np.frombuffer(uuid.uuid4().bytes, dtype=np.uint8))

    def goal(self, steps, gid=None):
        gid = gid or self.uuid()
        r = self.send_goal.call(goal_id=gid, goal=self.T[f"{A}_Goal"](steps=steps))
        assert r is not None, "send_goal timed out"
        return gid, r

    def result_later(self, gid):
        """get_result, answered when the goal ends: (event, holder)."""
        done, out = threading.Event(), {}

        def cb(r):
            out["r"], out["t"] = r, time.monotonic()
            done.set()

        self.get_result.call_async(cb, goal_id=gid)
        return done, out

    def state(self):
        t0 = time.monotonic()
        r = self.get_state.call(structure_needs_at_least_one_member=0)
        return r, time.monotonic() - t0

    def set(self, state):
        St = self.T.get("simulation_interfaces/msg/SimulationState") or self.T["simulation_interfaces/srv/msg/SimulationState"]
        return self.set_state.call(state=St(state=state)).result.result

    def cancel_goal(self, gid, sec=0, nanosec=0):
        GI = self.T.get("action_msgs/msg/GoalInfo") or self.T["action_msgs/srv/msg/GoalInfo"]
        Time = self.T["builtin_interfaces/msg/Time"]
        return self.cancel.call(goal_info=GI(goal_id=gid, stamp=Time(sec=sec, nanosec=nanosec)))

    def close(self):
        for e in self.entities:
            e.close()
        self.session.close()


def drain(q, timeout=0.3):
    out = []
    while True:
        try:
            out.append(q.get(timeout=timeout))
        except queue.Empty:
            return out


def statuses_of(status_msgs, gid):
    """The statuses of goal `gid` in the order the status topic showed them (repeats folded)."""
    seen = []
    for _, m in status_msgs:
        for s in m.status_list:
            if bytes(s.goal_info.goal_id.uuid) == bytes(gid.uuid) and (not seen or seen[-1] != s.status):
                seen.append(s.status)
    return seen


def feedback_of(fb_msgs, gid):
    return [(t, m.feedback) for t, m in fb_msgs if bytes(m.goal_id.uuid) == bytes(gid.uuid)]


@pytest.fixture(scope="module")
def messages_dir(tmp_path_factory):
    """ros2/interfaces plus the generated action messages as .msg files
    (where the SDK looks for `simulation_interfaces/action/<Name>`)."""
    d = tmp_path_factory.mktemp("ifaces")
    shutil.copytree(rc.IFACES, d, dirs_exist_ok=True)
    for t, text in {**at.parts(), **at.generated()}.items():
        (d / "simulation_interfaces" / "action" / f"{t.split('/')[-1]}.msg").write_text(text)
    return d


@pytest.fixture(scope="module")
def env(messages_dir):
    port = free_port()
    c = ActionClient(port, messages_dir)
    p = start_plant(port, ROBOT, "--step", "0.001")
    try:
        deadline = time.time() + 30
        while time.time() < deadline:
            services = dict(c.sdk.get_service_names_and_types(router_ip="127.0.0.1", router_port=port))
            if f"{NS}/get_result" in services:
                break
            time.sleep(0.2)
        time.sleep(0.5)
        yield c, p, port
    finally:
        err = stop(p)
        c.close()
        print(err[-3000:])
        assert "panicked" not in err


def test_the_action_is_listed_and_announced(env):
    """The SDK's graph queries (`ros2 service list -t`, `ros2 topic list -t`) show the five endpoints."""
    c, _, port = env
    services = dict(c.sdk.get_service_names_and_types(router_ip="127.0.0.1", router_port=port))
    assert services.get(f"{NS}/send_goal") == [f"{A}_SendGoal"], services
    assert services.get(f"{NS}/get_result") == [f"{A}_GetResult"], services
    assert services.get(f"{NS}/cancel_goal") == ["action_msgs/srv/CancelGoal"], services
    topics = dict(c.sdk.get_topic_names_and_types(router_ip="127.0.0.1", router_port=port))
    assert f"{A}_FeedbackMessage" in topics.get(f"{NS}/feedback", []), topics
    assert "action_msgs/msg/GoalStatusArray" in topics.get(f"{NS}/status", []), topics
    f = c.features.call(structure_needs_at_least_one_member=0)
    assert 33 in list(f.features.features), f  # STEP_SIMULATION_ACTION


def test_a_goal_of_n_steps_succeeds(env):
    c, _, _ = env
    assert c.reset.call(scope=0).result.result == OK  # t = 0
    # /clock only here: at the goal's step rate its Python deserialization
    # would saturate this process during the long goals below.
    clock = queue.Queue()
    sub = c.subscribe("/clock", "rosgraph_msgs/msg/Clock", clock)
    time.sleep(0.5)
    drain(clock, 0.2), drain(c.status, 0.05), drain(c.feedback, 0.05)
    n = 1500
    gid, r = c.goal(n)
    assert r.accepted, r
    done, out = c.result_later(gid)
    assert done.wait(60), "get_result never answered"
    res = out["r"]
    assert res is not None and res.status == SUCCEEDED, res
    assert res.result.result.result == OK, res
    time.sleep(0.3)
    # The robot's time advanced by exactly n steps of 1 ms.
    clocks = [m.clock for _, m in drain(clock, 0.2)]
    sub.close()
    last = max(k.sec * 10**9 + k.nanosec for k in clocks)
    assert last == n * STEP_NS, (last, n * STEP_NS)
    fb = feedback_of(drain(c.feedback, 0.1), gid)
    assert fb, "no feedback"
    assert all(f.completed_steps + f.remaining_steps == n for _, f in fb), fb
    assert (fb[-1][1].completed_steps, fb[-1][1].remaining_steps) == (n, 0)
    st = statuses_of(drain(c.status, 0.1), gid)
    assert st == [ACCEPTED, EXECUTING, SUCCEEDED], st
    # A finished goal's result is kept: asked again, answered at once.
    again = c.get_result.call(goal_id=gid)
    assert (again.status, again.result.result.result) == (SUCCEEDED, OK)
    unknown = c.get_result.call(goal_id=c.uuid())
    assert unknown.status == UNKNOWN and unknown.result.result.result == NOT_FOUND, unknown


def test_a_goal_of_2_63_steps_is_cancelled_while_the_node_answers(env):
    c, _, _ = env
    drain(c.status, 0.05), drain(c.feedback, 0.05)
    gid, r = c.goal(2**63)
    assert r.accepted
    t_start = time.monotonic()
    done, out = c.result_later(gid)
    time.sleep(0.2)
    waits = []
    for _ in range(20):
        s, dt = c.state()
        assert (s.result.result, s.state.state) == (OK, PAUSED), s
        waits.append(dt)
    waits.sort()
    print(f"GetSimulationState during a SimulateSteps goal of 2^63 steps, 20 queries through the SDK: "
          f"median {waits[10] * 1e3:.1f} ms, slowest {waits[-1] * 1e3:.1f} ms")
    assert waits[-1] < 0.1, waits
    # One goal at a time; StepSimulation refused while it runs.
    _, second = c.goal(5)
    assert not second.accepted
    step = c.step.call(steps=1).result
    assert step.result == INCORRECT_STATE and "SimulateSteps goal is running" in step.error_message, step
    assert not done.is_set()
    while time.monotonic() - t_start < 1.5:
        time.sleep(0.05)
    cr = c.cancel_goal(gid)
    assert cr.return_code == ERROR_NONE, cr
    assert [bytes(g.goal_id.uuid) for g in cr.goals_canceling] == [bytes(gid.uuid)]
    assert done.wait(10), "get_result never answered"
    t_end = out["t"]
    res = out["r"]
    assert res.status == CANCELED, res
    assert res.result.result.result == OPERATION_FAILED, res
    msg = res.result.result.error_message
    assert msg.startswith("canceled after ") and msg.endswith(f" of {2**63} steps"), msg
    k = int(msg.split(" after ")[1].split(" of ")[0])
    assert k > 0
    time.sleep(0.3)
    fb = feedback_of(drain(c.feedback, 0.1), gid)
    assert all(f.completed_steps + f.remaining_steps == 2**63 for _, f in fb)
    assert [f.completed_steps for _, f in fb] == sorted(f.completed_steps for _, f in fb)
    assert fb[-1][1].completed_steps == k, (fb[-1], k)
    periodic = [t for t, _ in fb[:-1]]
    gaps = np.diff(periodic)
    span = t_end - t_start
    print(f"SimulateSteps(2^63) cancelled after {k} steps in {span:.2f} s: {len(fb)} feedback messages, "
          f"{len(periodic) / span:.1f} Hz, gaps min {gaps.min() * 1e3:.0f} ms, median {np.median(gaps) * 1e3:.0f} ms")
    assert len(fb) <= 10 * span + 2, (len(fb), span)
    assert len(periodic) >= 5, "feedback while it ran"
    assert gaps.min() > 0.08, gaps
    st = statuses_of(drain(c.status, 0.1), gid)
    assert st == [ACCEPTED, EXECUTING, CANCELING, CANCELED], st
    assert c.cancel_goal(gid).return_code == ERROR_GOAL_TERMINATED
    assert c.cancel_goal(c.uuid()).return_code == ERROR_UNKNOWN_GOAL_ID
    z = c.T["unique_identifier_msgs/msg/UUID"](uuid=np.zeros(16, dtype=np.uint8))
    assert c.cancel_goal(z).return_code == ERROR_REJECTED, "nothing runs"


def test_stop_and_reset_abort_a_goal_and_a_goal_needs_paused(env):
    c, _, _ = env
    for how in ("STOPPED", "reset"):
        drain(c.status, 0.05)
        gid, r = c.goal(2**63)
        assert r.accepted
        done, out = c.result_later(gid)
        time.sleep(0.3)
        if how == "STOPPED":
            assert c.set(STOPPED) == OK
        else:
            assert c.reset.call(scope=0).result.result == OK
        assert done.wait(10)
        res = out["r"]
        assert res.status == ABORTED and res.result.result.result == OPERATION_FAILED, res
        assert how in res.result.result.error_message, res
        assert statuses_of(drain(c.status, 0.2), gid) == [ACCEPTED, EXECUTING, ABORTED]
        if how == "STOPPED":
            # Not paused: accepted, then ABORTED at once with the reason.
            gid2, r2 = c.goal(10)
            assert r2.accepted
            res2 = c.get_result.call(goal_id=gid2)
            assert res2.status == ABORTED and res2.result.result.result == OPERATION_FAILED, res2
            assert "paused" in res2.result.result.error_message
            assert statuses_of(drain(c.status, 0.2), gid2) == [ACCEPTED, ABORTED]
            assert c.set(PAUSED) == OK
    # 0 steps, as StepSimulation: refused with a result.
    gid, r = c.goal(0)
    res = c.get_result.call(goal_id=gid)
    assert r.accepted and res.status == ABORTED and "at least 1" in res.result.result.error_message


def test_sigterm_ends_the_node_during_a_goal(env):
    c, p, _ = env
    gid, r = c.goal(2**63)
    assert r.accepted
    done, out = c.result_later(gid)
    time.sleep(0.5)
    t0 = time.monotonic()
    p.terminate()
    p.wait(timeout=10)
    took = time.monotonic() - t0
    assert done.wait(5)
    res = out["r"]
    print(f"SIGTERM during SimulateSteps(2^63): the process ended {took * 1e3:.0f} ms later; result {res}")
    assert res.status == ABORTED and "stopping" in res.result.result.error_message, res
    assert took < 0.1, f"SIGTERM took {took:.3f} s"


def fresh_plant(c, port, *extra):
    """Another plant process for the same robot, connecting to the SDK's session."""
    p = start_plant(port, ROBOT, *extra)
    deadline = time.time() + 30
    while time.time() < deadline and not _listed(c, port):
        time.sleep(0.2)
    c.make_clients()
    r = c.get_state.call(structure_needs_at_least_one_member=0)
    if r is not None:
        return p
    err = stop(p)
    raise AssertionError(f"the plant never answered: {err[-2000:]}")


def _listed(c, port):
    services = dict(c.sdk.get_service_names_and_types(router_ip="127.0.0.1", router_port=port))
    return f"{NS}/get_result" in services and f"/{ROBOT}/get_simulation_state" in services


def test_a_failing_step_and_quitting_abort_a_goal(env):
    c, p, port = env
    assert p.poll() is not None, "runs after the SIGTERM test"
    # One step of 1e6 s exceeds the plant's step budget: the goal ends ABORTED saying so.
    p1 = fresh_plant(c, port, "--step", "1e6")
    try:
        gid, r = c.goal(2)
        assert r.accepted
        res = c.get_result.call(goal_id=gid)
        assert res.status == ABORTED and res.result.result.result == OPERATION_FAILED, res
        assert res.result.result.error_message.startswith("step 1 of 2 failed: "), res
    finally:
        stop(p1)
    # QUITTING ends the running goal (ABORTED) and then the node.
    p2 = fresh_plant(c, port, "--step", "0.001")
    try:
        gid, r = c.goal(2**63)
        assert r.accepted
        done, out = c.result_later(gid)
        time.sleep(0.3)
        assert c.set(3) == OK  # QUITTING
        assert done.wait(10)
        res = out["r"]
        assert res.status == ABORTED and "QUITTING" in res.result.result.error_message, res
        p2.wait(timeout=10)
    finally:
        err = stop(p2)
    assert "panicked" not in err, err
