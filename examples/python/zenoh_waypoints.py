#!/usr/bin/env python3
"""The reference waypoint controller (waypoint_law.py) over Zenoh: it steers
a plant served by `spherebot serve --transport zenoh` through waypoints, in
lockstep (one query per command on `spherebot/<robot>/cmd`, bus/README.md).
It uses eclipse-zenoh and the generated message module
bus/python/spherebot_msgs.py, nothing else of the project.

The controller reads only the IMU (imu_w*, imu_a*), the encoders
(drive_rate, tilt, tilt_rate) and a position fix (x, y at --fix-rate); the
CSV it writes (t and every output, as `spherebot simulate` writes it) is the
record to judge the run by.

    spherebot serve --transport zenoh --robot r1 --endpoint tcp/127.0.0.1:7447 &
    python examples/python/zenoh_waypoints.py --robot r1 --endpoint tcp/127.0.0.1:7447 \\
        --waypoints "3,0 3,3 0,3 0,0" --out square.csv
"""

import argparse
import random
import sys
import time
from pathlib import Path

import zenoh

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(HERE.parent.parent / "bus" / "python"))
import spherebot_msgs as msgs  # noqa: E402  (generated: cargo xtask bindings)
from waypoint_law import FixClock, WaypointController, add_run_arguments, parse_waypoints  # noqa: E402

# The default parameters of docs/model.md (R, l, m_shell, m_gimbal, m_pendulum,
# I_shell, I_gimbal_xyz, I_pendulum_xyz, g, damping_drive, damping_steer,
# friction_coefficient) and the default solver (dopri5, rtol = atol = 1e-10).
M_SHELL = 0.3 / (0.4 * 0.3 * 0.3)
PARAMS = (0.3, 0.15, M_SHELL, 25.0 - 6.0 - M_SHELL, 6.0, 0.3, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 9.81, 0.0, 0.0, 1.0)
SOLVER = dict(solver_integrator=0, solver_rtol=1e-10, solver_atol=1e-10, solver_max_step=0.0, solver_min_step=1e-12,
              solver_max_steps=500_000)
OUT = {n: i for i, n in enumerate(msgs.OUTPUT_NAMES)}


class Plant:
    """One served robot over Zenoh, in lockstep."""

    def __init__(self, session, robot, timeout):
        self.s, self.timeout = session, timeout
        self.key = f"spherebot/{robot}/cmd"
        self.client = random.getrandbits(63) | 1
        self.seq, self.session = 0, 0
        deadline = time.monotonic() + timeout
        while not list(session.liveliness().get(f"spherebot/{robot}/alive/plant", timeout=1.0)):
            if time.monotonic() > deadline:
                raise TimeoutError(f"plant {robot} not found")
            time.sleep(0.1)

    def _exchange(self, cmd):
        cmd.magic, cmd.version, cmd.seq, cmd.session, cmd.client = (msgs.COMMAND_MAGIC, msgs.FORMAT_VERSION, self.seq,
                                                                    self.session, self.client)
        payload = bytes(cmd)
        for _ in range(50):
            for reply in self.s.get(self.key, payload=payload, timeout=self.timeout):
                st = msgs.State.from_buffer_copy(reply.ok.payload.to_bytes())
                if st.magic == msgs.STATE_MAGIC and st.seq == self.seq and st.client == self.client:
                    if st.status not in (msgs.STATUS_OK, msgs.STATUS_WARNING_CONTACT):
                        raise RuntimeError(f"plant error {msgs.STATUS.get(st.status, st.status)} at seq {self.seq}")
                    return st
            time.sleep(0.05)  # no queryable matched yet: send again (a duplicate is harmless)
        raise TimeoutError("no reply from the plant")

    def reset(self):
        cmd = msgs.Command(kind=msgs.KIND_RESET, **SOLVER)
        cmd.params[:] = PARAMS  # initial conditions all 0: at rest at the origin, heading 0
        self.seq, self.session = 0, 0
        st = self._exchange(cmd)
        self.session = st.session
        return st

    def set_inputs(self, tau):
        self.seq += 1
        return self._exchange(msgs.Command(kind=msgs.KIND_SET_INPUTS, tau_drive=tau[0], tau_steer=tau[1]))

    def step(self, dt, tau):
        self.seq += 1
        return self._exchange(msgs.Command(kind=msgs.KIND_STEP, dt=dt, tau_drive=tau[0], tau_steer=tau[1]))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--robot", required=True)
    add_run_arguments(ap, "longest wait for the plant, wall-clock s")
    ap.add_argument("--period", type=float, default=0.01, help="control period, s")
    ap.add_argument("--out", required=True, help="CSV of every output at every control instant")
    a = ap.parse_args()

    conf = zenoh.Config()
    conf.insert_json5("mode", '"peer"')
    conf.insert_json5("scouting/multicast/enabled", "false")
    conf.insert_json5("listen/endpoints", "[]")
    conf.insert_json5("connect/endpoints", f'["{a.endpoint}"]')
    law = WaypointController(parse_waypoints(a.waypoints))
    fixes = FixClock(a.fix_rate)
    rows = []
    with zenoh.open(conf) as session:
        plant = Plant(session, a.robot, a.timeout)
        o = plant.reset().outputs
        k, t, stop_at = 0, 0.0, None
        while t <= a.duration + 1e-9:
            gyro = (o[OUT["imu_wx"]], o[OUT["imu_wy"]], o[OUT["imu_wz"]])
            accel = (o[OUT["imu_ax"]], o[OUT["imu_ay"]], o[OUT["imu_az"]])
            fix = (o[OUT["x"]], o[OUT["y"]]) if fixes.due(t) else None
            tau = law.update(t, gyro, accel, o[OUT["drive_rate"]], o[OUT["tilt"]], o[OUT["tilt_rate"]], fix)
            rows.append((t, list(plant.set_inputs(tau).outputs)))  # the record, with the torques in force
            if law.done() and stop_at is None:
                stop_at = t + 1.0  # one more second, braking, then stop
            if stop_at is not None and t >= stop_at:
                break
            o = plant.step(a.period, tau).outputs
            k += 1
            t = k * a.period
    with open(a.out, "w") as f:
        f.write("t," + ",".join(msgs.OUTPUT_NAMES) + "\n")
        for t, o in rows:
            f.write(repr(t) + "," + ",".join(repr(v) for v in o) + "\n")
    print("arrivals (by the estimate): " + ", ".join(f"{t:.2f}" for t in law.arrivals), file=sys.stderr)
    if not law.done():
        sys.exit(f"only {len(law.arrivals)} of {len(law.waypoints)} waypoints reached within {a.duration} s")


if __name__ == "__main__":
    main()
