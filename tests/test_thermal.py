"""library.thermal (MSL Thermal.HeatTransfer) against closed-form solutions.

Simulations run with rtol=1e-10, atol=1e-12; temperatures [K] must match within TOL_T and
heat flows [W] within TOL_Q unless a line says otherwise.
"""

import math

import numpy as np
import pytest

from acausal import (AcausalError, ConnectError, Model, Parameter, UnitError, build, connect,
                     simulate)
from library import signals
from library import thermal as th
from library import translational as tr
from library.thermal.interfaces import Element1D

RTOL, ATOL = 1e-10, 1e-12
TOL_T = 1e-6        # K, on temperatures of a few hundred K (relative 3e-9)
TOL_Q = 1e-5        # W, on heat flows of order 1..400 W (G*TOL_T for G <= 10 W/K)


def run(model, stop_time, interval=0.01):
    return simulate(model, stop_time=stop_time, interval=interval, rtol=RTOL, atol=ATOL)


def cooling(element, C=10.0, T0=400.0, T_amb=300.0, port_names=("port_a", "port_b")):
    """A capacitor at T0 connected through `element` to a fixed temperature T_amb."""
    m = Model("cooling")
    m.cap = th.HeatCapacitor(C=C, T=T0)
    m.element = element
    m.ambient = th.FixedTemperature(T=T_amb)
    connect(m.cap.port, getattr(m.element, port_names[0]))
    connect(getattr(m.element, port_names[1]), m.ambient.port)
    return m


@pytest.mark.parametrize("element", [th.ThermalConductor(G=2.0), th.ThermalResistor(R=0.5)],
                         ids=["ThermalConductor", "ThermalResistor"])
def test_capacitor_cools_exponentially_with_tau_C_over_G(element):
    res = run(cooling(element), 20.0)
    tau = 10.0 / 2.0
    exact = 300.0 + 100.0 * np.exp(-res.time / tau)
    np.testing.assert_allclose(res["cap.T"], exact, rtol=0, atol=TOL_T)
    # Heat leaves the capacitor at port_a and arrives at the ambient through port_b.
    q = 2.0 * (res["cap.T"] - 300.0)
    np.testing.assert_allclose(res["element.Q_flow"], q, rtol=0, atol=TOL_Q)
    np.testing.assert_allclose(res["cap.port.Q_flow"], -q, rtol=0, atol=TOL_Q)
    np.testing.assert_allclose(res["ambient.port.Q_flow"], q, rtol=0, atol=TOL_Q)
    np.testing.assert_allclose(res["element.dT"], res["cap.T"] - 300.0, rtol=0, atol=TOL_T)
    np.testing.assert_allclose(res["cap.der_T"], -(res["cap.T"] - 300.0) / tau, rtol=0,
                               atol=TOL_T)
    assert res.unit("cap.T") == "K" and res.unit("element.Q_flow") == "W"
    assert res.unit("cap.C") == "J/K"


def test_convection_with_a_conductance_signal():
    m = cooling(th.Convection(), port_names=("solid", "fluid"))
    m.gc = signals.Constant(k=4.0)
    connect(m.gc.y, m.element.Gc)
    res = run(m, 10.0)
    np.testing.assert_allclose(res["cap.T"], 300.0 + 100.0 * np.exp(-res.time * 4.0 / 10.0),
                               rtol=0, atol=TOL_T)
    np.testing.assert_allclose(res["element.Q_flow"], 4.0 * res["element.dT"], rtol=0,
                               atol=TOL_Q)


def test_convective_resistor():
    m = cooling(th.ConvectiveResistor(), port_names=("solid", "fluid"))
    m.rc = signals.Constant(k=0.25)
    connect(m.rc.y, m.element.Rc)
    res = run(m, 10.0)
    np.testing.assert_allclose(res["cap.T"], 300.0 + 100.0 * np.exp(-res.time * 4.0 / 10.0),
                               rtol=0, atol=TOL_T)


def test_body_radiation_to_a_fixed_temperature_follows_the_implicit_closed_form():
    # C dT/dt = -Gr sigma (T^4 - Ta^4) integrates to
    # t = (F(T) - F(T0)) / (4 k Ta^3), F(T) = ln((T + Ta)/(T - Ta)) + 2 atan(T/Ta),
    # k = Gr sigma / C.
    C, Gr, T0, Ta = 10.0, 0.5, 600.0, 300.0
    res = run(cooling(th.BodyRadiation(Gr=Gr), C=C, T0=T0, T_amb=Ta), 10.0)
    k = Gr * th.SIGMA / C

    def F(T):
        return np.log((T + Ta) / (T - Ta)) + 2 * np.arctan(T / Ta)

    t_of_T = (F(res["cap.T"]) - F(T0)) / (4 * k * Ta**3)
    np.testing.assert_allclose(t_of_T, res.time, rtol=0, atol=1e-6)
    np.testing.assert_allclose(
        res["element.Q_flow"], Gr * th.SIGMA * (res["cap.T"] ** 4 - Ta**4), rtol=1e-9)
    assert res["cap.T"][-1] > Ta


