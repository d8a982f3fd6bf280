#!/usr/bin/env python3
"""A Python controller of `spherebot serve --transport zenoh`, written only
from bus/README.md: it packs and unpacks the little-endian layout itself with
`struct` (nothing imported from the project). Drives paper-fig3 in lockstep
(one query per command on `spherebot/<robot>/cmd`) and writes a CSV like
`spherebot simulate`.

    spherebot serve --transport zenoh --robot r1 --endpoint tcp/127.0.0.1:7447 &
    python tests/python/zenoh_controller.py --robot r1 --endpoint tcp/127.0.0.1:7447 --out py.csv
"""

import argparse
import math
import random
import struct
import sys
import time

import zenoh

OUTPUTS = ("x y heading lean spin swing tilt heading_rate lean_rate spin_rate swing_rate tilt_rate vx vy "
           "q_w q_x q_y q_z pendulum_x pendulum_y pendulum_z energy contact_fx contact_fy contact_fz "
           "tau_drive tau_steer drive_angle drive_rate shell_wx shell_wy shell_wz "
           "imu_wx imu_wy imu_wz imu_ax imu_ay imu_az").split()

# Command: magic u32, version u16, kind u16, flags u32, pad u32, seq/session/client u64,
# dt/tau_drive/tau_steer f64, initial 12 f64, params 16 f64, integrator i32, pad u32,
# rtol/atol/max_step/min_step f64, max_steps u64 = 336 bytes.
COMMAND = struct.Struct("<IHHII3Q3d12d16diI4dQ")
# State: magic u32, version u16, status u16, detail u32, flags u32, seq/session/client u64,
# time f64, internal_steps/overruns u64, outputs 38 f64, value f64 = 376 bytes (format version 2).
STATE = struct.Struct("<IHHII3Qd2Q38dd")
assert COMMAND.size == 336 and STATE.size == 376
STEP, RESET, SET_INPUTS = 1, 2, 3
FORMAT_VERSION = 2


def command(kind, seq, session, client, dt=0.0, tau=(0.0, 0.0), initial=(0.0,) * 12, params=(0.0,) * 16,
            solver=(0, 0.0, 0.0, 0.0, 0.0, 0)):
    integ, rtol, atol, max_step, min_step, max_steps = solver
    return COMMAND.pack(0x4D434253, FORMAT_VERSION, kind, 0, 0, seq, session, client, dt, tau[0], tau[1], *initial, *params,
                        integ, 0, rtol, atol, max_step, min_step, max_steps)


def state(b):
    v = STATE.unpack(b)
    assert v[0] == 0x54534253, "not a state message"
    return {"status": v[2], "flags": v[4], "seq": v[5], "session": v[6], "client": v[7], "time": v[8],
            "outputs": list(v[11:49]), "value": v[49]}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--robot", required=True)
    ap.add_argument("--endpoint", default="tcp/127.0.0.1:7447")
    ap.add_argument("--out", required=True)
    ap.add_argument("--duration", type=float, default=10.0)
    ap.add_argument("--interval", type=float, default=0.01)
    ap.add_argument("--timeout", type=float, default=20.0)
    a = ap.parse_args()

    conf = zenoh.Config()
    conf.insert_json5("mode", '"peer"')
    conf.insert_json5("scouting/multicast/enabled", "false")
    conf.insert_json5("listen/endpoints", "[]")
    conf.insert_json5("connect/endpoints", f'["{a.endpoint}"]')
    with zenoh.open(conf) as session:
        # Wait (bounded) for the plant's liveliness token.
        deadline = time.monotonic() + a.timeout
        while not list(session.liveliness().get(f"spherebot/{a.robot}/alive/plant", timeout=1.0)):
            if time.monotonic() > deadline:
                raise TimeoutError(f"plant {a.robot} not found on {a.endpoint}")
            time.sleep(0.1)
        client = random.getrandbits(63) | 1
        key = f"spherebot/{a.robot}/cmd"

        def exchange(payload, seq):
            for _ in range(50):
                for reply in session.get(key, payload=payload, timeout=a.timeout):
                    s = state(reply.ok.payload.to_bytes())
                    if s["seq"] == seq and s["client"] == client:
                        if s["status"] not in (0, 1):
                            raise RuntimeError(f"plant error status {s['status']} at seq {seq}")
                        return s
                time.sleep(0.05)  # no queryable matched yet: send again (a duplicate is harmless)
            raise TimeoutError(f"no reply from plant {a.robot}")

        r, i_shell = 0.3, 0.3
        m_shell = i_shell / (0.4 * r * r)
        params = (r, 0.15, m_shell, 25.0 - 6.0 - m_shell, 6.0, i_shell, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 9.81,
                  0.0, 0.0, 1.0)
        initial = [0.0] * 12
        initial[3] = math.pi / 4
        solver = (0, 1e-10, 1e-10, 0.0, 1e-12, 10_000_000)
        sess = exchange(command(RESET, 0, 0, client, initial=initial, params=params, solver=solver), 0)["session"]
        seq = 1
        s = exchange(command(SET_INPUTS, seq, sess, client, tau=(1.0, 0.0)), seq)
        rows = [(0.0, s["outputs"])]
        n = math.ceil(a.duration / a.interval * (1.0 - 1e-12))
        per_second = round(1.0 / a.interval)
        exact = per_second >= 1 and abs(1.0 / per_second - a.interval) <= 1e-15 * a.interval
        t = 0.0
        for k in range(1, n + 1):
            target = min(k / per_second if exact else k * a.interval, a.duration)
            seq += 1
            s = exchange(command(STEP, seq, sess, client, dt=target - t, tau=(1.0, 0.0)), seq)
            t = target
            rows.append((t, s["outputs"]))
    with open(a.out, "w") as f:
        f.write("t," + ",".join(OUTPUTS) + "\n")
        for t, o in rows:
            f.write(repr(t) + "," + ",".join(repr(v) for v in o) + "\n")
    print(f"{len(rows)} rows, session {sess:016x}", file=sys.stderr)


if __name__ == "__main__":
    main()
