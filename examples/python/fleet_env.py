#!/usr/bin/env python3
"""A vectorised environment in the gymnasium style for N spherebot robots,
stepped in lockstep as one fleet over iceoryx2: one zero-copy
sample each way per step, whatever N.

It uses only the generated message module ``bus/python/spherebot_msgs.py``
and the ``iceoryx2`` wheel (pinned in tests/python/requirements.txt); no
other project code. Serve a fleet first, then drive it:

    spherebot serve --transport iceoryx2 --robot swarm --fleet &
    python examples/python/fleet_env.py --fleet swarm --robots 100 --steps 1000

API (gymnasium's ``VectorEnv`` shape, without depending on gymnasium):

    env = FleetEnv("swarm", robots=100, dt=0.01)
    obs, info = env.reset()                  # obs[i]: robot i's 38 outputs (OUTPUT_NAMES order)
    obs, info = env.step(actions)            # actions[i] = (tau_drive, tau_steer)
    info["status"][i], info["time"][i]       # robot i's own status code and time
    env.close()

``step`` returns observations only (no reward: that is the user's task);
``info["status"]`` holds each robot's status (0 ok, 1 contact warning,
12 non-finite torque, 15 tolerance, 16 too many steps): a failed robot keeps
its state and the others step on.
"""

import argparse
import ctypes
import math
import os
import random
import sys
import time
from pathlib import Path

import iceoryx2 as iox2

sys.path.insert(0, os.environ.get("SPHEREBOT_MSGS", str(Path(__file__).resolve().parents[2] / "bus" / "python")))
import spherebot_msgs as m  # noqa: E402

# Doubles per RobotState entry; the outputs start after status/detail, internal_steps, time, value.
_ENTRY_DOUBLES = m.ROBOT_STATE_SIZE // 8
_OUT0 = m.RobotState.outputs.offset // 8
_TIME = m.RobotState.time.offset // 8


def paper_fig3():
    """The builtin scenario paper-fig3's parameters (PARAM_NAMES order) and initial conditions."""
    r, i_shell = 0.3, 0.3
    m_shell = i_shell / (0.4 * r * r)
    params = [r, 0.15, m_shell, 25.0 - 6.0 - m_shell, 6.0, i_shell,
              0.1, 0.1, 0.1, 0.1, 0.1, 0.1, 9.81, 0.0, 0.0, 1.0]
    assert len(params) == m.N_PARAMS
    initial = [0.0] * m.N_INITIAL
    initial[m.INITIAL_NAMES.index("lean0")] = math.pi / 4
    return params, initial


class FleetError(RuntimeError):
    """The fleet plant answered a command with a fleet-level error status."""