def test_two_bodies_radiating_reach_the_energy_weighted_equilibrium():
    m = Model("radiation_pair")
    m.hot = th.HeatCapacitor(C=2.0, T=500.0)
    m.cold = th.HeatCapacitor(C=6.0, T=300.0)
    m.radiation = th.BodyRadiation(Gr=1.0)
    connect(m.hot.port, m.radiation.port_a)
    connect(m.radiation.port_b, m.cold.port)
    res = run(m, 2000.0, interval=1.0)
    energy = 2.0 * res["hot.T"] + 6.0 * res["cold.T"]
    np.testing.assert_allclose(energy, energy[0], rtol=1e-12)
    T_eq = (2.0 * 500.0 + 6.0 * 300.0) / 8.0
    assert abs(res["hot.T"][-1] - T_eq) < 1e-6 and abs(res["cold.T"][-1] - T_eq) < 1e-6


def test_fixed_heat_flow_with_temperature_coefficient():
    # C dT/dt = Q (1 + alpha (T - T_ref)): T - T_ref + 1/alpha grows as exp(Q alpha t / C).
    C, Q, alpha, T_ref, T0 = 5.0, 10.0, 0.01, 293.15, 300.0
    m = Model("heated")
    m.cap = th.HeatCapacitor(C=C, T=T0)
    m.heater = th.FixedHeatFlow(Q_flow=Q, T_ref=T_ref, alpha=alpha)
    connect(m.heater.port, m.cap.port)
    res = run(m, 5.0)
    exact = T_ref - 1 / alpha + (T0 - T_ref + 1 / alpha) * np.exp(Q * alpha * res.time / C)
    np.testing.assert_allclose(res["cap.T"], exact, rtol=0, atol=TOL_T)
    np.testing.assert_allclose(res["heater.port.Q_flow"], -C * res["cap.der_T"], rtol=0,
                               atol=TOL_Q)


def test_prescribed_heat_flow_and_prescribed_temperature_follow_their_inputs():
    m = Model("prescribed")
    m.cap = th.HeatCapacitor(C=4.0, T=300.0)
    m.heater = th.PrescribedHeatFlow()
    m.ramp = signals.Ramp(height=8.0, duration=2.0)
    connect(m.ramp.y, m.heater.Q_flow)
    connect(m.heater.port, m.cap.port)
    # A second network: a conductor between a prescribed temperature and a fixed one.
    m.sine = signals.Sine(amplitude=10.0, f=0.5, offset=350.0)
    m.source = th.PrescribedTemperature()
    m.conductor = th.ThermalConductor(G=3.0)
    m.ambient = th.FixedTemperature(T=300.0)
    connect(m.sine.y, m.source.T)
    connect(m.source.port, m.conductor.port_a)
    connect(m.conductor.port_b, m.ambient.port)
    res = run(m, 3.0)
    t = res.time
    # Q = 4 t for t < 2, then 8: T = 300 + t^2/2, then 302 + 2 (t - 2).
    exact = np.where(t < 2.0, 300.0 + t**2 / 2, 302.0 + 2.0 * (t - 2.0))
    np.testing.assert_allclose(res["cap.T"], exact, rtol=0, atol=TOL_T)
    T_src = 350.0 + 10.0 * np.sin(math.pi * t)
    np.testing.assert_allclose(res["source.port.T"], T_src, rtol=0, atol=TOL_T)
    np.testing.assert_allclose(res["conductor.Q_flow"], 3.0 * (T_src - 300.0), rtol=0,
                               atol=TOL_Q)
    assert res.unit("source.T") == "K" and res.unit("heater.Q_flow") == "W"


