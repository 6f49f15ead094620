"""FMU export: fmpy validation, ME/CS runs against simulate(), low-level FMI behaviour."""

import os
import shutil
import subprocess
import zipfile

import numpy as np
import pytest

fmpy = pytest.importorskip("fmpy")
if shutil.which(os.environ.get("CC", "cc")) is None and shutil.which("gcc") is None:
    pytest.skip("FMU export needs a C compiler", allow_module_level=True)

from fmpy import extract, read_model_description, simulate_fmu  # noqa: E402
from fmpy.fmi1 import FMICallException  # noqa: E402
from fmpy.fmi2 import FMU2Model, FMU2Slave  # noqa: E402
from fmpy.fmi3 import FMU3Slave  # noqa: E402
from fmpy.validation import validate_fmu  # noqa: E402

from acausal import (Component, FMUError, Model, RealInput, RealOutput, build,  # noqa: E402
                     connect, simulate)
from acausal.fmi import check_fmu, export_fmu  # noqa: E402
from acausal.fmi.build import binary_problems  # noqa: E402
from acausal.fmi.check import compare_signals  # noqa: E402
from library import translational as tr  # noqa: E402


class SignalForce(Component):
    """Force from a signal input (test stand-in for a force source)."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.flange = tr.Flange("Flange driven by the force")
        self.f = RealInput("Driving force", unit="N")

    def equations(self):
        return [self.flange.f == -self.f]


class PositionSensor(Component):
    """Absolute position as a signal output (test stand-in for a sensor)."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.flange = tr.Flange("Measured flange")
        self.s = RealOutput("Position of the flange", unit="m")

    def equations(self):
        return [self.flange.f == 0, self.s == self.flange.s]


def oscillator(c=4.0, d=0.4, m=0.1, s=0.1):
    model = Model("oscillator")
    model.fixed = tr.Fixed(s0=0.0)
    model.spring = tr.Spring(c=c)
    model.damper = tr.Damper(d=d)
    model.mass = tr.Mass(m=m, s=s, v=0.0)
    connect(model.fixed.flange, model.spring.flange_a)
    connect(model.spring.flange_b, model.mass.flange_a)
    connect(model.fixed.flange, model.damper.flange_a)
    connect(model.damper.flange_b, model.mass.flange_a)
    return model


def stiff_pair():
    """A 1e6 N/m spring between two 1 kg masses, softly tied to ground."""
    model = Model("stiff")
    model.fixed = tr.Fixed()
    model.soft = tr.SpringDamper(c=10.0, d=1.0)
    model.m1 = tr.Mass(m=1.0, s=0.2, v=0.0)
    model.hard = tr.SpringDamper(c=1e6, d=10.0)
    model.m2 = tr.Mass(m=1.0, s=0.201, v=0.0)
    connect(model.fixed.flange, model.soft.flange_a)
    connect(model.soft.flange_b, model.m1.flange_a)
    connect(model.m1.flange_b, model.hard.flange_a)
    connect(model.hard.flange_b, model.m2.flange_a)
    return model


def driven():
    """Mass on a spring driven by a top-level input, position as a top-level output."""
    model = Model("driven")
    model.fixed = tr.Fixed()
    model.spring = tr.SpringDamper(c=20.0, d=0.5)
    model.mass = tr.Mass(m=0.5, s=0.0, v=0.0)
    model.force = SignalForce()
    model.sensor = PositionSensor()
    model.f = RealInput("Force on the mass", unit="N")
    model.y = RealOutput("Position of the mass", unit="m")
    connect(model.fixed.flange, model.spring.flange_a)
    connect(model.spring.flange_b, model.mass.flange_a)
    connect(model.force.flange, model.mass.flange_b)
    connect(model.sensor.flange, model.mass.flange_b)
    connect(model.f, model.force.f)
    connect(model.sensor.s, model.y)
    return model


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    out = tmp_path_factory.mktemp("fmus")
    return {
        ("oscillator", v): export_fmu(oscillator(), out / f"oscillator{v}.fmu", fmi_version=v)
        for v in ("2.0", "3.0")
    } | {
        ("stiff", "2.0"): export_fmu(stiff_pair(), out / "stiff.fmu"),
        ("driven", "2.0"): export_fmu(driven(), out / "driven2.fmu"),
        ("driven", "3.0"): export_fmu(driven(), out / "driven3.fmu", fmi_version="3.0"),
    }


