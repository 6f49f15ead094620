"""Translational elements with events (MSL Translational.Components): contact with a gap,
Coulomb friction with stick/slip, and hard stops.

Friction elements share :class:`PartialFriction`, MSL's mode machine: ``mode`` is -1
(sliding backward), 0 (stuck), 1 (sliding forward), 2 (free, not active) or 3 (unknown,
before initialization); the Booleans ``startForward``, ``startBackward``, ``locked`` and
``free`` are reported as 0/1.
"""

import casadi as ca

from acausal import Component, Discrete, Parameter, RealInput, StateSelect, Variable, der, pre

from .._friction import (FORWARD, UNKNOWN, friction_table, interpolate, mode_machine,
                         sliding_value)
from .interfaces import (PartialCompliantWithRelativeStates,
                         PartialElementaryTwoFlangesAndSupport2, PartialRigid)

__all__ = ["PartialFriction", "ElastoGap", "SupportFriction", "Brake",
           "MassWithStopAndFriction"]


class ElastoGap(PartialCompliantWithRelativeStates):
    """Spring and damper in parallel that act only in contact (``s_rel < s_rel0``).

    In contact the spring force is ``f_c = -c*s_ref*|(s_rel - s_rel0)/s_ref|^n`` and the
    damper force ``d*v_rel`` is limited to ``|f_d| <= |f_c|``, so the contact force is
    continuous and never pulls (MSL's "no sticking" rule). Contact begins and ends with a
    state event.

    Parameters
    ----------
    c : float
        Spring constant [N/m], >= 0.
    d : float
        Damping constant [N.s/m], >= 0.
    s_rel0 : float
        Unstretched spring length [m]: contact while ``s_rel < s_rel0``.
    n : float
        Exponent of the spring force, >= 1 (1.5 for Hertzian contact of two spheres).
    s_ref : float
        Reference compression [m] > 0 at which the spring force is ``c*s_ref``
        (MSL 4.1's ``f_ref = c*s_ref``); with the default 1 m the law is MSL 4.0's
        ``c*|s_rel - s_rel0|^n``.

    Variables: ``contact`` (0/1), ``f_c``, ``f_d2``, ``f_d`` [N], ``lossPower`` [W].
    """

    c = Parameter(1.0, unit="N/m", min=0.0, description="Spring constant")
    d = Parameter(1.0, unit="N.s/m", min=0.0, description="Damping constant")
    s_rel0 = Parameter(0.0, unit="m", description="Unstretched spring length")
    n = Parameter(1.0, min=1.0, description="Exponent of spring force ( f_c = -c*|s_rel-s_rel0|^n )")
    s_ref = Parameter(1.0, unit="m", min=1e-15, description="Reference relative compression at which f_c = c*s_ref")
    contact = Discrete(0.0, description="= true, if contact, otherwise no contact")
    f_c = Variable(unit="N", description="Spring force")
    f_d2 = Variable(unit="N", description="Linear damping force")
    f_d = Variable(unit="N", description="Linear damping force which is limited by spring force (|f_d| <= |f_c|)")
    lossPower = Variable(unit="W", description="Loss power leaving component via heatPort")

    def equations(self):
        contact = self.event(self.s_rel < self.s_rel0)
        ratio = (self.s_rel - self.s_rel0) / self.s_ref
        return super().equations() + [
            self.contact == contact,
            self.f_c == ca.if_else(contact, -self.c * self.s_ref * ca.fabs(ratio) ** self.n, 0),
            self.f_d2 == ca.if_else(contact, self.d * self.v_rel, 0),
            self.f_d == ca.if_else(contact, ca.fmin(ca.fmax(self.f_d2, self.f_c), -self.f_c), 0),
            self.f == self.f_c + self.f_d,
            self.lossPower == self.f_d * self.v_rel,
        ]


