"""What the sources of both mechanical domains share.

MSL writes these once per domain (``Translational.Sources`` and ``Rotational.Sources``),
differing only in names; the domain modules take them from here, as the friction elements
take their mode machine from :mod:`library._friction`:

- the coefficients of the critically damped 2nd-order input filter of ``Position``;
- the regularised sign of ``SignForce``/``SignTorque`` and of the rolling resistance
  (``Modelica.Blocks.Types.Regularization``);
- the parameters, the optional heat port and the law of the eddy current brakes
  (``EddyCurrentForce``, ``EddyCurrentTorque``).
"""

import math

import casadi as ca

from acausal import Parameter, RealInput
from acausal.errors import ModelError

from .thermal.interfaces import T_DEFAULT, PartialElementaryConditionalHeatPort

__all__ = ["FILTER_AF", "FILTER_BF", "REGULARIZATIONS", "regularized_sign",
           "check_regularization", "PartialEddyCurrentBrake"]

#: Coefficients of MSL's critically damped 2nd-order input filter of Position sources.
FILTER_AF = 1.3617
FILTER_BF = 0.6180

#: The regularizations of ``Modelica.Blocks.Types.Regularization``.
REGULARIZATIONS = ("Exp", "Sine", "Linear", "CoSine")


def regularized_sign(x, x0, reg):
    """MSL's regularised sign(x) below |x| < x0 (Modelica.Blocks.Types.Regularization)."""
    if reg == "Exp":
        # MSL's 2/(1 + exp(-x/(0.01*x0))) - 1, written as the identical tanh: the exp
        # overflows for x < -7*x0 and makes the Jacobian NaN on a trial step.
        return ca.tanh(x / (0.02 * x0))
    if reg == "Sine":
        return ca.if_else(ca.fabs(x) >= x0, ca.sign(x), ca.sin(math.pi / 2 * x / x0))
    if reg == "Linear":
        return ca.if_else(ca.fabs(x) >= x0, ca.sign(x), x / x0)
    return ca.if_else(ca.fabs(x) >= x0, ca.sign(x),
                      ca.sign(x) * (1 - ca.cos(math.pi / 2 * x / x0)))


def check_regularization(component, reg):
    """``reg`` if it is one of :data:`REGULARIZATIONS`, else ModelError naming the
    component's class."""
    if reg not in REGULARIZATIONS:
        raise ModelError(f"{type(component).__name__}: reg={reg!r} is not one of "
                         f"{', '.join(REGULARIZATIONS)}")
    return reg


class PartialEddyCurrentBrake(PartialElementaryConditionalHeatPort):
    """What MSL's eddy current brakes share: the optional heat port whose temperature
    ``TheatPort`` shifts the nominal speed, the excitation, and their law."""

    TRef = Parameter(T_DEFAULT, unit="K", min=0.0, description="Reference temperature")
    alpha20 = Parameter(0.0, unit="1/K", description="Temperature coefficient of material")
    constantExcitation = Parameter(1.0, description="Excitation=1 to reach maximum force or "
                                                    "torque")

    def _add_excitation(self, use_excitation_input):
        self.use_excitation_input = bool(use_excitation_input)
        if self.use_excitation_input:
            self.excitation = RealInput("Excitation")

    def _braking(self, speed, speed_nominal, maximum, normalized):
        """``(equation of the normalized speed, the braking law's value)``."""
        e = self.excitation if self.use_excitation_input else self.constantExcitation
        # MSL's linearTemperatureDependency(1, TRef, alpha20, TheatPort): alpha20 is given
        # at 20 degC and converted to TRef (convertAlpha).
        alpha = self.alpha20 / (1 + self.alpha20 * (self.TRef - T_DEFAULT))
        scale = speed_nominal * (1 + alpha * (self.TheatPort - self.TRef))
        return (normalized == speed / scale,
                2 * maximum * e**2 * normalized / (1 + normalized * normalized))