def vrs(path):
    return {v.name: v.valueReference for v in read_model_description(path).modelVariables}


# ------------------------------------------------------------------ static checks

@pytest.mark.parametrize("key", [("oscillator", "2.0"), ("oscillator", "3.0"),
                                 ("driven", "2.0"), ("driven", "3.0")])
def test_validation_and_binary(fmus, key, tmp_path):
    path = fmus[key]
    assert validate_fmu(path) == []
    prefix = "fmi2" if key[1] == "2.0" else "fmi3"
    with zipfile.ZipFile(path) as zf:
        names = zf.namelist()
        lib = next(n for n in names if n.startswith("binaries/") and n.endswith(".so"))
        assert binary_problems(zf.extract(lib, tmp_path), prefix) == []
        assert "sources/acausal_fmu.c" in names and "sources/am_ode.c" in names
        assert ("sources/buildDescription.xml" in names) == (key[1] == "3.0")
    exported = subprocess.run(["nm", "-D", "--defined-only", str(tmp_path / lib)],
                              capture_output=True, text=True).stdout.split()
    assert f"{prefix}DoStep" in exported and f"{prefix}GetDirectionalDerivative" in exported


def test_model_description_content(fmus):
    md = read_model_description(fmus[("driven", "2.0")])
    by_name = {v.name: v for v in md.modelVariables}
    assert by_name["spring.c"].causality == "parameter"
    assert by_name["spring.c"].variability == "tunable"
    assert by_name["f"].causality == "input" and by_name["f"].unit == "N"
    assert by_name["y"].causality == "output"
    assert by_name["mass.s"].initial == "exact"
    assert by_name["spring.d"].unit == "N.s/m"
    units = {u.name: u.baseUnit for u in md.unitDefinitions}
    assert (units["N.s/m"].kg, units["N.s/m"].s, units["N.s/m"].m) == (1, -1, 0)
    states = [d.variable.derivative.name for d in md.derivatives]
    assert sorted(states) == sorted(build(driven()).state_names)
    assert all(v.nominal and float(v.nominal) > 0 for v in md.modelVariables
               if v.name in states)
    (out,) = md.outputs
    assert {d.name for d in out.dependencies} <= set(states)


def test_missing_compiler_leaves_no_file(tmp_path, monkeypatch):
    monkeypatch.setenv("PATH", str(tmp_path / "empty"))
    monkeypatch.delenv("CC", raising=False)
    with pytest.raises(FMUError, match="C compiler"):
        export_fmu(oscillator(), tmp_path / "x.fmu")
    assert not (tmp_path / "x.fmu").exists()


def test_compile_error_leaves_no_file(tmp_path, monkeypatch):
    fake = tmp_path / "bin"
    fake.mkdir()
    cc = fake / "badcc"
    cc.write_text("#!/bin/sh\necho 'fatal: no thanks' >&2\nexit 1\n")
    cc.chmod(0o755)
    monkeypatch.setenv("CC", str(cc))
    with pytest.raises(FMUError, match="no thanks"):
        export_fmu(oscillator(), tmp_path / "out" / "x.fmu")
    assert list((tmp_path / "out").iterdir()) == []


# ------------------------------------------------------------------ numerics

@pytest.mark.parametrize("version", ["2.0", "3.0"])
def test_me_and_cs_match_native(fmus, version):
    check = check_fmu(fmus[("oscillator", version)], oscillator(), stop_time=3.0,
                      interval=0.01)
    assert check.problems == []
    for interface in ("ModelExchange", "CoSimulation"):
        name, err = check.worst(interface)
        assert err < 1e-5, (interface, name, err)