class PartialFriction(Component):
    """MSL's Coulomb friction mode machine (Translational.Interfaces.PartialFriction).

    A subclass (listed before its topology partial among the bases) defines ``v_relfric``,
    ``a_relfric``, ``f0``, ``f0_max`` and ``free`` and its friction force, using ``sa``
    (the force while locked) and the mode variables; this class adds the equations of
    ``startForward``, ``startBackward``, ``locked``, ``mode`` and the acceleration law
    ``a_relfric = 0`` (locked) or ``sa -+ f0_max`` (sliding).

    Parameters
    ----------
    v_small : float
        Relative velocity near to zero [m/s]: a backward-sliding element whose velocity
        jumps (reinit) above it starts sliding forward at once.
    """

    v_small = Parameter(1e-3, unit="m/s", min=0.0, description="Relative velocity near to zero")
    # MSL's protected constants; min = max pins them (they only carry the units of sa).
    unit_force = Parameter(1.0, unit="N", min=1.0, max=1.0, description="Unit force (constant)")
    unit_acceleration = Parameter(1.0, unit="m/s2", min=1.0, max=1.0, description="Unit acceleration (constant)")
    unit_velocity = Parameter(1.0, unit="m/s", min=1.0, max=1.0, description="Unit velocity (constant: friction tables take v in m/s)")
    v_relfric = Variable(unit="m/s", description="Relative velocity between frictional surfaces")
    a_relfric = Variable(unit="m/s2", description="Relative acceleration between frictional surfaces")
    f0 = Variable(unit="N", description="Friction force for v_relfric=0 and forward sliding")
    f0_max = Variable(unit="N", description="Maximum friction force for v_relfric=0 and locked")
    free = Discrete(0.0, description="= true, if frictional element is not active")
    sa = Variable(0.0, description="Path parameter of friction characteristic f = f(a_relfric)")
    startForward = Discrete(0.0, description="= true, if v_relfric=0 and start of forward sliding")
    startBackward = Discrete(0.0, description="= true, if v_relfric=0 and start of backward sliding")
    locked = Discrete(0.0, description="= true, if v_relfric=0 and not sliding")
    mode = Discrete(float(UNKNOWN), min=-1, max=3, description="Mode of friction (-1: backward sliding, 0: stuck, 1: forward sliding, 2: inactive, 3: unknown)")

    def _stops(self):
        """Held conditions that allow sliding forward and backward (None: always)."""
        return None, None

    def equations(self):
        forward_ok, backward_ok = self._stops()
        return super().equations() + mode_machine(
            self, self.v_relfric, self.a_relfric, self.f0, self.f0_max, self.v_small,
            self.unit_force, self.unit_acceleration, forward_ok, backward_ok)


class _TableFriction(PartialFriction, PartialElementaryTwoFlangesAndSupport2):
    """Friction between the rigidly coupled flanges and the support, by a velocity table."""

    s = Variable(unit="m", description="Absolute position of flange_a and of flange_b")
    v = Variable(unit="m/s", description="Absolute velocity of flange_a and flange_b")
    a = Variable(unit="m/s2", description="Absolute acceleration of flange_a and flange_b")

    def equations(self):
        return super().equations() + [
            self.s == self.flange_a.s - self.s_support,
            self.flange_a.s == self.flange_b.s,
            self.v == der(self.s),
            self.a == der(self.v),
            self.v_relfric == self.v,
            self.a_relfric == self.a,
            self.flange_a.f + self.flange_b.f - self.f == 0,
            self.lossPower == self.f * self.v_relfric,
        ]


