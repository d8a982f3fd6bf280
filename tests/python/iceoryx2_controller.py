#!/usr/bin/env python3
"""A Python controller of `spherebot serve --transport iceoryx2`, written only
from bus/README.md (its own ctypes structures; nothing imported from the
project). Drives paper-fig3 in lockstep and writes a CSV like `spherebot
simulate`.

    spherebot serve --transport iceoryx2 --robot r1 &
    python tests/python/iceoryx2_controller.py --robot r1 --out py.csv
"""

import argparse
import ctypes
import math
import random
import sys
import time

import iceoryx2 as iox2

OUTPUTS = ("x y heading lean spin swing tilt heading_rate lean_rate spin_rate swing_rate tilt_rate vx vy "
           "q_w q_x q_y q_z pendulum_x pendulum_y pendulum_z energy contact_fx contact_fy contact_fz "
           "tau_drive tau_steer drive_angle drive_rate shell_wx shell_wy shell_wz "
           "imu_wx imu_wy imu_wz imu_ax imu_ay imu_az").split()


class Command(ctypes.Structure):
    _fields_ = [
        ("magic", ctypes.c_uint32), ("version", ctypes.c_uint16), ("kind", ctypes.c_uint16),
        ("flags", ctypes.c_uint32), ("pad0", ctypes.c_uint32),
        ("seq", ctypes.c_uint64), ("session", ctypes.c_uint64), ("client", ctypes.c_uint64),
        ("dt", ctypes.c_double), ("tau_drive", ctypes.c_double), ("tau_steer", ctypes.c_double),
        ("initial", ctypes.c_double * 12), ("params", ctypes.c_double * 16),
        ("solver_integrator", ctypes.c_int32), ("pad1", ctypes.c_uint32),
        ("solver_rtol", ctypes.c_double), ("solver_atol", ctypes.c_double),
        ("solver_max_step", ctypes.c_double), ("solver_min_step", ctypes.c_double),
        ("solver_max_steps", ctypes.c_uint64),
    ]

    @staticmethod
    def type_name():
        return "spherebot::Command"


class State(ctypes.Structure):
    _fields_ = [
        ("magic", ctypes.c_uint32), ("version", ctypes.c_uint16), ("status", ctypes.c_uint16),
        ("detail", ctypes.c_uint32), ("flags", ctypes.c_uint32),
        ("seq", ctypes.c_uint64), ("session", ctypes.c_uint64), ("client", ctypes.c_uint64),
        ("time", ctypes.c_double), ("internal_steps", ctypes.c_uint64), ("overruns", ctypes.c_uint64),
        ("outputs", ctypes.c_double * 38), ("value", ctypes.c_double),
    ]

    @staticmethod
    def type_name():
        return "spherebot::State"


assert ctypes.sizeof(Command) == 336 and ctypes.sizeof(State) == 376

STEP, RESET, SET_INPUTS = 1, 2, 3
MAGIC_CMD, MAGIC_STATE = 0x4D434253, 0x54534253


def paper_fig3():
    r, i_shell = 0.3, 0.3
    m_shell = i_shell / (0.4 * r * r)
    params = [r, 0.15, m_shell, 25.0 - 6.0 - m_shell, 6.0, i_shell,
              0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 9.81, 0.0, 0.0, 1.0]
    initial = [0.0] * 12
    initial[3] = math.pi / 4  # lean0
    return params, initial


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--robot", required=True)
    ap.add_argument("--prefix", help="iceoryx2 global.prefix (as `serve --iox-prefix`)")
    ap.add_argument("--out", required=True)
    ap.add_argument("--duration", type=float, default=10.0)
    ap.add_argument("--interval", type=float, default=0.01)
    ap.add_argument("--timeout", type=float, default=20.0)
    a = ap.parse_args()

    iox2.set_log_level_from_env_or(iox2.LogLevel.Error)
    cfg = iox2.config.global_config()
    if a.prefix:
        cfg.global_cfg.prefix = iox2.FileName.new(a.prefix)
    node = iox2.NodeBuilder.new().config(cfg).create(iox2.ServiceType.Ipc)
    base = f"spherebot/{a.robot}"
    cmd_service = node.service_builder(iox2.ServiceName.new(base + "/command")).publish_subscribe(Command).open()
    state_service = node.service_builder(iox2.ServiceName.new(base + "/state")).publish_subscribe(State).open()
    cmd_event = node.service_builder(iox2.ServiceName.new(base + "/command/event")).event().open()
    state_event = node.service_builder(iox2.ServiceName.new(base + "/state/event")).event().open()
    publisher = cmd_service.publisher_builder().create()
    subscriber = state_service.subscriber_builder().create()
    notifier = cmd_event.notifier_builder().create()
    listener = state_event.listener_builder().create()
    client = random.getrandbits(63) | 1

    def exchange(cmd):
        cmd.magic, cmd.version, cmd.client = MAGIC_CMD, 2, client
        deadline = time.monotonic() + a.timeout
        while time.monotonic() < deadline:
            publisher.send_copy(cmd)
            notifier.notify_with_custom_event_id(iox2.EventId.new(1))
            resend = time.monotonic() + 0.1
            while time.monotonic() < resend:
                sample = subscriber.receive()
                if sample is None:
                    listener.timed_wait(iox2.Duration.from_millis(20))
                    continue
                s = State.from_buffer_copy(sample.payload().contents)
                if s.magic == MAGIC_STATE and s.seq == cmd.seq and s.client == client and not (s.flags & 1):
                    if s.status not in (0, 1):
                        raise RuntimeError(f"plant error status {s.status} at seq {s.seq} (value {s.value})")
                    return s
        raise TimeoutError(f"no reply from plant {a.robot}")

    params, initial = paper_fig3()
    reset = Command(kind=RESET, seq=0, session=0)
    reset.params[:] = params
    reset.initial[:] = initial
    reset.solver_integrator, reset.solver_rtol, reset.solver_atol = 0, 1e-10, 1e-10
    reset.solver_max_step, reset.solver_min_step, reset.solver_max_steps = 0.0, 1e-12, 10_000_000
    session = exchange(reset).session
    seq = 1
    s = exchange(Command(kind=SET_INPUTS, seq=seq, session=session, tau_drive=1.0, tau_steer=0.0))
    rows = [(0.0, list(s.outputs))]
    # The output times of `spherebot simulate`: k/N for an interval of 1/N s, else k*interval.
    n = math.ceil(a.duration / a.interval * (1.0 - 1e-12))
    per_second = round(1.0 / a.interval)
    exact = per_second >= 1 and abs(1.0 / per_second - a.interval) <= 1e-15 * a.interval
    t = 0.0
    for k in range(1, n + 1):
        target = min(k / per_second if exact else k * a.interval, a.duration)
        seq += 1
        s = exchange(Command(kind=STEP, seq=seq, session=session, dt=target - t, tau_drive=1.0, tau_steer=0.0))
        t = target
        rows.append((t, list(s.outputs)))
    with open(a.out, "w") as f:
        f.write("t," + ",".join(OUTPUTS) + "\n")
        for t, o in rows:
            f.write(repr(t) + "," + ",".join(repr(v) for v in o) + "\n")
    print(f"{len(rows)} rows, session {session:016x}", file=sys.stderr)
    for port in (listener, notifier, subscriber, publisher):
        port.delete()


if __name__ == "__main__":
    main()