def test_cs_independent_of_communication_step(fmus):
    path = fmus[("oscillator", "2.0")]
    runs = {h: simulate_fmu(path, fmi_type="CoSimulation", stop_time=2.0, output_interval=h,
                            relative_tolerance=1e-8, output=["mass.s", "mass.v"])
            for h in (1e-3, 1e-2, 1e-1)}
    coarse = runs[1e-1]
    for h in (1e-3, 1e-2):
        fine = runs[h]
        idx = np.searchsorted(fine["time"], coarse["time"] - 1e-12)
        assert np.allclose(fine["time"][idx], coarse["time"], atol=1e-9)
        for name in ("mass.s", "mass.v"):
            err = np.max(np.abs(fine[name][idx] - coarse[name])) / np.ptp(coarse[name])
            assert err < 1e-7, (h, name, err)


def test_stiff_spring_in_cs(fmus):
    rm = build(stiff_pair())
    native = simulate(rm, stop_time=0.5, interval=1e-3, rtol=1e-10, atol=1e-12)
    res = simulate_fmu(fmus[("stiff", "2.0")], fmi_type="CoSimulation", stop_time=0.5,
                       output_interval=1e-3, relative_tolerance=1e-8,
                       output=["m1.s", "m2.s", "hard.f"])
    for name in ("m1.s", "m2.s", "hard.f"):
        assert compare_signals(res["time"], res[name], native.time, native[name]) < 1e-5


def test_inputs_and_outputs(fmus):
    # A constant input keeps the comparison free of fmpy's input sampling between outputs.
    native = simulate(driven(), stop_time=2.0, interval=0.01, rtol=1e-10, atol=1e-12,
                      inputs={"f": 1.5})
    for version in ("2.0", "3.0"):
        for interface in ("ModelExchange", "CoSimulation"):
            res = simulate_fmu(fmus[("driven", version)], fmi_type=interface,
                               stop_time=2.0, output_interval=0.01, relative_tolerance=1e-9,
                               start_values={"f": 1.5}, output=["y", "mass.v"])
            for name in ("y", "mass.v"):
                err = compare_signals(res["time"], res[name], native.time, native[name])
                assert err < 1e-5, (version, interface, name, err)


# ------------------------------------------------------------------ low-level FMI

def _slave(path, unzipdir, name):
    md = read_model_description(path)
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipdir,
                    modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
    fmu.instantiate()
    return fmu


def _start(fmu, values=None, tolerance=1e-8):
    fmu.setupExperiment(tolerance=tolerance, startTime=0.0)
    for vr, value in (values or {}).items():
        fmu.setReal([vr], [value])
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()


def _run(fmu, vr, steps=50, h=0.02, first=0):
    out = []
    for k in range(first, first + steps):
        fmu.doStep(currentCommunicationPoint=k * h, communicationStepSize=h)
        out.append(fmu.getReal([vr])[0])
    return np.array(out)


def test_instances_are_independent(fmus, tmp_path):
    path = fmus[("oscillator", "2.0")]
    unzipdir = extract(path, unzipdir=tmp_path / "x")
    v = vrs(path)
    single = _slave(path, unzipdir, "single")
    _start(single)
    expected = _run(single, v["mass.s"])
    single.terminate()
    single.freeInstance()
    a, b = _slave(path, unzipdir, "a"), _slave(path, unzipdir, "b")
    _start(a)
    _start(b, {v["spring.c"]: 9.0})          # b differs, a must not notice
    got_a, got_b = [], []
    for k in range(50):
        for fmu, got in ((a, got_a), (b, got_b)):
            fmu.doStep(currentCommunicationPoint=k * 0.02, communicationStepSize=0.02)
            got.append(fmu.getReal([v["mass.s"]])[0])
    assert np.array_equal(got_a, expected)
    assert not np.allclose(got_b, expected)
    for fmu in (a, b):
        fmu.terminate()
        fmu.freeInstance()


