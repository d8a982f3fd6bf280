"""Gymnasium environments over the spherebot plant.

``import spherebot.gym`` registers ``spherebot/Waypoints-v0``:

- ``gymnasium.make("spherebot/Waypoints-v0")``: one robot (``Plant``, or a
  served plant with ``transport="zenoh"`` / ``"iceoryx2"``);
- ``gymnasium.make_vec("spherebot/Waypoints-v0", num_envs=N,
  vectorization_mode="vector_entry_point")``: N robots on one ``Fleet``
  (the native vector environment), autoreset in gymnasium's default mode
  (``NEXT_STEP``: the step after an episode ends resets that robot and
  returns its first observation with reward 0).

The task is the reference waypoint controller's (``spherebot control``):
the model's defaults at rest, friction coefficient 1, control period 0.01 s
(torques held between steps), the plant's default solver. docs/python.md
has the details; ``OBSERVATIONS`` names the observation's entries.
"""

from __future__ import annotations

from typing import Any, Optional

import gymnasium
import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv

from . import OUTPUTS, Client, Fleet, FleetClient, Plant, StepError

#: The control period, s.
PERIOD = 0.01
#: Position fixes per second (the true centre, sampled).
FIX_RATE = 10.0
#: A waypoint counts as reached within this distance, m.
RADIUS = 0.2
#: Waypoints per episode, drawn uniformly in a disc of this radius about the start.
WAYPOINTS = 3
SPREAD = 5.0
#: An episode is truncated at this simulated time, s.
TIME_LIMIT = 120.0
#: The largest torque magnitude, N·m.
MAX_TORQUE = 3.0
#: The reward on reaching a waypoint, and per step with slip or lift-off.
REACHED_BONUS = 10.0
CONTACT_PENALTY = -1.0

_SENSORS = (
    "imu_wx", "imu_wy", "imu_wz", "imu_ax", "imu_ay", "imu_az",
    "drive_angle", "drive_rate", "tilt", "tilt_rate",
)  # fmt: skip
#: The observation's entries, in order.
OBSERVATIONS = _SENSORS + ("fix_x", "fix_y", "fix_age", "waypoint_dx", "waypoint_dy")
_SENSOR_IX = np.array([OUTPUTS.index(n) for n in _SENSORS])
_X, _Y = OUTPUTS.index("x"), OUTPUTS.index("y")
# The plant's settings of the reference controller's runs (`spherebot control`).
_PLANT = dict(scenario=None, friction_coefficient=1.0)
# The fixes' period in control steps: a fix every 10th step.
_FIX_EVERY = round(1.0 / (FIX_RATE * PERIOD))
_LIMIT_STEPS = round(TIME_LIMIT / PERIOD)
# The keywords of Client and FleetClient that an environment passes on.
_BUS_KEYWORDS = ("endpoint", "zenoh_mode", "timeout", "prefix", "zenoh_config")
# Status codes of the protocol (docs/protocol.md) a step can answer with.
_OK, _WARNING_CONTACT = 0, 1


def _observation_space(shape=()) -> spaces.Box:
    return spaces.Box(-np.inf, np.inf, shape=shape + (len(OBSERVATIONS),), dtype=np.float32)


def _action_space(shape=()) -> spaces.Box:
    lo = np.full(shape + (2,), -MAX_TORQUE, dtype=np.float32)
    return spaces.Box(lo, -lo, dtype=np.float32)


def _draw_waypoints(rng: np.random.Generator, start) -> np.ndarray:
    r = SPREAD * np.sqrt(rng.uniform(size=WAYPOINTS))
    a = rng.uniform(0.0, 2.0 * np.pi, size=WAYPOINTS)
    return np.stack([start[0] + r * np.cos(a), start[1] + r * np.sin(a)], axis=1)


