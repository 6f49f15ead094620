"""Exceptions raised by acausal.

Every error derives from :class:`AcausalError` and from the builtin that fits it, so
``except ValueError`` keeps working in user code. Messages name the component, variable or
equation concerned.
"""

__all__ = [
    "AcausalError",
    "ModelError",
    "UnitError",
    "ConnectError",
    "ParameterError",
    "ParameterTypeError",
    "StructureError",
    "InitializationError",
    "SimulationError",
    "FMUError",
]


class AcausalError(Exception):
    """Base class of every error raised by acausal."""


class ModelError(AcausalError, ValueError):
    """A component or model is defined inconsistently (bad equation, unknown argument)."""


class UnitError(ModelError):
    """An equation is dimensionally inconsistent, or a unit string cannot be read."""


class ConnectError(AcausalError, TypeError):
    """Two connectors cannot be connected (different types, different models, causality)."""


class ParameterError(AcausalError, ValueError):
    """A parameter value is outside its bounds or names an unknown parameter."""


class ParameterTypeError(AcausalError, TypeError):
    """A parameter or start value is not a real number."""


class StructureError(AcausalError, ValueError):
    """The equation system is under-determined, over-determined or structurally singular."""


class InitializationError(AcausalError, ValueError):
    """Initial conditions are missing, conflicting, or the initial system cannot be solved."""


class SimulationError(AcausalError, RuntimeError):
    """The integrator failed."""


class FMUError(AcausalError, RuntimeError):
    """An FMU could not be built, read, validated or run."""
