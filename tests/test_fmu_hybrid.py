"""Hybrid models in exported FMUs: event indicators and event iteration in Model Exchange,
events located inside doStep in Co-Simulation, both against the native simulate().

Models: a bouncing ball (state event, when + reinit, closed-form impact times), a mass
dropped onto a stiff ElastoGap (1e5 N/m contact that opens and closes), and MSL's
Translational.Brake (time event, friction mode machine with stick at t = 1.1 s).
"""

import math
import os
import shutil

import numpy as np
import pytest

fmpy = pytest.importorskip("fmpy")
if shutil.which(os.environ.get("CC", "cc")) is None and shutil.which("gcc") is None:
    pytest.skip("FMU export needs a C compiler", allow_module_level=True)

from fmpy import extract, read_model_description, simulate_fmu  # noqa: E402
from fmpy.fmi2 import FMU2Slave  # noqa: E402
from fmpy.fmi3 import FMU3Slave  # noqa: E402
from fmpy.validation import validate_fmu  # noqa: E402

from acausal import (Component, Model, Parameter, Variable, build, connect, der,  # noqa: E402
                     simulate)
from acausal.fmi import check_fmu, export_fmu  # noqa: E402
from library import translational as tr  # noqa: E402
from library.examples import msl_hybrid  # noqa: E402

#: Agreement with simulate(), relative to each signal's range (the bar of issue 4); the
#: runs below reach ~1e-7 .. 3e-6.
TOLERANCE = 1e-4
G, E, H0 = 9.81, 0.8, 1.0


class BouncingBall(Component):
    """A ball under gravity that bounces off the floor h = 0 with restitution e."""

    g = Parameter(G, unit="m/s2", description="Gravity")
    e = Parameter(E, min=0.0, max=1.0, description="Coefficient of restitution")
    h = Variable(unit="m", description="Height above the floor")
    v = Variable(unit="m/s", description="Velocity")

    def equations(self):
        hit = self.event(self.h < 0)
        self.when(hit, reinit=[(self.v, -self.e * self.v)])
        return [der(self.h) == self.v, der(self.v) == -self.g]


def ball():
    m = Model("ball")
    m.ball = BouncingBall(h=H0, v=0.0)
    return m


def contact():
    """1 kg dropped from 0.5 m onto a stiff, damped ElastoGap at s = 0."""
    m = Model("contact")
    m.fixed = tr.Fixed()
    m.gap = tr.ElastoGap(c=1e5, d=20.0, s_rel0=0.0)
    m.mass = tr.Mass(m=1.0, s=0.5, v=0.0)
    m.gravity = tr.ConstantForce(f_constant=-9.81)
    connect(m.fixed.flange, m.gap.flange_a)
    connect(m.gap.flange_b, m.mass.flange_a)
    connect(m.mass.flange_b, m.gravity.flange)
    return m


def impact_times(n):
    """Closed form: first impact after sqrt(2 h0/g), then flights of 2 e^k v1 / g."""
    t = math.sqrt(2 * H0 / G)
    v, times = G * t, [t]
    for _ in range(n - 1):
        v *= E
        t += 2 * v / G
        times.append(t)
    return np.array(times)


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    out = tmp_path_factory.mktemp("hybrid_fmus")
    built = {}
    for key, make in (("ball", ball), ("contact", contact), ("brake", msl_hybrid.brake)):
        for v in ("2.0", "3.0"):
            if key == "contact" and v == "3.0":
                continue
            built[key, v] = export_fmu(make(), out / f"{key}{v.replace('.', '')}.fmu",
                                       fmi_version=v)
    return built


def fmu_event_times(result):
    """Event instants of an fmpy ME result (recorded twice: before and after)."""
    t = result["time"]
    return t[np.flatnonzero(np.diff(t) == 0)]


def native_event_times(res):
    return np.unique(np.round(res.events, 9))


# ------------------------------------------------------------------ interface

@pytest.mark.parametrize("version", ["2.0", "3.0"])
def test_hybrid_model_description(fmus, version):
    path = fmus["brake", version]
    assert validate_fmu(path) == []
    rm = build(msl_hybrid.brake())
    md = read_model_description(path)
    assert md.numberOfEventIndicators == len(rm.condition_names) == 18
    by_name = {v.name: v for v in md.modelVariables}
    assert set(rm.names) <= set(by_name)
    for name in rm.discrete_names:
        assert by_name[name].variability == "discrete", name
    assert by_name["brake.mode"].variability == "discrete"
    assert by_name["mass1.v"].variability == "continuous"
    assert f"eventIndicator.{rm.condition_names[0]}" in by_name


