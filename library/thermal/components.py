"""Lumped thermal elements (MSL Thermal.HeatTransfer.Components).

Heat flows from ``port_a`` to ``port_b`` (``solid`` to ``fluid``) when it is positive; a
capacitor's ``port.Q_flow`` is the heat flow into it.
"""

from acausal import Component, Parameter, RealInput, Variable, der

from .interfaces import Element1D, HeatPort

__all__ = ["HeatCapacitor", "ThermalConductor", "ThermalResistor", "Convection",
           "ConvectiveResistor", "BodyRadiation", "SIGMA"]

#: Stefan-Boltzmann constant (Modelica.Constants.sigma, CODATA 2018) [W/(m2.K4)].
SIGMA = 5.670374419e-8


class HeatCapacitor(Component):
    """Lumped thermal element storing heat: ``C*der(T) = port.Q_flow``.

    Parameters
    ----------
    C : float
        Heat capacity of element (= cp*m) [J/K], >= 0. MSL has no default; here 1 J/K.

    Variables: ``T`` temperature of element [K] (a state; ``HeatCapacitor(T=300.0)`` fixes
    its start, ``T=start(300.0)`` guesses it; MSL's start 293.15 K, not fixed), ``der_T``
    its time derivative [K/s].
    """

    C = Parameter(1.0, unit="J/K", min=0.0, description="Heat capacity of element (= cp*m)")
    T = Variable(293.15, unit="K", description="Temperature of element")
    der_T = Variable(0.0, unit="K/s", description="Time derivative of temperature (= der(T))")

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.port = HeatPort("Heat port of the capacitor")

    def equations(self):
        return super().equations() + [
            self.T == self.port.T,
            self.der_T == der(self.T),
            self.C * der(self.T) == self.port.Q_flow,
        ]


class ThermalConductor(Element1D):
    """Lumped thermal element transporting heat without storing it: ``Q_flow = G*dT``.

    Parameters
    ----------
    G : float
        Constant thermal conductance of material [W/K], >= 0. MSL has no default; here
        1 W/K.
    """

    G = Parameter(1.0, unit="W/K", min=0.0, description="Constant thermal conductance of material")

    def equations(self):
        return super().equations() + [self.Q_flow == self.G * self.dT]


class ThermalResistor(Element1D):
    """Lumped thermal element transporting heat without storing it: ``dT = R*Q_flow``.

    Parameters
    ----------
    R : float
        Constant thermal resistance of material [K/W], >= 0 (0 is an ideal conductor).
        MSL has no default; here 1 K/W.
    """

    R = Parameter(1.0, unit="K/W", min=0.0, description="Constant thermal resistance of material")

    def equations(self):
        return super().equations() + [self.dT == self.R * self.Q_flow]


class _SolidFluid(Component):
    """The two ports of a convective element: heat flows from ``solid`` to ``fluid``."""

    Q_flow = Variable(unit="W", description="Heat flow rate from solid -> fluid")
    dT = Variable(unit="K", description="= solid.T - fluid.T")

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.solid = HeatPort("Heat port of the solid")
        self.fluid = HeatPort("Heat port of the fluid")

    def equations(self):
        return super().equations() + [
            self.dT == self.solid.T - self.fluid.T,
            self.solid.Q_flow == self.Q_flow,
            self.fluid.Q_flow == -self.Q_flow,
        ]


class Convection(_SolidFluid):
    """Lumped thermal element for heat convection: ``Q_flow = Gc*dT``.

    The convective thermal conductance is the input ``Gc`` [W/K] (MSL computes it from the
    heat transfer coefficient and the surface, ``Gc = A*h``, outside the element).
    """

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.Gc = RealInput("Signal representing the convective thermal conductance in [W/K]",
                            unit="W/K")

    def equations(self):
        return super().equations() + [self.Q_flow == self.Gc * self.dT]


class ConvectiveResistor(_SolidFluid):
    """Lumped thermal element for heat convection: ``dT = Rc*Q_flow``.

    The convective thermal resistance is the input ``Rc`` [K/W].
    """

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.Rc = RealInput("Signal representing the convective thermal resistance in [K/W]",
                            unit="K/W")

    def equations(self):
        return super().equations() + [self.dT == self.Rc * self.Q_flow]


class BodyRadiation(Element1D):
    """Lumped thermal element for radiation heat transfer between two surfaces:
    ``Q_flow = Gr*sigma*(port_a.T^4 - port_b.T^4)``.

    Parameters
    ----------
    Gr : float
        Net radiation conductance between two surfaces [m2], >= 0 (for two parallel
        plates ``A/(1/eps_a + 1/eps_b - 1)``, see MSL's documentation). MSL has no
        default; here 1 m2.
    """

    Gr = Parameter(1.0, unit="m2", min=0.0,
                   description="Net radiation conductance between two surfaces (see docu)")
    # Modelica.Constants.sigma as a parameter pinned by min = max: casadi numbers carry no
    # unit, and the unit check needs W/(m2.K4) here (written W.m-2.K-4: the FMU exporter
    # reads no parentheses).
    sigma = Parameter(SIGMA, unit="W.m-2.K-4", min=SIGMA, max=SIGMA,
                      description="Stefan-Boltzmann constant (constant)")

    def equations(self):
        return super().equations() + [
            self.Q_flow == self.Gr * self.sigma * (self.port_a.T ** 4 - self.port_b.T ** 4)]
