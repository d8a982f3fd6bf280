"""A soak: many lockstep steps on each transport of `spherebot serve` and
through the ROS 2 node, with the plant process's RSS read before and after
(it must grow by less than 2 MB after a warm-up), and, for iceoryx2,
/dev/shm and /tmp/iceoryx2 clean of the run's files once the processes end.

The test command runs the short form (SOAK_STEPS, default 10^5 steps per
transport); the long form is

    SOAK_STEPS=1000000 .venv/bin/python -m pytest -s tests/python/test_soak.py
"""

import glob
import os
import random
import time

import pytest

from bus_links import IoxLink, ZenohLink
from doc_controller import SOLVER, paper_fig3
from protocol_doc import Protocol
from test_ros2_bounded import rss_kb
from test_ros2_node import Client, free_port, make_store, start_plant, wait_node
from test_protocol_conformance import serve, stop

P = Protocol()
STEPS = int(os.environ.get("SOAK_STEPS", "100000"))
WARMUP = max(STEPS // 10, 1000)
GROWTH_KB = 2 * 1024


def leftovers(prefix):
    return sorted(glob.glob(f"/dev/shm/*{prefix}*") + glob.glob(f"/tmp/iceoryx2/**/*{prefix}*", recursive=True))


def report(what, t0, before, after, n):
    wall = time.monotonic() - t0
    print(f"soak {what}: {n} steps in {wall:.1f} s ({n / wall:.0f}/s); plant RSS after warm-up {before} kB, "
          f"at the end {after} kB ({after - before:+d} kB)")


@pytest.mark.parametrize("transport", ["iceoryx2", "zenoh"])
def test_soak_bus(transport):
    name = f"soak-{transport}-{os.getpid()}"
    p, where = serve(transport, name, tag="soak")
    link = ZenohLink(name, where) if transport == "zenoh" else IoxLink(name, where)
    try:
        client = random.getrandbits(63) | 1
        params, initial = paper_fig3()
        r = link.request(P.command(seq=0, client=client, kind=P.kinds["Reset"], initial=initial, params=params,
                                   **SOLVER))
        assert r["status"] == P.status["Ok"]
        session = r["session"]
        before, t0 = None, time.monotonic()
        for k in range(1, STEPS + 1):
            # A torque that changes sign now and then, so that the run stays bounded and moving.
            tau = 1.0 if (k // 5000) % 2 == 0 else -1.0
            s = link.request(P.command(seq=k, client=client, kind=P.kinds["Step"], session=session, dt=0.001,
                                       tau_drive=tau))
            assert s["status"] in (P.status["Ok"], P.status["WarningContact"]) and s["seq"] == k, s
            if k == WARMUP:
                before = rss_kb(p.pid)
        after = rss_kb(p.pid)
        report(transport, t0, before, after, STEPS)
        assert abs(s["time"] - STEPS * 0.001) < 1e-6
        assert after - before < GROWTH_KB, f"RSS grew by {after - before} kB"
    finally:
        link.close()
        del link
        stop(p)
    if transport == "iceoryx2":
        # iceoryx2 0.10 keeps one segment per prefix on purpose: the domain's node counter, a
        # 16-byte persistent storage created without ownership. Nothing else may be left.
        left = leftovers(where)
        counter = [f for f in left if f.startswith(f"/dev/shm/{where}") and f.endswith("_node.0_10_0.global_mgmt")]
        assert left == counter and len(counter) <= 1, f"iceoryx2 files left behind: {left}"
        for f in counter:
            os.remove(f)


def test_soak_ros2():
    store = make_store()
    port = free_port()
    c = Client(store, port)
    p = start_plant(port, "r1", "--step", "0.001")
    try:
        wait_node(c, "r1")
        Req = store.types["simulation_interfaces/srv/StepSimulation_Request"]
        n = STEPS
        before, t0 = None, time.monotonic()
        for k in range(1, n + 1):
            assert c.call("r1", "step_simulation", "simulation_interfaces/srv/StepSimulation", Req(steps=1)).result.result == 1
            if k == WARMUP:
                before = rss_kb(p.pid)
        after = rss_kb(p.pid)
        report("ros2", t0, before, after, n)
        assert after - before < GROWTH_KB, f"RSS grew by {after - before} kB"
    finally:
        p.terminate()
        p.communicate(timeout=20)
        c.close()