class _Tasks:
    """The episodes of ``n`` robots at once (arrays, one row per robot):
    waypoints, the last fix, the reward."""

    def __init__(self, n: int):
        self.waypoints = np.zeros((n, WAYPOINTS, 2))
        self.k = np.zeros(n, dtype=np.int64)
        self.steps = np.zeros(n, dtype=np.int64)
        self.fix = np.zeros((n, 2))
        self.fix_step = np.zeros(n, dtype=np.int64)
        self.dist = np.zeros(n)
        self._rows = np.arange(n)

    def start(self, i: int, rng: np.random.Generator, out: np.ndarray) -> None:
        """Robot ``i`` starts an episode at ``out`` (its outputs)."""
        pos = out[[_X, _Y]]
        self.waypoints[i] = _draw_waypoints(rng, pos)
        self.k[i] = self.steps[i] = self.fix_step[i] = 0
        self.fix[i] = pos
        self.dist[i] = np.hypot(*(self.waypoints[i, 0] - pos))

    def _target(self) -> np.ndarray:
        return self.waypoints[self._rows, np.minimum(self.k, WAYPOINTS - 1)]

    def observe(self, out: np.ndarray) -> np.ndarray:
        age = (self.steps - self.fix_step) * PERIOD
        obs = np.concatenate(
            [out[:, _SENSOR_IX], self.fix, age[:, None], self._target() - self.fix], axis=1
        )
        return obs.astype(np.float32)

    def advance(self, out: np.ndarray, status: np.ndarray, rows: np.ndarray):
        """After one step of the robots ``rows`` (a mask): (reward, terminated, truncated)."""
        self.steps[rows] += 1
        pos = out[:, [_X, _Y]]
        fixed = rows & (self.steps % _FIX_EVERY == 0)
        self.fix[fixed] = pos[fixed]
        self.fix_step[fixed] = self.steps[fixed]
        d = np.hypot(*(self._target() - pos).T)
        reward = np.where(rows, self.dist - d, 0.0)
        reward += np.where(rows & (status == _WARNING_CONTACT), CONTACT_PENALTY, 0.0)
        reached = rows & (d < RADIUS)
        reward += np.where(reached, REACHED_BONUS, 0.0)
        self.k[reached] += 1
        d = np.where(reached, np.hypot(*(self._target() - pos).T), d)
        self.dist = np.where(rows, d, self.dist)
        return reward, rows & (self.k >= WAYPOINTS), rows & (self.steps >= _LIMIT_STEPS)

    def info(self, i: int) -> dict[str, Any]:
        return {"t": self.steps[i] * PERIOD, "waypoint": int(self.k[i]), "waypoints": self.waypoints[i].copy()}


class _LocalRobot:
    def __init__(self, **plant):
        self._kw = {**_PLANT, **plant}
        self.plant = Plant(**self._kw)
        self._start = self.plant.get_state()

    def reset(self) -> np.ndarray:
        self.plant.set_state(self._start)
        return self.plant.output_array()

    def step(self, a) -> tuple[np.ndarray, int]:
        self.plant.step(PERIOD, float(a[0]), float(a[1]))
        return self.plant.output_array(), _WARNING_CONTACT if self.plant.contact else _OK


class _BusRobot:
    def __init__(self, transport: str, robot: str, **kw):
        bus = {k: kw.pop(k) for k in _BUS_KEYWORDS if k in kw}
        self.client = Client(transport, robot=robot, **bus)
        self._kw = {**_PLANT, **kw}

    @staticmethod
    def _array(r: dict) -> np.ndarray:
        return np.array([r[n] for n in OUTPUTS])

    def reset(self) -> np.ndarray:
        return self._array(self.client.reset(**self._kw))

    def step(self, a) -> tuple[np.ndarray, int]:
        r = self.client.step(PERIOD, float(a[0]), float(a[1]))
        return self._array(r), int(r["status"])


class WaypointsEnv(gymnasium.Env):
    """Drive through three random waypoints (``spherebot/Waypoints-v0``).

    ``transport=None`` runs the plant in-process; ``"zenoh"`` or
    ``"iceoryx2"`` drives a served plant (``spherebot serve``) through
    ``Client``, with ``robot=`` and the client's keywords (``endpoint``,
    ``zenoh_mode``, ``timeout``, ``prefix``). Other keywords override the
    plant's parameters by name.
    """

    metadata = {"render_modes": []}

    def __init__(self, transport: Optional[str] = None, robot: str = "spherebot", **plant):
        super().__init__()
        self.observation_space = _observation_space()
        self.action_space = _action_space()
        self._robot = _LocalRobot(**plant) if transport is None else _BusRobot(transport, robot, **plant)
        self._task = _Tasks(1)
        self._started = False
        self._one = np.ones(1, dtype=bool)

    def reset(self, *, seed: Optional[int] = None, options: Optional[dict] = None):
        super().reset(seed=seed)
        out = self._robot.reset()
        self._last = out
        self._task.start(0, self.np_random, out)
        self._started = True
        return self._task.observe(out[None])[0], self._task.info(0)

    def step(self, action):
        if not self._started:
            raise gymnasium.error.ResetNeeded("call reset() before step()")
        a = np.clip(np.asarray(action, dtype=np.float64), -MAX_TORQUE, MAX_TORQUE)
        try:
            out, status = self._robot.step(a)
        except StepError as e:
            # The plant refused or failed the step (state unchanged): the episode ends here.
            self._started = False
            info = {**self._task.info(0), "error": str(e), "error_status": e.status}
            return self._task.observe(self._last[None])[0], 0.0, True, False, info
        self._last = out
        reward, terminated, truncated = self._task.advance(out[None], np.array([status]), self._one)
        return self._task.observe(out[None])[0], float(reward[0]), bool(terminated[0]), bool(truncated[0]), self._task.info(0)


