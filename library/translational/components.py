"""Translational components (MSL Translational.Components)."""

from acausal import Component, Parameter, RealInput, StateSelect, Variable, der

from ..thermal.interfaces import PartialElementaryConditionalHeatPortWithoutT
from .interfaces import Flange, PartialCompliant, PartialCompliantWithRelativeStates, PartialRigid

__all__ = ["Fixed", "Mass", "Rod", "Spring", "Damper", "SpringDamper", "RelativeStates",
           "InitializeFlange"]


class Fixed(Component):
    """Flange fixed in housing at a given position.

    Parameters
    ----------
    s0 : float
        Fixed offset position of housing [m].
    """

    s0 = Parameter(0.0, unit="m", description="Fixed offset position of housing")

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.flange = Flange("Flange fixed in housing")

    def equations(self):
        return [self.flange.s == self.s0]


class Mass(PartialRigid):
    """Sliding mass with inertia.

    Parameters
    ----------
    m : float
        Mass of the sliding mass [kg], >= 0.
    L : float
        Length of component, from left flange to right flange [m].

    Variables: ``s`` centre position [m], ``v`` velocity [m/s], ``a`` acceleration [m/s2].
    """

    m = Parameter(1.0, unit="kg", min=0.0, description="Mass of the sliding mass")
    v = Variable(0.0, unit="m/s", description="Absolute velocity of component")
    a = Variable(0.0, unit="m/s2", description="Absolute acceleration of component")

    def equations(self):
        return super().equations() + [
            self.v == der(self.s),
            self.a == der(self.v),
            self.m * self.a == self.flange_a.f + self.flange_b.f,
        ]


class Rod(PartialRigid):
    """Rod without inertia: rigid connection of two flanges at distance ``L`` [m]."""

    def equations(self):
        return super().equations() + [0 == self.flange_a.f + self.flange_b.f]


class Spring(PartialCompliant):
    """Linear 1D translational spring.

    Parameters
    ----------
    c : float
        Spring constant [N/m], >= 0.
    s_rel0 : float
        Unstretched spring length [m].
    """

    c = Parameter(1.0, unit="N/m", min=0.0, description="Spring constant")
    s_rel0 = Parameter(0.0, unit="m", description="Unstretched spring length")

    def equations(self):
        return super().equations() + [self.f == self.c * (self.s_rel - self.s_rel0)]


class Damper(PartialElementaryConditionalHeatPortWithoutT, PartialCompliantWithRelativeStates):
    """Linear 1D translational damper.

    Parameters
    ----------
    d : float
        Damping constant [N.s/m], >= 0.
    use_heat_port : bool, keyword-only
        Enable the connector ``heatPort`` through which ``lossPower`` leaves as heat
        (``heatPort.Q_flow = -lossPower``, MSL ``useHeatPort``).

    ``lossPower`` [W] is the power dissipated, ``f*v_rel``.
    """

    d = Parameter(0.0, unit="N.s/m", min=0.0, description="Damping constant")

    def equations(self):
        return super().equations() + [
            self.f == self.d * self.v_rel,
            self.lossPower == self.f * self.v_rel,
        ]


class SpringDamper(PartialElementaryConditionalHeatPortWithoutT,
                   PartialCompliantWithRelativeStates):
    """Linear spring and linear damper in parallel.

    Parameters
    ----------
    c : float
        Spring constant [N/m], >= 0.
    d : float
        Damping constant [N.s/m], >= 0.
    s_rel0 : float
        Unstretched spring length [m].
    use_heat_port : bool, keyword-only
        Enable the connector ``heatPort`` through which ``lossPower`` leaves as heat
        (``heatPort.Q_flow = -lossPower``, MSL ``useHeatPort``).

    ``lossPower`` [W] is the power dissipated by the damper, ``f_d*v_rel``.
    """

    c = Parameter(1.0, unit="N/m", min=0.0, description="Spring constant")
    d = Parameter(0.0, unit="N.s/m", min=0.0, description="Damping constant")
    s_rel0 = Parameter(0.0, unit="m", description="Unstretched spring length")
    f_c = Variable(unit="N", description="Spring force")
    f_d = Variable(unit="N", description="Linear damping force")

    def equations(self):
        return super().equations() + [
            self.f_c == self.c * (self.s_rel - self.s_rel0),
            self.f_d == self.d * self.v_rel,
            self.f == self.f_c + self.f_d,
            self.lossPower == self.f_d * self.v_rel,
        ]


class RelativeStates(PartialCompliantWithRelativeStates):
    """Definition of relative state variables: between its two flanges, ``s_rel`` [m] and
    ``v_rel`` [m/s] are preferred as states (initial values given on them), no force acts.

    ``a_rel`` [m/s2] is the relative acceleration. Connected between two masses, the
    masses' relative position and velocity are states, with one mass's absolute ones.
    """

    a_rel = Variable(0.0, unit="m/s2", description="Relative acceleration (= der(v_rel))")

    def equations(self):
        return super().equations() + [self.a_rel == der(self.v_rel), self.f == 0]


class InitializeFlange(Component):
    """Initializes a flange with position, speed and acceleration given as input signals
    (usually reference data from a control bus); no force acts on the flange.

    Parameters
    ----------
    use_s_start, use_v_start, use_a_start : bool, keyword-only
        Whether the initial position (input ``s_start`` [m]), speed (``v_start`` [m/s]) and
        acceleration (``a_start`` [m/s2]) are given; MSL's defaults: all three.
    state_select : StateSelect, keyword-only
        Priority of the flange's position and speed as states.

    Variables: ``s_flange`` [m] and ``v_flange`` [m/s], the flange's position and speed.
    """

    s_flange = Variable(unit="m", description="Flange position")
    v_flange = Variable(unit="m/s", description="= der(s_flange)")

    def __init__(self, *, use_s_start=True, use_v_start=True, use_a_start=True,
                 state_select=StateSelect.default, **kwargs):
        super().__init__(**kwargs)
        self.flange = Flange("Flange that is initialized")
        self.use_s_start, self.use_v_start, self.use_a_start = (
            bool(use_s_start), bool(use_v_start), bool(use_a_start))
        if self.use_s_start:
            self.s_start = RealInput("Initial position of flange", unit="m")
        if self.use_v_start:
            self.v_start = RealInput("Initial speed of flange", unit="m/s")
        if self.use_a_start:
            self.a_start = RealInput("Initial acceleration of flange", unit="m/s2")
        for name in ("s_flange", "v_flange"):
            self.quantity(name).set_state_select(state_select)

    def equations(self):
        return [self.s_flange == self.flange.s, self.v_flange == der(self.s_flange),
                self.flange.f == 0]

    def initial_equations(self):
        eqs = []
        if self.use_s_start:
            eqs.append(self.s_flange == self.s_start)
        if self.use_v_start:
            eqs.append(self.v_flange == self.v_start)
        if self.use_a_start:
            eqs.append(der(self.v_flange) == self.a_start)
        return eqs
