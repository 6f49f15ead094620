"""Rotational components (MSL Rotational.Components): continuous elements without friction."""

from acausal import Component, Parameter, RealInput, StateSelect, Variable, der

from ..thermal.interfaces import PartialElementaryConditionalHeatPortWithoutT
from .interfaces import (
    Flange,
    PartialCompliant,
    PartialCompliantWithRelativeStates,
    PartialElementaryTwoFlangesAndSupport2,
    PartialTwoFlanges,
)

__all__ = ["Fixed", "Inertia", "Disc", "Spring", "Damper", "SpringDamper", "IdealGear",
           "IdealPlanetary", "RelativeStates", "InitializeFlange"]


class Fixed(Component):
    """Flange fixed in housing at a given angle.

    Parameters
    ----------
    phi0 : float
        Fixed offset angle of housing [rad].
    """

    phi0 = Parameter(0.0, unit="rad", description="Fixed offset angle of housing")

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.flange = Flange("(right) flange fixed in housing")

    def equations(self):
        return super().equations() + [self.flange.phi == self.phi0]


class Inertia(PartialTwoFlanges):
    """1D-rotational component with inertia; both flanges at angle ``phi``.

    Parameters
    ----------
    J : float
        Moment of inertia [kg.m2], >= 0.

    Variables: ``phi`` [rad], ``w = der(phi)`` [rad/s], ``a = der(w)`` [rad/s2].
    """

    J = Parameter(1.0, unit="kg.m2", min=0.0, description="Moment of inertia")
    phi = Variable(0.0, unit="rad", description="Absolute rotation angle of component")
    w = Variable(0.0, unit="rad/s",
                 description="Absolute angular velocity of component (= der(phi))")
    a = Variable(0.0, unit="rad/s2",
                 description="Absolute angular acceleration of component (= der(w))")

    def equations(self):
        return super().equations() + [
            self.phi == self.flange_a.phi,
            self.phi == self.flange_b.phi,
            self.w == der(self.phi),
            self.a == der(self.w),
            self.J * self.a == self.flange_a.tau + self.flange_b.tau,
        ]


class Disc(PartialTwoFlanges):
    """Massless disc: flanges ``delta_phi`` apart around angle ``phi``.

    Parameters
    ----------
    delta_phi : float
        Fixed rotation of left flange with respect to right flange
        (= flange_b.phi - flange_a.phi) [rad] (MSL ``deltaPhi``).
    """

    delta_phi = Parameter(0.0, unit="rad",
                          description="Fixed rotation of left flange with respect to right "
                                      "flange (= flange_b.phi - flange_a.phi)")
    phi = Variable(unit="rad", description="Absolute rotation angle of component")

    def equations(self):
        return super().equations() + [
            self.flange_a.phi == self.phi - self.delta_phi / 2,
            self.flange_b.phi == self.phi + self.delta_phi / 2,
            0 == self.flange_a.tau + self.flange_b.tau,
        ]


class Spring(PartialCompliant):
    """Linear 1D rotational spring.

    Parameters
    ----------
    c : float
        Spring constant [N.m/rad], >= 0.
    phi_rel0 : float
        Unstretched spring angle [rad].
    """

    c = Parameter(1.0e5, unit="N.m/rad", min=0.0, description="Spring constant")
    phi_rel0 = Parameter(0.0, unit="rad", description="Unstretched spring angle")

    def equations(self):
        return super().equations() + [self.tau == self.c * (self.phi_rel - self.phi_rel0)]


class Damper(PartialElementaryConditionalHeatPortWithoutT, PartialCompliantWithRelativeStates):
    """Linear 1D rotational damper.

    Parameters
    ----------
    d : float
        Damping constant [N.m.s/rad], >= 0.
    use_heat_port : bool, keyword-only
        Enable the connector ``heatPort`` through which ``lossPower`` leaves as heat
        (``heatPort.Q_flow = -lossPower``, MSL ``useHeatPort``).

    ``lossPower`` [W] is the power dissipated, ``tau*w_rel``.
    """

    d = Parameter(0.0, unit="N.m.s/rad", min=0.0, description="Damping constant")

    def equations(self):
        return super().equations() + [
            self.tau == self.d * self.w_rel,
            self.lossPower == self.tau * self.w_rel,
        ]


class SpringDamper(PartialElementaryConditionalHeatPortWithoutT,
                   PartialCompliantWithRelativeStates):
    """Linear 1D rotational spring and damper in parallel.

    Parameters
    ----------
    c : float
        Spring constant [N.m/rad], >= 0.
    d : float
        Damping constant [N.m.s/rad], >= 0.
    phi_rel0 : float
        Unstretched spring angle [rad].
    use_heat_port : bool, keyword-only
        Enable the connector ``heatPort`` through which ``lossPower`` leaves as heat
        (``heatPort.Q_flow = -lossPower``, MSL ``useHeatPort``).

    ``lossPower`` [W] is the power dissipated by the damper, ``tau_d*w_rel``.
    """

    c = Parameter(1.0e5, unit="N.m/rad", min=0.0, description="Spring constant")
    d = Parameter(0.0, unit="N.m.s/rad", min=0.0, description="Damping constant")
    phi_rel0 = Parameter(0.0, unit="rad", description="Unstretched spring angle")
    tau_c = Variable(unit="N.m", description="Spring torque")
    tau_d = Variable(unit="N.m", description="Damping torque")

    def equations(self):
        return super().equations() + [
            self.tau_c == self.c * (self.phi_rel - self.phi_rel0),
            self.tau_d == self.d * self.w_rel,
            self.tau == self.tau_c + self.tau_d,
            self.lossPower == self.tau_d * self.w_rel,
        ]


