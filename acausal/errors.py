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
    "InconsistentModes",
    "FMUError",
    "DataError",
    "IdentifiabilityError",
    "OptimizationError",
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


class InconsistentModes(SimulationError):
    """No combination of the held relations is consistent with the equations (the event
    iteration's mixed system, :mod:`acausal.events`)."""


class FMUError(AcausalError, RuntimeError):
    """An FMU could not be built, read, validated or run."""


# -- parameter estimation and design optimization (acausal.estimation) --------------------

class IdentifiabilityError(AcausalError, ValueError):
    """The data do not determine the requested parameters (rank-deficient sensitivities).

    Attributes
    ----------
    parameters : list of str
        The parameters that combine in the null space of the sensitivity Jacobian.
    directions : list of dict
        Each null-space direction as name -> coefficient of the relative change
        ``d(theta)/theta`` along which the model response does not change.
    singular_values : numpy.ndarray
        Singular values of the relative sensitivity matrix, largest first.
    """

    def __init__(self, message, parameters, directions, singular_values):
        super().__init__(message)
        self.parameters = parameters
        self.directions = directions
        self.singular_values = singular_values


class DataError(AcausalError, ValueError):
    """Measurement data are malformed or name something that is not a model variable."""


class OptimizationError(AcausalError, RuntimeError):
    """IPOPT did not converge. ``status`` holds IPOPT's return status."""

    def __init__(self, message, status, stats):
        super().__init__(message)
        self.status = status
        self.stats = stats