def test_only_implicit_models_are_refused(tmp_path):
    # Hybrid models export now; the FMUError for nz > 0 is covered in test_fmu_export.
    assert os.path.isfile(export_fmu(ball(), tmp_path / "b.fmu"))


# ------------------------------------------------------------------ numerics

@pytest.mark.parametrize("version", ["2.0", "3.0"])
def test_bouncing_ball_matches_native_and_closed_form(fmus, version):
    path = fmus["ball", version]
    check = check_fmu(path, ball(), stop_time=3.0, interval=0.01, rtol=1e-10,
                      tolerance=TOLERANCE)
    assert check.problems == []
    for interface in ("ModelExchange", "CoSimulation"):
        name, err = check.worst(interface)
        assert err < TOLERANCE, (interface, name, err)
    native = simulate(ball(), stop_time=3.0, interval=0.01, rtol=1e-10, atol=1e-12)
    me = simulate_fmu(path, fmi_type="ModelExchange", stop_time=3.0, output_interval=0.01,
                      relative_tolerance=1e-10, output=["ball.h", "ball.v"])
    # Each impact is two events: h < 0 becomes true (reinit of v), and false again just
    # after, when the ball has climbed back through h = 0.
    impacts = impact_times(6)
    fmu_events = fmu_event_times(me)
    hits = fmu_events[np.r_[True, np.diff(fmu_events) > 1e-6]][:6]
    np.testing.assert_allclose(hits, impacts, atol=1e-7)
    nat = native_event_times(native)
    nat_hits = nat[np.r_[True, np.diff(nat) > 1e-6]][:6]
    np.testing.assert_allclose(hits, nat_hits, atol=1e-7)
    # Velocity after each impact: -e times the impact velocity.
    k = np.searchsorted(me["time"], impacts[0] + 0.01)
    v1 = G * impacts[0]
    assert me["ball.v"][k] == pytest.approx(E * v1 - G * (me["time"][k] - impacts[0]),
                                            rel=1e-7)


def _cs_event_times(path, tmp_path, stop_time, step):
    """Event times a Co-Simulation run reports in its log (FMI 3.0, logging on)."""
    md = read_model_description(path)
    times = []

    def log(env, status, category, message):
        text = message.decode() if isinstance(message, bytes) else str(message)
        if ": event at t=" in text:
            times.append(float(text.split("t=")[1].split()[0]))

    fmu = FMU3Slave(guid=md.instantiationToken, unzipDirectory=extract(path, tmp_path / "x"),
                    modelIdentifier=md.coSimulation.modelIdentifier, instanceName="log")
    fmu.instantiate(loggingOn=True, logMessage=log)
    fmu.enterInitializationMode(tolerance=1e-10, startTime=0.0)
    fmu.exitInitializationMode()
    t = 0.0
    while t < stop_time - 1e-12:
        fmu.doStep(t, step)
        t += step
    fmu.terminate()
    fmu.freeInstance()
    return np.array(times)


def test_cs_locates_the_events_of_the_native_run(fmus, tmp_path):
    native = simulate(ball(), stop_time=3.0, interval=0.01, rtol=1e-10, atol=1e-12)
    cs = _cs_event_times(fmus["ball", "3.0"], tmp_path, 3.0, 0.01)
    nat = np.asarray(native.events)
    assert len(cs) == len(nat) == 12
    np.testing.assert_allclose(cs, nat, atol=1e-9)
    np.testing.assert_allclose(cs[::2][:6], impact_times(6), atol=1e-9)


def test_cs_independent_of_communication_step(fmus):
    path = fmus["ball", "2.0"]
    runs = {h: simulate_fmu(path, fmi_type="CoSimulation", stop_time=2.0, output_interval=h,
                            relative_tolerance=1e-10, output=["ball.h", "ball.v"])
            for h in (1e-3, 1e-2, 1e-1)}
    coarse = runs[1e-1]
    for h in (1e-3, 1e-2):
        fine = runs[h]
        idx = np.searchsorted(fine["time"], coarse["time"] - 1e-12)
        for name in ("ball.h", "ball.v"):
            assert np.max(np.abs(fine[name][idx] - coarse[name])) < 1e-7, (h, name)


def test_stiff_contact_matches_native(fmus):
    check = check_fmu(fmus["contact", "2.0"], contact(), stop_time=2.0, interval=1e-3,
                      names=["mass.s", "mass.v", "gap.contact", "gap.f", "gap.s_rel"],
                      tolerance=TOLERANCE)
    assert check.problems == []
    for interface in ("ModelExchange", "CoSimulation"):
        name, err = check.worst(interface)
        assert err < TOLERANCE, (interface, name, err)


