"""spherebot bus messages (format version 1) as ctypes structures.

The layout is bus/README.md's; tests/tests/bus_layout.rs checks it against the
Rust types. Usable as iceoryx2 payloads (``type_name()`` matches the Rust
``#[type_name]``) and, through ``bytes(msg)`` / ``from_buffer_copy``, as Zenoh
payloads (little-endian hosts).
"""

import ctypes

COMMAND_MAGIC = 0x4D434253  # b"SBCM" little-endian
STATE_MAGIC = 0x54534253  # b"SBST" little-endian
FORMAT_VERSION = 1
N_INITIAL = 12
N_PARAMS = 16
N_OUTPUTS = 27
STATE_FLAG_PERIODIC = 1

KIND_STEP, KIND_RESET, KIND_SET_INPUTS, KIND_GET = 1, 2, 3, 4

STATUS = {
    0: "ok",
    1: "warning_contact",
    10: "malformed",
    11: "bad_version",
    12: "non_finite",
    13: "invalid_dt",
    14: "singularity",
    15: "tolerance",
    16: "too_many_steps",
    17: "stale_seq",
    18: "seq_gap",
    19: "session_mismatch",
    20: "needs_reset",
    21: "bad_reset",
}

INITIAL_NAMES = [
    "x0", "y0", "heading0", "lean0", "spin0", "swing0", "tilt0",
    "heading_rate0", "lean_rate0", "spin_rate0", "swing_rate0", "tilt_rate0",
]
PARAM_NAMES = [
    "R", "l", "m_shell", "m_gimbal", "m_pendulum", "I_shell",
    "I_gimbal_x", "I_gimbal_y", "I_gimbal_z", "I_pendulum_x", "I_pendulum_y", "I_pendulum_z",
    "g", "damping_drive", "damping_steer", "friction_coefficient",
]
OUTPUT_NAMES = [
    "x", "y", "heading", "lean", "spin", "swing", "tilt",
    "heading_rate", "lean_rate", "spin_rate", "swing_rate", "tilt_rate",
    "vx", "vy", "q_w", "q_x", "q_y", "q_z", "pendulum_x", "pendulum_y", "pendulum_z",
    "energy", "contact_fx", "contact_fy", "contact_fz", "tau_drive", "tau_steer",
]


class Command(ctypes.Structure):
    """Controller -> plant, 336 bytes."""

    _fields_ = [
        ("magic", ctypes.c_uint32),
        ("version", ctypes.c_uint16),
        ("kind", ctypes.c_uint16),
        ("flags", ctypes.c_uint32),
        ("_pad0", ctypes.c_uint32),
        ("seq", ctypes.c_uint64),
        ("session", ctypes.c_uint64),
        ("client", ctypes.c_uint64),
        ("dt", ctypes.c_double),
        ("tau_drive", ctypes.c_double),
        ("tau_steer", ctypes.c_double),
        ("initial", ctypes.c_double * N_INITIAL),
        ("params", ctypes.c_double * N_PARAMS),
        ("solver_integrator", ctypes.c_int32),
        ("_pad1", ctypes.c_uint32),
        ("solver_rtol", ctypes.c_double),
        ("solver_atol", ctypes.c_double),
        ("solver_max_step", ctypes.c_double),
        ("solver_min_step", ctypes.c_double),
        ("solver_max_steps", ctypes.c_uint64),
    ]

    @staticmethod
    def type_name():
        return "spherebot::Command"


class State(ctypes.Structure):
    """Plant -> controller, 288 bytes."""

    _fields_ = [
        ("magic", ctypes.c_uint32),
        ("version", ctypes.c_uint16),
        ("status", ctypes.c_uint16),
        ("detail", ctypes.c_uint32),
        ("flags", ctypes.c_uint32),
        ("seq", ctypes.c_uint64),
        ("session", ctypes.c_uint64),
        ("client", ctypes.c_uint64),
        ("time", ctypes.c_double),
        ("internal_steps", ctypes.c_uint64),
        ("overruns", ctypes.c_uint64),
        ("outputs", ctypes.c_double * N_OUTPUTS),
        ("value", ctypes.c_double),
    ]

    @staticmethod
    def type_name():
        return "spherebot::State"


assert ctypes.sizeof(Command) == 336 and ctypes.sizeof(State) == 288
