"""Rotational elements with events (MSL Rotational.Components): backlash, Coulomb
friction in bearings, brakes and clutches, a freewheel, and gears with mesh efficiency and
bearing friction.

Friction elements share :class:`PartialFriction`, MSL's mode machine: ``mode`` is -1
(sliding backward), 0 (stuck), 1 (sliding forward), 2 (free, not active) or 3 (unknown,
before initialization); the Booleans ``startForward``, ``startBackward``, ``locked`` and
``free`` are reported as 0/1.
"""

import casadi as ca
import numpy as np

from acausal import (
    Component,
    Discrete,
    Parameter,
    RealInput,
    StateSelect,
    Variable,
    connect,
    der,
    initial,
    pre,
)
from acausal.errors import ParameterError

from .._friction import (
    BACKWARD,
    FORWARD,
    FREE,
    STUCK,
    UNKNOWN,
    friction_table,
    interpolate,
    mode_machine,
    sliding_value,
)
from ..thermal.interfaces import (
    PartialConditionalHeatPort,
    PartialElementaryConditionalHeatPortWithoutT,
)
from .interfaces import (
    PartialCompliantWithRelativeStates,
    PartialElementaryTwoFlangesAndSupport2,
    PartialTwoFlanges,
    Support,
)

__all__ = ["ElastoBacklash", "ElastoBacklash2", "PartialFriction", "BearingFriction",
           "Brake", "Clutch", "OneWayClutch", "LossyGear", "Gearbox"]

#: Backlash below which the element is a plain spring-damper (MSL ``bEps``): avoids an
#: endless sequence of state events for b = 0.
B_EPS = 1e-10


class _PartialBacklash(PartialElementaryConditionalHeatPortWithoutT,
                       PartialCompliantWithRelativeStates):
    """Spring-damper in series with a backlash of total width ``b`` (MSL's ElastoBacklash
    parameters and the characteristic used during initialization)."""

    c = Parameter(1.0e5, unit="N.m/rad", min=1e-60, description="Spring constant (c > 0 required)")
    d = Parameter(0.0, unit="N.m.s/rad", min=0.0, description="Damping constant")
    b = Parameter(0.0, unit="rad", min=0.0, description="Total backlash")
    phi_rel0 = Parameter(0.0, unit="rad", description="Unstretched spring angle")
    tau_c = Variable(unit="N.m", description="Spring torque")
    tau_d = Variable(unit="N.m", description="Damping torque")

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
    use_heat_port : bool, keyword-only
        Enable the connector ``heatPort`` through which ``lossPower`` leaves as heat
        (``heatPort.Q_flow = -lossPower``, MSL ``useHeatPort``).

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


class _Units:
    """MSL's protected unit constants of the friction elements; min = max pins them (they
    only carry the units of the path parameter ``sa``)."""

    unit_torque = Parameter(1.0, unit="N.m", min=1.0, max=1.0, description="Unit torque (constant)")
    unit_angular_acceleration = Parameter(1.0, unit="rad/s2", min=1.0, max=1.0,
                                          description="Unit angular acceleration (constant)")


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

    w_small = Parameter(1.0e10, unit="rad/s", min=0.0,
                        description="Relative angular velocity near to zero if jumps due to a "
                                    "reinit(..) of the velocity can occur")
    unit_torque = _Units.unit_torque
    unit_angular_acceleration = _Units.unit_angular_acceleration
    unit_angular_velocity = Parameter(1.0, unit="rad/s", min=1.0, max=1.0,
                                      description="Unit angular velocity (constant: friction "
                                                  "tables take w in rad/s)")
    w_relfric = Variable(unit="rad/s",
                         description="Relative angular velocity between frictional surfaces")
    a_relfric = Variable(unit="rad/s2",
                         description="Relative angular acceleration between frictional surfaces")
    tau0 = Variable(unit="N.m", description="Friction torque for w_relfric=0 and forward sliding")
    tau0_max = Variable(unit="N.m",
                        description="Maximum friction torque for w_relfric=0 and locked")
    free = Discrete(0.0, description="= true, if frictional element is not active")
    sa = Variable(0.0, description="Path parameter of friction characteristic tau = f(a_relfric)")
    startForward = Discrete(0.0, description="= true, if w_relfric=0 and start of forward sliding")
    startBackward = Discrete(0.0,
                             description="= true, if w_relfric=0 and start of backward sliding")
    locked = Discrete(0.0, description="= true, if w_rel=0 and not sliding")
    mode = Discrete(float(UNKNOWN), min=-1, max=3,
                    description="Mode of friction (-1: backward sliding, 0: stuck, 1: forward "
                                "sliding, 2: inactive, 3: unknown)")

    def equations(self):
        return super().equations() + mode_machine(
            self, self.w_relfric, self.a_relfric, self.tau0, self.tau0_max, self.w_small,
            self.unit_torque, self.unit_angular_acceleration)


