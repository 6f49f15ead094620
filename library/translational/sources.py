"""Translational sources (MSL Translational.Sources): driving forces and prescribed motion.

Sign convention (see :mod:`library.translational.interfaces`): a force source's ``f`` is
the force that accelerates the flange in positive direction, ``flange.f = -f``. Sources
with ``use_support=True`` get a ``support`` flange that takes the reaction; otherwise they
act against the ground (support position 0).
"""

import math

import casadi as ca

from acausal import Parameter, RealInput, StateSelect, Variable, der, input_derivative, time

from .._sources import (
    FILTER_AF,
    FILTER_BF,
    PartialEddyCurrentBrake,
    check_regularization,
    regularized_sign,
)
from .interfaces import PartialElementaryOneFlangeAndSupport2, PartialForce, PartialTwoFlanges

__all__ = [
    "Position", "Speed", "Accelerate", "Move", "Force", "Force2", "ConstantForce", "ForceStep",
    "LinearSpeedDependentForce", "QuadraticSpeedDependentForce", "InverseSpeedDependentForce",
    "ConstantSpeed", "SignForce", "EddyCurrentForce",
]

class _PartialOneFlangeAndSupportPosition(PartialElementaryOneFlangeAndSupport2):
    """One flange, optional support, and ``s = flange.s - support.s`` (as MSL's partial)."""

    s = Variable(unit="m",
                 description="Distance between flange and support (= flange.s - support.s)")

    def equations(self):
        return super().equations() + [self.s == self.flange.s - self.s_support]


class Position(_PartialOneFlangeAndSupportPosition):
    """Forced movement of a flange according to a reference position ``s_ref`` [m].

    Parameters
    ----------
    f_crit : float
        If exact=False, critical frequency of the input filter [Hz].
    exact : bool, keyword-only
        True: ``s = s_ref`` exactly (the reference must be twice differentiable, which the
        index reduction differentiates). False (default): ``s_ref`` passes MSL's critically
        damped 2nd-order filter ``s = s_ref/(1 + (af/w)p + (bf/w^2)p^2)``, ``w = 2*pi*f_crit``,
        ``af = 1.3617``, ``bf = 0.6180``; it starts at ``s = s_ref`` with ``v = 0``.
    use_support : bool, keyword-only
        Enable the support flange.

    Variables: ``s`` [m] flange position relative to support, ``v`` [m/s] and ``a`` [m/s2]
    (filter states if exact=False, else 0).
    """

    f_crit = Parameter(50.0, unit="Hz",
                       description="If exact=false, critical frequency of filter to filter input "
                                   "signal")
    s = Variable(unit="m", state_select=StateSelect.prefer,
                 description="Distance between flange and support (= flange.s - support.s)")
    # MSL leaves v's start unfixed and lets the tool choose; fixing it starts the filter at
    # rest, which is what the tool's choice amounts to.
    v = Variable(0.0, unit="m/s", fixed=True, state_select=StateSelect.prefer,
                 description="If exact=false, absolute velocity of flange else dummy")
    a = Variable(0.0, unit="m/s2",
                 description="If exact=false, absolute acceleration of flange else dummy")

    def __init__(self, *, exact=False, use_support=False, **kwargs):
        super().__init__(use_support=use_support, **kwargs)
        self.exact = bool(exact)
        self.s_ref = RealInput("Reference position of flange as input signal", unit="m")

    def equations(self):
        eqs = super().equations()
        if self.exact:
            return eqs + [self.s == self.s_ref, self.v == 0, self.a == 0]
        w_crit = 2 * math.pi * self.f_crit
        return eqs + [
            self.v == der(self.s),
            self.a == der(self.v),
            self.a == ((self.s_ref - self.s) * w_crit - FILTER_AF * self.v) * (w_crit / FILTER_BF),
        ]

    def initial_equations(self):
        if self.exact:
            return super().initial_equations()
        return super().initial_equations() + [self.s == self.s_ref]