def test_sensors_measure_without_disturbing():
    m = cooling(th.ThermalConductor(G=2.0))
    m.T_cap = th.TemperatureSensor()
    m.T_rel = th.RelTemperatureSensor()
    m.T_degC = th.celsius.TemperatureSensor()
    connect(m.T_cap.port, m.cap.port)
    connect(m.T_rel.port_a, m.cap.port)
    connect(m.T_rel.port_b, m.ambient.port)
    connect(m.T_degC.port, m.cap.port)
    # The heat flow sensor in series between the conductor and the ambient.
    m2 = Model("series")
    m2.cap = th.HeatCapacitor(C=10.0, T=400.0)
    m2.conductor = th.ThermalConductor(G=2.0)
    m2.flow = th.HeatFlowSensor()
    m2.ambient = th.FixedTemperature(T=300.0)
    connect(m2.cap.port, m2.conductor.port_a)
    connect(m2.conductor.port_b, m2.flow.port_a)
    connect(m2.flow.port_b, m2.ambient.port)
    exact = None
    for model in (m, m2):
        res = run(model, 10.0)
        exact = 300.0 + 100.0 * np.exp(-res.time / 5.0)
        np.testing.assert_allclose(res["cap.T"], exact, rtol=0, atol=TOL_T)
    res = run(m, 10.0)
    np.testing.assert_allclose(res["T_cap.T"], exact, rtol=0, atol=TOL_T)
    np.testing.assert_allclose(res["T_rel.T_rel"], exact - 300.0, rtol=0, atol=TOL_T)
    np.testing.assert_allclose(res["T_degC.T"], exact - 273.15, rtol=0, atol=TOL_T)
    assert res.unit("T_degC.T") == "degC" and res.unit("T_rel.T_rel") == "K"
    res2 = run(m2, 10.0)
    np.testing.assert_allclose(res2["flow.Q_flow"], 2.0 * (exact - 300.0), rtol=0, atol=TOL_Q)
    assert res2.unit("flow.Q_flow") == "W"


def test_celsius_conversions_and_sources():
    m = Model("celsius")
    m.degC = signals.Constant(k=25.0)
    m.to_kelvin = th.celsius.ToKelvin()
    m.from_kelvin = th.celsius.FromKelvin()
    connect(m.degC.y, m.to_kelvin.Celsius)
    connect(m.to_kelvin.Kelvin, m.from_kelvin.Kelvin)
    m.cap = th.HeatCapacitor(C=1.0, T=350.0)
    m.conductor = th.ThermalConductor(G=1.0)
    m.ambient = th.celsius.PrescribedTemperature()
    connect(m.from_kelvin.Celsius, m.ambient.T)
    connect(m.cap.port, m.conductor.port_a)
    connect(m.conductor.port_b, m.ambient.port)
    m.fixed = th.celsius.FixedTemperature(T=-10.0)
    m.probe = th.TemperatureSensor()
    connect(m.fixed.port, m.probe.port)
    res = run(m, 5.0)
    assert np.allclose(res["to_kelvin.Kelvin"], 298.15, rtol=0, atol=1e-12)
    assert np.allclose(res["from_kelvin.Celsius"], 25.0, rtol=0, atol=1e-12)
    assert np.allclose(res["probe.T"], 263.15, rtol=0, atol=1e-12)
    np.testing.assert_allclose(res["cap.T"], 298.15 + 51.85 * np.exp(-res.time), rtol=0,
                               atol=TOL_T)
    with pytest.raises(AcausalError, match="minimum"):
        th.celsius.FixedTemperature(T=-300.0)


@pytest.mark.parametrize("make, name, bound", [
    (lambda: th.HeatCapacitor(C=-1.0), "C", "minimum"),
    (lambda: th.ThermalConductor(G=-1.0), "G", "minimum"),
    (lambda: th.ThermalResistor(R=-1.0), "R", "minimum"),
    (lambda: th.BodyRadiation(Gr=-1.0), "Gr", "minimum"),
    (lambda: th.FixedTemperature(T=-1.0), "T", "minimum"),
    (lambda: th.BodyRadiation(sigma=1.0), "sigma", "maximum"),
])
def test_bounds_are_checked_at_build_time(make, name, bound):
    with pytest.raises(AcausalError, match=rf"\.{name} = .* {bound}"):
        make()


def test_unit_errors_name_the_component_and_units():
    class WrongConductor(Element1D):     # Q_flow = G*dT written as dT = G*Q_flow
        G = Parameter(1.0, unit="W/K", min=0.0, description="Thermal conductance")

        def equations(self):
            return super().equations() + [self.dT == self.G * self.Q_flow]

    with pytest.raises(UnitError, match=r"in element, equation 4: .* in K and kg2\.m4/\(s6\.K\)"):
        build(cooling(WrongConductor()))
    # A temperature signal cannot drive a force.
    m = Model("temperature_as_force")
    m.cap = th.HeatCapacitor(C=1.0, T=300.0)
    m.sensor = th.TemperatureSensor()
    m.force = tr.Force()
    m.mass = tr.Mass(m=1.0, s=0.0, v=0.0)
    connect(m.cap.port, m.sensor.port)
    connect(m.sensor.T, m.force.f)
    connect(m.force.flange, m.mass.flange_a)
    with pytest.raises(UnitError, match=r"connect\(sensor\.T, force\.f\).*\(N\) and K"):
        build(m)
    # A heat port is not a flange.
    with pytest.raises(ConnectError, match="different types"):
        connect(m.cap.port, m.mass.flange_b)
