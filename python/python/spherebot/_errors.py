"""The exceptions of spherebot (raised by the Rust core, defined here so that
they can also be the built-in exceptions Python code expects)."""


class SpherebotError(Exception):
    """The base of every spherebot error."""


class ParameterError(SpherebotError, ValueError):
    """A parameter, initial condition, solver setting or scenario is unknown or
    out of its bounds; the message names the field and the bound (or lists the
    valid names)."""


class StepError(SpherebotError):
    """A step was refused or failed, and the state is unchanged.

    ``status`` is the protocol's status code (docs/protocol.md), ``status_name``
    its name (``InvalidDt``, ``NonFinite``, ``Tolerance``, ``TooManySteps``, ...),
    ``detail`` the message and ``value`` the value the status names (the step,
    the torque, the lean angle).
    """

    def __init__(self, detail: str, status: int, status_name: str, value: float):
        super().__init__(detail)
        self.detail = detail
        self.status = status
        self.status_name = status_name
        self.value = value


class StateError(SpherebotError, ValueError):
    """A saved state could not be restored (not this format or version)."""


class BusError(SpherebotError):
    """A bus call failed. ``kind`` is one of ``timeout``, ``plant_gone``,
    ``plant_restarted``, ``busy``, ``transport``, ``no_run``; a plant's error
    status is a :class:`StepError` (or, for a refused reset, a
    :class:`ParameterError`)."""

    def __init__(self, message: str, kind: str):
        super().__init__(message)
        self.kind = kind