class Speed(_PartialOneFlangeAndSupportPosition):
    """Forced movement of a flange according to a reference speed ``v_ref`` [m/s].

    Parameters
    ----------
    f_crit : float
        If exact=False, critical frequency of the 1st-order input filter [Hz].
    exact : bool, keyword-only
        True: ``v = v_ref``; False (default): ``a = (v_ref - v)*2*pi*f_crit`` starting at
        ``v = v_ref``.
    use_support : bool, keyword-only
        Enable the support flange.

    Variables: ``s`` [m] (start 0, fixed), ``v`` [m/s], ``a`` [m/s2] (0 if exact).
    """

    f_crit = Parameter(50.0, unit="Hz",
                       description="If exact=false, critical frequency of filter to filter input "
                                   "signal")
    s = Variable(0.0, unit="m", fixed=True, state_select=StateSelect.prefer,
                 description="Distance between flange and support (= flange.s - support.s)")
    v = Variable(unit="m/s", state_select=StateSelect.prefer,
                 description="Absolute velocity of flange")
    a = Variable(unit="m/s2",
                 description="If exact=false, absolute acceleration of flange else dummy")

    def __init__(self, *, exact=False, use_support=False, **kwargs):
        super().__init__(use_support=use_support, **kwargs)
        self.exact = bool(exact)
        self.v_ref = RealInput("Reference speed of flange as input signal", unit="m/s")

    def equations(self):
        eqs = super().equations() + [self.v == der(self.s)]
        if self.exact:
            return eqs + [self.v == self.v_ref, self.a == 0]
        return eqs + [
            self.a == der(self.v),
            self.a == (self.v_ref - self.v) * (2 * math.pi * self.f_crit),
        ]

    def initial_equations(self):
        if self.exact:
            return super().initial_equations()
        return super().initial_equations() + [self.v == self.v_ref]


class Accelerate(_PartialOneFlangeAndSupportPosition):
    """Forced movement of a flange according to an acceleration signal ``a_ref`` [m/s2].

    Parameters
    ----------
    use_support : bool, keyword-only
        Enable the support flange.

    Variables: ``s`` [m] and ``v`` [m/s] (both start 0, fixed), ``a`` [m/s2].
    """

    s = Variable(0.0, unit="m", fixed=True, state_select=StateSelect.prefer,
                 description="Distance between flange and support (= flange.s - support.s)")
    v = Variable(0.0, unit="m/s", fixed=True, state_select=StateSelect.prefer,
                 description="Absolute velocity of flange")
    a = Variable(unit="m/s2", description="Absolute acceleration of flange")

    def __init__(self, *, use_support=False, **kwargs):
        super().__init__(use_support=use_support, **kwargs)
        self.a_ref = RealInput("Absolute acceleration of flange as input signal", unit="m/s2")

    def equations(self):
        return super().equations() + [
            self.v == der(self.s),
            self.a == der(self.v),
            self.a == self.a_ref,
        ]


class Move(_PartialOneFlangeAndSupportPosition):
    """Forced movement of a flange according to a position, velocity and acceleration signal
    (MSL Translational.Sources.Move): ``s = u1`` [m], and wherever index reduction
    differentiates it, ``der(s) = u2`` [m/s] and ``der(der(s)) = u3`` [m/s2] (MSL's
    ``u[1]``, ``u[2]``, ``u[3]``).

    Parameters
    ----------
    use_support : bool, keyword-only
        Enable the support flange, which takes the reaction force.

    Notes
    -----
    MSL writes ``s = position(u, time)`` with a function whose derivative annotations
    return ``u[2]`` and ``u[3]``. Here ``u2`` and ``u3`` are declared the derivatives of
    ``u1`` and ``u2`` (:func:`acausal.input_derivative`): used as such when the inputs are
    inputs of the top-level model (an FMU's, or ``simulate(inputs=...)``), so that even
    inconsistent inputs (a position with zero velocity and acceleration, to compute only
    the position-dependent terms) act as in MSL. When blocks inside the model drive them,
    index reduction differentiates the block driving ``u1`` instead; the result is MSL's
    for consistent signals (which MSL asks the user to provide).
    """

    def __init__(self, *, use_support=False, **kwargs):
        super().__init__(use_support=use_support, **kwargs)
        self.u1 = RealInput("Position of flange as input signal", unit="m")
        self.u2 = RealInput("Velocity of flange as input signal", unit="m/s")
        self.u3 = RealInput("Acceleration of flange as input signal", unit="m/s2")
        input_derivative(self.u1, self.u2)
        input_derivative(self.u2, self.u3)

    def equations(self):
        return super().equations() + [self.s == self.u1]


