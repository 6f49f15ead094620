"""Rotational elements with events (MSL Rotational.Components): backlash, and Coulomb
friction in bearings, brakes and clutches.

Friction elements share :class:`PartialFriction`, MSL's mode machine: ``mode`` is -1
(sliding backward), 0 (stuck), 1 (sliding forward), 2 (free, not active) or 3 (unknown,
before initialization); the Booleans ``startForward``, ``startBackward``, ``locked`` and
``free`` are reported as 0/1.
"""

import casadi as ca

from acausal import Component, Discrete, Parameter, RealInput, Variable, der, initial

from .._friction import UNKNOWN, friction_table, interpolate, mode_machine, sliding_value
from .interfaces import PartialCompliantWithRelativeStates, PartialElementaryTwoFlangesAndSupport2

__all__ = ["ElastoBacklash", "ElastoBacklash2", "PartialFriction", "BearingFriction",
           "Brake", "Clutch"]

#: Backlash below which the element is a plain spring-damper (MSL ``bEps``): avoids an
#: endless sequence of state events for b = 0.
B_EPS = 1e-10


class _PartialBacklash(PartialCompliantWithRelativeStates):
    """Spring-damper in series with a backlash of total width ``b`` (MSL's ElastoBacklash
    parameters and the characteristic used during initialization)."""

    c = Parameter(1.0e5, unit="N.m/rad", min=1e-60, description="Spring constant (c > 0 required)")
    d = Parameter(0.0, unit="N.m.s/rad", min=0.0, description="Damping constant")
    b = Parameter(0.0, unit="rad", min=0.0, description="Total backlash")
    phi_rel0 = Parameter(0.0, unit="rad", description="Unstretched spring angle")
    tau_c = Variable(unit="N.m", description="Spring torque")
    tau_d = Variable(unit="N.m", description="Damping torque")
    lossPower = Variable(unit="W", description="Loss power leaving component via heatPort")

    def _contact(self):
        """(phi_diff, bMax, bMin, no backlash, beyond bMax, beyond bMin) as held relations."""
        phi_diff = self.phi_rel - self.phi_rel0
        b_max = self.b / 2
        return (phi_diff, b_max, -b_max, self.b <= B_EPS,
                self.event(phi_diff > b_max), self.event(phi_diff < -b_max))

    def _initial_spring(self, phi_diff, b_max):
        # During initialization MSL makes the characteristic strictly monotonic (slope c/3
        # inside +-1.5*bMax) so that it can be inverted; Newton sees it directly, so these
        # relations need no events.
        return ca.if_else(phi_diff > 1.5 * b_max, self.c * (phi_diff - b_max), ca.if_else(
            phi_diff < -1.5 * b_max, self.c * (phi_diff + b_max), self.c / 3 * phi_diff))

    def _spring(self):
        phi_diff, b_max, b_min, rigid, above, below = self._contact()
        running = ca.if_else(rigid, self.c * phi_diff, ca.if_else(
            above, self.c * (phi_diff - b_max), ca.if_else(below, self.c * (phi_diff - b_min), 0)))
        tau_c = ca.if_else(initial, self._initial_spring(phi_diff, b_max), running)
        return tau_c, rigid, above, below


class ElastoBacklash(_PartialBacklash):
    """Backlash in series with a linear spring and damper; the torque is continuous at the
    start of contact and never pulls (the damper torque is limited by the spring torque).

    Parameters
    ----------
    c : float
        Spring constant [N.m/rad], > 0.
    d : float
        Damping constant [N.m.s/rad], >= 0.
    b : float
        Total backlash [rad], >= 0: no torque while ``|phi_rel - phi_rel0| < b/2``.
    phi_rel0 : float
        Unstretched spring angle [rad].

    Variables: ``tau_c``, ``tau_d`` [N.m], ``lossPower`` [W] and those of
    :class:`~library.rotational.interfaces.PartialCompliantWithRelativeStates`.
    """

    def equations(self):
        tau_c, rigid, above, below = self._spring()
        total = self.tau_c + self.tau_d
        pushing = ca.if_else(total <= 0, 0, self.tau_c + ca.fmin(self.tau_c, self.tau_d))
        pulling = ca.if_else(total >= 0, 0, self.tau_c + ca.fmax(self.tau_c, self.tau_d))
        loss_push = ca.if_else(total <= 0, 0, ca.fmin(self.tau_c, self.tau_d) * self.w_rel)
        loss_pull = ca.if_else(total >= 0, 0, ca.fmax(self.tau_c, self.tau_d) * self.w_rel)
        return super().equations() + [
            self.tau_c == tau_c,
            self.tau_d == self.d * self.w_rel,
            self.tau == ca.if_else(ca.logic_or(initial, rigid), total, ca.if_else(
                above, pushing, ca.if_else(below, pulling, 0))),
            self.lossPower == ca.if_else(ca.logic_or(initial, rigid), self.tau_d * self.w_rel,
                                         ca.if_else(above, loss_push,
                                                    ca.if_else(below, loss_pull, 0))),
        ]


