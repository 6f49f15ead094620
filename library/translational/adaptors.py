"""Signal adaptors for cutting translational models into FMUs (MSL Translational.Components).

An FMU has causal inputs and outputs only, so a flange that crosses an FMU boundary is cut
into signals. The two sides of a cut use complementary adaptors:

- *force to position* (MSL ``GeneralForceToPositionAdaptor``, ``ForceToPositionAdaptor``): the
  force is an input, the flange's position (and optionally its velocity and acceleration,
  derivatives of the position) are outputs. Use it on the side that has the inertia (states).
- *position to force* (MSL ``GeneralPositionToForceAdaptor``, ``PositionToForceAdaptor``):
  position (and optionally velocity and acceleration) are inputs, the force needed to move the
  flange that way is the output. The inputs must be consistent (``v = der(s)``,
  ``a = der(v)``); index reduction uses them as the derivatives of the position, as MSL's
  ``state1``/``state2`` functions do, instead of differentiating the position input.

Signs as in MSL: the force-to-position adaptor sets its flange's cut force to the input,
``flange.f = f``, so the part connected to it feels ``-f`` (``f`` is the force with which
that part pushes the other side of the cut); the position-to-force adaptor outputs
``f = -flange.f``, the force with which the part connected to it pushes back. Connecting
the outputs of one to the inputs of the other reproduces the uncut connection.

The general adaptors carry MSL's generic connector names (``p``, ``pder``, ``pder2``, ``f``);
the specific ones the mechanical names (``s``, ``v``, ``a``, ``f``).
"""

from acausal import Component, RealInput, RealOutput, der, input_derivative

from .interfaces import Flange

__all__ = ["GeneralForceToPositionAdaptor", "GeneralPositionToForceAdaptor",
           "ForceToPositionAdaptor", "PositionToForceAdaptor"]


def _ports(adaptor, p, pder, pder2, f):
    """Keep generic references to the signal connectors (their public names differ per
    adaptor); plain attributes, so they are not added to the component a second time."""
    for name, port in (("_p", p), ("_pder", pder), ("_pder2", pder2), ("_f", f)):
        object.__setattr__(adaptor, name, port)


class FlowToPotentialAdaptor(Component):
    """Flow as input, potential and its derivatives as outputs (MSL
    ``Blocks.Interfaces.Adaptors.FlowToPotentialAdaptor``), for one flange type.

    Subclasses set ``_flange`` (connector class), ``_potential``/``_flow`` (its variable
    names) and ``_signals``: names and units of the potential, its two derivatives and the
    flow, in that order.
    """

    _flange = Flange
    _potential, _flow = "s", "f"
    _signals = (("p", "m"), ("pder", "m/s"), ("pder2", "m/s2"), ("f", "N"))

    def __init__(self, *, use_pder=True, use_pder2=True, **kwargs):
        super().__init__(**kwargs)
        self.use_pder = bool(use_pder)
        self.use_pder2 = self.use_pder and bool(use_pder2)
        (p, pu), (d1, d1u), (d2, d2u), (f, fu) = self._signals
        self.flange = self._flange("Flange moved by the flow input")
        _ports(self, self.add(p, RealOutput("Potential of the flange", unit=pu)),
               self.add(d1, RealOutput("Derivative of the potential", unit=d1u))
               if self.use_pder else None,
               self.add(d2, RealOutput("Second derivative of the potential", unit=d2u))
               if self.use_pder2 else None,
               self.add(f, RealInput("Flow (cut force or torque) into the flange", unit=fu)))

    def equations(self):
        pot = getattr(self.flange, self._potential)
        eqs = [self._p == pot, getattr(self.flange, self._flow) == self._f]
        if self._pder is not None:
            eqs.append(self._pder == der(pot))
        if self._pder2 is not None:
            eqs.append(self._pder2 == der(self._pder.__SX__()))
        return super().equations() + eqs


