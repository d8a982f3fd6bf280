"""spherebot: a pendulum-driven spherical robot over the Rust core.

The plant (``Plant``), whole runs (``simulate``), SIMD fleets (``Fleet``) and
the bus clients (``Client``, ``FleetClient``) are the project's Rust code; the
names are the public names of docs/model.md. ``import spherebot.gym``
registers the gymnasium environments. See docs/python.md.
"""

from ._errors import BusError, ParameterError, SpherebotError, StateError, StepError
from ._native import (
    INITIAL,
    INPUTS,
    OUTPUTS,
    PARAMETERS,
    SCENARIOS,
    SOLVER,
    STATE_VERSION,
    Client,
    Fleet,
    FleetClient,
    Plant,
    __version__,
    simd_path,
    simulate,
)

__all__ = [
    "__version__",
    "OUTPUTS",
    "INPUTS",
    "PARAMETERS",
    "INITIAL",
    "SOLVER",
    "SCENARIOS",
    "STATE_VERSION",
    "Plant",
    "simulate",
    "Fleet",
    "Client",
    "FleetClient",
    "simd_path",
    "SpherebotError",
    "ParameterError",
    "StepError",
    "StateError",
    "BusError",
]
