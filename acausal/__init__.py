"""acausal: acausal (Modelica-style) modeling of 1-D mechanical systems with casadi.

Compose components, connect their flanges, simulate natively, export FMUs, fit parameters.
"""

from .component import Component, Model, connect
from .connector import Connector, RealInput, RealOutput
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
from .flattening import flatten
from .fmi import check_fmu, export_fmu, import_fmu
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

__all__ = [
    "Component", "Model", "connect", "Connector", "RealInput", "RealOutput",
    "Variable", "Discrete", "Parameter", "Potential", "Flow", "StateSelect", "der", "pre",
    "start", "time", "initial", "input_derivative",
    "flatten", "build", "ReducedModel", "simulate", "Result", "export_fmu", "check_fmu",
    "import_fmu",
    "AcausalError", "ModelError", "ConnectError", "ParameterError", "ParameterTypeError",
    "StructureError", "InitializationError", "SimulationError", "InconsistentModes",
    "FMUError", "UnitError",
    "fit", "optimize", "FitResult", "OptimizeResult", "IdentifiabilityError", "DataError",
    "OptimizationError", "sweep",
]
