"""Logical blocks (MSL Modelica.Blocks.Logical): Boolean functions of Boolean inputs,
comparisons of Real inputs with a Boolean output, and switches selecting one of two inputs
by a Boolean one.

A Boolean is carried as 0 (false) or 1 (true). Comparisons are event-generating relations
(:meth:`~acausal.Component.event`), as relations in Modelica equations are: their output
switches at the crossing, which the simulator locates, and is held between events.
"""

import casadi as ca

from acausal import BooleanInput, RealInput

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
    "Switch", "LogicalSwitch",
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