class IdealGear(PartialElementaryTwoFlangesAndSupport2):
    """Ideal gear without inertia: ``phi_a = ratio*phi_b``,
    ``0 = ratio*flange_a.tau + flange_b.tau``.

    Angles are relative to the support (or to the ground if ``use_support=False``).

    Parameters
    ----------
    ratio : float
        Transmission ratio (flange_a.phi/flange_b.phi).
    use_support : bool, keyword-only
        Enable the support flange, which takes the reaction torque.
    """

    ratio = Parameter(1.0, description="Transmission ratio (flange_a.phi/flange_b.phi)")
    phi_a = Variable(unit="rad", description="Angle between left shaft flange and support")
    phi_b = Variable(unit="rad", description="Angle between right shaft flange and support")

    def equations(self):
        return super().equations() + [
            self.phi_a == self.flange_a.phi - self.phi_support,
            self.phi_b == self.flange_b.phi - self.phi_support,
            self.phi_a == self.ratio * self.phi_b,
            0 == self.ratio * self.flange_a.tau + self.flange_b.tau,
        ]


class IdealPlanetary(Component):
    """Ideal planetary gear box with flanges ``sun``, ``carrier`` and ``ring``.

    ``(1 + ratio)*carrier.phi = sun.phi + ratio*ring.phi``; torques ``ring.tau = ratio*sun.tau``
    and ``carrier.tau = -(1 + ratio)*sun.tau`` (no inertias).

    Parameters
    ----------
    ratio : float
        Number of ring_teeth/sun_teeth (e.g., ratio=100/50).
    """

    ratio = Parameter(2.0, description="Number of ring_teeth/sun_teeth (e.g., ratio=100/50)")

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.sun = Flange("Flange of sun shaft")
        self.carrier = Flange("Flange of carrier shaft")
        self.ring = Flange("Flange of ring shaft")

    def equations(self):
        return super().equations() + [
            (1 + self.ratio) * self.carrier.phi == self.sun.phi + self.ratio * self.ring.phi,
            self.ring.tau == self.ratio * self.sun.tau,
            self.carrier.tau == -(1 + self.ratio) * self.sun.tau,
        ]


class RelativeStates(PartialCompliantWithRelativeStates):
    """Definition of relative state variables: between its two flanges, ``phi_rel`` [rad]
    and ``w_rel`` [rad/s] are preferred as states (initial values given on them), no
    torque acts; ``a_rel`` [rad/s2] is the relative acceleration.

    ``phi_nominal`` (MSL's, default 1 rad here as in MSL's RelativeStates) scales
    ``phi_rel`` in the integrator's error test.
    """

    def __init__(self, *, phi_nominal=1.0, **kwargs):
        super().__init__(phi_nominal=phi_nominal, **kwargs)

    def equations(self):
        return super().equations() + [self.tau == 0]


class InitializeFlange(Component):
    """Initializes a flange with angle, speed and angular acceleration given as input
    signals (usually reference data from a control bus); no torque acts on the flange.

    Parameters
    ----------
    use_phi_start, use_w_start, use_a_start : bool, keyword-only
        Whether the initial angle (input ``phi_start`` [rad]), speed (``w_start`` [rad/s])
        and angular acceleration (``a_start`` [rad/s2]) are given; MSL's defaults: all.
    state_select : StateSelect, keyword-only
        Priority of the flange's angle and speed as states.

    Variables: ``phi_flange`` [rad] and ``w_flange`` [rad/s], the flange's angle and speed.
    """

    phi_flange = Variable(unit="rad", description="Flange angle")
    w_flange = Variable(unit="rad/s", description="= der(phi_flange)")

    def __init__(self, *, use_phi_start=True, use_w_start=True, use_a_start=True,
                 state_select=StateSelect.default, **kwargs):
        super().__init__(**kwargs)
        self.flange = Flange("Flange that is initialized")
        self.use_phi_start, self.use_w_start, self.use_a_start = (
            bool(use_phi_start), bool(use_w_start), bool(use_a_start))
        if self.use_phi_start:
            self.phi_start = RealInput("Initial angle of flange", unit="rad")
        if self.use_w_start:
            self.w_start = RealInput("Initial speed of flange", unit="rad/s")
        if self.use_a_start:
            self.a_start = RealInput("Initial angular acceleration of flange", unit="rad/s2")
        for name in ("phi_flange", "w_flange"):
            self.quantity(name).set_state_select(state_select)

    def equations(self):
        return [self.phi_flange == self.flange.phi, self.w_flange == der(self.phi_flange),
                self.flange.tau == 0]

    def initial_equations(self):
        eqs = []
        if self.use_phi_start:
            eqs.append(self.phi_flange == self.phi_start)
        if self.use_w_start:
            eqs.append(self.w_flange == self.w_start)
        if self.use_a_start:
            eqs.append(der(self.w_flange) == self.a_start)
        return eqs