class _SupportFriction(PartialElementaryConditionalHeatPortWithoutT, PartialFriction,
                       PartialElementaryTwoFlangesAndSupport2):
    """Friction between the rigidly coupled flanges and the support."""

    phi = Variable(unit="rad",
                   description="Angle between shaft flanges (flange_a, flange_b) and support")
    w = Variable(unit="rad/s", description="Absolute angular velocity of flange_a and flange_b")
    a = Variable(unit="rad/s2",
                 description="Absolute angular acceleration of flange_a and flange_b")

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
    use_heat_port : bool, keyword-only
        Enable the connector ``heatPort`` through which ``lossPower`` leaves as heat
        (``heatPort.Q_flow = -lossPower``, MSL ``useHeatPort``).
    """

    peak = Parameter(1.0, min=1.0,
                     description="Peak for maximum friction torque at w==0 (tau0_max = "
                                 "peak*tau_pos[1,2])")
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

    peak = Parameter(1.0, min=1.0,
                     description="Peak for maximum value of mu at w==0 (mu0_max = "
                                 "peak*mu_pos[1,2])")
    # MSL declares cgeo without a unit; torque = cgeo*mu*fn makes it a length (an
    # effective friction radius).
    cgeo = Parameter(1.0, unit="m", min=0.0,
                     description="Geometry constant containing friction distribution assumption")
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
    use_heat_port : bool, keyword-only
        Enable the connector ``heatPort`` through which ``lossPower`` leaves as heat
        (``heatPort.Q_flow = -lossPower``, MSL ``useHeatPort``).

    Input ``f_normalized``: normalized normal force 0..1 (the brake is free when <= 0).
    """

    tau = Variable(unit="N.m", description="Brake friction torque")

    def __init__(self, *, mu_pos=((0.0, 0.5),), **kwargs):
        super().__init__(**kwargs)
        self._add_normal_force(mu_pos, "Brake")

    def equations(self):
        return super().equations() + self._friction_law(self.w)


class Clutch(_NormalForce, PartialElementaryConditionalHeatPortWithoutT, PartialFriction,
             PartialCompliantWithRelativeStates):
    """Clutch based on Coulomb friction between its two flanges.

    Parameters are those of :class:`Brake` (without support); the friction acts on the
    relative angular velocity ``w_rel = der(phi_rel)``, which is preferred as a state
    together with ``phi_rel``.

    MSL 4.0 interpolates ``-mu_pos(w_rel)`` (not ``-mu_pos(-w_rel)``) while starting to
    slide backward; with ``w_rel`` ~ 0 at that instant both are ``-mu0`` and this
    implementation uses the point-symmetric branch throughout.
    """

    def __init__(self, *, mu_pos=((0.0, 0.5),), **kwargs):
        super().__init__(**kwargs)
        self._add_normal_force(mu_pos, "Clutch")

    def equations(self):
        return super().equations() + [
            self.w_relfric == self.w_rel,
            self.a_relfric == self.a_rel,
            self.lossPower == self.tau * self.w_relfric,
        ] + self._friction_law(self.w_rel)


