"""Connectors and partial models of the rotational library (MSL Rotational.Interfaces).

Partials hold the topology and the sign conventions; each concrete element adds its
physics law only. Relative quantities are b minus a; a compliant element has
``flange_b.tau = tau`` and ``flange_a.tau = -tau``; a torque source writes
``flange.tau = -tau``.
"""

import casadi as ca

from acausal import Component, Connector, Flow, Potential, StateSelect, Variable, der

__all__ = [
    "Flange", "Flange_a", "Flange_b", "Support",
    "PartialTwoFlanges", "PartialCompliant", "PartialCompliantWithRelativeStates",
    "PartialElementaryOneFlangeAndSupport2", "PartialElementaryTwoFlangesAndSupport2",
    "PartialTorque", "PartialAbsoluteSensor", "PartialRelativeSensor",
]


class Flange(Connector):
    """Rotational flange: absolute rotation angle ``phi`` [rad] and cut torque ``tau`` [N.m]."""

    phi = Potential(unit="rad", description="Absolute rotation angle of flange")
    tau = Flow(unit="N.m", description="Cut torque in the flange")


Flange_a = Flange
Flange_b = Flange


class Support(Flange):
    """Support (housing) flange of a one-dimensional rotational element."""


class PartialTwoFlanges(Component):
    """Two flanges, ``flange_a`` (left) and ``flange_b`` (right)."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.flange_a = Flange("Flange of left shaft")
        self.flange_b = Flange("Flange of right shaft")


class PartialCompliant(PartialTwoFlanges):
    """Compliant connection: ``phi_rel = flange_b.phi - flange_a.phi``, torque ``tau`` at
    flange_b."""

    phi_rel = Variable(0.0, unit="rad",
                       description="Relative rotation angle (= flange_b.phi - flange_a.phi)")
    tau = Variable(unit="N.m", description="Torque between flanges (= flange_b.tau)")

    def equations(self):
        return super().equations() + [
            self.phi_rel == self.flange_b.phi - self.flange_a.phi,
            self.flange_b.tau == self.tau,
            self.flange_a.tau == -self.tau,
        ]


class PartialCompliantWithRelativeStates(PartialTwoFlanges):
    """Compliant connection with relative angle and speed preferred as states.

    ``phi_rel`` has MSL's default nominal value 1e-4 rad (used for scaling).
    """

    phi_rel = Variable(0.0, unit="rad", nominal=1e-4, state_select=StateSelect.prefer,
                       description="Relative rotation angle (= flange_b.phi - flange_a.phi)")
    w_rel = Variable(0.0, unit="rad/s", state_select=StateSelect.prefer,
                     description="Relative angular velocity (= der(phi_rel))")
    a_rel = Variable(0.0, unit="rad/s2", description="Relative angular acceleration (= der(w_rel))")
    tau = Variable(unit="N.m", description="Torque between flanges (= flange_b.tau)")

    def __init__(self, *, state_select=StateSelect.prefer, phi_nominal=None, **kwargs):
        """``state_select`` is MSL's ``stateSelect`` parameter: the priority of ``phi_rel``
        and ``w_rel`` as states. Relative states around the closed loops of a network
        (a lattice) cannot all be states, and those chosen couple every loop's element
        forces; ``StateSelect.avoid`` there lets the absolute positions be the states.
        ``phi_nominal`` is MSL's ``phi_nominal`` [rad]: the nominal of ``phi_rel``
        (default 1e-4)."""
        super().__init__(**kwargs)
        for name in ("phi_rel", "w_rel"):
            self.quantity(name).set_state_select(state_select)
        self.state_select = self.quantity("phi_rel").state_select
        if phi_nominal is not None:
            self.quantity("phi_rel").set_nominal(phi_nominal)

    def equations(self):
        return super().equations() + [
            self.phi_rel == self.flange_b.phi - self.flange_a.phi,
            self.w_rel == der(self.phi_rel),
            self.a_rel == der(self.w_rel),
            self.flange_b.tau == self.tau,
            self.flange_a.tau == -self.tau,
        ]


class _OptionalSupport:
    """Mixin: an optional support flange (``use_support``), grounded at 0 when absent."""

    def _add_support(self, use_support):
        self.use_support = bool(use_support)
        if use_support:
            self.support = Support("Support/housing of component")

    @property
    def phi_support(self):
        """Absolute angle of the support (0 when the element is grounded)."""
        return self.support.phi if self.use_support else ca.SX(0)


class PartialElementaryOneFlangeAndSupport2(_OptionalSupport, Component):
    """One flange and an optional support; the support reacts ``-flange.tau``."""

    def __init__(self, *, use_support=False, **kwargs):
        super().__init__(**kwargs)
        self.flange = Flange("Flange of shaft")
        self._add_support(use_support)

    def equations(self):
        eqs = super().equations()
        if self.use_support:
            return eqs + [self.support.tau == -self.flange.tau]
        return eqs


class PartialElementaryTwoFlangesAndSupport2(_OptionalSupport, PartialTwoFlanges):
    """Two flanges and an optional support reacting ``-(flange_a.tau + flange_b.tau)``."""

    def __init__(self, *, use_support=False, **kwargs):
        super().__init__(**kwargs)
        self._add_support(use_support)

    def equations(self):
        eqs = super().equations()
        if self.use_support:
            return eqs + [self.support.tau == -self.flange_a.tau - self.flange_b.tau]
        return eqs


class PartialTorque(PartialElementaryOneFlangeAndSupport2):
    """Torque source: ``tau`` accelerates the flange (``flange.tau = -tau``)."""

    phi = Variable(unit="rad",
                   description="Angle of flange with respect to support (= flange.phi - "
                               "support.phi)")
    tau = Variable(unit="N.m", description="Accelerating torque acting at flange (= -flange.tau)")

    def equations(self):
        return super().equations() + [
            self.phi == self.flange.phi - self.phi_support,
            self.flange.tau == -self.tau,
        ]


class PartialAbsoluteSensor(Component):
    """Measures an absolute flange quantity; takes no torque."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.flange = Flange("Flange of shaft from which sensor information shall be measured")

    def equations(self):
        return super().equations() + [0 == self.flange.tau]


class PartialRelativeSensor(PartialTwoFlanges):
    """Measures a relative quantity between two flanges; passes the torque through."""

    def equations(self):
        return super().equations() + [0 == self.flange_a.tau + self.flange_b.tau]
