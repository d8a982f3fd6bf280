#!/usr/bin/env python3
"""Measurement, one run (not a test: nothing here asserts a time): `serve
--transport ros2 --clock realtime --step 0.001` publishing every topic
(clock, tf, joint_states, imu, odom) at 1 kHz for D seconds, beside the
Zenoh transport's realtime clock at --rate 1000 (state publications) in the
same run, both received by one Python eclipse-zenoh client on loopback.

Reports, per side: messages received against the 1 kHz expected count,
inter-arrival p50/p99/max, simulated time against wall time (a plant that
falls behind drops ticks: its simulated time runs slow), and the ros2
node's own count of overruns (a tick started more than one step late) and
tick-start lateness.

    cargo build --release -p spherebot-cli
    .venv/bin/python tests/python/bench_ros2_realtime.py [SECONDS]
"""

import random
import statistics
import subprocess
import sys
import threading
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


def gaps_us(ts):
    return [(b - a) * 1e6 for a, b in zip(ts, ts[1:])]


def describe(name, ts, sims, wall, counts=None):
    g = gaps_us(ts)
    span = ts[-1] - ts[0]
    line = (f"{name}: {len(ts)} in {span:.3f} s wall = {len(ts) / span:.1f} Hz; inter-arrival p50 {statistics.median(g):.0f} us, "
            f"p99 {pct(g, 0.99):.0f} us, max {max(g):.0f} us, gaps > 2 ms: {sum(1 for x in g if x > 2000)}; "
            f"simulated {sims[-1] - sims[0]:.3f} s in {span:.3f} s wall (ratio {(sims[-1] - sims[0]) / span:.4f})")
    if counts:
        line += "; per topic " + ", ".join(f"{k} {v}" for k, v in sorted(counts.items()))
    print(line)


def main():
    dur = float(sys.argv[1]) if len(sys.argv) > 1 else 10.0
    store = tn.make_store()
    port = tn.free_port()
    c = tn.Client(store, port)
    robot = "rt"
    p = tn.start_plant(port, robot, "--step", "0.001", "--clock", "realtime")
    zport = tn.free_port()
    zp = subprocess.Popen([str(tn.BIN), "serve", "--transport", "zenoh", "--robot", "zrt", "--clock", "realtime",
                           "--rate", "1000", "--endpoint", f"tcp/127.0.0.1:{zport}", "-q"],
                          stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    lock = threading.Lock()
    ros_ts, ros_sim, counts = [], [], {}
    zen_ts, zen_sim = [], []
    recording = threading.Event()
    try:
        tn.wait_node(c, robot)
        topics = [("/clock", "rosgraph_msgs/msg/Clock"), (f"/{robot}/tf", "tf2_msgs/msg/TFMessage"),
                  (f"/{robot}/joint_states", "sensor_msgs/msg/JointState"), (f"/{robot}/imu", "sensor_msgs/msg/Imu"),
                  (f"/{robot}/odom", "nav_msgs/msg/Odometry")]
        subs = []
        for topic, t in topics:
            def cb(sample, topic=topic):
                if not recording.is_set():
                    return
                now = time.perf_counter()
                with lock:
                    counts[topic] = counts.get(topic, 0) + 1
                    if topic == "/clock":
                        b = bytes(sample.payload)
                        sec, nsec = int.from_bytes(b[4:8], "little", signed=True), int.from_bytes(b[8:12], "little")
                        ros_ts.append(now)
                        ros_sim.append(sec + nsec * 1e-9)
            subs.append(c.s.declare_subscriber(tn.topic_key(store, topic, t), cb))
        conf = zenoh.Config()
        conf.insert_json5("mode", '"peer"')
        conf.insert_json5("scouting/multicast/enabled", "false")
        conf.insert_json5("listen/endpoints", "[]")
        conf.insert_json5("connect/endpoints", f'["tcp/127.0.0.1:{zport}"]')
        with zenoh.open(conf) as s:
            def zcb(sample):
                if recording.is_set():
                    now = time.perf_counter()
                    st = dc.P.state(sample.payload.to_bytes())
                    with lock:
                        zen_ts.append(now)
                        zen_sim.append(st["time"])
            zsub = s.declare_subscriber("spherebot/zrt/state", zcb)
            # The Zenoh plant's realtime clock steps only after a reset: paper-fig3's
            # parameters and lean0 = pi/4, tau_drive = 1 (as bench_ros2_rtt.py does).
            while not list(s.liveliness().get("spherebot/zrt/alive/plant", timeout=1.0)):
                time.sleep(0.1)
            params, initial = dc.paper_fig3()
            client = random.getrandbits(63) | 1
            reset = dc.P.command(kind=dc.P.kinds["Reset"], seq=0, client=client, initial=initial, params=params, **dc.SOLVER)
            sess = None
            for _ in range(50):
                for rep in s.get("spherebot/zrt/cmd", payload=reset, timeout=10.0):
                    sess = dc.P.state(rep.ok.payload.to_bytes())["session"]
                if sess is not None:
                    break
                time.sleep(0.05)
            for rep in s.get("spherebot/zrt/cmd", payload=dc.P.command(kind=dc.P.kinds["SetInputs"], seq=1, session=sess, client=client, tau_drive=1.0),
                             timeout=10.0):
                pass
            time.sleep(2.0)  # both clocks run; discovery settles
            recording.set()
            time.sleep(dur)
            recording.clear()
            del zsub
        del subs
    finally:
        err = tn.stop(p)
        zp.terminate()
        _, zerr = zp.communicate(timeout=10)
        c.close()
    print(f"realtime 1 kHz over {dur:.0f} s (2 shared cores; other builds may be running)")
    if ros_ts:
        describe("ros2 /clock (5 topics per tick)", ros_ts, ros_sim, dur, counts)
    else:
        print("ros2: nothing received")
    if zen_ts:
        describe("zenoh transport state     ", zen_ts, zen_sim, dur)
    else:
        print("zenoh transport: nothing received (does its realtime clock need a reset first?)")
    for line in err.splitlines():
        if "realtime:" in line or "stopped after" in line:
            print("ros2 node:", line.strip())
    for line in zerr.splitlines():
        if "overruns" in line:
            print("zenoh plant:", line.strip())


if __name__ == "__main__":
    main()
