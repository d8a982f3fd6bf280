"""No client can stall the ROS 2 node: a `StepSimulation` of 2^63 steps runs
in chunks while the node answers other requests (docs/ros2.md, "Long
requests"), the state change or reset that ends it, SIGTERM during it, and
a flood of 8 MB effort commands against the node's RSS, and a full request
queue answered "busy". The client is
test_ros2_node.py's (eclipse-zenoh with rosbags' types, rmw_zenoh's keys).

    cargo build --release -p spherebot-cli
    .venv/bin/python -m pytest tests/python/test_ros2_bounded.py -s
"""

import queue
import struct
import threading
import time

from test_ros2_node import Client, attachment, free_port, make_store, msgs_of, start_plant, stop, wait_node

import pytest

STATES = "simulation_interfaces/srv/GetSimulationState"
SET_STATE = "simulation_interfaces/srv/SetSimulationState"
STEP = "simulation_interfaces/srv/StepSimulation"
RESET = "simulation_interfaces/srv/ResetSimulation"
PAUSED, STOPPED, PLAYING = 2, 0, 1
OK, INCORRECT_STATE, OPERATION_FAILED, ALREADY = 1, 3, 4, 101


@pytest.fixture(scope="module")
def store():
    return make_store()


SEQ_LOCK = threading.Lock()


def call(c, name, srv, req, timeout=60.0):
    """Client.call for concurrent callers: each call matches its reply to its own sequence number."""
    key, _ = c.service_key("r1", name)
    with SEQ_LOCK:
        c.seq += 1
        seq = c.seq
    payload = bytes(c.store.serialize_cdr(req, f"{srv}_Request"))
    replies = list(c.s.get(key, payload=payload, attachment=attachment(seq), timeout=timeout))
    assert len(replies) == 1 and replies[0].ok is not None, replies
    att = bytes(replies[0].ok.attachment)
    assert len(att) == 33 and struct.unpack("<q", att[:8])[0] == seq
    return c.store.deserialize_cdr(bytes(replies[0].ok.payload), f"{srv}_Response")


def get_state(c, store):
    Req = store.types[f"{STATES}_Request"]
    t0 = time.monotonic()
    r = call(c, "get_simulation_state", STATES, Req(structure_needs_at_least_one_member=0))
    return r, time.monotonic() - t0


def set_state(c, store, state):
    Req, St = store.types[f"{SET_STATE}_Request"], store.types["simulation_interfaces/msg/SimulationState"]
    return call(c, "set_simulation_state", SET_STATE, Req(state=St(state=state))).result


def long_step(c, store, steps):
    """A StepSimulation in a thread; its result lands in the returned dict."""
    out = {}
    Req = store.types[f"{STEP}_Request"]

    def run():
        t0 = time.monotonic()
        out["result"] = call(c, "step_simulation", STEP, Req(steps=steps)).result
        out["t_end"] = time.monotonic()
        out["seconds"] = out["t_end"] - t0

    th = threading.Thread(target=run, daemon=True)
    th.start()
    return th, out


def sim_time(c, store):
    """The simulation time of the next /clock sample."""
    c.drain(0.05)
    topic, t, payload, _ = c.q.get(timeout=10)
    m = store.deserialize_cdr(payload, t)
    return m.clock.sec + m.clock.nanosec * 1e-9


def rss_kb(pid):
    for line in open(f"/proc/{pid}/status"):
        if line.startswith("VmRSS:"):
            return int(line.split()[1])
    raise AssertionError("no VmRSS")


