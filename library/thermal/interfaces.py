"""Connectors and partial models of the thermal library (MSL Thermal.HeatTransfer.Interfaces).

A heat port carries the temperature ``T`` [K] (a potential) and the heat flow rate
``Q_flow`` [W] (a flow, positive when it flows from outside into the component). The
``PartialElementaryConditionalHeatPort*`` partials give a mechanical element MSL's optional
heat port: ``use_heat_port=True`` adds the connector ``heatPort`` through which the
element's ``lossPower`` leaves it (``heatPort.Q_flow = -lossPower``).
"""

from acausal import Component, Connector, Flow, Parameter, Potential, Variable

__all__ = [
    "HeatPort", "HeatPort_a", "HeatPort_b", "Element1D",
    "PartialElementaryConditionalHeatPort", "PartialElementaryConditionalHeatPortWithoutT",
    "PartialConditionalHeatPort",
]

#: Default device temperature of an element without heat port (20 degC) [K].
T_DEFAULT = 293.15


class HeatPort(Connector):
    """Thermal port for 1-dim. heat transfer: temperature ``T`` [K], heat flow ``Q_flow`` [W]."""

    T = Potential(unit="K", description="Port temperature")
    Q_flow = Flow(unit="W", description="Heat flow rate (positive if flowing from outside "
                                         "into the component)")


# MSL's HeatPort_a and HeatPort_b differ in their icons only.
HeatPort_a = HeatPort
HeatPort_b = HeatPort


class Element1D(Component):
    """Heat transfer element with two heat ports that stores no energy.

    ``Q_flow`` flows from ``port_a`` to ``port_b`` through the element (``port_a.Q_flow =
    Q_flow``, ``port_b.Q_flow = -Q_flow``); ``dT = port_a.T - port_b.T``.
    """

    Q_flow = Variable(unit="W", description="Heat flow rate from port_a -> port_b")
    dT = Variable(unit="K", description="port_a.T - port_b.T")

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.port_a = HeatPort("Heat port a")
        self.port_b = HeatPort("Heat port b")

    def equations(self):
        return super().equations() + [
            self.dT == self.port_a.T - self.port_b.T,
            self.port_a.Q_flow == self.Q_flow,
            self.port_b.Q_flow == -self.Q_flow,
        ]


class PartialElementaryConditionalHeatPortWithoutT(Component):
    """Optional heat port for the losses of an element whose law does not depend on its
    temperature (MSL's ``PartialElementaryConditionalHeatPortWithoutT``).

    The element writes the equation of ``lossPower``; with ``use_heat_port=True`` this
    partial adds the connector ``heatPort`` and ``heatPort.Q_flow = -lossPower`` (the
    losses leave the element as heat). Without the port there is no ``heatPort``
    attribute and the losses leave the model, as if to an ambient of any temperature.

    List this partial before the element's mechanical partial among its bases, so that its
    ``equations()`` and ``__init__`` are chained by ``super()``.

    Parameters
    ----------
    use_heat_port : bool, keyword-only
        Enable the connector ``heatPort`` (MSL ``useHeatPort``).
    """

    lossPower = Variable(unit="W", description="Loss power leaving component via heatPort "
                                                "(> 0, if heat is flowing out of component)")

    def __init__(self, *, use_heat_port=False, **kwargs):
        super().__init__(**kwargs)
        self.use_heat_port = bool(use_heat_port)
        if self.use_heat_port:
            self.heatPort = HeatPort("Optional port to which dissipated losses are "
                                     "transported in form of heat")

    def equations(self):
        eqs = super().equations()
        if self.use_heat_port:
            eqs = eqs + [self.heatPort.Q_flow == -self.lossPower]
        return eqs


class PartialElementaryConditionalHeatPort(PartialElementaryConditionalHeatPortWithoutT):
    """Optional heat port for the losses of an element whose law depends on its temperature
    ``TheatPort`` (MSL's ``PartialElementaryConditionalHeatPort``).

    As :class:`PartialElementaryConditionalHeatPortWithoutT`, and ``TheatPort`` is the
    temperature of ``heatPort``; without the port it is the fixed device temperature ``T``.

    Parameters
    ----------
    use_heat_port : bool, keyword-only
        Enable the connector ``heatPort`` (MSL ``useHeatPort``).
    T : float
        Fixed device temperature if ``use_heat_port`` is False [K], >= 0.
    """

    T = Parameter(T_DEFAULT, unit="K", min=0.0,
                  description="Fixed device temperature if useHeatPort = false")
    TheatPort = Variable(T_DEFAULT, unit="K", description="Temperature of heatPort")

    def equations(self):
        port_T = self.heatPort.T if self.use_heat_port else self.T
        return super().equations() + [self.TheatPort == port_T]


class PartialConditionalHeatPort(Component):
    """Optional heat port of a composite whose sub-components dissipate losses (MSL's
    ``PartialConditionalHeatPort``, for models built by connecting components).

    The composite connects the heat ports of its lossy sub-components to
    :attr:`internal_heat_port`: the connector ``heatPort`` when ``use_heat_port`` is True,
    otherwise the port of the sub-component ``fixedTemperature`` (a
    :class:`~library.thermal.sources.FixedTemperature` at ``T``), where the heat leaves.

    Parameters
    ----------
    use_heat_port : bool, keyword-only
        Enable the connector ``heatPort`` (MSL ``useHeatPort``).
    T : float
        Fixed device temperature if ``use_heat_port`` is False [K], >= 0.
    """

    T = Parameter(T_DEFAULT, unit="K", min=0.0,
                  description="Fixed device temperature if useHeatPort = false")

    def __init__(self, *, use_heat_port=False, **kwargs):
        super().__init__(**kwargs)
        self.use_heat_port = bool(use_heat_port)
        if self.use_heat_port:
            self.heatPort = HeatPort("Optional port to which dissipated losses are "
                                     "transported in form of heat")
        else:
            # Imported here: sources imports this module.
            from .sources import FixedTemperature
            self.fixedTemperature = FixedTemperature(T=self.T)

    @property
    def internal_heat_port(self):
        """The connector the sub-components' heat ports are connected to."""
        return self.heatPort if self.use_heat_port else self.fixedTemperature.port
