"""Couplings between the rotational and the translational domain (MSL Rotational.Components).

``flangeR`` is a rotational flange (angle [rad], torque [N.m]), ``flangeT`` a translational
one (position [m], force [N]). Each side has an optional support (``supportR``,
``supportT``); a side without one is grounded (support angle or position 0).
"""

import casadi as ca

from acausal import Component, Parameter

from .rotational.interfaces import Flange as RotationalFlange, Support as RotationalSupport
from .translational.interfaces import Flange as TranslationalFlange, Support as TranslationalSupport

__all__ = ["PartialElementaryRotationalToTranslational", "IdealGearR2T", "IdealRollingWheel"]


class PartialElementaryRotationalToTranslational(Component):
    """A rotational flange ``flangeR`` and a translational flange ``flangeT``, optional supports.

    The supports react the flange loads: ``supportR.tau = -flangeR.tau`` and
    ``supportT.f = -flangeT.f``.

    Parameters
    ----------
    use_support : bool, keyword-only
        Shorthand that enables (or disables) both supports.
    use_support_r, use_support_t : bool, keyword-only
        Enable the rotational / translational support flange (MSL ``useSupportR``,
        ``useSupportT``); default ``use_support``.
    """

    def __init__(self, *, use_support=False, use_support_r=None, use_support_t=None,
                 **kwargs):
        super().__init__(**kwargs)
        self.use_support_r = bool(use_support if use_support_r is None else use_support_r)
        self.use_support_t = bool(use_support if use_support_t is None else use_support_t)
        self.flangeR = RotationalFlange("Flange of rotational shaft")
        self.flangeT = TranslationalFlange("Flange of translational rod")
        if self.use_support_r:
            self.supportR = RotationalSupport("Rotational support/housing of component")
        if self.use_support_t:
            self.supportT = TranslationalSupport("Translational support/housing of component")

    @property
    def phi_support(self):
        """Absolute angle of the rotational support (0 when grounded)."""
        return self.supportR.phi if self.use_support_r else ca.SX(0)

    @property
    def s_support(self):
        """Absolute position of the translational support (0 when grounded)."""
        return self.supportT.s if self.use_support_t else ca.SX(0)

    def equations(self):
        eqs = super().equations()
        if self.use_support_r:
            eqs.append(self.supportR.tau == -self.flangeR.tau)
        if self.use_support_t:
            eqs.append(self.supportT.f == -self.flangeT.f)
        return eqs


class IdealGearR2T(PartialElementaryRotationalToTranslational):
    """Gearbox transforming rotational into translational motion (rack and pinion).

    ``flangeR.phi - supportR.phi = ratio*(flangeT.s - supportT.s)`` and
    ``0 = ratio*flangeR.tau + flangeT.f``.

    Parameters
    ----------
    ratio : float
        Transmission ratio (flange_a.phi/flange_b.s) [rad/m].
    use_support, use_support_r, use_support_t : bool, keyword-only
        See :class:`PartialElementaryRotationalToTranslational`.
    """

    ratio = Parameter(1.0, unit="rad/m", description="Transmission ratio (flange_a.phi/flange_b.s)")

    def equations(self):
        return super().equations() + [
            self.flangeR.phi - self.phi_support == self.ratio * (self.flangeT.s - self.s_support),
            0 == self.ratio * self.flangeR.tau + self.flangeT.f,
        ]


class IdealRollingWheel(PartialElementaryRotationalToTranslational):
    """Ideal rolling wheel without inertia:
    ``(flangeR.phi - supportR.phi)*radius = flangeT.s - supportT.s``.

    Torque balance ``0 = radius*flangeT.f + flangeR.tau``.

    Parameters
    ----------
    radius : float
        Wheel radius [m].
    use_support, use_support_r, use_support_t : bool, keyword-only
        See :class:`PartialElementaryRotationalToTranslational`.
    """

    radius = Parameter(0.3, unit="m", description="Wheel radius")

    def equations(self):
        return super().equations() + [
            (self.flangeR.phi - self.phi_support) * self.radius
            == self.flangeT.s - self.s_support,
            0 == self.radius * self.flangeT.f + self.flangeR.tau,
        ]
