"""Translational elements with events (MSL Translational.Components): contact with a gap,
Coulomb friction with stick/slip, hard stops, and the driving resistances of a vehicle.

Friction elements share :class:`PartialFriction`, MSL's mode machine: ``mode`` is -1
(sliding backward), 0 (stuck), 1 (sliding forward), 2 (free, not active) or 3 (unknown,
before initialization); the Booleans ``startForward``, ``startBackward``, ``locked`` and
``free`` are reported as 0/1.
"""

import casadi as ca

from acausal import (
    Component,
    Discrete,
    Parameter,
    RealInput,
    StateSelect,
    Variable,
    connect,
    der,
    pre,
)

from .. import rotational as _rotational, signals as _signals
from .._friction import FORWARD, UNKNOWN, friction_table, interpolate, mode_machine, sliding_value
from .._sources import check_regularization, regularized_sign
from ..thermal.interfaces import PartialElementaryConditionalHeatPortWithoutT
from .components import Mass
from .interfaces import (
    Flange,
    PartialCompliantWithRelativeStates,
    PartialElementaryTwoFlangesAndSupport2,
    PartialForce,
    PartialRigid,
)
from .sources import Force, QuadraticSpeedDependentForce, Speed

__all__ = ["PartialFriction", "ElastoGap", "SupportFriction", "Brake",
           "MassWithStopAndFriction", "RollingResistance", "Vehicle"]

#: Standard acceleration of gravity (Modelica.Constants.g_n) [m/s2].
G_N = 9.80665


