#!/usr/bin/env python3
"""Benchmark, one run: the round trip of one `StepSimulation` (1 step of
1 ms, all 5 topics published to a subscribing client before the reply) of `serve --transport ros2`
against the Zenoh transport's lockstep round trip (one 1 ms Step query),
both from the same Python eclipse-zenoh client, on loopback. Prints
medians, p90 and the ratio.

    cargo build --release -p spherebot-cli
    .venv/bin/python tests/python/bench_ros2_rtt.py [N] [--no-subscribe]

`--no-subscribe`: the client does not subscribe to the topics (they are
published but, with no subscriber, Zenoh does not send them): the plant's
own cost of a step without the delivery.
"""

import random
import statistics
import struct
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
import zenoh  # noqa: E402
import doc_controller as dc  # noqa: E402
import test_ros2_node as tn  # noqa: E402


def pct(v, p):
    v = sorted(v)
    return v[min(len(v) - 1, int(p * len(v)))]


def main():
    args = [a for a in sys.argv[1:] if not a.startswith("--")]
    n = int(args[0]) if args else 2000
    store = tn.make_store()
    # ROS 2 node: the client listens, the node connects.
    port = tn.free_port()
    c = tn.Client(store, port)
    p = tn.start_plant(port, "bench", "--step", "0.001", "-q")
    zport = tn.free_port()
    zp = subprocess.Popen([str(tn.BIN), "serve", "--transport", "zenoh", "--robot", "zb",
                           "--endpoint", f"tcp/127.0.0.1:{zport}", "-q"],
                          stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        tn.wait_node(c, "bench")
        # Subscribe to every topic, so that each step's 5 publications really
        # travel to this client before the reply (without a subscriber Zenoh
        # drops them in the plant's process).
        got = {}
        topics = [("/clock", "rosgraph_msgs/msg/Clock"), ("/bench/tf", "tf2_msgs/msg/TFMessage"),
                  ("/bench/joint_states", "sensor_msgs/msg/JointState"), ("/bench/imu", "sensor_msgs/msg/Imu"),
                  ("/bench/odom", "nav_msgs/msg/Odometry")]
        subs = []
        subscribe = "--no-subscribe" not in sys.argv
        for topic, t in topics if subscribe else []:
            def count(sample, topic=topic):
                got[topic] = got.get(topic, 0) + 1
            subs.append(c.s.declare_subscriber(tn.topic_key(store, topic, t), count))
        # The same torque as the Zenoh side's steps.
        time.sleep(0.5)
        c.publish("/bench/effort_controller/commands", "std_msgs/msg/Float64MultiArray",
                  tn.msgs_of(store)([1.0, 0.0]))
        Req = store.types["simulation_interfaces/srv/StepSimulation_Request"]
        key, _ = c.service_key("bench", "step_simulation")
        payload = bytes(store.serialize_cdr(Req(steps=1), "simulation_interfaces/srv/StepSimulation_Request"))
        ros, zen = [], []

        def ros_step():
            c.seq += 1
            t0 = time.perf_counter()
            rs = list(c.s.get(key, payload=payload, attachment=tn.attachment(c.seq), timeout=10.0))
            dt = time.perf_counter() - t0
            assert len(rs) == 1 and rs[0].ok is not None
            return dt
        # Zenoh transport: lockstep Step queries of 1 ms.
        conf = zenoh.Config()
        conf.insert_json5("mode", '"peer"')
        conf.insert_json5("scouting/multicast/enabled", "false")
        conf.insert_json5("listen/endpoints", "[]")
        conf.insert_json5("connect/endpoints", f'["tcp/127.0.0.1:{zport}"]')
        with zenoh.open(conf) as s:
            while not list(s.liveliness().get("spherebot/zb/alive/plant", timeout=1.0)):
                time.sleep(0.1)
            client = random.getrandbits(63) | 1
            zkey = "spherebot/zb/cmd"

            def ask(payload):
                for _ in range(50):
                    for r in s.get(zkey, payload=payload, timeout=10.0):
                        return dc.P.state(r.ok.payload.to_bytes())
                    time.sleep(0.05)
                raise TimeoutError

            params, initial = dc.paper_fig3()
            sess = ask(dc.P.command(kind=dc.P.kinds["Reset"], seq=0, client=client, initial=initial, params=params, **dc.SOLVER))["session"]
            seq = 0

            def zen_step():
                nonlocal seq
                seq += 1
                cmd = dc.P.command(kind=dc.P.kinds["Step"], seq=seq, session=sess, client=client, dt=0.001, tau_drive=1.0)
                t0 = time.perf_counter()
                st = ask(cmd)
                dt = time.perf_counter() - t0
                assert st["seq"] == seq and st["status"] in (0, 1), st
                return dt

            for _ in range(200):  # warm-up
                ros_step()
                zen_step()
            # Alternating one by one, so that both see the same machine load
            # (blocks of 100 gave ratios from 0.57 to 3.0 on a loaded machine).
            for _ in range(n):
                ros.append(ros_step())
                zen.append(zen_step())
        time.sleep(0.5)
        steps = 200 + len(ros)
        print(f"topic messages received by the client: {dict(sorted(got.items()))} for {steps} ros2 steps")
        f = lambda v: f"min {min(v) * 1e6:.0f} us, p50 {statistics.median(v) * 1e6:.0f} us, p90 {pct(v, 0.9) * 1e6:.0f} us"  # noqa: E731
        print(f"ros2 StepSimulation (1 step, 5 topics): {f(ros)}  (n={n})")
        print(f"zenoh lockstep Step:                    {f(zen)}  (n={n})")
        print(f"ratio of medians ros2/zenoh: {statistics.median(ros) / statistics.median(zen):.2f}, "
              f"of minima {min(ros) / min(zen):.2f}")
    finally:
        tn.stop(p)
        zp.terminate()
        zp.wait(10)
        c.close()


if __name__ == "__main__":
    main()