class FleetEnv:
    """N robots of one fleet plant, reset and stepped together."""

    def __init__(self, fleet, robots, dt=0.01, prefix=None, timeout=20.0, params=None, initial=None, solver=None):
        self.fleet, self.robots, self.dt, self.timeout = fleet, robots, dt, timeout
        default_params, default_initial = paper_fig3()
        self.params = params or default_params
        self.initial = initial or default_initial
        # (integrator code, rtol, atol, max_step, min_step, max_steps): dopri5 as `spherebot simulate`.
        self.solver = solver or (0, 1e-10, 1e-10, 0.0, 1e-12, 500_000)
        iox2.set_log_level_from_env_or(iox2.LogLevel.Error)
        cfg = iox2.config.global_config()
        if prefix:
            cfg.global_cfg.prefix = iox2.FileName.new(prefix)
        self._node = iox2.NodeBuilder.new().config(cfg).create(iox2.ServiceType.Ipc)
        base = f"spherebot/{fleet}/fleet"
        service = self._node.service_builder
        cmd = service(iox2.ServiceName.new(base + "/command")).publish_subscribe(iox2.Slice[m.RobotInput])
        state = service(iox2.ServiceName.new(base + "/state")).publish_subscribe(iox2.Slice[m.RobotState])
        # Commands are never overwritten (no safe overflow, docs/protocol.md "Bounded memory"): one that
        # finds the plant's buffer full is not delivered, and `send` returns 0 (Busy at the sender).
        self._cmd = cmd.user_header(m.FleetCommand).enable_safe_overflow(False).open_or_create()
        self._state = state.user_header(m.FleetState).open_or_create()
        self._cmd_event = service(iox2.ServiceName.new(base + "/command/event")).event().open_or_create()
        self._state_event = service(iox2.ServiceName.new(base + "/state/event")).event().open_or_create()
        self._pub = (self._cmd.publisher_builder().initial_max_slice_len(max(robots, 1))
                     .allocation_strategy(iox2.AllocationStrategy.PowerOfTwo)
                     .backpressure_strategy(iox2.BackpressureStrategy.DiscardData).create())
        self._sub = self._state.subscriber_builder().create()
        self._notifier = self._cmd_event.notifier_builder().create()
        self._listener = self._state_event.listener_builder().create()
        self._client = random.getrandbits(63) | 1
        self._session, self._seq = 0, 0
        self._inputs = (m.RobotInput * robots)()

    def _exchange(self, header, entries):
        """Send one fleet command; return (reply header, flat doubles of its entries)."""
        header.magic, header.version, header.client = m.FLEET_COMMAND_MAGIC, m.FLEET_FORMAT_VERSION, self._client
        header.count = len(entries)
        deadline = time.monotonic() + self.timeout
        while time.monotonic() < deadline:
            sample = self._pub.loan_slice_uninit(len(entries))
            ctypes.memmove(ctypes.addressof(sample.user_header().contents), ctypes.byref(header),
                           ctypes.sizeof(header))
            if len(entries):
                ctypes.memmove(sample.payload().as_ptr(), ctypes.addressof(entries), ctypes.sizeof(entries))
            if sample.assume_init().send():  # else the plant is busy (or not up): sent again below
                self._notifier.notify_with_custom_event_id(iox2.EventId.new(1))
            resend = time.monotonic() + 0.2
            while time.monotonic() < resend:
                s = self._sub.receive()
                if s is None:
                    self._listener.timed_wait(iox2.Duration.from_millis(20))
                    continue
                h = m.FleetState.from_buffer_copy(s.user_header().contents)
                if h.magic != m.FLEET_STATE_MAGIC or h.client != self._client or h.seq != header.seq:
                    continue
                if h.status != m.STATUS_OK:
                    raise FleetError(f"fleet status {m.STATUS.get(h.status, h.status)} at seq {h.seq} "
                                     f"(detail {h.detail}, robot {h.robot}, value {h.value})")
                flat = memoryview(bytes(s.payload().as_memory_view())).cast("B").cast("d")
                return h, flat
        raise TimeoutError(f"no reply from fleet plant {self.fleet} within {self.timeout} s")

    def _observe(self, flat):
        n = self.robots
        obs = [flat[i * _ENTRY_DOUBLES + _OUT0:(i + 1) * _ENTRY_DOUBLES].tolist() for i in range(n)]
        raw = memoryview(flat.cast("B"))
        status = [int.from_bytes(raw[i * m.ROBOT_STATE_SIZE:i * m.ROBOT_STATE_SIZE + 2], "little") for i in range(n)]
        info = {"status": status, "time": [flat[i * _ENTRY_DOUBLES + _TIME] for i in range(n)]}
        return obs, info

    def reset(self, actions=None):
        """Start a fresh run of every robot (torques `actions` held from t = 0, default zero)."""
        h = m.FleetCommand(kind=m.FLEET_KIND_RESET, seq=0, session=0, robots=self.robots)
        h.params[:] = self.params
        h.initial[:] = self.initial
        (h.solver_integrator, h.solver_rtol, h.solver_atol, h.solver_max_step, h.solver_min_step,
         h.solver_max_steps) = self.solver
        self._set_inputs(actions or [(0.0, 0.0)] * self.robots)
        reply, flat = self._exchange(h, self._inputs)
        self._session, self._seq = reply.session, 0
        return self._observe(flat)

    def _set_inputs(self, actions):
        if len(actions) != self.robots:
            raise ValueError(f"{len(actions)} actions for {self.robots} robots")
        for e, (tau_drive, tau_steer) in zip(self._inputs, actions):
            e.tau_drive, e.tau_steer = tau_drive, tau_steer

    def step(self, actions, dt=None):
        """Advance every robot `dt` s (default: the env's); robot i with actions[i] = (tau_drive, tau_steer)."""
        self._set_inputs(actions)
        self._seq += 1
        h = m.FleetCommand(kind=m.FLEET_KIND_STEP, seq=self._seq, session=self._session, robots=self.robots,
                           dt=self.dt if dt is None else dt)
        _, flat = self._exchange(h, self._inputs)
        return self._observe(flat)

    def close(self):
        for port in (self._listener, self._notifier, self._sub, self._pub):
            port.delete()


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--fleet", required=True)
    ap.add_argument("--robots", type=int, default=10)
    ap.add_argument("--steps", type=int, default=100)
    ap.add_argument("--dt", type=float, default=0.01)
    ap.add_argument("--prefix", help="iceoryx2 global.prefix (as `serve --iox-prefix`)")
    ap.add_argument("--out", help="CSV of every robot's outputs after every step: step,robot,t,<outputs>")
    a = ap.parse_args()
    env = FleetEnv(a.fleet, a.robots, dt=a.dt, prefix=a.prefix)
    # Even robots drive with 1 N·m (paper-fig3), odd ones with 0.1 N·m (paper-fig4).
    actions = [(1.0 if i % 2 == 0 else 0.1, 0.0) for i in range(a.robots)]
    rows = []
    obs, info = env.reset(actions)
    rows += [(0, i, info["time"][i], o) for i, o in enumerate(obs)]
    t0 = time.perf_counter()
    # The output times of `spherebot simulate` for an interval of 1/N s: k/N, each step to the next.
    per_second = round(1.0 / a.dt)
    exact = abs(1.0 / per_second - a.dt) <= 1e-15 * a.dt
    t = 0.0
    for k in range(1, a.steps + 1):
        target = k / per_second if exact else k * a.dt
        obs, info = env.step(actions, dt=target - t)
        t = target
        bad = [i for i, s in enumerate(info["status"]) if s not in (m.STATUS_OK, m.STATUS_WARNING_CONTACT)]
        if bad:
            print(f"step {k}: robots {bad} failed", file=sys.stderr)
        if a.out:
            rows += [(k, i, info["time"][i], o) for i, o in enumerate(obs)]
    wall = time.perf_counter() - t0
    print(f"{a.steps} fleet steps of {a.robots} robots in {wall:.3f} s = {a.steps * a.robots / wall:.0f} robot-steps/s",
          file=sys.stderr)
    if a.out:
        with open(a.out, "w") as f:
            f.write("step,robot,t," + ",".join(m.OUTPUT_NAMES) + "\n")
            for k, i, t, o in rows:
                f.write(f"{k},{i},{t!r}," + ",".join(repr(v) for v in o) + "\n")
    env.close()


if __name__ == "__main__":
    main()