def test_reset_and_state_restore(fmus, tmp_path):
    path = fmus[("oscillator", "2.0")]
    v = vrs(path)
    fmu = _slave(path, extract(path, unzipdir=tmp_path / "x"), "r")
    _start(fmu)
    first = _run(fmu, v["mass.s"])
    fmu.reset()
    _start(fmu)
    assert np.array_equal(_run(fmu, v["mass.s"], steps=25), first[:25])
    state = fmu.getFMUstate()
    blob = fmu.serializeFMUstate(state)
    rest = _run(fmu, v["mass.s"], steps=25, first=25)
    assert np.array_equal(rest, first[25:])
    fmu.setFMUstate(state)
    assert np.array_equal(_run(fmu, v["mass.s"], steps=25, first=25), first[25:])
    restored = fmu.deSerializeFMUstate(blob)
    fmu.setFMUstate(restored)
    assert np.array_equal(_run(fmu, v["mass.s"], steps=25, first=25), first[25:])
    fmu.freeFMUstate(state)
    fmu.freeFMUstate(restored)
    fmu.terminate()
    fmu.freeInstance()


def test_parameters_and_start_values_before_init(fmus, tmp_path):
    path = fmus[("oscillator", "2.0")]
    v = vrs(path)
    fmu = _slave(path, extract(path, unzipdir=tmp_path / "x"), "p")
    _start(fmu, {v["spring.c"]: 9.0, v["mass.s"]: 0.25}, tolerance=1e-9)
    assert fmu.getReal([v["mass.s"]])[0] == pytest.approx(0.25, abs=1e-12)
    got = _run(fmu, v["mass.s"])
    native = simulate(oscillator(), stop_time=1.0, interval=0.02, rtol=1e-10, atol=1e-12,
                      parameters={"spring.c": 9.0, "mass.s": 0.25})
    assert np.max(np.abs(got - native["mass.s"][1:])) < 1e-6
    fmu.terminate()
    fmu.freeInstance()


def test_illegal_calls_return_errors(fmus, tmp_path):
    path = fmus[("oscillator", "2.0")]
    fmu = _slave(path, extract(path, unzipdir=tmp_path / "x"), "e")
    with pytest.raises(FMICallException):
        fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=0.1)   # before init
    _start(fmu)
    for call in (lambda: fmu.setReal([10**6], [1.0]), lambda: fmu.getReal([10**6]),
                 lambda: fmu.setReal([vrs(path)["mass.a"]], [1.0]),
                 lambda: fmu.getInteger([0])):
        with pytest.raises(FMICallException) as info:
            call()
        assert info.value.status == 3   # fmi2Error, not a crash
    fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=0.1)       # still usable
    fmu.terminate()
    fmu.freeInstance()


def test_fmi3_low_level(fmus, tmp_path):
    path = fmus[("driven", "3.0")]
    md = read_model_description(path)
    v = vrs(path)
    fmu = FMU3Slave(guid=md.instantiationToken, unzipDirectory=extract(path, tmp_path / "x"),
                    modelIdentifier=md.coSimulation.modelIdentifier, instanceName="f3")
    fmu.instantiate()
    fmu.enterInitializationMode(tolerance=1e-9, startTime=0.0)
    fmu.exitInitializationMode()
    fmu.setFloat64([v["f"]], [2.0])
    for k in range(200):
        fmu.doStep(currentCommunicationPoint=k * 0.05, communicationStepSize=0.05)
    native = simulate(driven(), stop_time=10.0, interval=0.05, rtol=1e-10, atol=1e-12,
                      inputs={"f": 2.0})
    assert fmu.getFloat64([v["y"]])[0] == pytest.approx(native["y"][-1], abs=1e-6 * 0.1)
    with pytest.raises(FMICallException):
        fmu.setFloat64([10**6], [1.0])
    fmu.terminate()
    fmu.freeInstance()


