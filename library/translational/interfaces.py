"""Connectors and partial models of the translational library (MSL Translational.Interfaces).

Partials hold the topology and the sign conventions; each concrete element adds its
physics law only. Relative quantities are b minus a; a compliant element has
``flange_b.f = f`` and ``flange_a.f = -f``; a force source writes ``flange.f = -f``.
"""

import casadi as ca

from acausal import Component, Connector, Flow, Parameter, Potential, StateSelect, Variable, der

__all__ = [
    "Flange", "Flange_a", "Flange_b", "Support",
    "PartialTwoFlanges", "PartialRigid", "PartialCompliant",
    "PartialCompliantWithRelativeStates", "PartialElementaryOneFlangeAndSupport2",
    "PartialElementaryTwoFlangesAndSupport2", "PartialForce", "PartialAbsoluteSensor",
    "PartialRelativeSensor",
]


class Flange(Connector):
    """Translational flange: absolute position ``s`` [m] and cut force ``f`` [N]."""

    s = Potential(unit="m", description="Absolute position of flange")
    f = Flow(unit="N", description="Cut force directed into flange")


Flange_a = Flange
Flange_b = Flange


class Support(Flange):
    """Support (housing) flange of a one-dimensional translational element."""


class PartialTwoFlanges(Component):
    """Two flanges, ``flange_a`` (left) and ``flange_b`` (right)."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.flange_a = Flange("Left flange")
        self.flange_b = Flange("Right flange")


class PartialRigid(PartialTwoFlanges):
    """Rigid connection of two flanges with length ``L`` around centre position ``s``."""

    L = Parameter(0.0, unit="m", min=0.0,
                  description="Length of component, from left flange to right flange")
    s = Variable(0.0, unit="m", description="Absolute position of center of component")

    def equations(self):
        return [
            self.flange_a.s == self.s - self.L / 2,
            self.flange_b.s == self.s + self.L / 2,
        ]


class PartialCompliant(PartialTwoFlanges):
    """Compliant connection: ``s_rel = flange_b.s - flange_a.s``, force ``f`` at flange_b."""

    s_rel = Variable(0.0, unit="m", description="Relative distance (= flange_b.s - flange_a.s)")
    f = Variable(unit="N",
                 description="Force between flanges (positive in direction of flange axis R)")

    def equations(self):
        return [
            self.s_rel == self.flange_b.s - self.flange_a.s,
            self.flange_b.f == self.f,
            self.flange_a.f == -self.f,
        ]


class PartialCompliantWithRelativeStates(PartialTwoFlanges):
    """Compliant connection with relative position and velocity preferred as states."""

    s_rel = Variable(0.0, unit="m", state_select=StateSelect.prefer,
                     description="Relative distance (= flange_b.s - flange_a.s)")
    v_rel = Variable(0.0, unit="m/s", state_select=StateSelect.prefer,
                     description="Relative velocity (= der(s_rel))")
    f = Variable(unit="N", description="Force between flanges (= flange_b.f)")

    def __init__(self, *, state_select=StateSelect.prefer, s_nominal=None, **kwargs):
        """``state_select`` is MSL's ``stateSelect`` parameter: the priority of ``s_rel``
        and ``v_rel`` as states. Relative states around the closed loops of a network
        (a lattice) cannot all be states, and those chosen couple every loop's element
        forces; ``StateSelect.avoid`` there lets the absolute positions be the states.
        ``s_nominal`` is MSL's ``s_nominal`` [m]: the nominal of ``s_rel`` (scales it in the
        integrator's error test). MSL's default is 1e-4 m; here there is none (the
        integrator's absolute tolerance applies as is) unless given."""
        super().__init__(**kwargs)
        for name in ("s_rel", "v_rel"):
            self._quantities[name].set_state_select(state_select)
        self.state_select = self._quantities["s_rel"].state_select
        if s_nominal is not None:
            self._quantities["s_rel"].set_nominal(s_nominal)

    def equations(self):
        return [
            self.s_rel == self.flange_b.s - self.flange_a.s,
            self.v_rel == der(self.s_rel),
            self.flange_b.f == self.f,
            self.flange_a.f == -self.f,
        ]


class _OptionalSupport:
    """Mixin: an optional support flange (``use_support``), grounded at 0 when absent."""

    def _add_support(self, use_support):
        self.use_support = bool(use_support)
        if use_support:
            self.support = Support("Support/housing of component")

    @property
    def s_support(self):
        """Absolute position of the support (0 when the element is grounded)."""
        return self.support.s if self.use_support else ca.SX(0)


class PartialElementaryOneFlangeAndSupport2(_OptionalSupport, Component):
    """One flange and an optional support; the support reacts ``-flange.f``."""

    def __init__(self, *, use_support=False, **kwargs):
        super().__init__(**kwargs)
        self.flange = Flange("Flange of component")
        self._add_support(use_support)

    def equations(self):
        if self.use_support:
            return [self.support.f == -self.flange.f]
        return []


class PartialElementaryTwoFlangesAndSupport2(_OptionalSupport, PartialTwoFlanges):
    """Two flanges and an optional support reacting ``-(flange_a.f + flange_b.f)``."""

    def __init__(self, *, use_support=False, **kwargs):
        super().__init__(**kwargs)
        self._add_support(use_support)

    def equations(self):
        if self.use_support:
            return [self.support.f == -self.flange_a.f - self.flange_b.f]
        return []


class PartialForce(PartialElementaryOneFlangeAndSupport2):
    """Force element: ``f = flange.f`` (MSL sign: a positive ``f`` pulls the flange back)."""

    s = Variable(unit="m",
                 description="Distance between flange and support (= flange.s - support.s)")
    f = Variable(unit="N", description="Accelerating force acting at flange (= flange.f)")

    def equations(self):
        return super().equations() + [
            self.s == self.flange.s - self.s_support,
            self.f == self.flange.f,
        ]


class PartialAbsoluteSensor(Component):
    """Measures an absolute flange quantity; takes no force."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.flange = Flange("Flange to be measured")

    def equations(self):
        return [self.flange.f == 0]


class PartialRelativeSensor(PartialTwoFlanges):
    """Measures a relative quantity between two flanges; takes no force."""

    def equations(self):
        return [0 == self.flange_a.f + self.flange_b.f]