class ElastoGap(PartialElementaryConditionalHeatPortWithoutT, PartialCompliantWithRelativeStates):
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
    use_heat_port : bool, keyword-only
        Enable the connector ``heatPort`` through which ``lossPower`` leaves as heat
        (``heatPort.Q_flow = -lossPower``, MSL ``useHeatPort``).

    Variables: ``contact`` (0/1), ``f_c``, ``f_d2``, ``f_d`` [N], ``lossPower`` [W].
    """

    c = Parameter(1.0, unit="N/m", min=0.0, description="Spring constant")
    d = Parameter(1.0, unit="N.s/m", min=0.0, description="Damping constant")
    s_rel0 = Parameter(0.0, unit="m", description="Unstretched spring length")
    n = Parameter(1.0, min=1.0,
                  description="Exponent of spring force ( f_c = -c*|s_rel-s_rel0|^n )")
    s_ref = Parameter(1.0, unit="m", min=1e-15,
                      description="Reference relative compression at which f_c = c*s_ref")
    contact = Discrete(0.0, description="= true, if contact, otherwise no contact")
    f_c = Variable(unit="N", description="Spring force")
    f_d2 = Variable(unit="N", description="Linear damping force")
    f_d = Variable(unit="N",
                   description="Linear damping force which is limited by spring force (|f_d| <= "
                               "|f_c|)")

    def equations(self):
        contact = self.event(self.s_rel < self.s_rel0)
        ratio = (self.s_rel - self.s_rel0) / self.s_ref
        return super().equations() + [
            self.contact == contact,
            # MSL's |ratio|^n, continued by 0 past the contact's end: between an output
            # point and the event located there the contact is held, and |ratio|^n would
            # push the separating bodies apart ever harder (PreLoad's 1e6 N/m contacts
            # reached Inf inside a 0.1 s interval).
            self.f_c == ca.if_else(contact, -self.c * self.s_ref * ca.fmax(-ratio, 0) ** self.n,
                                   0),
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
    unit_acceleration = Parameter(1.0, unit="m/s2", min=1.0, max=1.0,
                                  description="Unit acceleration (constant)")
    unit_velocity = Parameter(1.0, unit="m/s", min=1.0, max=1.0,
                              description="Unit velocity (constant: friction tables take v in m/s)")
    v_relfric = Variable(unit="m/s", description="Relative velocity between frictional surfaces")
    a_relfric = Variable(unit="m/s2",
                         description="Relative acceleration between frictional surfaces")
    f0 = Variable(unit="N", description="Friction force for v_relfric=0 and forward sliding")
    f0_max = Variable(unit="N", description="Maximum friction force for v_relfric=0 and locked")
    free = Discrete(0.0, description="= true, if frictional element is not active")
    sa = Variable(0.0, description="Path parameter of friction characteristic f = f(a_relfric)")
    startForward = Discrete(0.0, description="= true, if v_relfric=0 and start of forward sliding")
    startBackward = Discrete(0.0,
                             description="= true, if v_relfric=0 and start of backward sliding")
    locked = Discrete(0.0, description="= true, if v_relfric=0 and not sliding")
    mode = Discrete(float(UNKNOWN), min=-1, max=3,
                    description="Mode of friction (-1: backward sliding, 0: stuck, 1: forward "
                                "sliding, 2: inactive, 3: unknown)")

    def _stops(self):
        """Held conditions that allow sliding forward and backward (None: always)."""
        return None, None

    def equations(self):
        forward_ok, backward_ok = self._stops()
        return super().equations() + mode_machine(
            self, self.v_relfric, self.a_relfric, self.f0, self.f0_max, self.v_small,
            self.unit_force, self.unit_acceleration, forward_ok, backward_ok)


class _TableFriction(PartialElementaryConditionalHeatPortWithoutT, PartialFriction,
                     PartialElementaryTwoFlangesAndSupport2):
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
    use_heat_port : bool, keyword-only
        Enable the connector ``heatPort`` through which ``lossPower`` leaves as heat
        (``heatPort.Q_flow = -lossPower``, MSL ``useHeatPort``).

    Variables: ``s`` [m], ``v`` [m/s], ``a`` [m/s2], ``f`` friction force [N],
    ``lossPower`` [W] and the mode variables of :class:`PartialFriction`.
    """

    peak = Parameter(1.0, min=1.0,
                     description="Peak for maximum friction force at v==0 (f0_max = "
                                 "peak*f_pos[1,2])")
    f = Variable(unit="N", description="Friction force")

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
    use_heat_port : bool, keyword-only
        Enable the connector ``heatPort`` through which ``lossPower`` leaves as heat
        (``heatPort.Q_flow = -lossPower``, MSL ``useHeatPort``).

    Input ``f_normalized``: normalized normal force 0..1 (the brake is free when <= 0).
    Variables: ``s``, ``v``, ``a``, ``f`` brake force [N], ``mu``, ``fn`` [N],
    ``lossPower`` [W] and the mode variables of :class:`PartialFriction`.
    """

    peak = Parameter(1.0, min=1.0,
                     description="Peak for maximum value of mu at v==0 (mu0_max = "
                                 "peak*mu_pos[1,2])")
    cgeo = Parameter(1.0, min=0.0,
                     description="Geometry constant containing friction distribution assumption")
    fn_max = Parameter(1.0, unit="N", min=0.0, description="Maximum normal force")
    f = Variable(unit="N", description="Brake friction force")
    mu = Variable(description="Friction coefficient")
    fn = Variable(unit="N", description="Normal force (=fn_max*f_normalized)")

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


class MassWithStopAndFriction(PartialElementaryConditionalHeatPortWithoutT, PartialFriction,
                              PartialRigid):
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
    use_heat_port : bool, keyword-only
        Enable the connector ``heatPort`` through which ``lossPower`` leaves as heat
        (``heatPort.Q_flow = -lossPower``, MSL ``useHeatPort``).

    Variables: ``s`` (a state), ``v`` (a state), ``a``, ``f`` friction force [N],
    ``stopped`` (-1 at the left stop, 0 none, +1 at the right stop), ``lossPower`` and the
    mode variables of :class:`PartialFriction`.
    """

    s = Variable(0.0, unit="m", state_select=StateSelect.always,
                 description="Absolute position of center of component")
    v = Variable(0.0, unit="m/s", state_select=StateSelect.always,
                 description="Absolute velocity of flange_a and flange_b")
    a = Variable(0.0, unit="m/s2", description="Absolute acceleration of flange_a and flange_b")
    m = Parameter(1.0, unit="kg", min=0.0, description="Mass")
    smax = Parameter(25.0, unit="m", description="Right stop for (right end of) sliding mass")
    smin = Parameter(-25.0, unit="m", description="Left stop for (left end of) sliding mass")
    F_prop = Parameter(1.0, unit="N.s/m", min=0.0, description="Velocity dependent friction")
    F_Coulomb = Parameter(5.0, unit="N", description="Constant friction: Coulomb force")
    F_Stribeck = Parameter(10.0, unit="N", description="Stribeck effect")
    fexp = Parameter(2.0, unit="s/m", min=0.0, description="Exponential decay")
    f = Variable(unit="N",
                 description="Friction force (positive, if directed in opposite direction of "
                             "v_rel)")
    stopped = Discrete(0.0,
                       description="Mode of stop (-1: hard stop at flange_a, 0: no stop, +1: "
                                   "hard stop at flange_b")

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


