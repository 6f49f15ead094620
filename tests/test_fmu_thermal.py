"""Models with thermal networks as FMUs (FMI 2.0 and 3.0): ``check_fmu`` validates them and
compares Model Exchange and Co-Simulation with ``simulate()``; temperatures [K] and heat
flows [W] are FMU variables with their units."""

import os
import shutil

import casadi as ca
import pytest

fmpy = pytest.importorskip("fmpy")
if shutil.which(os.environ.get("CC", "cc")) is None and shutil.which("gcc") is None:
    pytest.skip("FMU export needs a C compiler", allow_module_level=True)

from fmpy import read_model_description  # noqa: E402

from acausal import Model, RealOutput, build, connect  # noqa: E402
from acausal.fmi import export_fmu  # noqa: E402
from fmu_agreement import assert_fmu_matches_native  # noqa: E402
from library import signals  # noqa: E402
from library import thermal as th  # noqa: E402
from library.examples import msl_thermal, with_experiment  # noqa: E402

RTOL = 1e-11        # FMU runs; the native reference at 1e-12 (check_fmu's default)
LIMIT = 1e-5        # of each signal's range (as tests/test_fmu_examples.py)


def thermal_network():
    """A heated body cooling through a conductor, a convection and radiation.

    ``heater`` (2 + sin(2 pi 0.1 t) W) heats ``body`` (C = 5 J/K), which conducts (G =
    0.5 W/K) to ``shell`` (C = 20 J/K); the shell loses heat by ``convection`` (Gc = 0.2
    W/K) to ``air`` (20 degC) and radiates (Gr = 0.01 m2) to ``walls`` (300 K). The
    outputs are the body's temperature in degC and the heat flow into the air.
    """
    m = Model("thermal_network")
    m.heat = signals.Sine(amplitude=1.0, f=0.1, offset=2.0)
    m.heater = th.PrescribedHeatFlow()
    m.body = th.HeatCapacitor(C=5.0, T=320.0)
    m.conductor = th.ThermalConductor(G=0.5)
    m.shell = th.HeatCapacitor(C=20.0, T=300.0)
    m.gc = signals.Constant(k=0.2)
    m.convection = th.Convection()
    m.air = th.celsius.FixedTemperature(T=20.0)
    m.radiation = th.BodyRadiation(Gr=0.01)
    m.walls = th.FixedTemperature(T=300.0)
    m.thermometer = th.celsius.TemperatureSensor()
    m.flowmeter = th.HeatFlowSensor()
    m.T_body = RealOutput("Body temperature", unit="degC")
    m.Q_air = RealOutput("Heat flow into the air", unit="W")
    connect(m.heat.y, m.heater.Q_flow)
    connect(m.heater.port, m.body.port)
    connect(m.body.port, m.conductor.port_a)
    connect(m.conductor.port_b, m.shell.port)
    connect(m.gc.y, m.convection.Gc)
    connect(m.shell.port, m.convection.solid)
    connect(m.convection.fluid, m.flowmeter.port_a)
    connect(m.flowmeter.port_b, m.air.port)
    connect(m.shell.port, m.radiation.port_a)
    connect(m.radiation.port_b, m.walls.port)
    connect(m.body.port, m.thermometer.port)
    connect(m.thermometer.T, m.T_body)
    connect(m.flowmeter.Q_flow, m.Q_air)
    return with_experiment(m, stop_time=50.0, interval=0.05)


def two_bodies():
    """Two capacitors joined by a conductor: their state Jacobian is structurally dense,
    which casadi's generated code writes in its compressed form {nrow, ncol, 1} (the FMU
    runtime read it as CCS and overran its buffers in Co-Simulation)."""
    m = Model("two_bodies")
    m.hot = th.HeatCapacitor(C=5.0, T=400.0)
    m.conductor = th.ThermalConductor(G=0.5)
    m.cold = th.HeatCapacitor(C=20.0, T=300.0)
    connect(m.hot.port, m.conductor.port_a)
    connect(m.conductor.port_b, m.cold.port)
    return with_experiment(m, stop_time=50.0, interval=0.05)


def test_two_bodies_have_a_dense_state_jacobian():
    rm = build(two_bodies())
    assert ca.jacobian_sparsity(rm.ode, rm.x).is_dense() and rm.nx == 2


MODELS = {
    "two_bodies": two_bodies,
    "thermal_network": thermal_network,
    "translational_eddy_current_brake": msl_thermal.translational_eddy_current_brake,
    "rotational_eddy_current_brake": msl_thermal.rotational_eddy_current_brake,
    "eddy_current_brake_ramp": lambda: msl_thermal.translational_eddy_current_brake(
        excitation_ramp=True),
}


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    out = tmp_path_factory.mktemp("thermal_fmus")
    cache = {}

    def get(name, version):
        if (name, version) not in cache:
            cache[name, version] = export_fmu(
                MODELS[name](), out / f"{name}{version.replace('.', '')}.fmu",
                fmi_version=version)
        return cache[name, version]
    return get


@pytest.mark.parametrize("version", ["2.0", "3.0"])
@pytest.mark.parametrize("name", sorted(MODELS))
def test_thermal_fmu_matches_native(exported, name, version):
    assert_fmu_matches_native(exported(name, version), MODELS[name](), RTOL, LIMIT)


def test_temperatures_and_heat_flows_are_fmu_variables_with_units(exported):
    md = read_model_description(exported("thermal_network", "2.0"))
    by_name = {v.name: v for v in md.modelVariables}
    states = {d.variable.derivative.name for d in md.derivatives}
    assert {"body.T", "shell.T"} <= states
    assert sorted(states) == sorted(build(thermal_network()).state_names)
    for name in ("body.T", "shell.T", "body.port.T", "walls.port.T"):
        assert by_name[name].unit == "K", name
    for name in ("conductor.Q_flow", "convection.Q_flow", "radiation.Q_flow",
                 "walls.port.Q_flow"):
        assert by_name[name].unit == "W", name
    assert by_name["body.C"].causality == "parameter" and by_name["body.C"].unit == "J/K"
    assert by_name["conductor.G"].unit == "W/K" and by_name["radiation.Gr"].unit == "m2"
    assert by_name["air.T"].unit == "degC" and by_name["air.T"].causality == "parameter"
    assert by_name["T_body"].causality == "output" and by_name["T_body"].unit == "degC"
    assert by_name["Q_air"].causality == "output" and by_name["Q_air"].unit == "W"
    units = {u.name: u.baseUnit for u in md.unitDefinitions}
    assert units["K"].K == 1 and (units["J/K"].kg, units["J/K"].K) == (1, -1)
    # degC: T[K] = T[degC] + 273.15, FMI's BaseUnit offset.
    assert (units["degC"].K, units["degC"].factor, units["degC"].offset) == (1, 1.0, 273.15)
    md = read_model_description(exported("translational_eddy_current_brake", "3.0"))
    by_name = {v.name: v for v in md.modelVariables}
    assert by_name["eddyCurrentForce.TheatPort"].unit == "K"
    assert by_name["eddyCurrentForce.heatPort.Q_flow"].unit == "W"
    assert by_name["heatCapacitor.T"].unit == "K"