class Force(_PartialOneFlangeAndSupportPosition):
    """External force ``f`` [N] (a RealInput) acting on the flange: ``flange.f = -f``.

    Parameters
    ----------
    use_support : bool, keyword-only
        Enable the support flange, which takes the reaction force.
    """

    def __init__(self, *, use_support=False, **kwargs):
        super().__init__(use_support=use_support, **kwargs)
        self.f = RealInput("Driving force as input signal", unit="N")

    def equations(self):
        return super().equations() + [self.flange.f == -self.f]


class Force2(PartialTwoFlanges):
    """Input force ``f`` [N] pushing the two flanges apart (``flange_a.f = f``,
    ``flange_b.f = -f``)."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.f = RealInput("Driving force as input signal", unit="N")

    def equations(self):
        return super().equations() + [self.flange_a.f == self.f, self.flange_b.f == -self.f]


class ConstantForce(PartialForce):
    """Constant force, not dependent on speed.

    Parameters
    ----------
    f_constant : float
        Nominal force [N] (if negative, force is acting as load in positive direction of
        motion).
    use_support : bool, keyword-only
        Enable the support flange.
    """

    f_constant = Parameter(1.0, unit="N",
                           description="Nominal force (if negative, force is acting as load in "
                                       "positive direction of motion)")

    def equations(self):
        return super().equations() + [self.f == -self.f_constant]


class ForceStep(PartialForce):
    """Force step: ``offset_force`` before ``start_time``, ``offset_force + step_force`` after.

    Parameters
    ----------
    step_force : float
        Height of force step [N] (if negative, force is acting as load).
    offset_force : float
        Offset of force [N].
    start_time : float
        Force = offset for time < start_time [s].
    use_support : bool, keyword-only
        Enable the support flange.
    """

    step_force = Parameter(1.0, unit="N",
                           description="Height of force step (if negative, force is acting as "
                                       "load)")
    offset_force = Parameter(0.0, unit="N", description="Offset of force")
    start_time = Parameter(0.0, unit="s", description="Force = offset for time < start_time")

    def equations(self):
        return super().equations() + [
            self.f == -self.offset_force - ca.if_else(time < self.start_time, 0, self.step_force)]

    def time_events(self):
        return (self.start_time,)


class _SpeedDependentForce(PartialForce):
    """Force depending on the flange speed ``v = der(s)`` [m/s]."""

    f_nominal = Parameter(1.0, unit="N",
                          description="Nominal force (if negative, force is acting as load in "
                                      "positive direction of motion)")
    v_nominal = Parameter(1.0, unit="m/s", min=2.220446049250313e-16, description="Nominal speed")
    v = Variable(unit="m/s", description="Velocity of flange with respect to support (= der(s))")

    def __init__(self, *, force_direction=True, use_support=False, **kwargs):
        super().__init__(use_support=use_support, **kwargs)
        self.force_direction = bool(force_direction)

    def equations(self):
        return super().equations() + [self.v == der(self.s)]


class LinearSpeedDependentForce(_SpeedDependentForce):
    """Force linear in speed: accelerating force ``f_nominal*|v/v_nominal|`` (or
    ``f_nominal*v/v_nominal``); as in MSL, the variable ``f = flange.f`` is its negative.

    Parameters
    ----------
    f_nominal : float
        Nominal force [N] (if negative, force is acting as load in positive direction of
        motion).
    v_nominal : float
        Nominal speed [m/s], > 0.
    force_direction : bool, keyword-only
        True (default): same direction of force in both directions of motion.
    use_support : bool, keyword-only
        Enable the support flange.
    """

    def equations(self):
        ratio = self.v / self.v_nominal
        law = ca.fabs(ratio) if self.force_direction else ratio
        return super().equations() + [self.f == -self.f_nominal * law]


class QuadraticSpeedDependentForce(_SpeedDependentForce):
    """Force quadratic in speed: accelerating force ``f_nominal*(v/v_nominal)^2``, or with
    ``force_direction=False`` ``f_nominal*sign(v)*(v/v_nominal)^2`` (square-law drag when
    ``f_nominal < 0``); as in MSL, the variable ``f = flange.f`` is its negative.

    Parameters
    ----------
    f_nominal : float
        Nominal force [N] (if negative, force is acting as load in positive direction of
        motion).
    v_nominal : float
        Nominal speed [m/s], > 0.
    force_direction : bool, keyword-only
        True (default): same direction of force in both directions of motion.
    use_support : bool, keyword-only
        Enable the support flange.
    """

    def equations(self):
        ratio = self.v / self.v_nominal
        # ratio*|ratio| is MSL's smooth(1, if v >= 0 then ratio^2 else -ratio^2) without a branch.
        law = ratio ** 2 if self.force_direction else ratio * ca.fabs(ratio)
        return super().equations() + [self.f == -self.f_nominal * law]


class ConstantSpeed(PartialForce):
    """Constant speed ``v_fixed`` [m/s] of the flange, whatever force it takes.

    Parameters
    ----------
    v_fixed : float
        Fixed speed [m/s] (if negative, force is acting as load).
    use_support : bool, keyword-only
        Enable the support flange.

    ``s`` is a state: give an initial position (here or on a connected element).
    """

    v_fixed = Parameter(1.0, unit="m/s",
                        description="Fixed speed (if negative, force is acting as load)")
    v = Variable(unit="m/s", description="Velocity of flange with respect to support (= der(s))")

    def equations(self):
        return super().equations() + [self.v == der(self.s), self.v == self.v_fixed]


class SignForce(PartialForce):
    """Constant force changing sign with speed: accelerating force ``f_nominal*sign(v)``,
    regularised; as in MSL, the variable ``f = flange.f`` is its negative.

    Parameters
    ----------
    f_nominal : float
        Nominal force [N] (if negative, force is acting as load).
    v0 : float
        Regularization below v0 [m/s], > 0.
    reg : {"Exp", "Sine", "Linear", "CoSine"}, keyword-only
        Type of regularization (MSL ``Modelica.Blocks.Types.Regularization``); ``"Exp"``
        (default) is ``2/(1 + exp(-v/(0.01*v0))) - 1``.
    use_support : bool, keyword-only
        Enable the support flange.
    """

    f_nominal = Parameter(1.0, unit="N",
                          description="Nominal force (if negative, force is acting as load)")
    v0 = Parameter(0.1, unit="m/s", min=2.220446049250313e-16,
                   description="Regularization below v0")
    v = Variable(unit="m/s", description="Velocity of flange with respect to support (= der(s))")

    def __init__(self, *, reg="Exp", use_support=False, **kwargs):
        super().__init__(use_support=use_support, **kwargs)
        self.reg = check_regularization(self, reg)

    def equations(self):
        return super().equations() + [
            self.v == der(self.s),
            self.f == -self.f_nominal * regularized_sign(self.v, self.v0, self.reg),
        ]


class InverseSpeedDependentForce(_SpeedDependentForce):
    """Force reciprocal to speed (constant power ``f_nominal*v_nominal``): ``f =
    -f_nominal*v_nominal/|v|``, or with ``force_direction=False`` ``-f_nominal*v_nominal/v``;
    below ``v0`` regularized as MSL, ``-f_nominal*v_nominal/v0`` (``-f_nominal*v/v0``; that
    switch at ``|v| = v0`` is a jump, and an event).

    Parameters
    ----------
    f_nominal : float
        Nominal force [N] (if negative, force is acting as load in positive direction).
    v_nominal : float
        Nominal speed [m/s], > 0.
    v0 : float
        Regularization below v0 [m/s], > 0.
    force_direction : bool, keyword-only
        True (default): same direction of force in both directions of motion.
    use_support : bool, keyword-only
        Enable the support flange.
    """

    v0 = Parameter(0.1, unit="m/s", min=2.220446049250313e-16,
                   description="Regularization below v0")

    def equations(self):
        speed, v0 = self.v, self.v0
        # Below v0 MSL's law is regularized; the other branch is kept finite there (the
        # initial Newton iteration starts at speed 0).
        if self.force_direction:   # continuous, with a kink at v0
            law = self.v_nominal / ca.fmax(ca.fabs(speed), v0)
        else:               # jumps at +-v0 (unless v_nominal = v0): an event
            slow = self.event(ca.fabs(speed) < v0)
            law = ca.if_else(slow, speed / v0,
                             self.v_nominal / ca.if_else(ca.fabs(speed) < v0, v0, speed))
        return super().equations() + [self.f == -self.f_nominal * law]


class EddyCurrentForce(PartialEddyCurrentBrake, PartialForce):
    """Eddy current brake (MSL Translational.Sources.EddyCurrentForce):
    ``f = 2 f_nominal e^2 v_n/(1 + v_n^2)`` with ``v_n = v/(v_nominal (1 + alpha (TheatPort -
    TRef)))``, ``alpha = alpha20/(1 + alpha20 (TRef - 293.15 K))``: braking, the largest
    force ``f_nominal`` at the nominal speed; its resistance, and so its nominal speed,
    grows with the temperature ``TheatPort`` of the heat port (``T`` without it).

    Parameters
    ----------
    f_nominal : float
        Maximum force [N] (always braking).
    v_nominal : float
        Nominal speed (leads to maximum force) at reference temperature [m/s], > 0.
    TRef : float
        Reference temperature [K].
    alpha20 : float
        Temperature coefficient of material at 20 degC [1/K] (copper: 3.92e-3).
    T : float
        Fixed device temperature if ``use_heat_port`` is False [K].
    constantExcitation : float
        Excitation ``e`` (1 reaches the maximum force), unless given by the input.
    use_excitation_input : bool, keyword-only
        Excitation from the input ``excitation`` instead.
    use_support : bool, keyword-only
        Enable the support flange.
    use_heat_port : bool, keyword-only
        Enable the connector ``heatPort``: ``lossPower`` leaves through it as heat
        (``heatPort.Q_flow = -lossPower``) and ``TheatPort = heatPort.T`` (MSL
        ``useHeatPort``).

    Variables: ``v`` [m/s], ``v_normalized``, ``lossPower`` [W] = ``f*v``, ``TheatPort``
    [K].
    """

    f_nominal = Parameter(1.0, unit="N", description="Maximum force (always braking)")
    v_nominal = Parameter(1.0, unit="m/s", min=2.220446049250313e-16,
                          description="Nominal speed (leads to maximum force) at reference "
                                      "temperature")
    v = Variable(unit="m/s", description="Velocity of flange with respect to support (= der(s))")
    v_normalized = Variable(description="Relative speed v/v_nominal")

    def __init__(self, *, use_excitation_input=False, use_support=False, **kwargs):
        super().__init__(use_support=use_support, **kwargs)
        self._add_excitation(use_excitation_input)

    def equations(self):
        normalized, law = self._braking(self.v, self.v_nominal, self.f_nominal,
                                        self.v_normalized)
        return super().equations() + [
            self.v == der(self.s), normalized, self.f == law,
            self.lossPower == self.f * self.v,
        ]