class ElastoBacklash2(_PartialBacklash):
    """Backlash in series with a linear spring and damper; unlike :class:`ElastoBacklash`
    the flange torque can jump at the start of contact (the damper torque is not limited),
    and contact ends with a state event when the total torque would pull.

    Parameters are those of :class:`ElastoBacklash`.
    """

    def equations(self):
        tau_c, rigid, above, below = self._spring()
        total = self.tau_c + self.tau_d
        # Unlike ElastoBacklash these relations are not noEvent: lift-off is an event.
        pushing = ca.logic_not(self.event(total <= 0))
        pulling = ca.logic_not(self.event(total >= 0))
        acting = ca.logic_or(ca.logic_or(initial, rigid), ca.if_else(
            above, pushing, ca.if_else(below, pulling, 0)))
        return super().equations() + [
            self.tau_c == tau_c,
            self.tau_d == self.d * self.w_rel,
            self.tau == ca.if_else(acting, total, 0),
            self.lossPower == ca.if_else(acting, self.tau_d * self.w_rel, 0),
        ]


class PartialFriction(Component):
    """MSL's Coulomb friction mode machine (Rotational.Interfaces.PartialFriction).

    A subclass (listed before its topology partial among the bases) defines ``w_relfric``,
    ``a_relfric``, ``tau0``, ``tau0_max`` and ``free`` and its friction torque, using ``sa``
    (the torque while locked) and the mode variables; this class adds the equations of
    ``startForward``, ``startBackward``, ``locked``, ``mode`` and the acceleration law
    ``a_relfric = 0`` (locked) or ``sa -+ tau0_max`` (sliding).

    Parameters
    ----------
    w_small : float
        Relative angular velocity near to zero [rad/s]: a backward-sliding element whose
        velocity jumps (reinit) above it starts sliding forward at once. MSL's default
        1e10 disables this; set it low only where such impulses occur.
    """

    w_small = Parameter(1.0e10, unit="rad/s", min=0.0, description="Relative angular velocity near to zero if jumps due to a reinit(..) of the velocity can occur")
    # MSL's protected constants; min = max pins them (they only carry the units of sa).
    unit_torque = Parameter(1.0, unit="N.m", min=1.0, max=1.0, description="Unit torque (constant)")
    unit_angular_acceleration = Parameter(1.0, unit="rad/s2", min=1.0, max=1.0, description="Unit angular acceleration (constant)")
    unit_angular_velocity = Parameter(1.0, unit="rad/s", min=1.0, max=1.0, description="Unit angular velocity (constant: friction tables take w in rad/s)")
    w_relfric = Variable(unit="rad/s", description="Relative angular velocity between frictional surfaces")
    a_relfric = Variable(unit="rad/s2", description="Relative angular acceleration between frictional surfaces")
    tau0 = Variable(unit="N.m", description="Friction torque for w_relfric=0 and forward sliding")
    tau0_max = Variable(unit="N.m", description="Maximum friction torque for w_relfric=0 and locked")
    free = Discrete(0.0, description="= true, if frictional element is not active")
    sa = Variable(0.0, description="Path parameter of friction characteristic tau = f(a_relfric)")
    startForward = Discrete(0.0, description="= true, if w_relfric=0 and start of forward sliding")
    startBackward = Discrete(0.0, description="= true, if w_relfric=0 and start of backward sliding")
    locked = Discrete(0.0, description="= true, if w_rel=0 and not sliding")
    mode = Discrete(float(UNKNOWN), min=-1, max=3, description="Mode of friction (-1: backward sliding, 0: stuck, 1: forward sliding, 2: inactive, 3: unknown)")

    def equations(self):
        return super().equations() + mode_machine(
            self, self.w_relfric, self.a_relfric, self.tau0, self.tau0_max, self.w_small,
            self.unit_torque, self.unit_angular_acceleration)


class _SupportFriction(PartialFriction, PartialElementaryTwoFlangesAndSupport2):
    """Friction between the rigidly coupled flanges and the support."""

    phi = Variable(unit="rad", description="Angle between shaft flanges (flange_a, flange_b) and support")
    w = Variable(unit="rad/s", description="Absolute angular velocity of flange_a and flange_b")
    a = Variable(unit="rad/s2", description="Absolute angular acceleration of flange_a and flange_b")
    lossPower = Variable(unit="W", description="Loss power leaving component via heatPort")

    def equations(self):
        return super().equations() + [
            self.phi == self.flange_a.phi - self.phi_support,
            self.flange_b.phi == self.flange_a.phi,
            self.w == der(self.phi),
            self.a == der(self.w),
            self.w_relfric == self.w,
            self.a_relfric == self.a,
            self.flange_a.tau + self.flange_b.tau - self.tau == 0,
            self.lossPower == self.tau * self.w_relfric,
        ]