class SupportFriction(_TableFriction):
    """Coulomb friction between the flanges and the support (housing).

    Parameters
    ----------
    f_pos : array_like, keyword-only
        Positive sliding friction characteristic: rows ``[v, f]`` (velocity [m/s] >= 0,
        force [N]), interpolated linearly and extrapolated through the last two rows; the
        negative branch is point-symmetric. Default ``[[0, 1]]``.
    peak : float
        Peak for maximum friction force at v == 0 (``f0_max = peak*f0``), >= 1.
    v_small : float
        See :class:`PartialFriction`.
    use_support : bool, keyword-only
        Enable the support flange (otherwise grounded).

    Variables: ``s`` [m], ``v`` [m/s], ``a`` [m/s2], ``f`` friction force [N],
    ``lossPower`` [W] and the mode variables of :class:`PartialFriction`.
    """

    peak = Parameter(1.0, min=1.0, description="Peak for maximum friction force at v==0 (f0_max = peak*f_pos[1,2])")
    f = Variable(unit="N", description="Friction force")
    lossPower = Variable(unit="W", description="Loss power leaving component via heatPort")

    def __init__(self, *, f_pos=((0.0, 1.0),), **kwargs):
        super().__init__(**kwargs)
        self.f_pos = friction_table(f_pos, "SupportFriction.f_pos")

    def equations(self):
        return super().equations() + [
            self.f0 == interpolate(self.f_pos, 0.0) * self.unit_force,
            self.f0_max == self.peak * self.f0,
            self.free == 0,
            self.f == ca.if_else(
                self.locked, self.sa * self.unit_force,
                sliding_value(self, self.f_pos, self.v / self.unit_velocity) * self.unit_force),
        ]


class Brake(_TableFriction):
    """Brake based on Coulomb friction, engaged by the normal force ``fn_max*f_normalized``.

    Parameters
    ----------
    mu_pos : array_like, keyword-only
        Positive sliding friction coefficient as rows ``[v, mu]`` (velocity [m/s] >= 0),
        interpolated linearly, extrapolated through the last two rows. Default ``[[0, 0.5]]``.
    peak : float
        Peak for maximum value of mu at v == 0 (``mu0_max = peak*mu0``), >= 1.
    cgeo : float
        Geometry constant containing friction distribution assumption, >= 0.
    fn_max : float
        Maximum normal force [N], >= 0.
    v_small : float
        See :class:`PartialFriction`.
    use_support : bool, keyword-only
        Enable the support flange (otherwise grounded).

    Input ``f_normalized``: normalized normal force 0..1 (the brake is free when <= 0).
    Variables: ``s``, ``v``, ``a``, ``f`` brake force [N], ``mu``, ``fn`` [N],
    ``lossPower`` [W] and the mode variables of :class:`PartialFriction`.
    """

    peak = Parameter(1.0, min=1.0, description="Peak for maximum value of mu at v==0 (mu0_max = peak*mu_pos[1,2])")
    cgeo = Parameter(1.0, min=0.0, description="Geometry constant containing friction distribution assumption")
    fn_max = Parameter(1.0, unit="N", min=0.0, description="Maximum normal force")
    f = Variable(unit="N", description="Brake friction force")
    mu = Variable(description="Friction coefficient")
    fn = Variable(unit="N", description="Normal force (=fn_max*f_normalized)")
    lossPower = Variable(unit="W", description="Loss power leaving component via heatPort")

    def __init__(self, *, mu_pos=((0.0, 0.5),), **kwargs):
        super().__init__(**kwargs)
        self.mu_pos = friction_table(mu_pos, "Brake.mu_pos")
        self.f_normalized = RealInput("Normalized force signal 0..1 (normal force = "
                                      "fn_max*f_normalized; brake is active if > 0)")

    def equations(self):
        mu0 = interpolate(self.mu_pos, 0.0)
        return super().equations() + [
            self.fn == self.fn_max * self.f_normalized,
            self.f0 == mu0 * self.cgeo * self.fn,
            self.f0_max == self.peak * self.f0,
            self.free == self.event(self.fn <= 0),
            self.mu == sliding_value(self, self.mu_pos, self.v / self.unit_velocity),
            self.f == ca.if_else(self.locked, self.sa * self.unit_force,
                                 ca.if_else(self.free, 0, self.mu * self.cgeo * self.fn)),
        ]


