"""Thermal boundary conditions (MSL Thermal.HeatTransfer.Sources).

A source's ``port.Q_flow`` is the heat flow into the source, so a source that delivers
``Q_flow`` to the network has ``port.Q_flow = -Q_flow``.
"""

from acausal import Component, Parameter, RealInput

from .interfaces import T_DEFAULT, HeatPort

__all__ = ["FixedTemperature", "PrescribedTemperature", "FixedHeatFlow", "PrescribedHeatFlow"]


class FixedTemperature(Component):
    """Fixed temperature boundary condition in Kelvin: ``port.T = T``.

    The port takes whatever heat the network sends to it.

    Parameters
    ----------
    T : float
        Fixed temperature at port [K], >= 0. MSL has no default; here 293.15 K.
    """

    T = Parameter(T_DEFAULT, unit="K", min=0.0, description="Fixed temperature at port")

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.port = HeatPort("Heat port at the fixed temperature")

    def equations(self):
        return super().equations() + [self.port.T == self.T]


class PrescribedTemperature(Component):
    """Variable temperature boundary condition in Kelvin: ``port.T = T``, the input ``T`` [K]."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.port = HeatPort("Heat port at the prescribed temperature")
        self.T = RealInput("Temperature at port", unit="K")

    def equations(self):
        return super().equations() + [self.port.T == self.T]


class _HeatFlowSource(Component):
    """The heat flow ``Q_flow*(1 + alpha*(port.T - T_ref))`` into the network at ``port``."""

    T_ref = Parameter(T_DEFAULT, unit="K", min=0.0, description="Reference temperature")
    alpha = Parameter(0.0, unit="1/K", description="Temperature coefficient of heat flow rate")

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.port = HeatPort("Heat port through which the heat flow leaves the source")

    def _delivered(self, q_flow):
        return self.port.Q_flow == -q_flow * (1 + self.alpha * (self.port.T - self.T_ref))


class FixedHeatFlow(_HeatFlowSource):
    """Fixed heat flow boundary condition: ``port.Q_flow = -Q_flow*(1 + alpha*(port.T -
    T_ref))``.

    Parameters
    ----------
    Q_flow : float
        Fixed heat flow rate at port [W] (into the network at ``T_ref``). MSL has no
        default; here 0 W.
    T_ref : float
        Reference temperature [K], >= 0.
    alpha : float
        Temperature coefficient of heat flow rate [1/K].
    """

    Q_flow = Parameter(0.0, unit="W", description="Fixed heat flow rate at port")

    def equations(self):
        return super().equations() + [self._delivered(self.Q_flow)]


class PrescribedHeatFlow(_HeatFlowSource):
    """Prescribed heat flow boundary condition: the input ``Q_flow`` [W] enters the network,
    ``port.Q_flow = -Q_flow*(1 + alpha*(port.T - T_ref))``.

    Parameters
    ----------
    T_ref : float
        Reference temperature [K], >= 0.
    alpha : float
        Temperature coefficient of heat flow rate [1/K].
    """

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.Q_flow = RealInput("Heat flow rate into the network", unit="W")

    def equations(self):
        return super().equations() + [self._delivered(self.Q_flow)]
