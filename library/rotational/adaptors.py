"""Signal adaptors for cutting rotational models into FMUs (MSL Rotational.Components).

The rotational counterparts of :mod:`library.translational.adaptors`: a *torque to angle*
adaptor takes the torque as input and outputs the flange's angle (and optionally speed and
acceleration); an *angle to torque* adaptor takes angle (and optionally speed and
acceleration, used as the angle's derivatives) as inputs and outputs the torque
``tau = -flange.tau`` needed to move the flange so. ``General*`` adaptors carry MSL's generic
names (``p``, ``pder``, ``pder2``, ``f``, options ``use_pder``/``use_pder2``); the others the
rotational names (``phi``, ``w``, ``a``, ``tau``, options ``use_w``/``use_a``).
"""

from ..translational.adaptors import FlowToPotentialAdaptor, PotentialToFlowAdaptor
from .interfaces import Flange

__all__ = ["GeneralTorqueToAngleAdaptor", "GeneralAngleToTorqueAdaptor",
           "TorqueToAngleAdaptor", "AngleToTorqueAdaptor"]

_GENERAL = (("p", "rad"), ("pder", "rad/s"), ("pder2", "rad/s2"), ("f", "N.m"))
_NAMED = (("phi", "rad"), ("w", "rad/s"), ("a", "rad/s2"), ("tau", "N.m"))


class GeneralTorqueToAngleAdaptor(FlowToPotentialAdaptor):
    """Torque ``f`` [N.m] as input (``flange.tau = f``); angle ``p`` [rad], speed ``pder``
    [rad/s] and acceleration ``pder2`` [rad/s2] as outputs (MSL
    ``GeneralTorqueToAngleAdaptor``).

    Parameters
    ----------
    use_pder, use_pder2 : bool, keyword-only
        Provide the derivative outputs (``pder2`` only together with ``pder``).
    """

    _flange = Flange
    _potential, _flow = "phi", "tau"
    _signals = _GENERAL


class GeneralAngleToTorqueAdaptor(PotentialToFlowAdaptor):
    """Angle ``p`` [rad], speed ``pder`` [rad/s], acceleration ``pder2`` [rad/s2] as inputs;
    torque ``f = -flange.tau`` [N.m] as output (MSL ``GeneralAngleToTorqueAdaptor``).

    Parameters
    ----------
    use_pder, use_pder2 : bool, keyword-only
        Take the derivative inputs (``pder2`` only together with ``pder``).
    """

    _flange = Flange
    _potential, _flow = "phi", "tau"
    _signals = _GENERAL


class TorqueToAngleAdaptor(FlowToPotentialAdaptor):
    """Torque ``tau`` [N.m] as input; ``phi`` [rad], ``w`` [rad/s], ``a`` [rad/s2] as outputs
    (MSL ``TorqueToAngleAdaptor``; ``use_w``/``use_a`` enable the derivative outputs)."""

    _flange = Flange
    _potential, _flow = "phi", "tau"
    _signals = _NAMED

    def __init__(self, *, use_w=True, use_a=True, **kwargs):
        super().__init__(use_pder=use_w, use_pder2=use_a, **kwargs)


class AngleToTorqueAdaptor(PotentialToFlowAdaptor):
    """``phi`` [rad], ``w`` [rad/s], ``a`` [rad/s2] as inputs; torque ``tau = -flange.tau``
    [N.m] as output (MSL ``AngleToTorqueAdaptor``; ``use_w``/``use_a`` enable the derivative
    inputs)."""

    _flange = Flange
    _potential, _flow = "phi", "tau"
    _signals = _NAMED

    def __init__(self, *, use_w=True, use_a=True, **kwargs):
        super().__init__(use_pder=use_w or use_a, use_pder2=use_a, **kwargs)