class RollingResistance(PartialForce):
    """Rolling resistance of a wheel: ``f = Cr*fWeight*cos(atan(inclination))*sign(v)``.

    ``f`` (= flange.f) opposes the velocity ``v`` of the flange with respect to the
    support; below ``|v| < v0`` the sign is regularised (``reg``), so the force vanishes
    at rest and the element never sticks.

    Parameters
    ----------
    fWeight : float
        Wheel load due to gravity [N] (the normal force on level ground).
    CrConstant : float
        Constant rolling resistance coefficient, >= 0 (used unless ``use_cr_input``).
    inclinationConstant : float
        Constant inclination = tan(angle) (used unless ``use_inclination_input``): the
        normal force is ``fWeight*cos(atan(inclination))``.
    v0 : float
        Regularization below v0 [m/s], > 0.
    reg : {"Exp", "Sine", "Linear", "CoSine"}, keyword-only
        Type of regularization (MSL ``Modelica.Blocks.Types.Regularization``); ``"Exp"``
        (default) is ``2/(1 + exp(-v/(0.01*v0))) - 1``, ``"Linear"`` is ``v/v0`` for
        ``|v| < v0``.
    use_cr_input : bool, keyword-only
        Enable the signal input ``cr`` for the rolling resistance coefficient.
    use_inclination_input : bool, keyword-only
        Enable the signal input ``inclination`` (= tan(angle)), e.g. a road profile.
    use_support : bool, keyword-only
        Enable the support flange (otherwise grounded).

    Variables: ``s`` [m], ``v`` [m/s], ``f`` [N], ``f_nominal`` [N] (the unregularised
    force ``-Cr*fWeight*cos(atan(inclination))``).
    """

    fWeight = Parameter(0.0, unit="N", description="Wheel load due to gravity")
    CrConstant = Parameter(0.01, min=0.0, description="Constant rolling resistance coefficient")
    inclinationConstant = Parameter(0.0, description="Constant inclination = tan(angle)")
    v0 = Parameter(0.1, unit="m/s", min=2.220446049250313e-16,
                   description="Regularization below v0")
    v = Variable(unit="m/s", description="Velocity of flange with respect to support (= der(s))")
    f_nominal = Variable(unit="N", description="Nominal rolling resistance without regularization")

    def __init__(self, *, reg="Exp", use_cr_input=False, use_inclination_input=False,
                 use_support=False, **kwargs):
        super().__init__(use_support=use_support, **kwargs)
        self.reg = check_regularization(self, reg)
        self.use_cr_input = bool(use_cr_input)
        self.use_inclination_input = bool(use_inclination_input)
        if self.use_cr_input:
            self.cr = RealInput("Rolling resistance coefficient")
        if self.use_inclination_input:
            self.inclination = RealInput("Inclination=tan(angle)")

    def equations(self):
        cr = self.cr if self.use_cr_input else self.CrConstant
        inclination = self.inclination if self.use_inclination_input else self.inclinationConstant
        return super().equations() + [
            self.v == der(self.s),
            self.f_nominal == -cr * self.fWeight * ca.cos(ca.atan(inclination)),
            self.f == -self.f_nominal * regularized_sign(self.v, self.v0, self.reg),
        ]