class OneWayClutch(_NormalForce, _Units, PartialElementaryConditionalHeatPortWithoutT,
                   PartialCompliantWithRelativeStates):
    """Freewheel in parallel with a clutch: the flanges lock when ``w_rel`` would become
    negative and separate freely (or against the clutch friction) when ``w_rel > 0``.

    While stuck the element transmits any torque ``tau = sa`` that holds ``w_rel`` at 0 or
    pushes it negative; it starts sliding forward when ``sa`` exceeds ``tau0_max`` (the
    clutch's breakaway torque, or a tiny ``1e-4*mu0*cgeo*fn_max`` when disengaged). Sliding
    forward, the clutch torque is ``mu(w_rel)*cgeo*fn``; when ``w_rel`` returns to 0 the
    flanges lock again. There is no backward sliding, so MSL's OneWayClutch has neither
    ``startBackward`` nor ``mode``: its states are ``startForward``, ``locked`` and
    ``stuck``.

    Parameters
    ----------
    mu_pos : array_like, keyword-only
        Positive sliding friction coefficient as rows ``[w_rel, mu]`` (relative angular
        velocity [rad/s] >= 0), interpolated linearly, extrapolated through the last two
        rows. Default ``[[0, 0.5]]``.
    peak : float
        Peak for maximum value of mu at w_rel == 0 (``tau0_max = max(peak, 1 + 1e-4)*tau0``),
        >= 1.
    cgeo : float
        Geometry constant containing friction distribution assumption [m] (clutch torque
        = cgeo*mu*fn), >= 0.
    fn_max : float
        Maximum normal force [N], >= 0.
    w_small : float
        Relative angular velocity [rad/s] above which a stuck element starts sliding at
        once (after a reinit of the velocity); MSL's default 1e10 disables this.
    use_heat_port : bool, keyword-only
        Enable the connector ``heatPort`` through which ``lossPower`` leaves as heat
        (``heatPort.Q_flow = -lossPower``, MSL ``useHeatPort``).

    Input ``f_normalized``: normalized normal force 0..1 (the clutch is disengaged when
    <= 0). Variables: ``u`` (= f_normalized), ``mu``, ``fn`` [N], ``tau0``, ``tau0_max``
    [N.m], ``sa``, ``lossPower`` [W] (0 while stuck), the Booleans (0/1) ``free``,
    ``startForward``, ``locked``, ``stuck`` (= locked or w_rel <= 0), and those of
    :class:`~library.rotational.interfaces.PartialCompliantWithRelativeStates`.
    """

    #: MSL's relative hysteresis eps0 of the breakaway torque.
    EPS0 = 1.0e-4
    #: w_rel [rad/s] below which the freewheel turns backward, an error (MSL: "initial
    #: values have to be chosen such that the relative speed >= 0"); the events leave
    #: ~1e-12 where it locks.
    W_TOLERANCE = 1e-8

    w_small = Parameter(1.0e10, unit="rad/s", min=0.0,
                        description="Relative angular velocity near to zero if jumps due to a "
                                    "reinit(..) of the velocity can occur")
    unit_angular_velocity = PartialFriction.unit_angular_velocity
    u = Variable(description="Normalized force input signal (0..1)")
    tau0 = Variable(unit="N.m", description="Friction torque for w=0 and sliding")
    tau0_max = Variable(unit="N.m", description="Maximum friction torque for w=0 and locked")
    sa = Variable(0.0, description="Path parameter of tau = f(a_rel) Friction characteristic")
    free = Discrete(0.0, description="= true, if frictional element is not active")
    startForward = Discrete(0.0,
                            description="= true, if w_rel=0 and start of forward sliding or "
                                        "w_rel > w_small")
    locked = Discrete(0.0, description="= true, if w_rel=0 and not sliding")
    stuck = Discrete(0.0, description="w_rel=0 (locked or start forward sliding)")

    def __init__(self, *, mu_pos=((0.0, 0.5),), **kwargs):
        super().__init__(**kwargs)
        self._add_normal_force(mu_pos, "OneWayClutch")

    def equations(self):
        and_, or_ = ca.logic_and, ca.logic_or
        mu0 = interpolate(self.mu_pos, 0.0)
        peak2 = ca.fmax(self.peak, 1 + self.EPS0)
        tau0_max_low = self.EPS0 * mu0 * self.cgeo * self.fn_max
        sa_torque = self.sa * self.unit_torque
        start_forward = or_(
            and_(pre(self.stuck), or_(or_(
                self.event(sa_torque > self.tau0_max),
                and_(pre(self.startForward), self.event(sa_torque > self.tau0))),
                self.event(self.w_rel > self.w_small))),
            and_(initial, self.event(self.w_rel > 0)))
        self.assert_(self.w_rel >= -self.W_TOLERANCE,
                     "the relative speed w_rel of a one-way clutch is negative: a freewheel "
                     "cannot turn backward (MSL: start values must give w_rel >= 0)")
        return super().equations() + [
            self.u == self.f_normalized,
            self.free == self.event(self.u <= 0),
            self.fn == ca.if_else(self.free, 0, self.fn_max * self.u),
            self.tau0 == mu0 * self.cgeo * self.fn,
            self.tau0_max == ca.if_else(self.free, tau0_max_low, peak2 * self.tau0),
            self.startForward == start_forward,
            self.locked == and_(pre(self.stuck), ca.logic_not(self.startForward)),
            # MSL interpolates mu_pos at w_rel itself: the clutch only slides forward.
            self.mu == interpolate(self.mu_pos, self.w_rel / self.unit_angular_velocity),
            self.a_rel == self.unit_angular_acceleration * ca.if_else(
                self.locked, 0, self.sa - self.tau0 / self.unit_torque),
            self.tau == ca.if_else(self.locked, sa_torque, ca.if_else(
                self.free, 0, self.mu * self.cgeo * self.fn)),
            self.stuck == or_(self.locked, self.event(self.w_rel <= 0)),
            self.lossPower == ca.if_else(self.stuck, 0, self.tau * self.w_rel),
        ]