class MassWithStopAndFriction(PartialFriction, PartialRigid):
    """Sliding mass with hard stops and Stribeck friction.

    The friction force while sliding is ``F_prop*v + sign(v)*(F_Coulomb +
    F_Stribeck*exp(-fexp*|v|))``; at zero velocity the mass sticks until the applied force
    exceeds ``f0_max = 1.001*(F_Coulomb + F_Stribeck)``. When the mass reaches a stop
    (``s - L/2 = smin`` or ``s + L/2 = smax``) its position is reset onto the stop and its
    velocity to zero (a fully inelastic impact), and it cannot slide further into it.

    Parameters
    ----------
    m : float
        Mass [kg].
    smax, smin : float
        Right stop for the right end and left stop for the left end of the mass [m].
    F_prop : float
        Velocity dependent friction [N.s/m], >= 0.
    F_Coulomb : float
        Constant friction: Coulomb force [N].
    F_Stribeck : float
        Stribeck effect [N].
    fexp : float
        Exponential decay [s/m], >= 0.
    L : float
        Length of the mass [m].
    v_small : float
        See :class:`PartialFriction`.

    Variables: ``s`` (a state), ``v`` (a state), ``a``, ``f`` friction force [N],
    ``stopped`` (-1 at the left stop, 0 none, +1 at the right stop), ``lossPower`` and the
    mode variables of :class:`PartialFriction`.
    """

    s = Variable(0.0, unit="m", state_select=StateSelect.always, description="Absolute position of center of component")
    v = Variable(0.0, unit="m/s", state_select=StateSelect.always, description="Absolute velocity of flange_a and flange_b")
    a = Variable(0.0, unit="m/s2", description="Absolute acceleration of flange_a and flange_b")
    m = Parameter(1.0, unit="kg", min=0.0, description="Mass")
    smax = Parameter(25.0, unit="m", description="Right stop for (right end of) sliding mass")
    smin = Parameter(-25.0, unit="m", description="Left stop for (left end of) sliding mass")
    F_prop = Parameter(1.0, unit="N.s/m", min=0.0, description="Velocity dependent friction")
    F_Coulomb = Parameter(5.0, unit="N", description="Constant friction: Coulomb force")
    F_Stribeck = Parameter(10.0, unit="N", description="Stribeck effect")
    fexp = Parameter(2.0, unit="s/m", min=0.0, description="Exponential decay")
    f = Variable(unit="N", description="Friction force (positive, if directed in opposite direction of v_rel)")
    stopped = Discrete(0.0, description="Mode of stop (-1: hard stop at flange_a, 0: no stop, +1: hard stop at flange_b")
    lossPower = Variable(unit="W", description="Loss power leaving component via heatPort")

    def _stops(self):
        # One event per stop: "s < smax - L/2" is the negation of the stop's relation.
        self._at_max = self.event(self.s >= self.smax - self.L / 2)
        self._at_min = self.event(self.s <= self.smin + self.L / 2)
        return ca.logic_not(self._at_max), ca.logic_not(self._at_min)

    def equations(self):
        eqs = super().equations()
        at_max, at_min = self._at_max, self._at_min
        f0 = self.F_Coulomb + self.F_Stribeck
        decay = self.F_Stribeck * ca.exp(-self.fexp * ca.fabs(self.v))
        sliding = ca.if_else(
            self.startForward, self.F_prop * self.v + f0, ca.if_else(
                self.startBackward, self.F_prop * self.v - f0, ca.if_else(
                    pre(self.mode) == FORWARD, self.F_prop * self.v + self.F_Coulomb + decay,
                    self.F_prop * self.v - self.F_Coulomb - decay)))
        free = ca.logic_and(ca.logic_and(f0 <= 0, self.F_prop <= 0),
                            ca.logic_and(ca.logic_not(at_min), ca.logic_not(at_max)))
        self.when(self.stopped != 0, reinit=[
            (self.s, ca.if_else(self.stopped < 0, self.smin + self.L / 2, self.smax - self.L / 2)),
            (self.v, 0.0)])
        return eqs + [
            self.f0 == f0,
            self.f0_max == 1.001 * self.f0,
            self.free == free,
            self.v == der(self.s),
            self.a == der(self.v),
            self.v_relfric == self.v,
            self.a_relfric == self.a,
            0 == self.flange_a.f + self.flange_b.f - self.f - self.m * self.a,
            self.f == ca.if_else(self.locked, self.sa * self.unit_force,
                                 ca.if_else(self.free, 0, sliding)),
            self.lossPower == self.f * self.v_relfric,
            self.stopped == ca.if_else(at_min, -1, ca.if_else(at_max, 1, 0)),
        ]