class PotentialToFlowAdaptor(Component):
    """Potential and its derivatives as inputs, flow as output (MSL
    ``Blocks.Interfaces.Adaptors.PotentialToFlowAdaptor``), for one flange type.

    The derivative inputs are declared as the derivatives of the potential input
    (:func:`acausal.input_derivative`), so the adaptor works when they are inputs of the
    top-level model (an exported FMU) without differentiating an input.
    """

    _flange = Flange
    _potential, _flow = "s", "f"
    _signals = FlowToPotentialAdaptor._signals

    def __init__(self, *, use_pder=True, use_pder2=True, **kwargs):
        super().__init__(**kwargs)
        self.use_pder = bool(use_pder)
        self.use_pder2 = self.use_pder and bool(use_pder2)
        (p, pu), (d1, d1u), (d2, d2u), (f, fu) = self._signals
        self.flange = self._flange("Flange moved by the potential inputs")
        _ports(self, self.add(p, RealInput("Potential to move the flange to", unit=pu)),
               self.add(d1, RealInput("Derivative of the potential input", unit=d1u))
               if self.use_pder else None,
               self.add(d2, RealInput("Second derivative of the potential input", unit=d2u))
               if self.use_pder2 else None,
               self.add(f, RealOutput("Flow needed to move the flange (= -flange flow)",
                                      unit=fu)))
        if self._pder is not None:
            input_derivative(self._p, self._pder)
        if self._pder2 is not None:
            input_derivative(self._pder, self._pder2)

    def equations(self):
        return super().equations() + [
            getattr(self.flange, self._potential) == self._p,
            self._f == -getattr(self.flange, self._flow),
        ]


class GeneralForceToPositionAdaptor(FlowToPotentialAdaptor):
    """Force ``f`` [N] as input; position ``p`` [m], velocity ``pder`` [m/s] and acceleration
    ``pder2`` [m/s2] of the flange as outputs (MSL ``GeneralForceToPositionAdaptor``).

    Parameters
    ----------
    use_pder : bool, keyword-only
        Provide the output ``pder = der(p)`` (default True).
    use_pder2 : bool, keyword-only
        Provide the output ``pder2 = der(pder)`` (only together with ``pder``; default True).
    """


class GeneralPositionToForceAdaptor(PotentialToFlowAdaptor):
    """Position ``p`` [m], velocity ``pder`` [m/s] and acceleration ``pder2`` [m/s2] as
    inputs; the force ``f = -flange.f`` [N] needed to move the flange so as output (MSL
    ``GeneralPositionToForceAdaptor``).

    Parameters
    ----------
    use_pder : bool, keyword-only
        Take the input ``pder`` as ``der(p)`` (default True).
    use_pder2 : bool, keyword-only
        Take the input ``pder2`` as ``der(pder)`` (only together with ``pder``; default True).
    """


class ForceToPositionAdaptor(FlowToPotentialAdaptor):
    """Force ``f`` [N] as input; ``s`` [m], ``v`` [m/s], ``a`` [m/s2] as outputs (MSL
    ``ForceToPositionAdaptor``; ``use_v``/``use_a`` enable the derivative outputs)."""

    _signals = (("s", "m"), ("v", "m/s"), ("a", "m/s2"), ("f", "N"))

    def __init__(self, *, use_v=True, use_a=True, **kwargs):
        super().__init__(use_pder=use_v, use_pder2=use_a, **kwargs)


class PositionToForceAdaptor(PotentialToFlowAdaptor):
    """``s`` [m], ``v`` [m/s], ``a`` [m/s2] as inputs; force ``f = -flange.f`` [N] as output
    (MSL ``PositionToForceAdaptor``; ``use_v``/``use_a`` enable the derivative inputs)."""

    _signals = (("s", "m"), ("v", "m/s"), ("a", "m/s2"), ("f", "N"))

    def __init__(self, *, use_v=True, use_a=True, **kwargs):
        super().__init__(use_pder=use_v or use_a, use_pder2=use_a, **kwargs)
