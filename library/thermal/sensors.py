"""Thermal sensors (MSL Thermal.HeatTransfer.Sensors): ideal, they take no heat (the
temperature sensors) or no temperature difference (the heat flow sensor)."""

from acausal import Component, RealOutput

from .interfaces import HeatPort

__all__ = ["TemperatureSensor", "RelTemperatureSensor", "HeatFlowSensor"]


class TemperatureSensor(Component):
    """Absolute temperature sensor in Kelvin: output ``T`` [K] = ``port.T``."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.T = RealOutput("Absolute temperature as output signal", unit="K")
        self.port = HeatPort("Heat port whose temperature is measured")

    def equations(self):
        return super().equations() + [self.T == self.port.T, self.port.Q_flow == 0]


class RelTemperatureSensor(Component):
    """Relative temperature sensor: output ``T_rel`` [K] = ``port_a.T - port_b.T``."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.port_a = HeatPort("Heat port a")
        self.port_b = HeatPort("Heat port b")
        self.T_rel = RealOutput("Relative temperature as output signal", unit="K")

    def equations(self):
        return super().equations() + [
            self.T_rel == self.port_a.T - self.port_b.T,
            0 == self.port_a.Q_flow,
            0 == self.port_b.Q_flow,
        ]


class HeatFlowSensor(Component):
    """Heat flow rate sensor: output ``Q_flow`` [W], the heat flow from ``port_a`` to
    ``port_b`` through the sensor (whose ports have one temperature)."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.Q_flow = RealOutput("Heat flow from port_a to port_b as output signal", unit="W")
        self.port_a = HeatPort("Heat port a")
        self.port_b = HeatPort("Heat port b")

    def equations(self):
        return super().equations() + [
            self.port_a.T == self.port_b.T,
            self.port_a.Q_flow + self.port_b.Q_flow == 0,
            self.Q_flow == self.port_a.Q_flow,
        ]
