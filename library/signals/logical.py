"""Logical blocks (MSL Modelica.Blocks.Logical): Boolean functions of Boolean inputs,
comparisons of Real inputs with a Boolean output, and switches selecting one of two inputs
by a Boolean one.

A Boolean is carried as 0 (false) or 1 (true). Comparisons are event-generating relations
(:meth:`~acausal.Component.event`), as relations in Modelica equations are: their output
switches at the crossing, which the simulator locates, and is held between events.
"""

import casadi as ca

from acausal import BooleanInput, Discrete, Parameter, RealInput, pre
from acausal.errors import ParameterError

from .interfaces import (
    SO,
    PartialBooleanComparison,
    PartialBooleanSI2SO,
    PartialBooleanSISO,
    PartialBooleanSource,
    PartialBooleanThresholdComparison,
)

__all__ = [
    "And", "Or", "Xor", "Nor", "Nand", "Not",
    "GreaterThreshold", "GreaterEqualThreshold", "LessThreshold", "LessEqualThreshold",
    "Greater", "GreaterEqual", "Less", "LessEqual",
    "Switch", "LogicalSwitch", "Hysteresis", "OnOffController",
]


class And(PartialBooleanSI2SO):
    """Logical 'and': ``y = u1 and u2``."""

    def equations(self):
        return super().equations() + [self.y == ca.logic_and(self.u1, self.u2)]


class Or(PartialBooleanSI2SO):
    """Logical 'or': ``y = u1 or u2``."""

    def equations(self):
        return super().equations() + [self.y == ca.logic_or(self.u1, self.u2)]


class Xor(PartialBooleanSI2SO):
    """Logical 'xor': ``y = u1 <> u2`` (exactly one input true)."""

    def equations(self):
        return super().equations() + [self.y == (self.u1.__SX__() != self.u2.__SX__())]


class Nor(PartialBooleanSI2SO):
    """Logical 'nor': ``y = not (u1 or u2)``."""

    def equations(self):
        return super().equations() + [
            self.y == ca.logic_not(ca.logic_or(self.u1, self.u2))]


class Nand(PartialBooleanSI2SO):
    """Logical 'nand': ``y = not (u1 and u2)``."""

    def equations(self):
        return super().equations() + [
            self.y == ca.logic_not(ca.logic_and(self.u1, self.u2))]


class Not(PartialBooleanSISO):
    """Logical 'not': ``y = not u``."""

    def equations(self):
        return super().equations() + [self.y == ca.logic_not(self.u)]


class GreaterThreshold(PartialBooleanThresholdComparison):
    """``y = u > threshold`` (see :class:`PartialBooleanThresholdComparison`)."""

    def equations(self):
        return super().equations() + [self.y == self.event(self.u > self.threshold)]


class GreaterEqualThreshold(PartialBooleanThresholdComparison):
    """``y = u >= threshold``."""

    def equations(self):
        return super().equations() + [self.y == self.event(self.u >= self.threshold)]


class LessThreshold(PartialBooleanThresholdComparison):
    """``y = u < threshold``."""

    def equations(self):
        return super().equations() + [self.y == self.event(self.u < self.threshold)]


class LessEqualThreshold(PartialBooleanThresholdComparison):
    """``y = u <= threshold``."""

    def equations(self):
        return super().equations() + [self.y == self.event(self.u <= self.threshold)]


class Greater(PartialBooleanComparison):
    """``y = u1 > u2``."""

    def equations(self):
        return super().equations() + [self.y == self.event(self.u1 > self.u2)]


class GreaterEqual(PartialBooleanComparison):
    """``y = u1 >= u2``."""

    def equations(self):
        return super().equations() + [self.y == self.event(self.u1 >= self.u2)]


class Less(PartialBooleanComparison):
    """``y = u1 < u2``."""

    def equations(self):
        return super().equations() + [self.y == self.event(self.u1 < self.u2)]


class LessEqual(PartialBooleanComparison):
    """``y = u1 <= u2``."""

    def equations(self):
        return super().equations() + [self.y == self.event(self.u1 <= self.u2)]