class _LocalFleet:
    def __init__(self, n: int, threads: int, **kw):
        integrator = kw.pop("integrator", "dopri5")
        self.fleet = Fleet(n, integrator=integrator, threads=threads, **kw)
        self._start = self.fleet.get_state(0)

    def reset(self, rows) -> None:
        for i in rows:
            self.fleet.reset_robot(int(i), self._start)

    def step(self, a) -> np.ndarray:
        return self.fleet.step(PERIOD, a)

    def outputs(self) -> np.ndarray:
        return self.fleet.outputs()


class _BusFleet:
    def __init__(self, n: int, transport: str, fleet: str, **kw):
        bus = {k: kw.pop(k) for k in _BUS_KEYWORDS if k in kw}
        self.client = FleetClient(transport, fleet=fleet, **bus)
        self._n, self._kw, self._out = n, kw, None

    def reset(self, rows) -> None:
        rows = list(rows)
        if len(rows) == self._n:
            self._out = self.client.reset(self._n, **self._kw)["outputs"]
            return
        for i in rows:
            self._out = self.client.reset_robots(int(i), 1, **self._kw)["outputs"]

    def step(self, a) -> np.ndarray:
        r = self.client.step(PERIOD, a)
        self._out = r["outputs"]
        return r["status"]

    def outputs(self) -> np.ndarray:
        return self._out


class WaypointsVectorEnv(VectorEnv):
    """``num_envs`` robots of the waypoint task on one ``Fleet`` (the
    plant's default solver; each robot bit-identical to ``WaypointsEnv``'s
    own plant), or, with ``transport="zenoh"`` / ``"iceoryx2"``, on a served
    fleet (``spherebot serve --fleet``, named by ``fleet=``) through
    ``FleetClient``. Autoreset mode ``NEXT_STEP``. A robot whose step fails
    (a status other than 0 or 1) ends its episode (terminated,
    ``info["error_status"]``)."""

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}

    def __init__(self, num_envs: int = 1, threads: int = 0, transport: Optional[str] = None, fleet: str = "fleet", **plant):
        super().__init__()
        self.num_envs = num_envs
        self.single_observation_space = _observation_space()
        self.single_action_space = _action_space()
        self.observation_space = _observation_space((num_envs,))
        self.action_space = _action_space((num_envs,))
        kw = {**_PLANT, **plant}
        if transport is None:
            self._robots = _LocalFleet(num_envs, threads, **kw)
        else:
            self._robots = _BusFleet(num_envs, transport, fleet, **kw)
        self._rngs = [np.random.default_rng() for _ in range(num_envs)]
        self._tasks = _Tasks(num_envs)
        self._started = False
        self._autoreset = np.zeros(num_envs, dtype=bool)

    def reset(self, *, seed=None, options=None):
        if seed is not None:
            seeds = [seed + i for i in range(self.num_envs)] if isinstance(seed, int) else list(seed)
            self._rngs = [np.random.default_rng(s) for s in seeds]
        self._robots.reset(range(self.num_envs))
        out = self._robots.outputs()
        for i in range(self.num_envs):
            self._tasks.start(i, self._rngs[i], out[i])
        self._autoreset[:] = False
        self._started = True
        return self._tasks.observe(out), {}

    def step(self, actions):
        if not self._started:
            raise gymnasium.error.ResetNeeded("call reset() before step()")
        a = np.clip(np.asarray(actions, dtype=np.float64), -MAX_TORQUE, MAX_TORQUE)
        status = self._robots.step(a)
        reset = np.flatnonzero(self._autoreset)
        if len(reset):
            self._robots.reset(reset)
        out = self._robots.outputs()
        for i in reset:
            self._tasks.start(int(i), self._rngs[i], out[i])
        stepped = ~self._autoreset
        rew, term, trunc = self._tasks.advance(out, status, stepped)
        failed = stepped & (status != _OK) & (status != _WARNING_CONTACT)
        term |= failed
        self._autoreset = term | trunc
        info = {"error_status": np.where(failed, status, 0)} if failed.any() else {}
        return self._tasks.observe(out), rew, term, trunc, info


gymnasium.register(
    id="spherebot/Waypoints-v0",
    entry_point="spherebot.gym:WaypointsEnv",
    vector_entry_point="spherebot.gym:WaypointsVectorEnv",
)
