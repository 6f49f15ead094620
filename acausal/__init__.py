"""acausal: acausal (Modelica-style) modeling of 1-D mechanical systems with casadi.

Compose components, connect their flanges, simulate natively, export FMUs, fit parameters.
"""

from importlib.metadata import PackageNotFoundError, version as _distribution_version

from .component import Component, Model, connect
from .connector import BooleanInput, BooleanOutput, Connector, RealInput, RealOutput
from .errors import (
    AcausalError,
    ConnectError,
    DataError,
    FMUError,
    IdentifiabilityError,
    InconsistentModes,
    InitializationError,
    ModelError,
    OptimizationError,
    ParameterError,
    ParameterTypeError,
    SimulationError,
    StructureError,
    UnitError,
)
from .estimation import FitResult, OptimizeResult, fit, optimize
from .experiment import Experiment
from .flattening import flatten
from .fmi import check_fmu, export_fmu, import_fmu
from .inputs import InputTable
from .linear import LinearModel, Modes, SteadyState, linearize, modes, steady_state
from .reduced import ReducedModel, build
from .result import Result
from .simulation import simulate
from .sweeps import sweep
from .variable import (
    Discrete,
    Flow,
    Parameter,
    Potential,
    StateSelect,
    Variable,
    der,
    initial,
    input_derivative,
    pre,
    start,
    time,
)

try:
    __version__ = _distribution_version("acausal")
except PackageNotFoundError:   # run from a source tree that was never installed
    __version__ = "0+unknown"

__all__ = [
    "Component", "Model", "connect", "Connector", "RealInput", "RealOutput",
    "BooleanInput", "BooleanOutput",
    "Variable", "Discrete", "Parameter", "Potential", "Flow", "StateSelect", "der", "pre",
    "start", "time", "initial", "input_derivative",
    "flatten", "build", "ReducedModel", "simulate", "Result", "InputTable", "Experiment",
    "export_fmu", "check_fmu", "import_fmu",
    "AcausalError", "ModelError", "ConnectError", "ParameterError", "ParameterTypeError",
    "StructureError", "InitializationError", "SimulationError", "InconsistentModes",
    "FMUError", "UnitError",
    "fit", "optimize", "FitResult", "OptimizeResult", "IdentifiabilityError", "DataError",
    "OptimizationError", "sweep",
    "linearize", "modes", "steady_state", "LinearModel", "Modes", "SteadyState",
]