#: Tolerance of MSL's isEqual(eta, 1.0, Modelica.Constants.eps).
_EPS = float(np.finfo(float).eps)


def _loss_columns(table, what="LossyGear.loss_table"):
    """Check a LossyGear table and return its four characteristics.

    Parameters
    ----------
    table : array_like
        Rows ``[w, eta_mf1, eta_mf2, tau_bf1, tau_bf2]``: angular velocity [rad/s] >= 0 of
        flange_a (strictly increasing), mesh efficiencies 0 < eta <= 1 when flange_a /
        flange_b drives, and the bearing friction torques [N.m] with respect to flange_a in
        both cases (MSL ``lossTable``).
    what : str
        Name used in error messages.

    Returns
    -------
    tuple
        ``(ideal, [eta_mf1, eta_mf2, tau_bf1, tau_bf2])``: whether the table is MSL's
        lossless ``[[0, 1, 1, 0, 0]]``, and each column as a ``[[w, value], ...]`` table for
        :func:`~library._friction.interpolate`.
    """
    arr = np.atleast_2d(np.asarray(table, dtype=float))
    if arr.ndim != 2 or arr.shape[1] != 5 or arr.shape[0] < 1:
        raise ParameterError(f"{what} must have rows [w, eta_mf1, eta_mf2, tau_bf1, tau_bf2], "
                             f"got shape {np.shape(table)}")
    columns = [friction_table(arr[:, [0, k]], what) for k in range(1, 5)]
    if np.any(arr[:, 0] < 0):
        raise ParameterError(f"{what}: the speeds (first column) must be >= 0, since the "
                             "table is interpolated at |w|")
    if np.any(arr[:, 1:3] <= 0) or np.any(arr[:, 1:3] > 1):
        raise ParameterError(f"{what}: mesh efficiencies must be in (0, 1], got "
                             f"{arr[:, 1:3].tolist()}")
    ideal = arr.shape == (1, 5) and np.array_equal(arr, [[0, 1, 1, 0, 0]])
    return ideal, columns