def test_a_long_step_simulation_leaves_the_node_answering(store):
    port = free_port()
    c = Client(store, port)
    p = start_plant(port, "r1", "--step", "0.001")
    try:
        wait_node(c, "r1")
        c.subscribe("/clock", "rosgraph_msgs/msg/Clock")
        th, out = long_step(c, store, 2**63)
        time.sleep(0.3)
        # Queries answered while the steps run; the state reads PAUSED.
        waits = []
        for _ in range(20):
            r, dt = get_state(c, store)
            assert (r.result.result, r.state.state) == (OK, PAUSED)
            waits.append(dt)
        waits.sort()
        worst = waits[-1]
        print(f"GetSimulationState during StepSimulation(2^63), 20 queries: median {waits[10] * 1e3:.1f} ms, "
              f"slowest {worst * 1e3:.1f} ms")
        assert worst < 1.0, f"a state query waited {worst:.3f} s"
        t1 = sim_time(c, store)
        time.sleep(0.2)
        assert sim_time(c, store) > t1, "the steps go on"
        # PAUSED is the state already: no cancel. Another StepSimulation and PLAYING are refused.
        assert set_state(c, store, PAUSED).result == ALREADY
        th2, second = long_step(c, store, 5)
        th2.join(timeout=30)
        assert "result" in second, "a second StepSimulation was not answered within 30 s"
        print(f"a second StepSimulation was refused in {second['seconds'] * 1e3:.1f} ms")
        assert second["result"].result == INCORRECT_STATE and "running" in second["result"].error_message
        r = set_state(c, store, PLAYING)
        assert r.result == INCORRECT_STATE, r
        assert th.is_alive(), "the long request still runs"
        # STOPPED ends it, saying how many steps were done, then resets.
        assert set_state(c, store, STOPPED).result == OK
        th.join(timeout=10)
        res = out["result"]
        assert res.result == OPERATION_FAILED and "STOPPED" in res.error_message, res
        done = int(res.error_message.split(" after ")[1].split(" of ")[0])
        assert done > 0, res.error_message
        print(f"STOPPED ended StepSimulation(2^63): {res.error_message!r}")
        assert get_state(c, store)[0].state.state == STOPPED
        # ResetSimulation ends a running request the same way.
        assert set_state(c, store, PAUSED).result == OK
        th, out = long_step(c, store, 2**64 - 1)
        time.sleep(0.3)
        Reset = store.types[f"{RESET}_Request"]
        assert call(c, "reset_simulation", RESET, Reset(scope=0)).result.result == OK
        th.join(timeout=10)
        assert out["result"].result == OPERATION_FAILED and "reset" in out["result"].error_message
        clocks = [store.deserialize_cdr(m[2], m[1]).clock for m in c.drain(0.3) if m[0] == "/clock"]
        assert clocks and (clocks[-1].sec, clocks[-1].nanosec) == (0, 0), "reset to t = 0, published"
    finally:
        err = stop(p)
        c.close()
    assert "panicked" not in err, err


def test_sigterm_ends_the_node_during_a_long_step_simulation(store):
    port = free_port()
    c = Client(store, port)
    p = start_plant(port, "r1", "--step", "0.001")
    try:
        wait_node(c, "r1")
        th, out = long_step(c, store, 2**63)
        time.sleep(0.5)
        t0 = time.monotonic()
        p.terminate()
        p.wait(timeout=10)
        took = time.monotonic() - t0
        th.join(timeout=10)
        print(f"SIGTERM during StepSimulation(2^63): the process ended {took * 1e3:.0f} ms later; "
              f"the request got {out.get('result')}")
        assert p.returncode is not None
        assert out["result"].result == OPERATION_FAILED and "stopping" in out["result"].error_message
        assert took < 2.0, f"SIGTERM took {took:.2f} s"
    finally:
        if p.poll() is None:
            p.kill()
        c.close()


def documented_rss_bound_mib():
    """The node's RSS bound under a flood, as docs/ros2.md states it."""
    import re
    from pathlib import Path
    doc = (Path(__file__).resolve().parents[2] / "docs" / "ros2.md").read_text()
    m = re.search(r"the node's RSS grows by less than \*\*(\d+)\*\* MiB", doc)
    assert m, "docs/ros2.md no longer states the node's RSS bound under a flood"
    return int(m.group(1))


