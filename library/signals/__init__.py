"""Causal signal blocks (MSL Modelica.Blocks): sources, math, logical blocks.

Every block has an output named ``y``; blocks with inputs name them ``u`` (or ``u1``,
``u2``, ...), as in MSL, so ``connect(sine.y, force.f)`` reads like the Modelica original.
Real blocks carry :class:`~acausal.RealInput`/:class:`~acausal.RealOutput`; the Boolean
ones (``BooleanStep``, ``And``, ``BooleanToReal``'s input, ...)
:class:`~acausal.BooleanInput`/:class:`~acausal.BooleanOutput`, which connect to Boolean
connectors only (a ConnectError names both otherwise).

- :mod:`.interfaces`: the partial blocks (``SO``, ``SISO``, ``SI2SO``, their Boolean
  variants).
- :mod:`.sources`: Blocks.Sources (``Constant``, ``Step``, ..., ``CombiTimeTable``,
  ``KinematicPTP2``, ``BooleanStep``, ``BooleanPulse``, ``BooleanTable``, ...).
- :mod:`.math`: Blocks.Math (``Gain``, ``Add``, ..., ``BooleanToReal``, ``RealToBoolean``).
- :mod:`.logical`: Blocks.Logical (``And``, ``Or``, ``Not``, thresholds, ``Switch``).
"""

from .interfaces import (
    SI2SO,
    SISO,
    SO,
    PartialBooleanComparison,
    PartialBooleanSI2SO,
    PartialBooleanSISO,
    PartialBooleanSource,
    PartialBooleanThresholdComparison,
    SignalSource,
)
from .logical import (
    And,
    Greater,
    GreaterEqual,
    GreaterEqualThreshold,
    GreaterThreshold,
    Hysteresis,
    Less,
    LessEqual,
    LessEqualThreshold,
    LessThreshold,
    LogicalSwitch,
    Nand,
    Nor,
    Not,
    OnOffController,
    Or,
    Switch,
    Xor,
)
from .math import (
    Abs,
    Add,
    Atan,
    BooleanToReal,
    Division,
    Feedback,
    Gain,
    Limiter,
    Product,
    RealToBoolean,
    Sin,
)
from .sources import (
    PULSE_EVENT_PERIODS,
    BooleanConstant,
    BooleanPulse,
    BooleanStep,
    BooleanTable,
    CombiTimeTable,
    Constant,
    Cosine,
    ExpSine,
    KinematicPTP,
    KinematicPTP2,
    Pulse,
    Ramp,
    Sine,
    Step,
    TimeTable,
    Trapezoid,
)

__all__ = [
    "SO", "SignalSource", "SISO", "SI2SO",
    "Constant", "Step", "Ramp", "Sine", "Cosine", "ExpSine", "Pulse", "Trapezoid", "TimeTable",
    "CombiTimeTable",
    "KinematicPTP", "KinematicPTP2",
    "Gain", "Add", "Feedback", "Product", "Division", "Abs", "Limiter", "Sin", "Atan",
    "PartialBooleanSource", "PartialBooleanSISO", "PartialBooleanSI2SO",
    "PartialBooleanThresholdComparison", "PartialBooleanComparison",
    "BooleanConstant", "BooleanStep", "BooleanPulse", "BooleanTable",
    "BooleanToReal", "RealToBoolean",
    "And", "Or", "Xor", "Nor", "Nand", "Not",
    "GreaterThreshold", "GreaterEqualThreshold", "LessThreshold", "LessEqualThreshold",
    "Greater", "GreaterEqual", "Less", "LessEqual",
    "Switch", "LogicalSwitch", "Hysteresis", "OnOffController",
    "PULSE_EVENT_PERIODS",
]