class LossyGear(_Units, PartialElementaryConditionalHeatPortWithoutT,
                PartialElementaryTwoFlangesAndSupport2):
    """Gear with mesh efficiency and bearing friction; it can stick (``phi_a = ratio*phi_b``).

    The torque loss ``tauLoss`` enters the balance ``0 = flange_b.tau + ratio*(flange_a.tau -
    tauLoss)``. Rolling, it is ``(1 - eta_mf1)*flange_a.tau + tau_bf1`` while flange_a
    drives forward (``tau_eta >= 0``) and ``(1 - 1/eta_mf2)*flange_a.tau + tau_bf2`` while
    flange_b drives, with the signs mirrored rolling backward; so a driving flange_a
    delivers ``eta_mf1*ratio*flange_a.tau`` at flange_b (less the bearing friction). At
    ``w_a = 0`` the gear is stuck and ``tauLoss = sa`` holds it until ``sa`` leaves
    ``[tauLossMin_m, tauLossMax_p]``, the losses evaluated at w = 0: MSL's LossyGear mode
    machine (``mode``: -1 rolling backward, 0 stuck, 1 rolling forward, 2 free, when the
    table is the lossless ``[[0, 1, 1, 0, 0]]``).

    Parameters
    ----------
    ratio : float
        Transmission ratio (flange_a.phi/flange_b.phi), nonzero.
    loss_table : array_like, keyword-only
        MSL ``lossTable``: rows ``[w, eta_mf1, eta_mf2, tau_bf1, tau_bf2]`` interpolated
        linearly at ``|w_a|`` [rad/s] and extrapolated through the last two rows; see
        Default ``[[0, 1, 1, 0, 0]]`` (ideal gear).
    use_support : bool, keyword-only
        Enable the support flange, which takes the reaction torque.
    use_heat_port : bool, keyword-only
        Enable the connector ``heatPort`` through which ``lossPower`` leaves as heat
        (``heatPort.Q_flow = -lossPower``, MSL ``useHeatPort``).

    Variables (MSL names): ``phi_a``, ``phi_b`` [rad], ``w_a`` [rad/s], ``a_a`` [rad/s2],
    ``sa``, ``eta_mf1``, ``eta_mf2``, the torques [N.m] ``tau_bf_a``, ``tau_eta``,
    ``tau_bf1``, ``tau_bf2``, ``quadrant1`` .. ``quadrant4``, ``quadrant1_p``,
    ``quadrant2_p``, ``quadrant3_m``, ``quadrant4_m``, ``tauLoss``, ``tauLossMax``,
    ``tauLossMin``, ``tauLossMax_p``, ``tauLossMin_m``, ``tau_eta_p``, ``tau_eta_m``,
    ``lossPower`` [W], the Booleans (0/1) ``tau_aPos``, ``tau_etaPos``, ``startForward``,
    ``startBackward``, ``locked``, ``ideal`` and the Integer ``mode``. MSL's
    ``interpolation_result`` matrix is not repeated: its entries are ``eta_mf1``,
    ``eta_mf2``, ``tau_bf1``, ``tau_bf2``.
    """

    ratio = Parameter(1.0, description="Transmission ratio (flange_a.phi/flange_b.phi)")
    unit_angular_velocity = PartialFriction.unit_angular_velocity
    phi_a = Variable(unit="rad", description="Angle between left shaft flange and support")
    phi_b = Variable(unit="rad", description="Angle between right shaft flange and support")
    sa = Variable(0.0, description="Path parameter for acceleration and torque loss")
    w_a = Variable(unit="rad/s", description="Angular velocity of flange_a with respect to support")
    a_a = Variable(unit="rad/s2",
                   description="Angular acceleration of flange_a with respect to support")
    eta_mf1 = Variable(description="Mesh efficiency in case that flange_a is driving")
    eta_mf2 = Variable(description="Mesh efficiency in case that flange_b is driving")
    tau_bf_a = Variable(unit="N.m", description="Bearing friction torque on flange_a side")
    tau_eta = Variable(unit="N.m",
                       description="Torque that determines the driving side (= if forwardSliding "
                                   "then flange_a.tau-tau_bf_a else if backwardSliding then "
                                   "flange_a.tau+tau_bf_a else flange_a.tau)")
    tau_bf1 = Variable(unit="N.m",
                       description="Absolute resultant bearing friction torque with respect to "
                                   "flange_a in case that flange_a is driving (= "
                                   "|tau_bf_a*eta_mf1 + tau_bf_b/i|)")
    tau_bf2 = Variable(unit="N.m",
                       description="Absolute resultant bearing friction torque with respect to "
                                   "flange_a in case that flange_b is driving (= "
                                   "|tau_bf_a/eta_mf2 + tau_bf_b/i|)")
    quadrant1 = Variable(unit="N.m", description="Torque loss if w_a > 0 and flange_a.tau >= 0")
    quadrant2 = Variable(unit="N.m", description="Torque loss if w_a > 0 and flange_a.tau < 0")
    quadrant3 = Variable(unit="N.m", description="Torque loss if w_a < 0 and flange_a.tau >= 0")
    quadrant4 = Variable(unit="N.m", description="Torque loss if w_a < 0 and flange_a.tau < 0")
    quadrant1_p = Variable(unit="N.m",
                           description="Torque loss at w_a = 0+ to determine driving side "
                                       "(flange_a.tau >= 0)")
    quadrant2_p = Variable(unit="N.m",
                           description="Torque loss at w_a = 0+ to determine driving side "
                                       "(flange_a.tau < 0)")
    quadrant3_m = Variable(unit="N.m",
                           description="Torque loss at w_a = 0- to determine driving side "
                                       "(flange_a.tau >=0)")
    quadrant4_m = Variable(unit="N.m",
                           description="Torque loss at w_a = 0- to determine driving side "
                                       "(flange_a.tau < 0)")
    tauLoss = Variable(unit="N.m",
                       description="Torque loss due to friction in the gear teeth and in the "
                                   "bearings")
    tauLossMax = Variable(unit="N.m", description="Torque loss for positive speed")
    tauLossMin = Variable(unit="N.m", description="Torque loss for negative speed")
    tauLossMax_p = Variable(unit="N.m", description="Torque loss for positive speed")
    tauLossMin_m = Variable(unit="N.m", description="Torque loss for negative speed")
    tau_aPos = Discrete(1.0,
                        description="Only for backwards compatibility (was previously: true, if "
                                    "torque of flange_a is not negative)")
    tau_etaPos = Discrete(1.0, description="= true, if torque tau_eta is not negative")
    startForward = Discrete(0.0, description="= true, if starting to roll forward")
    startBackward = Discrete(0.0, description="= true, if starting to roll backward")
    locked = Discrete(0.0, description="= true, if gear is locked")
    ideal = Discrete(0.0,
                     description="= true, if losses are neglected (that is lossTable = [0, 1, 1, "
                                 "0, 0])")
    mode = Discrete(float(FREE), min=-1, max=3,
                    description="Mode of friction element (unknown, not active, forward/backward "
                                "rolling, stuck)")
    tau_eta_p = Variable(unit="N.m", description="tau_eta assuming positive omega")
    tau_eta_m = Variable(unit="N.m", description="tau_eta assuming negative omega")

    def __init__(self, *, loss_table=((0.0, 1.0, 1.0, 0.0, 0.0),), use_support=False,
                 **kwargs):
        super().__init__(use_support=use_support, **kwargs)
        if self.quantity("ratio").value == 0:
            raise ParameterError("LossyGear.ratio may not be zero")
        self.is_ideal, self.loss_columns = _loss_columns(loss_table)

    def _bearing_split(self, eta1, eta2, bf1, bf2):
        """tau_bf_a from tau_bf1 = eta1*tau_bf_a + tau_bf_b/ratio and tau_bf2 = tau_bf_a/eta2
        + tau_bf_b/ratio; with eta1 = eta2 = 1 they do not separate and MSL takes half."""
        lossless = ca.logic_and(ca.fabs(eta1 - 1) <= _EPS, ca.fabs(eta2 - 1) <= _EPS)
        return ca.if_else(lossless, bf1 / 2,
                          (bf1 - bf2) / ca.if_else(lossless, 1, eta1 - 1 / eta2))

    def equations(self):
        and_, or_, not_ = ca.logic_and, ca.logic_or, ca.logic_not
        ideal = ca.SX(float(self.is_ideal))
        eta1_tab, eta2_tab, bf1_tab, bf2_tab = self.loss_columns
        eta1_0, eta2_0 = interpolate(eta1_tab, 0.0), interpolate(eta2_tab, 0.0)
        bf1_0, bf2_0 = abs(interpolate(bf1_tab, 0.0)), abs(interpolate(bf2_tab, 0.0))
        bf_a_0 = float(ca.evalf(self._bearing_split(eta1_0, eta2_0, bf1_0, bf2_0)))
        # The table's speeds are in rad/s, its bearing torques in N.m (MSL's lossTable).
        speed = ca.fabs(self.w_a) / self.unit_angular_velocity
        tau_a = self.flange_a.tau
        pm = pre(self.mode)
        rolling_forward = or_(self.startForward, pm == FORWARD)
        moving_forward = self.event(self.w_a > 0)
        moving_backward = self.event(self.w_a < 0)
        unit = self.unit_torque
        return super().equations() + [
            self.ideal == ideal,
            self.eta_mf1 == (1 if self.is_ideal else interpolate(eta1_tab, speed)),
            self.eta_mf2 == (1 if self.is_ideal else interpolate(eta2_tab, speed)),
            self.tau_bf1 == (0 if self.is_ideal
                             else unit * ca.fabs(interpolate(bf1_tab, speed))),
            self.tau_bf2 == (0 if self.is_ideal
                             else unit * ca.fabs(interpolate(bf2_tab, speed))),
            self.tau_bf_a == self._bearing_split(self.eta_mf1, self.eta_mf2, self.tau_bf1,
                                                 self.tau_bf2),
            self.phi_a == self.flange_a.phi - self.phi_support,
            self.phi_b == self.flange_b.phi - self.phi_support,
            self.phi_a == self.ratio * self.phi_b,
            0 == self.flange_b.tau + self.ratio * (tau_a - self.tauLoss),
            self.w_a == der(self.phi_a),
            self.a_a == der(self.w_a),
            self.tau_eta_p == tau_a - bf_a_0,
            self.tau_eta_m == tau_a + bf_a_0,
            # The losses at w = 0 decide between sticking and rolling; their choice of the
            # driving side is noEvent in MSL.
            self.quadrant1_p == (1 - eta1_0) * tau_a + bf1_0,
            self.quadrant2_p == (1 - 1 / eta2_0) * tau_a + bf2_0,
            self.tauLossMax_p == ca.if_else(self.tau_eta_p > 0, self.quadrant1_p,
                                            self.quadrant2_p),
            self.quadrant4_m == (1 - 1 / eta2_0) * tau_a - bf2_0,
            self.quadrant3_m == (1 - eta1_0) * tau_a - bf1_0,
            self.tauLossMin_m == ca.if_else(self.tau_eta_m > 0, self.quadrant4_m,
                                            self.quadrant3_m),
            self.quadrant1 == (1 - self.eta_mf1) * tau_a + self.tau_bf1,
            self.quadrant2 == (1 - 1 / self.eta_mf2) * tau_a + self.tau_bf2,
            self.quadrant4 == (1 - 1 / self.eta_mf2) * tau_a - self.tau_bf2,
            self.quadrant3 == (1 - self.eta_mf1) * tau_a - self.tau_bf1,
            self.tau_eta == ca.if_else(or_(ideal, self.locked), tau_a, ca.if_else(
                rolling_forward, tau_a - self.tau_bf_a, tau_a + self.tau_bf_a)),
            self.tau_etaPos == self.event(self.tau_eta >= 0),
            self.tau_aPos == self.tau_etaPos,
            self.tauLossMax == ca.if_else(self.tau_etaPos, self.quadrant1, self.quadrant2),
            self.tauLossMin == ca.if_else(self.tau_etaPos, self.quadrant4, self.quadrant3),
            self.startForward == or_(
                and_(pm == STUCK, self.event(self.sa > self.tauLossMax_p / unit)),
                and_(initial, moving_forward)),
            self.startBackward == or_(
                and_(pm == STUCK, self.event(self.sa < self.tauLossMin_m / unit)),
                and_(initial, moving_backward)),
            self.locked == not_(or_(or_(ideal, or_(pm == FORWARD, self.startForward)),
                                    or_(pm == BACKWARD, self.startBackward))),
            self.tauLoss == ca.if_else(ideal, 0, ca.if_else(
                self.locked, self.sa * unit, ca.if_else(
                    rolling_forward, self.tauLossMax, self.tauLossMin))),
            self.a_a == self.unit_angular_acceleration * ca.if_else(
                self.locked, 0, self.sa - self.tauLoss / unit),
            # Depends on pre(mode), not on mode: the configuration is fixed in one step.
            self.mode == ca.if_else(ideal, FREE, ca.if_else(
                and_(rolling_forward, moving_forward), FORWARD, ca.if_else(
                    and_(or_(pm == BACKWARD, self.startBackward), moving_backward),
                    BACKWARD, STUCK))),
            self.lossPower == self.tauLoss * self.w_a,
        ]