class Vehicle(Component):
    """Simple vehicle: mass, drive-train inertia and wheel, with drag, rolling and
    inclination resistance (MSL Translational.Components.Vehicle).

    ``flangeR`` (the drive shaft) turns ``inertia`` (J), which rolls ``idealRollingWheel``
    (radius R) on ``mass`` (m); ``flangeT`` is the mass's free flange (e.g. for a trailer).
    On the mass act ``fDrag`` (``Cd*A*rho*(v - vWind)^2/2`` against the air speed, the
    wind from ``windSpeed``), ``fRoll`` (a :class:`RollingResistance` with
    ``fWeight = m*g`` and linear regularization below ``vReg``) and ``fGrav`` (the
    downhill force ``-m*g*sin(atan(inclination))``). As in MSL the sub-components'
    parameters are bound to the vehicle's (``mass.m = m``, ``fRoll.fWeight = m*g``,
    ``gravForceGain.k = -m*g``, ...): a run sets ``"vehicle.m"`` and they follow. MSL has
    no defaults for m, J and R; these are 1000 kg, 1 kg.m2 and 0.3 m.

    Parameters
    ----------
    m : float
        Total mass of vehicle [kg], >= 0.
    g : float
        Constant gravity acceleration [m/s2] (default g_n = 9.80665).
    J : float
        Total rotational inertia of drive train [kg.m2], >= 0.
    R : float
        Wheel radius [m].
    A : float
        Cross section of vehicle [m2].
    Cd : float
        Drag resistance coefficient.
    rho : float
        Density of air [kg/m3].
    use_wind_input : bool, keyword-only
        Enable the signal input ``vWind`` [m/s]; otherwise the wind is ``vWindConstant``.
    vWindConstant : float
        Constant wind velocity [m/s].
    use_cr_input : bool, keyword-only
        Enable the signal input ``cr``; otherwise the coefficient is ``CrConstant``.
    CrConstant : float
        Constant rolling resistance coefficient, >= 0.
    vReg : float
        Velocity for regularization around 0 [m/s], > 0.
    use_inclination_input : bool, keyword-only
        Enable the signal input ``inclination`` (= tan(angle)); otherwise
        ``inclinationConstant``.
    inclinationConstant : float
        Constant inclination = tan(angle).

    Variables: ``s`` position [m], ``v`` velocity [m/s] and ``a`` acceleration [m/s2] of
    the vehicle (those of ``mass``); ``Vehicle(v=20.0)`` starts it at 20 m/s.
    """

    m = Parameter(1000.0, unit="kg", min=0.0, description="Total mass of vehicle")
    g = Parameter(G_N, unit="m/s2", description="Constant gravity acceleration")
    J = Parameter(1.0, unit="kg.m2", min=0.0, description="Total rotational inertia of drive train")
    R = Parameter(0.3, unit="m", description="Wheel radius")
    A = Parameter(1.0, unit="m2", description="Cross section of vehicle")
    Cd = Parameter(0.5, description="Drag resistance coefficient")
    rho = Parameter(1.2, unit="kg/m3", description="Density of air")
    vWindConstant = Parameter(0.0, unit="m/s", description="Constant wind velocity")
    CrConstant = Parameter(0.015, min=0.0, description="Constant rolling resistance coefficient")
    vReg = Parameter(1e-3, unit="m/s", min=2.220446049250313e-16,
                     description="Velocity for regularization around 0")
    inclinationConstant = Parameter(0.0, description="Constant inclination = tan(angle)")
    # MSL's protected constant vRef: a parameter here, as casadi numbers carry no unit; the
    # drag f_nominal*(v/v_nominal)^2 does not depend on its value.
    vRef = Parameter(1.0, unit="m/s", min=2.220446049250313e-16,
                     description="Reference velocity for air drag")
    s = Variable(0.0, unit="m", description="Position of vehicle")
    v = Variable(0.0, unit="m/s", description="Velocity of vehicle")
    a = Variable(unit="m/s2", description="Acceleration of vehicle")

    def __init__(self, *, use_wind_input=False, use_cr_input=False,
                 use_inclination_input=False, **kwargs):
        super().__init__(**kwargs)
        self.flangeT = Flange("Translational flange")
        self.flangeR = _rotational.Flange("Rotational flange")
        self.mass = Mass(m=self.m)
        self.inertia = _rotational.Inertia(J=self.J)
        # Imported here: library.conversion imports this package's interfaces, so a
        # module-level import would be circular when conversion is imported first.
        from ..conversion import IdealRollingWheel
        self.idealRollingWheel = IdealRollingWheel(radius=self.R)
        self.fDrag = QuadraticSpeedDependentForce(
            f_nominal=-self.Cd * self.A * self.rho * self.vRef ** 2 / 2,
            v_nominal=self.vRef, force_direction=False, use_support=True)
        self.windSpeed = Speed()
        self.fRoll = RollingResistance(
            fWeight=self.m * self.g, CrConstant=self.CrConstant,
            inclinationConstant=self.inclinationConstant, v0=self.vReg, reg="Linear",
            use_cr_input=use_cr_input, use_inclination_input=use_inclination_input)
        self.fGrav = Force()
        self.atan = _signals.Atan()
        self.sin = _signals.Sin()
        self.gravForceGain = _signals.Gain(k=-self.m * self.g)
        connect(self.flangeR, self.inertia.flange_a)
        connect(self.inertia.flange_b, self.idealRollingWheel.flangeR)
        connect(self.idealRollingWheel.flangeT, self.mass.flange_a)
        connect(self.mass.flange_b, self.flangeT)
        for force in (self.fDrag, self.fRoll, self.fGrav):
            connect(self.mass.flange_b, force.flange)
        connect(self.fDrag.support, self.windSpeed.flange)
        connect(self.atan.y, self.sin.u)
        connect(self.sin.y, self.gravForceGain.u)
        connect(self.gravForceGain.y, self.fGrav.f)
        self.use_wind_input = bool(use_wind_input)
        if self.use_wind_input:
            self.vWind = RealInput("Wind velocity", unit="m/s")
            connect(self.vWind, self.windSpeed.v_ref)
        else:
            self.constWindSpeed = _signals.Constant(k=self.vWindConstant)
            connect(self.constWindSpeed.y, self.windSpeed.v_ref)
        self.use_inclination_input = bool(use_inclination_input)
        if self.use_inclination_input:
            self.inclination = RealInput("Inclination=tan(angle)")
            connect(self.inclination, self.fRoll.inclination)
            connect(self.inclination, self.atan.u)
        else:
            self.constInclination = _signals.Constant(k=self.inclinationConstant)
            connect(self.constInclination.y, self.atan.u)
        self.use_cr_input = bool(use_cr_input)
        if self.use_cr_input:
            self.cr = RealInput("Rolling resistance coefficient")
            connect(self.cr, self.fRoll.cr)

    def equations(self):
        return super().equations() + [
            self.s == self.mass.s,
            self.v == self.mass.v,
            self.a == self.mass.a,
        ]