class Switch(SO):
    """Switch between two Real signals: ``y = u1`` if the Boolean ``u2`` is true, else
    ``u3`` (MSL Blocks.Logical.Switch)."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.u1 = RealInput("Connector of first Real input signal")
        self.u2 = BooleanInput("Connector of Boolean input signal")
        self.u3 = RealInput("Connector of second Real input signal")

    def equations(self):
        return super().equations() + [self.y == ca.if_else(self.u2, self.u1, self.u3)]


class LogicalSwitch(PartialBooleanSource):
    """Switch between two Boolean signals: ``y = u1`` if ``u2`` is true, else ``u3`` (MSL
    Blocks.Logical.LogicalSwitch)."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.u1 = BooleanInput("Connector of first Boolean input signal")
        self.u2 = BooleanInput("Connector of second Boolean input signal")
        self.u3 = BooleanInput("Connector of third Boolean input signal")

    def equations(self):
        return super().equations() + [self.y == ca.if_else(self.u2, self.u1, self.u3)]


class Hysteresis(PartialBooleanSource):
    """Transform a Real into a Boolean signal with hysteresis (MSL Blocks.Logical.Hysteresis):
    ``y`` becomes true when ``u > uHigh``, false when ``u < uLow``, and holds in between
    (``y = not pre(y) and u > uHigh or pre(y) and u >= uLow``).

    Parameters
    ----------
    uLow : float
        If y=true and u<uLow, switch to y=false.
    uHigh : float
        If y=false and u>uHigh, switch to y=true (> uLow).
    pre_y_start : bool, keyword-only
        Value of pre(y) at initial time (default False).

    Variable ``on``: the held output (``y = on``).
    """

    unit_generic = True
    uLow = Parameter(0.0, description="If y=true and u<uLow, switch to y=false")
    uHigh = Parameter(1.0, description="If y=false and u>uHigh, switch to y=true")
    on = Discrete(0.0, description="Held output (= y)")

    def __init__(self, *, pre_y_start=False, **kwargs):
        super().__init__(**kwargs)
        self.u = RealInput("Connector of Real input signal")
        self._apply_arguments({"on": 1.0 if pre_y_start else 0.0})
        low, high = self.quantity("uLow").value, self.quantity("uHigh").value
        if low is not None and high is not None and not high > low:
            raise ParameterError(f"Hysteresis: uHigh = {high:g} must be above uLow = {low:g}")

    def equations(self):
        held = pre(self.on)
        return super().equations() + [
            self.on == ca.logic_or(ca.logic_and(ca.logic_not(held),
                                                self.event(self.u > self.uHigh)),
                                   ca.logic_and(held, self.event(self.u >= self.uLow))),
            self.y == self.on,
        ]


class OnOffController(PartialBooleanSource):
    """On-off controller (MSL Blocks.Logical.OnOffController): ``y`` becomes true when
    ``u < reference - bandwidth/2`` and false when ``u > reference + bandwidth/2``
    (``y = pre(y) and u < reference + bandwidth/2 or u < reference - bandwidth/2``).

    Parameters
    ----------
    bandwidth : float
        Bandwidth around reference signal.
    pre_y_start : bool, keyword-only
        Value of pre(y) at initial time (default False).

    Inputs ``reference`` and ``u`` (Real); variable ``on``: the held output (``y = on``).
    """

    unit_generic = True
    bandwidth = Parameter(0.1, description="Bandwidth around reference signal")
    on = Discrete(0.0, description="Held output (= y)")

    def __init__(self, *, pre_y_start=False, **kwargs):
        super().__init__(**kwargs)
        self.reference = RealInput("Connector of Real input signal used as reference signal")
        self.u = RealInput("Connector of Real input signal used as measurement signal")
        self._apply_arguments({"on": 1.0 if pre_y_start else 0.0})

    def equations(self):
        half = self.bandwidth / 2
        return super().equations() + [
            self.on == ca.logic_or(
                ca.logic_and(pre(self.on), self.event(self.u < self.reference + half)),
                self.event(self.u < self.reference - half)),
            self.y == self.on,
        ]