def test_a_flood_of_large_commands_keeps_rss_bounded(store):
    port = free_port()
    c = Client(store, port)
    p = start_plant(port, "r1", "--step", "0.001")
    try:
        wait_node(c, "r1")
        time.sleep(1.0)
        th, out = long_step(c, store, 500_000)
        time.sleep(0.3)
        before = rss_kb(p.pid)
        cmd = msgs_of(store)
        big = cmd([0.5] * (1 << 20))  # 8 MB
        for _ in range(20):
            c.publish("/r1/effort_controller/commands", "std_msgs/msg/Float64MultiArray", big)
        for _ in range(5):
            c.publish("/r1/effort_controller/commands", "std_msgs/msg/Float64MultiArray", cmd([0.25, 0.0]))
        time.sleep(2.0)
        after = rss_kb(p.pid)
        r, dt = get_state(c, store)
        assert r.result.result == OK
        print(f"20 commands of 8 MB during a StepSimulation: RSS {before} kB -> {after} kB "
              f"(+{(after - before) / 1024:.1f} MB); a state query then took {dt * 1e3:.1f} ms")
        # docs/ros2.md states the bound (the inbox holds at most 10 commands of
        # at most 64 KiB; the rest is Zenoh's receive buffers, one sample each).
        bound_mib = documented_rss_bound_mib()
        assert after - before < bound_mib * 1024, f"RSS grew by {(after - before) / 1024:.1f} MB (bound {bound_mib} MiB)"
        assert set_state(c, store, STOPPED).result == OK
        th.join(timeout=10)
    finally:
        err = stop(p)
        c.close()
    assert "dropped" in err and "over 65536 bytes" in err, err[-2000:]


SERVICE_QUEUE = 64  # docs/ros2.md's limits table


def test_a_full_request_queue_is_answered_busy_never_dropped(store):
    """One step of 1e6 s holds the node (a chunk is at least one step): it
    reaches the plant's step budget after about a second. 200 state queries
    sent meanwhile: 64 wait and are answered after it, every other one is
    answered at once RESULT_OPERATION_FAILED "busy"; none is dropped."""
    port = free_port()
    c = Client(store, port)
    p = start_plant(port, "r1", "--step", "1e6")
    try:
        wait_node(c, "r1")
        key, _ = c.service_key("r1", "get_simulation_state")
        c.service_key("r1", "step_simulation")
        th, out = long_step(c, store, 1)
        time.sleep(0.1)
        Req = store.types[f"{STATES}_Request"]
        payload = bytes(store.serialize_cdr(Req(structure_needs_at_least_one_member=0), f"{STATES}_Request"))
        replies = queue.Queue()
        n = 200
        for i in range(n):
            c.s.get(key, lambda r, i=i: replies.put((i, time.monotonic(), r)), payload=payload,
                    attachment=attachment(10_000 + i), timeout=60)
        sent = time.monotonic()
        got = []
        while len(got) < n:
            try:
                got.append(replies.get(timeout=30))
            except queue.Empty:
                break
        th.join(timeout=30)
        assert "result" in out, "the long StepSimulation was answered"
        step_end = out["t_end"]
        busy, waited = [], []
        for i, t, r in got:
            assert r.ok is not None, r.err
            att = bytes(r.ok.attachment)
            assert struct.unpack("<q", att[:8])[0] == 10_000 + i, "each reply carries its request's sequence number"
            m = store.deserialize_cdr(bytes(r.ok.payload), f"{STATES}_Response")
            if m.result.result == OPERATION_FAILED:
                assert m.result.error_message.startswith("busy: 64 requests are waiting"), m
                busy.append(t)
            else:
                assert (m.result.result, m.state.state) == (OK, PAUSED), m
                waited.append(t)
        print(f"{n} GetSimulationState during one 1e6 s step ({out['seconds']:.2f} s): {len(waited)} waited, "
              f"{len(busy)} answered busy; all sent {step_end - sent:.2f} s before the step ended")
        assert sorted(i for i, _, _ in got) == list(range(n)), "every request answered once"
        assert busy and max(busy) < step_end, "busy answers come at once, during the step"
        assert len(waited) >= SERVICE_QUEUE
        if sent < step_end:
            assert len(waited) == SERVICE_QUEUE and len(busy) == n - SERVICE_QUEUE
    finally:
        err = stop(p)
        c.close()
    assert "panicked" not in err, err