@pytest.mark.parametrize("version", ["2.0", "3.0"])
def test_msl_brake_fmu_matches_simulate(fmus, version):
    # Issue 4's Done-when: Translational.Brake exported, simulated with fmpy in ME and CS.
    model = msl_hybrid.brake()
    rm = build(model)
    names = list(rm.names)
    check = check_fmu(fmus["brake", version], model, stop_time=2.0, interval=5e-4,
                      names=names, tolerance=TOLERANCE)
    assert check.problems == []
    for interface in ("ModelExchange", "CoSimulation"):
        name, err = check.worst(interface)
        assert err < TOLERANCE, (interface, name, err)
    me = simulate_fmu(fmus["brake", version], fmi_type="ModelExchange", stop_time=2.0,
                      output_interval=5e-4, relative_tolerance=1e-9,
                      output=["brake.mode", "mass1.v"])
    # Both brakes stick when the masses stop at t = 1.1 s (1 m/s at 1 m/s2 from t = 0.1).
    stuck = me["time"][np.flatnonzero(me["brake.mode"] == 0)[0]]
    assert stuck == pytest.approx(1.1, abs=1e-6)
    assert me["mass1.v"][-1] == pytest.approx(0.0, abs=1e-9)


def test_fmu_state_restores_discrete_values(fmus, tmp_path):
    # get/set FMU state in the middle of a run brings back the held event values too.
    path = fmus["brake", "2.0"]
    md = read_model_description(path)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    refs = [vr["brake.mode"], vr["mass1.v"], vr["brake.locked"]]
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(path, tmp_path / "x"),
                    modelIdentifier=md.coSimulation.modelIdentifier, instanceName="s")
    fmu.instantiate()
    fmu.setupExperiment(tolerance=1e-9, startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    t = 0.0
    for _ in range(10):
        fmu.doStep(t, 0.1)
        t += 0.1
    saved = fmu.getFMUstate()
    before = fmu.getReal(refs)
    assert before[0] == 1            # sliding forward at t = 1.0
    for _ in range(5):
        fmu.doStep(t, 0.1)
        t += 0.1
    after = fmu.getReal(refs)
    assert after[0] == 0 and after[2] == 1   # stuck from t = 1.1
    fmu.setFMUstate(saved)
    assert fmu.getReal(refs) == before
    t = 1.0
    for _ in range(5):
        fmu.doStep(t, 0.1)
        t += 0.1
    assert fmu.getReal(refs) == after
    fmu.freeFMUstate(saved)
    fmu.terminate()
    fmu.freeInstance()


@pytest.mark.parametrize("version", ["2.0", "3.0"])
def test_parameter_moves_the_time_event_of_an_fmu(tmp_path, version):
    """A Step's start_time set on the FMU moves its time event: ME and CS follow the
    closed form of the kicked mass, s = h/(2m) (t - t0)^2 after t0, for t0 = 0.55 (built
    with 0.3). Before, the FMU kept its events at the built instants."""
    from library import signals
    m = Model("kick")
    m.step = signals.Step(height=2.0, start_time=0.3)
    m.force = tr.Force()
    m.mass = tr.Mass(m=0.5, s=0.0, v=0.0)
    connect(m.step.y, m.force.f)
    connect(m.force.flange, m.mass.flange_a)
    path = export_fmu(m, str(tmp_path / f"kick{version[0]}.fmu"), fmi_version=version)
    for fmi_type in ("ModelExchange", "CoSimulation"):
        res = simulate_fmu(path, fmi_type=fmi_type, stop_time=1.0, output_interval=0.01,
                           relative_tolerance=1e-10, start_values={"step.start_time": 0.55},
                           output=["mass.s", "step.y"])
        t = res["time"]
        tau = np.maximum(t - 0.55, 0.0)
        assert np.max(np.abs(res["mass.s"] - 2.0 * tau**2)) < 1e-7, fmi_type
        assert np.all(res["step.y"][t > 0.55 + 1e-9] == 2.0)
        assert np.all(res["step.y"][t < 0.55 - 1e-9] == 0.0)
        if fmi_type == "ModelExchange":   # fmpy records both limits at an event
            assert np.count_nonzero(np.abs(t - 0.55) < 1e-12) == 2
            assert np.count_nonzero(np.abs(t - 0.3) < 1e-12) < 2