def test_directional_derivatives_match_finite_differences(fmus, tmp_path):
    path = fmus[("driven", "2.0")]
    md = read_model_description(path)
    v = vrs(path)
    rm = build(driven())
    fmu = FMU2Model(guid=md.guid, unzipDirectory=extract(path, tmp_path / "x"),
                    modelIdentifier=md.modelExchange.modelIdentifier, instanceName="d")
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.setReal([v["mass.s"]], [0.03])
    fmu.enterInitializationMode()
    # Initialization Mode: derivatives of initial unknowns with respect to start values.
    ders = [v[f"der({n})"] for n in rm.state_names]
    states = [v[n] for n in rm.state_names]
    (sens_init,) = [fmu.getDirectionalDerivative(states, [v["mass.s"]], [1.0])]
    fmu.exitInitializationMode()
    fmu.newDiscreteStates()
    fmu.enterContinuousTimeMode()
    x0 = np.array(fmu.getReal(states))
    fmu.setReal([v["f"]], [0.7])
    knowns = states + [v["f"], v["spring.c"]]
    unknowns = ders + [v["y"], v["spring.f"]]

    def evaluate(xu):
        fmu.setContinuousStates(np.ctypeslib.as_ctypes(np.array(xu[:len(states)])),
                                len(states))
        fmu.setReal([v["f"]], [xu[len(states)]])
        return np.array(fmu.getReal(unknowns))

    base = np.concatenate([x0, [0.7]])
    for j, known in enumerate(knowns[:-1]):
        seed = [0.0] * len(knowns[:-1])
        seed[j] = 1.0
        evaluate(base)
        ad = np.array(fmu.getDirectionalDerivative(unknowns, knowns[:-1], seed))
        eps = 1e-6 * max(1.0, abs(base[j]))
        up, down = base.copy(), base.copy()
        up[j] += eps
        down[j] -= eps
        fd = (evaluate(up) - evaluate(down)) / (2 * eps)
        assert np.allclose(ad, fd, rtol=1e-6, atol=1e-6), (known, ad, fd)
    evaluate(base)
    # the parameter as a known: spring force changes by s_rel per unit of c
    (dfdc,) = fmu.getDirectionalDerivative([v["spring.f"]], [v["spring.c"]], [1.0])
    assert dfdc == pytest.approx(fmu.getReal([v["spring.s_rel"]])[0], rel=1e-12)
    # mass.s = s_rel (fixed at 0) -> d s_rel(0) / d start(mass.s) = 1
    assert sens_init[states.index(v["spring.s_rel"])] == pytest.approx(1.0)
    fmu.terminate()
    fmu.freeInstance()


@pytest.mark.parametrize("version", ["2.0", "3.0"])
def test_fmu_checks_initial_equations_left_over(tmp_path, version, capsys):
    """An InitializeFlange gives a mass on a spring three initial conditions for two states.
    With a consistent acceleration the FMU initializes (mass.a = -0.8, as native); with
    another set before initialization, exitInitializationMode fails with an error naming
    the initial equation, as native initialization does."""
    from test_library_translational import _initialized_oscillator

    model = _initialized_oscillator({"s_start": 0.2, "v_start": -1.0, "a_start": -0.8})
    path = export_fmu(model, tmp_path / "initialized.fmu", fmi_version=version)
    out = simulate_fmu(str(path), stop_time=0.5, output=["mass.s", "mass.a"])
    native = simulate(model, stop_time=0.5, rtol=1e-10, atol=1e-12)
    assert out["mass.a"][0] == pytest.approx(-0.8, abs=1e-10)
    assert np.interp(0.5, out["time"], out["mass.s"]) == pytest.approx(native["mass.s"][-1],
                                                                      abs=1e-6)
    # fmpy's default logger prints the FMU's messages (a logger passed to simulate_fmu is
    # freed while fmpy's FMI 2.0 log proxy still points at it: a later FMU's log crashes).
    capsys.readouterr()
    with pytest.raises(FMICallException, match="ExitInitializationMode failed with status 3"):
        simulate_fmu(str(path), stop_time=0.5, start_values={"a_start_signal.k": 0.3})
    text = capsys.readouterr().out
    assert ("conflicting initial conditions: init, initial equation 3: 0 = (der(v_flange)"
            "-a_start) does not hold (residual -1.1)") in text, text
