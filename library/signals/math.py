"""Mathematical functions of signals (MSL Modelica.Blocks.Math, and Blocks.Nonlinear's
Limiter): ``y`` from the inputs ``u`` or ``u1``, ``u2``; :class:`BooleanToReal` and
:class:`RealToBoolean` convert between the Boolean and the Real signals.
"""

import casadi as ca

from acausal import BooleanInput, Parameter, RealInput

from .interfaces import SI2SO, SISO, SO, PartialBooleanSource

__all__ = [
    "Gain", "Add", "Feedback", "Product", "Division", "Abs", "Limiter", "Sin", "Atan",
    "BooleanToReal", "RealToBoolean",
]


class Gain(SISO):
    """Output the product of a gain and the input, ``y = k*u``.

    Parameters
    ----------
    k : float
        Gain value multiplied with input signal.
    """

    k = Parameter(1.0, description="Gain value multiplied with input signal")

    def equations(self):
        return super().equations() + [self.y == self.k * self.u]


class Add(SI2SO):
    """Weighted sum of two inputs, ``y = k1*u1 + k2*u2``.

    Parameters
    ----------
    k1, k2 : float
        Gains of input signals 1 and 2.
    """

    k1 = Parameter(1.0, description="Gain of input signal 1")
    k2 = Parameter(1.0, description="Gain of input signal 2")

    def equations(self):
        return super().equations() + [self.y == self.k1 * self.u1 + self.k2 * self.u2]


class Feedback(SI2SO):
    """Difference between commanded input ``u1`` and feedback input ``u2``: ``y = u1 - u2``."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.u1.description = "Commanded input"
        self.u2.description = "Feedback input"

    def equations(self):
        return super().equations() + [self.y == self.u1 - self.u2]


class Product(SI2SO):
    """Product of the two inputs, ``y = u1*u2``."""

    def equations(self):
        return super().equations() + [self.y == self.u1 * self.u2]


class Division(SI2SO):
    """Quotient of the two inputs, ``y = u1/u2`` (a zero ``u2`` gives a non-finite output,
    reported by the simulation)."""

    def equations(self):
        return super().equations() + [self.y == self.u1 / self.u2]


class Abs(SISO):
    """Absolute value of the input, ``y = |u|`` (MSL Blocks.Math.Abs with
    ``generateEvent = false``)."""

    def equations(self):
        return super().equations() + [self.y == ca.fabs(self.u)]


class Limiter(SISO):
    """Limit the range of the signal: ``y = min(max(u, uMin), uMax)`` (MSL
    Blocks.Nonlinear.Limiter, which limits without events).

    Parameters
    ----------
    uMax : float
        Upper limits of input signals.
    uMin : float
        Lower limits of input signals, <= uMax (MSL's default: -uMax).
    """

    uMax = Parameter(1.0, description="Upper limits of input signals")
    uMin = Parameter(None, description="Lower limits of input signals")

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self._limits("uMin", "uMax")

    def equations(self):
        return super().equations() + [
            self.y == ca.fmin(ca.fmax(self.u, self.uMin), self.uMax)]


class Sin(SISO):
    """Output the sine of the input, ``y = sin(u)`` (MSL Blocks.Math.Sin)."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.u.unit = "rad"

    def equations(self):
        return super().equations() + [self.y == ca.sin(self.u)]


class Atan(SISO):
    """Output the inverse tangent of the input, ``y = atan(u)`` [rad] (MSL Blocks.Math.Atan)."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.y.unit = "rad"

    def equations(self):
        return super().equations() + [self.y == ca.atan(self.u)]


class BooleanToReal(SO):
    """Convert a Boolean to a Real signal: ``y = real_true`` if ``u`` else ``real_false``
    (MSL Blocks.Math.BooleanToReal).

    Parameters
    ----------
    real_true : float
        Output signal for true Boolean input.
    real_false : float
        Output signal for false Boolean input.
    """

    real_true = Parameter(1.0, description="Output signal for true Boolean input")
    real_false = Parameter(0.0, description="Output signal for false Boolean input")

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.u = BooleanInput("Connector of Boolean input signal")

    def equations(self):
        return super().equations() + [
            self.y == ca.if_else(self.u, self.real_true, self.real_false)]


class RealToBoolean(PartialBooleanSource):
    """Convert a Real to a Boolean signal: ``y = u >= threshold`` (MSL
    Blocks.Math.RealToBoolean), an event-generating relation.

    Parameters
    ----------
    threshold : float
        Output signal y is true, if input u >= threshold.
    """

    unit_generic = True
    threshold = Parameter(0.5, description="Output signal y is true, if input u >= threshold")

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.u = RealInput("Connector of Real input signal")

    def equations(self):
        return super().equations() + [self.y == self.event(self.u >= self.threshold)]