class Gearbox(PartialConditionalHeatPort, PartialTwoFlanges):
    """Realistic gearbox: a :class:`LossyGear` (mesh efficiency, bearing friction, sticking)
    in series with an :class:`ElastoBacklash` (gear elasticity, damping and backlash).

    ``flange_a`` drives ``lossyGear``, whose ``flange_b`` drives ``elastoBacklash``
    (``phi_rel0 = 0``) up to ``flange_b``. As in MSL the sub-components' parameters are
    bound to the gearbox's (``lossyGear.ratio = ratio``, ``elastoBacklash.c = c``, ...): a
    run sets ``"gearbox.ratio"``, ``"gearbox.c"`` etc.

    Parameters
    ----------
    ratio : float
        Transmission ratio (flange_a.phi/flange_b.phi), nonzero.
    loss_table : array_like, keyword-only
        Mesh efficiencies and bearing friction depending on speed, see :class:`LossyGear`.
    c : float
        Gear elasticity (spring constant) [N.m/rad], > 0.
    d : float
        Gear damping (relative damping) [N.m.s/rad], >= 0.
    b : float
        Total backlash [rad], >= 0.
    use_support : bool, keyword-only
        Enable the support flange, which takes the gear's reaction torque.
    use_heat_port : bool, keyword-only
        Enable the connector ``heatPort``, which takes the losses of ``lossyGear`` and
        ``elastoBacklash`` as heat (MSL ``useHeatPort``); otherwise they go to the
        sub-component ``fixedTemperature`` at ``T``.
    T : float
        Fixed device temperature if ``use_heat_port`` is False [K] (MSL fixes it at
        293.15 K; it does not act on the mechanics).

    Variables: ``phi_rel`` (= flange_b.phi - lossyGear.flange_b.phi) [rad], ``w_rel``
    [rad/s], ``a_rel`` [rad/s2], preferred as states (MSL ``stateSelect=prefer``).
    """

    ratio = Parameter(1.0, description="Transmission ratio (flange_a.phi/flange_b.phi)")
    c = Parameter(1.0e5, unit="N.m/rad", min=1e-60, description="Gear elasticity (spring constant)")
    d = Parameter(0.0, unit="N.m.s/rad", min=0.0, description="(relative) gear damping")
    b = Parameter(0.0, unit="rad", min=0.0, description="Total backlash")
    phi_rel = Variable(0.0, unit="rad", nominal=1e-4, state_select=StateSelect.prefer,
                       description="Relative rotation angle over gear elasticity (= flange_b.phi "
                                   "- lossyGear.flange_b.phi)")
    w_rel = Variable(0.0, unit="rad/s", state_select=StateSelect.prefer,
                     description="Relative angular velocity over gear elasticity (= der(phi_rel))")
    a_rel = Variable(0.0, unit="rad/s2",
                     description="Relative angular acceleration over gear elasticity (= "
                                 "der(w_rel))")

    def __init__(self, *, loss_table=((0.0, 1.0, 1.0, 0.0, 0.0),), use_support=False,
                 **kwargs):
        super().__init__(**kwargs)
        if self.quantity("ratio").value == 0:
            raise ParameterError("Gearbox.ratio may not be zero")
        self.use_support = bool(use_support)
        self.lossyGear = LossyGear(ratio=self.ratio, loss_table=loss_table,
                                   use_support=self.use_support, use_heat_port=True)
        self.elastoBacklash = ElastoBacklash(c=self.c, d=self.d, b=self.b, phi_rel0=0.0,
                                             use_heat_port=True)
        connect(self.flange_a, self.lossyGear.flange_a)
        connect(self.lossyGear.flange_b, self.elastoBacklash.flange_a)
        connect(self.elastoBacklash.flange_b, self.flange_b)
        if self.use_support:
            self.support = Support("Support/housing of component")
            connect(self.lossyGear.support, self.support)
        connect(self.elastoBacklash.heatPort, self.internal_heat_port)
        connect(self.lossyGear.heatPort, self.internal_heat_port)

    def equations(self):
        return super().equations() + [
            self.phi_rel == self.flange_b.phi - self.lossyGear.flange_b.phi,
            self.w_rel == der(self.phi_rel),
            self.a_rel == der(self.w_rel),
        ]
