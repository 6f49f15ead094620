"""Components with Celsius input and/or output (MSL Thermal.HeatTransfer.Celsius).

``T[K] = T[degC] + 273.15`` (MSL ``Modelica.Units.Conversions.from_degC``). The units are
checked: ``degC`` is a temperature, so a Celsius signal cannot be added to a heat flow.
"""

from acausal import Component, Parameter, RealInput, RealOutput

from .interfaces import HeatPort

__all__ = ["ToKelvin", "FromKelvin", "FixedTemperature", "PrescribedTemperature",
           "TemperatureSensor", "ZERO_CELSIUS"]

#: 0 degC in Kelvin.
ZERO_CELSIUS = 273.15


class ToKelvin(Component):
    """Conversion from degree Celsius to Kelvin: ``Kelvin = Celsius + 273.15``."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.Celsius = RealInput("Temperature in degree Celsius", unit="degC")
        self.Kelvin = RealOutput("Temperature in Kelvin", unit="K")

    def equations(self):
        return super().equations() + [self.Kelvin == self.Celsius + ZERO_CELSIUS]


class FromKelvin(Component):
    """Conversion from Kelvin to degree Celsius: ``Celsius = Kelvin - 273.15``."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.Kelvin = RealInput("Temperature in Kelvin", unit="K")
        self.Celsius = RealOutput("Temperature in degree Celsius", unit="degC")

    def equations(self):
        return super().equations() + [self.Celsius == self.Kelvin - ZERO_CELSIUS]


class FixedTemperature(Component):
    """Fixed temperature boundary condition in degree Celsius: ``port.T = T + 273.15``.

    Parameters
    ----------
    T : float
        Fixed temperature at the port [degC], >= -273.15. MSL has no default; here 20 degC.
    """

    T = Parameter(20.0, unit="degC", min=-ZERO_CELSIUS, description="Fixed temperature at the port")

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.port = HeatPort("Heat port at the fixed temperature")

    def equations(self):
        return super().equations() + [self.port.T == self.T + ZERO_CELSIUS]


class PrescribedTemperature(Component):
    """Variable temperature boundary condition in degree Celsius: ``port.T = T + 273.15``,
    the input ``T`` [degC]."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.port = HeatPort("Heat port at the prescribed temperature")
        self.T = RealInput("Temperature at port in degree Celsius", unit="degC")

    def equations(self):
        return super().equations() + [self.port.T == self.T + ZERO_CELSIUS]


class TemperatureSensor(Component):
    """Absolute temperature sensor in degree Celsius: output ``T`` [degC] = ``port.T -
    273.15``; it takes no heat."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.T = RealOutput("Absolute temperature in degree Celsius as output signal",
                            unit="degC")
        self.port = HeatPort("Heat port whose temperature is measured")

    def equations(self):
        return super().equations() + [self.T == self.port.T - ZERO_CELSIUS,
                                      self.port.Q_flow == 0]
