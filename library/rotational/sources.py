"""Rotational sources (MSL Rotational.Sources): driving torques and prescribed motion.

Sign convention (see :mod:`library.rotational.interfaces`): a torque source's ``tau`` is
the torque that accelerates the flange in positive direction, ``flange.tau = -tau``. Sources
with ``use_support=True`` get a ``support`` flange that takes the reaction; otherwise they
act against the ground (support angle 0).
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
from .interfaces import PartialElementaryOneFlangeAndSupport2, PartialTorque, PartialTwoFlanges

__all__ = [
    "Position", "Speed", "Accelerate", "Move", "Torque", "Torque2", "ConstantTorque", "TorqueStep",
    "LinearSpeedDependentTorque", "QuadraticSpeedDependentTorque", "InverseSpeedDependentTorque",
    "ConstantSpeed", "SignTorque", "EddyCurrentTorque",
]


class _PartialOneFlangeAndSupportAngle(PartialElementaryOneFlangeAndSupport2):
    """One flange, optional support, and ``phi = flange.phi - support.phi``."""

    phi = Variable(unit="rad", description="Rotation angle of flange with respect to support")

    def equations(self):
        return super().equations() + [self.phi == self.flange.phi - self.phi_support]


class Position(_PartialOneFlangeAndSupportAngle):
    """Forced movement of a flange according to a reference angle ``phi_ref`` [rad].

    Parameters
    ----------
    f_crit : float
        If exact=False, critical frequency of the input filter [Hz].
    exact : bool, keyword-only
        True: ``phi = phi_ref`` exactly (the reference must be twice differentiable).
        False (default): ``phi_ref`` passes MSL's critically damped 2nd-order filter
        (``af = 1.3617``, ``bf = 0.6180``, ``w_crit = 2*pi*f_crit``), starting at
        ``phi = phi_ref`` with ``w = 0``.
    use_support : bool, keyword-only
        Enable the support flange.

    Variables: ``phi`` [rad] relative to support, ``w`` [rad/s], ``a`` [rad/s2] (filter
    states if exact=False, else 0).
    """

    f_crit = Parameter(50.0, unit="Hz",
                       description="If exact=false, critical frequency of filter to filter input "
                                   "signal")
    phi = Variable(unit="rad", state_select=StateSelect.prefer,
                   description="Rotation angle of flange with respect to support")
    # MSL leaves w's start unfixed for the tool to choose; fixing it starts the filter at rest.
    w = Variable(0.0, unit="rad/s", fixed=True, state_select=StateSelect.prefer,
                 description="If exact=false, Angular velocity of flange with respect to "
                             "support else dummy")
    a = Variable(0.0, unit="rad/s2",
                 description="If exact=false, Angular acceleration of flange with respect to "
                             "support else dummy")

    def __init__(self, *, exact=False, use_support=False, **kwargs):
        super().__init__(use_support=use_support, **kwargs)
        self.exact = bool(exact)
        self.phi_ref = RealInput("Reference angle of flange with respect to support as input "
                                 "signal", unit="rad")

    def equations(self):
        eqs = super().equations()
        if self.exact:
            return eqs + [self.phi == self.phi_ref, self.w == 0, self.a == 0]
        w_crit = 2 * math.pi * self.f_crit
        return eqs + [
            self.w == der(self.phi),
            self.a == der(self.w),
            self.a == ((self.phi_ref - self.phi) * w_crit - FILTER_AF * self.w)
            * (w_crit / FILTER_BF),
        ]

    def initial_equations(self):
        if self.exact:
            return super().initial_equations()
        return super().initial_equations() + [self.phi == self.phi_ref]


class Speed(_PartialOneFlangeAndSupportAngle):
    """Forced movement of a flange according to a reference angular velocity ``w_ref`` [rad/s].

    Parameters
    ----------
    f_crit : float
        If exact=False, critical frequency of the 1st-order input filter [Hz].
    exact : bool, keyword-only
        True: ``w = w_ref``; False (default): ``a = (w_ref - w)*2*pi*f_crit`` starting at
        ``w = w_ref``.
    use_support : bool, keyword-only
        Enable the support flange.

    Variables: ``phi`` [rad] (start 0, fixed), ``w`` [rad/s], ``a`` [rad/s2] (0 if exact).
    """

    f_crit = Parameter(50.0, unit="Hz",
                       description="If exact=false, critical frequency of filter to filter input "
                                   "signal")
    phi = Variable(0.0, unit="rad", fixed=True, state_select=StateSelect.prefer,
                   description="Rotation angle of flange with respect to support")
    w = Variable(unit="rad/s", state_select=StateSelect.prefer,
                 description="Angular velocity of flange with respect to support")
    a = Variable(unit="rad/s2",
                 description="If exact=false, angular acceleration of flange with respect to "
                             "support else dummy")

    def __init__(self, *, exact=False, use_support=False, **kwargs):
        super().__init__(use_support=use_support, **kwargs)
        self.exact = bool(exact)
        self.w_ref = RealInput("Reference angular velocity of flange with respect to support as "
                               "input signal", unit="rad/s")

    def equations(self):
        eqs = super().equations() + [self.w == der(self.phi)]
        if self.exact:
            return eqs + [self.w == self.w_ref, self.a == 0]
        return eqs + [
            self.a == der(self.w),
            self.a == (self.w_ref - self.w) * (2 * math.pi * self.f_crit),
        ]

    def initial_equations(self):
        if self.exact:
            return super().initial_equations()
        return super().initial_equations() + [self.w == self.w_ref]


class Accelerate(_PartialOneFlangeAndSupportAngle):
    """Forced movement of a flange according to an angular acceleration ``a_ref`` [rad/s2].

    Parameters
    ----------
    use_support : bool, keyword-only
        Enable the support flange.

    Variables: ``phi`` [rad] and ``w`` [rad/s] (both start 0, fixed), ``a`` [rad/s2].
    """

    phi = Variable(0.0, unit="rad", fixed=True, state_select=StateSelect.prefer,
                   description="Rotation angle of flange with respect to support")
    w = Variable(0.0, unit="rad/s", fixed=True, state_select=StateSelect.prefer,
                 description="Angular velocity of flange with respect to support")
    a = Variable(unit="rad/s2",
                 description="Angular acceleration of flange with respect to support")

    def __init__(self, *, use_support=False, **kwargs):
        super().__init__(use_support=use_support, **kwargs)
        self.a_ref = RealInput("Absolute angular acceleration of flange with respect to support "
                               "as input signal", unit="rad/s2")

    def equations(self):
        return super().equations() + [
            self.w == der(self.phi),
            self.a == der(self.w),
            self.a == self.a_ref,
        ]


class Move(_PartialOneFlangeAndSupportAngle):
    """Forced movement of a flange according to an angle, speed and angular acceleration
    signal (MSL Rotational.Sources.Move): ``phi = u1`` [rad], and wherever index reduction
    differentiates it, ``der(phi) = u2`` [rad/s] and ``der(der(phi)) = u3`` [rad/s2] (MSL's
    ``u[1]``, ``u[2]``, ``u[3]``).

    Parameters
    ----------
    use_support : bool, keyword-only
        Enable the support flange, which takes the reaction torque.

    Notes
    -----
    As :class:`library.translational.Move`: ``u2``, ``u3`` are the declared derivatives of
    ``u1``, ``u2`` (:func:`acausal.input_derivative`), used as such when they are inputs of
    the top-level model; blocks inside the model that drive ``u1`` are differentiated
    instead (MSL's result for consistent signals).
    """

    def __init__(self, *, use_support=False, **kwargs):
        super().__init__(use_support=use_support, **kwargs)
        self.u1 = RealInput("Angle of flange as input signal", unit="rad")
        self.u2 = RealInput("Speed of flange as input signal", unit="rad/s")
        self.u3 = RealInput("Angular acceleration of flange as input signal", unit="rad/s2")
        input_derivative(self.u1, self.u2)
        input_derivative(self.u2, self.u3)

    def equations(self):
        return super().equations() + [self.phi == self.u1]


class Torque(PartialElementaryOneFlangeAndSupport2):
    """External torque ``tau`` [N.m] (a RealInput) accelerating the flange: ``flange.tau = -tau``.

    Parameters
    ----------
    use_support : bool, keyword-only
        Enable the support flange, which takes the reaction torque.
    """

    def __init__(self, *, use_support=False, **kwargs):
        super().__init__(use_support=use_support, **kwargs)
        self.tau = RealInput("Accelerating torque acting at flange (= -flange.tau)", unit="N.m")

    def equations(self):
        return super().equations() + [self.flange.tau == -self.tau]


class Torque2(PartialTwoFlanges):
    """Input torque ``tau`` [N.m] acting on two flanges (``flange_a.tau = tau``,
    ``flange_b.tau = -tau``)."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.tau = RealInput("Torque driving the two flanges (a positive value accelerates the "
                             "flange)", unit="N.m")

    def equations(self):
        return super().equations() + [
            self.flange_a.tau == self.tau, self.flange_b.tau == -self.tau]


class ConstantTorque(PartialTorque):
    """Constant torque, not dependent on speed.

    Parameters
    ----------
    tau_constant : float
        Constant torque [N.m] (if negative, torque is acting as load in positive direction
        of rotation).
    use_support : bool, keyword-only
        Enable the support flange.

    ``w = der(phi)`` [rad/s] is the flange speed relative to the support.
    """

    tau_constant = Parameter(1.0, unit="N.m",
                             description="Constant torque (if negative, torque is acting as load "
                                         "in positive direction of rotation)")
    w = Variable(unit="rad/s",
                 description="Angular velocity of flange with respect to support (= der(phi))")

    def equations(self):
        return super().equations() + [self.w == der(self.phi), self.tau == self.tau_constant]


class TorqueStep(PartialTorque):
    """Torque step: ``offset_torque`` before ``start_time``, ``offset_torque + step_torque`` after.

    Parameters
    ----------
    step_torque : float
        Height of torque step [N.m] (if negative, torque is acting as load).
    offset_torque : float
        Offset of torque [N.m].
    start_time : float
        Torque = offset for time < start_time [s].
    use_support : bool, keyword-only
        Enable the support flange.
    """

    step_torque = Parameter(1.0, unit="N.m",
                            description="Height of torque step (if negative, torque is acting as "
                                        "load)")
    offset_torque = Parameter(0.0, unit="N.m", description="Offset of torque")
    start_time = Parameter(0.0, unit="s", description="Torque = offset for time < start_time")

    def equations(self):
        return super().equations() + [
            self.tau == self.offset_torque + ca.if_else(time < self.start_time, 0,
                                                        self.step_torque)]

    def time_events(self):
        return (self.start_time,)


class _SpeedDependentTorque(PartialTorque):
    """Torque depending on the flange speed ``w = der(phi)`` [rad/s]."""

    tau_nominal = Parameter(1.0, unit="N.m",
                            description="Nominal torque (if negative, torque is acting as load "
                                        "in positive direction of rotation)")
    w_nominal = Parameter(1.0, unit="rad/s", min=2.220446049250313e-16, description="Nominal speed")
    w = Variable(unit="rad/s",
                 description="Angular velocity of flange with respect to support (= der(phi))")

    def __init__(self, *, torque_direction=True, use_support=False, **kwargs):
        super().__init__(use_support=use_support, **kwargs)
        self.torque_direction = bool(torque_direction)

    def equations(self):
        return super().equations() + [self.w == der(self.phi)]


class LinearSpeedDependentTorque(_SpeedDependentTorque):
    """Torque linear in speed: ``tau = tau_nominal*|w/w_nominal|`` (or ``tau_nominal*w/w_nominal``).

    Parameters
    ----------
    tau_nominal : float
        Nominal torque [N.m] (if negative, torque is acting as load).
    w_nominal : float
        Nominal speed [rad/s], > 0.
    torque_direction : bool, keyword-only
        True (default): same direction of torque in both directions of rotation.
    use_support : bool, keyword-only
        Enable the support flange.
    """

    def equations(self):
        ratio = self.w / self.w_nominal
        law = ca.fabs(ratio) if self.torque_direction else ratio
        return super().equations() + [self.tau == self.tau_nominal * law]


class QuadraticSpeedDependentTorque(_SpeedDependentTorque):
    """Torque quadratic in speed: ``tau = tau_nominal*(w/w_nominal)^2``, or with
    ``torque_direction=False`` ``tau = tau_nominal*sign(w)*(w/w_nominal)^2``.

    Parameters
    ----------
    tau_nominal : float
        Nominal torque [N.m] (if negative, torque is acting as load).
    w_nominal : float
        Nominal speed [rad/s], > 0.
    torque_direction : bool, keyword-only
        True (default): same direction of torque in both directions of rotation.
    use_support : bool, keyword-only
        Enable the support flange.
    """

    def equations(self):
        ratio = self.w / self.w_nominal
        # ratio*|ratio| is MSL's smooth(1, if w >= 0 then ratio^2 else -ratio^2) without a branch.
        law = ratio ** 2 if self.torque_direction else ratio * ca.fabs(ratio)
        return super().equations() + [self.tau == self.tau_nominal * law]


class ConstantSpeed(PartialTorque):
    """Constant angular velocity ``w_fixed`` [rad/s] of the flange, whatever torque it takes.

    Parameters
    ----------
    w_fixed : float
        Fixed speed [rad/s].
    use_support : bool, keyword-only
        Enable the support flange.

    ``phi`` is a state: give an initial angle (here or on a connected element).
    """

    w_fixed = Parameter(1.0, unit="rad/s", description="Fixed speed")
    w = Variable(unit="rad/s",
                 description="Angular velocity of flange with respect to support (= der(phi))")

    def equations(self):
        return super().equations() + [self.w == der(self.phi), self.w == self.w_fixed]


class SignTorque(PartialTorque):
    """Constant torque changing sign with speed: ``tau = tau_nominal*sign(w)``, regularised.

    Parameters
    ----------
    tau_nominal : float
        Nominal torque [N.m] (if negative, torque is acting as load).
    w0 : float
        Regularization below w0 [rad/s], > 0.
    reg : {"Exp", "Sine", "Linear", "CoSine"}, keyword-only
        Type of regularization (MSL ``Modelica.Blocks.Types.Regularization``); ``"Exp"``
        (default) is ``2/(1 + exp(-w/(0.01*w0))) - 1``.
    use_support : bool, keyword-only
        Enable the support flange.
    """

    tau_nominal = Parameter(1.0, unit="N.m",
                            description="Nominal torque (if negative, torque is acting as load)")
    w0 = Parameter(0.1, unit="rad/s", min=2.220446049250313e-16,
                   description="Regularization below w0")
    w = Variable(unit="rad/s",
                 description="Angular velocity of flange with respect to support (= der(phi))")

    def __init__(self, *, reg="Exp", use_support=False, **kwargs):
        super().__init__(use_support=use_support, **kwargs)
        self.reg = check_regularization(self, reg)

    def equations(self):
        return super().equations() + [
            self.w == der(self.phi),
            self.tau == self.tau_nominal * regularized_sign(self.w, self.w0, self.reg),
        ]


class InverseSpeedDependentTorque(_SpeedDependentTorque):
    """Torque reciprocal to speed (constant power ``tau_nominal*w_nominal``): ``tau =
    tau_nominal*w_nominal/|w|``, or with ``torque_direction=False``
    ``tau_nominal*w_nominal/w``; below ``w0`` regularized as MSL,
    ``tau_nominal*w_nominal/w0`` (``tau_nominal*w/w0``; that switch at ``|w| = w0`` is a
    jump, and an event).

    Parameters
    ----------
    tau_nominal : float
        Nominal torque [N.m] (if negative, torque is acting as load).
    w_nominal : float
        Nominal speed [rad/s], > 0.
    w0 : float
        Regularization below w0 [rad/s], > 0.
    torque_direction : bool, keyword-only
        True (default): same direction of torque in both directions of rotation.
    use_support : bool, keyword-only
        Enable the support flange.
    """

    w0 = Parameter(0.1, unit="rad/s", min=2.220446049250313e-16,
                   description="Regularization below w0")

    def equations(self):
        speed, w0 = self.w, self.w0
        # Below w0 MSL's law is regularized; the other branch is kept finite there (the
        # initial Newton iteration starts at speed 0).
        if self.torque_direction:   # continuous, with a kink at w0
            law = self.w_nominal / ca.fmax(ca.fabs(speed), w0)
        else:                       # jumps at +-w0 (unless w_nominal = w0): an event
            slow = self.event(ca.fabs(speed) < w0)
            law = ca.if_else(slow, speed / w0,
                             self.w_nominal / ca.if_else(ca.fabs(speed) < w0, w0, speed))
        return super().equations() + [self.tau == self.tau_nominal * law]


class EddyCurrentTorque(PartialEddyCurrentBrake, PartialElementaryOneFlangeAndSupport2):
    """Eddy current brake (MSL Rotational.Sources.EddyCurrentTorque):
    ``tau = flange.tau = 2 tau_nominal e^2 w_n/(1 + w_n^2)`` with ``w_n = w/(w_nominal (1 +
    alpha (TheatPort - TRef)))``, ``alpha = alpha20/(1 + alpha20 (TRef - 293.15 K))``:
    braking, the largest torque ``tau_nominal`` at the nominal speed, which grows with the
    temperature ``TheatPort`` of the heat port (``T`` without it).

    Parameters
    ----------
    tau_nominal : float
        Maximum torque [N.m] (always braking).
    w_nominal : float
        Nominal speed (leads to maximum torque) at reference temperature [rad/s], > 0.
    TRef, alpha20, T, constantExcitation : float
        As :class:`library.translational.EddyCurrentForce`.
    use_excitation_input : bool, keyword-only
        Excitation from the input ``excitation`` instead.
    use_support : bool, keyword-only
        Enable the support flange.
    use_heat_port : bool, keyword-only
        Enable the connector ``heatPort`` (``heatPort.Q_flow = -lossPower``, ``TheatPort =
        heatPort.T``; MSL ``useHeatPort``).

    Variables: ``phi`` [rad], ``w`` [rad/s] relative to the support, ``tau`` [N.m] (=
    ``flange.tau``, MSL's sign for this source), ``w_normalized``, ``lossPower`` [W],
    ``TheatPort`` [K].
    """

    tau_nominal = Parameter(1.0, unit="N.m", description="Maximum torque (always braking)")
    w_nominal = Parameter(1.0, unit="rad/s", min=2.220446049250313e-16,
                          description="Nominal speed (leads to maximum torque) at reference "
                                      "temperature")
    phi = Variable(unit="rad",
                   description="Angle of flange with respect to support (= flange.phi - "
                               "support.phi)")
    tau = Variable(unit="N.m", description="Accelerating torque acting at flange (= flange.tau)")
    w = Variable(unit="rad/s",
                 description="Angular velocity of flange with respect to support (= der(phi))")
    w_normalized = Variable(description="Relative speed w/w_nominal")

    def __init__(self, *, use_excitation_input=False, use_support=False, **kwargs):
        super().__init__(use_support=use_support, **kwargs)
        self._add_excitation(use_excitation_input)

    def equations(self):
        normalized, law = self._braking(self.w, self.w_nominal, self.tau_nominal,
                                        self.w_normalized)
        return super().equations() + [
            self.phi == self.flange.phi - self.phi_support,
            self.tau == self.flange.tau,
            self.w == der(self.phi), normalized, self.tau == law,
            self.lossPower == self.tau * self.w,
        ]