class BearingFriction(_SupportFriction):
    """Coulomb friction in bearings, by a table of the sliding friction torque.

    Parameters
    ----------
    tau_pos : array_like, keyword-only
        Positive sliding friction characteristic: rows ``[w, tau]`` (angular velocity
        [rad/s] >= 0, torque [N.m]), interpolated linearly and extrapolated through the
        last two rows; the negative branch is point-symmetric. Default ``[[0, 1]]``.
    peak : float
        Peak for maximum friction torque at w == 0 (``tau0_max = peak*tau0``), >= 1.
    w_small : float
        See :class:`PartialFriction`.
    use_support : bool, keyword-only
        Enable the support flange (otherwise grounded).
    """

    peak = Parameter(1.0, min=1.0, description="Peak for maximum friction torque at w==0 (tau0_max = peak*tau_pos[1,2])")
    tau = Variable(unit="N.m", description="Friction torque")

    def __init__(self, *, tau_pos=((0.0, 1.0),), **kwargs):
        super().__init__(**kwargs)
        self.tau_pos = friction_table(tau_pos, "BearingFriction.tau_pos")

    def equations(self):
        return super().equations() + [
            self.tau0 == interpolate(self.tau_pos, 0.0) * self.unit_torque,
            self.tau0_max == self.peak * self.tau0,
            self.free == 0,
            self.tau == ca.if_else(self.locked, self.sa * self.unit_torque, sliding_value(
                self, self.tau_pos, self.w / self.unit_angular_velocity) * self.unit_torque),
        ]


class _NormalForce:
    """Mixin: friction coefficient table ``mu_pos`` and normal force ``fn_max*f_normalized``."""

    peak = Parameter(1.0, min=1.0, description="Peak for maximum value of mu at w==0 (mu0_max = peak*mu_pos[1,2])")
    # MSL declares cgeo without a unit; torque = cgeo*mu*fn makes it a length (an
    # effective friction radius).
    cgeo = Parameter(1.0, unit="m", min=0.0, description="Geometry constant containing friction distribution assumption")
    fn_max = Parameter(1.0, unit="N", min=0.0, description="Maximum normal force")
    mu = Variable(description="Friction coefficient")
    fn = Variable(unit="N", description="Normal force (=fn_max*f_normalized)")

    def _add_normal_force(self, mu_pos, what):
        self.mu_pos = friction_table(mu_pos, f"{what}.mu_pos")
        self.f_normalized = RealInput("Normalized force signal 0..1 (normal force = "
                                      "fn_max*f_normalized; active if > 0)")

    def _friction_law(self, w):
        mu0 = interpolate(self.mu_pos, 0.0)
        return [
            self.fn == self.fn_max * self.f_normalized,
            self.free == self.event(self.fn <= 0),
            self.tau0 == mu0 * self.cgeo * self.fn,
            self.tau0_max == self.peak * self.tau0,
            self.mu == sliding_value(self, self.mu_pos, w / self.unit_angular_velocity),
            self.tau == ca.if_else(self.locked, self.sa * self.unit_torque,
                                   ca.if_else(self.free, 0, self.mu * self.cgeo * self.fn)),
        ]


class Brake(_NormalForce, _SupportFriction):
    """Brake based on Coulomb friction between the flanges and the support.

    Parameters
    ----------
    mu_pos : array_like, keyword-only
        Positive sliding friction coefficient as rows ``[w, mu]`` (angular velocity
        [rad/s] >= 0), interpolated linearly, extrapolated through the last two rows.
        Default ``[[0, 0.5]]``.
    peak : float
        Peak for maximum value of mu at w == 0, >= 1.
    cgeo : float
        Geometry constant containing friction distribution assumption [m] (friction torque
        = cgeo*mu*fn), >= 0.
    fn_max : float
        Maximum normal force [N], >= 0.
    w_small : float
        See :class:`PartialFriction`.
    use_support : bool, keyword-only
        Enable the support flange (otherwise grounded).

    Input ``f_normalized``: normalized normal force 0..1 (the brake is free when <= 0).
    """

    tau = Variable(unit="N.m", description="Brake friction torque")

    def __init__(self, *, mu_pos=((0.0, 0.5),), **kwargs):
        super().__init__(**kwargs)
        self._add_normal_force(mu_pos, "Brake")

    def equations(self):
        return super().equations() + self._friction_law(self.w)


class Clutch(_NormalForce, PartialFriction, PartialCompliantWithRelativeStates):
    """Clutch based on Coulomb friction between its two flanges.

    Parameters are those of :class:`Brake` (without support); the friction acts on the
    relative angular velocity ``w_rel = der(phi_rel)``, which is preferred as a state
    together with ``phi_rel``.

    MSL 4.0 interpolates ``-mu_pos(w_rel)`` (not ``-mu_pos(-w_rel)``) while starting to
    slide backward; with ``w_rel`` ~ 0 at that instant both are ``-mu0`` and this
    implementation uses the point-symmetric branch throughout.
    """

    lossPower = Variable(unit="W", description="Loss power leaving component via heatPort")

    def __init__(self, *, mu_pos=((0.0, 0.5),), **kwargs):
        super().__init__(**kwargs)
        self._add_normal_force(mu_pos, "Clutch")

    def equations(self):
        return super().equations() + [
            self.w_relfric == self.w_rel,
            self.a_relfric == self.a_rel,
            self.lossPower == self.tau * self.w_relfric,
        ] + self._friction_law(self.w_rel)
