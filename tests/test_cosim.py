"""The co-simulation master: orders, extrapolation, algebraic loops, step rejection, errors.

Native models take part as exported FMUs. A two-mass oscillator cut at the spring into a
mass FMU (force in, position/speed out) and a spring FMU (positions and speeds in, forces
out) is compared with the uncut native model; the MSL GenerationOfFMUs co-simulation is in
tests/test_msl_reference.py.
"""

import numpy as np
import pytest

from acausal import FMUError, Model, RealInput, RealOutput, connect, export_fmu, simulate
from acausal.fmi.cosim import cosimulate
from library import translational as tr
from library.examples import msl_fmus


def _mass(name, m, s0):
    model = Model(name)
    model.mass = tr.Mass(m=m, s=s0, v=0.0)
    model.adaptor = tr.GeneralForceToPositionAdaptor(use_pder2=False)
    model.f = RealInput(unit="N")
    model.s = RealOutput(unit="m")
    model.v = RealOutput(unit="m/s")
    connect(model.mass.flange_b, model.adaptor.flange)
    connect(model.f, model.adaptor.f)
    connect(model.adaptor.p, model.s)
    connect(model.adaptor.pder, model.v)
    return model


def _spring():
    model = Model("SpringDamperBlock")
    model.a1 = tr.GeneralPositionToForceAdaptor(use_pder2=False)
    model.a2 = tr.GeneralPositionToForceAdaptor(use_pder2=False)
    model.sd = tr.SpringDamper(c=100.0, d=1.0)
    for k in (1, 2):
        model.add(f"s{k}", RealInput(unit="m"))
        model.add(f"v{k}", RealInput(unit="m/s"))
        model.add(f"f{k}", RealOutput(unit="N"))
        adaptor = getattr(model, f"a{k}")
        connect(getattr(model, f"s{k}"), adaptor.p)
        connect(getattr(model, f"v{k}"), adaptor.pder)
        connect(adaptor.f, getattr(model, f"f{k}"))
    connect(model.a1.flange, model.sd.flange_a)
    connect(model.sd.flange_b, model.a2.flange)
    return model


def _native():
    m = Model("TwoMasses")
    m.m1 = tr.Mass(m=1.0, s=0.1, v=0.0)
    m.m2 = tr.Mass(m=2.0, s=0.0, v=0.0)
    m.sd = tr.SpringDamper(c=100.0, d=1.0)
    connect(m.m1.flange_b, m.sd.flange_a)
    connect(m.sd.flange_b, m.m2.flange_a)
    return m


CONNECTIONS = [("m1.s", "spring.s1"), ("m1.v", "spring.v1"), ("m2.s", "spring.s2"),
               ("m2.v", "spring.v2"), ("spring.f1", "m1.f"), ("spring.f2", "m2.f")]


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    d = tmp_path_factory.mktemp("cosim")
    return {"m1": export_fmu(_mass("Mass1", 1.0, 0.1), d / "m1.fmu"),
            "m2": export_fmu(_mass("Mass2", 2.0, 0.0), d / "m2.fmu"),
            "spring": export_fmu(_spring(), d / "spring.fmu")}


@pytest.fixture(scope="module")
def reference():
    return simulate(_native(), stop_time=1.0, interval=1e-3, rtol=1e-10, atol=1e-12)


def _error(res, ref):
    return max(np.max(np.abs(np.interp(res.time, ref.time, ref[f"{k}.s"]) - res[f"{k}.s"]))
               for k in ("m1", "m2"))


@pytest.mark.parametrize("order", ["gauss-seidel", "jacobi"])
@pytest.mark.parametrize("extrapolation", ["hold", "linear"])
def test_cut_oscillator_converges_to_the_native_model(fmus, reference, order, extrapolation):
    errors = [_error(cosimulate(fmus, CONNECTIONS, stop_time=1.0, step=h, order=order,
                                extrapolation=extrapolation), reference) for h in (4e-3, 2e-3)]
    # Amplitude 0.1 m: first-order coupling error, shrinking with the step.
    assert errors[1] < 0.6 * errors[0]
    assert errors[1] < (2e-3 if extrapolation == "linear" else 1e-2)


def test_linear_extrapolation_beats_hold(fmus, reference):
    hold, linear = (_error(cosimulate(fmus, CONNECTIONS, stop_time=1.0, step=2e-3,
                                      extrapolation=e), reference) for e in ("hold", "linear"))
    assert linear < 0.5 * hold


def test_result_names_and_statistics(fmus):
    res = cosimulate(fmus, CONNECTIONS, stop_time=0.1, step=1e-2, output_interval=2e-2)
    assert "m1.mass.s" in res.names and "spring.f1" in res.names
    np.testing.assert_allclose(res.time, np.linspace(0, 0.1, 6))
    assert res.statistics["steps"] == 10


def test_step_rejection_subdivides(fmus, reference):
    plain = cosimulate(fmus, CONNECTIONS, stop_time=1.0, step=1e-2)
    checked = cosimulate(fmus, CONNECTIONS, stop_time=1.0, step=1e-2, rejection_tolerance=0.05)
    assert checked.statistics["rejected"] > 0
    assert _error(checked, reference) < _error(plain, reference)


def test_algebraic_loop_is_solved(tmp_path):
    """DirectInertia and InverseInertia of GenerationOfFMUs form an algebraic loop (gain
    J2/J1 = 2, so plain fixed-point iteration would diverge); the master solves it."""
    paths = {"direct": export_fmu(msl_fmus.direct_inertia(1.1), tmp_path / "d.fmu"),
             "inverse": export_fmu(msl_fmus.inverse_inertia(2.2), tmp_path / "i.fmu")}
    conns = [("direct.phi", "inverse.phi"), ("direct.w", "inverse.w"),
             ("direct.a", "inverse.a"), ("inverse.tau", "direct.tau")]
    # An unconnected input keeps the value given before initialization: 3.3 N.m drive.
    res = cosimulate(paths, conns, stop_time=0.2, step=1e-3, order="jacobi",
                     parameters={"direct.tauDrive": 3.3})
    np.testing.assert_allclose(res["direct.a"], 1.0, rtol=1e-9)     # (J1 + J2) a = 3.3
    np.testing.assert_allclose(res["inverse.tau"], 2.2, rtol=1e-9)
    np.testing.assert_allclose(res["direct.w"], res.time, rtol=1e-6, atol=1e-9)


def test_connection_errors_name_the_variable(fmus):
    with pytest.raises(FMUError, match="m1.nothing.*no Real variable 'nothing'"):
        cosimulate(fmus, [("m1.nothing", "spring.s1")], stop_time=0.1, step=0.01)
    with pytest.raises(FMUError, match="'spring.s1' is not an output"):
        cosimulate(fmus, [("spring.s1", "m1.f")], stop_time=0.1, step=0.01)
    with pytest.raises(FMUError, match="connected twice"):
        cosimulate(fmus, [("m1.s", "spring.s1"), ("m2.s", "spring.s1")], stop_time=0.1,
                   step=0.01)
    with pytest.raises(FMUError, match="order must be"):
        cosimulate(fmus, CONNECTIONS, stop_time=0.1, step=0.01, order="random")


def _plant():
    m = Model("Plant")
    m.fixed = tr.Fixed()
    m.spring = tr.Spring(c=4.0)
    m.mass = tr.Mass(m=0.1, s=0.1, v=0.0)
    m.adaptor = tr.GeneralForceToPositionAdaptor(use_pder=False)
    m.f = RealInput(unit="N")
    m.s = RealOutput(unit="m")
    connect(m.fixed.flange, m.spring.flange_a)
    connect(m.spring.flange_b, m.mass.flange_a)
    connect(m.mass.flange_b, m.adaptor.flange)
    connect(m.f, m.adaptor.f)
    connect(m.adaptor.p, m.s)
    return m


@pytest.mark.parametrize("fmi_version", ["2.0", "3.0"])
def test_fmus_of_both_versions_in_the_dae_and_under_the_master(tmp_path, fmi_version):
    from acausal import import_fmu
    from library import signals

    path = export_fmu(_plant(), tmp_path / "plant.fmu", fmi_version=fmi_version)
    native = Model("native")
    native.plant = _plant()
    native.src = signals.Constant(k=0.2)
    connect(native.src.y, native.plant.f)
    ref = simulate(native, stop_time=2.0, interval=0.01, rtol=1e-10, atol=1e-12)
    imported = Model("imported")
    imported.plant = import_fmu(path)
    imported.src = signals.Constant(k=0.2)
    connect(imported.src.y, imported.plant.f)
    res = simulate(imported, stop_time=2.0, interval=0.01, rtol=1e-10, atol=1e-12)
    assert np.max(np.abs(res["plant.s"] - ref["plant.s"])) < 1e-8
    for interface in ("cs", "me"):
        co = cosimulate({"plant": path}, [], stop_time=2.0, step=0.01,
                        interfaces={"plant": interface}, parameters={"plant.f": 0.2},
                        tolerance=1e-8)
        assert np.max(np.abs(co["plant.s"] - ref["plant.s"])) < 1e-5


def test_angle_to_torque_adaptor_takes_its_input_derivatives():
    """InverseInertia's inputs phi, w, a are top-level inputs: index reduction must use w
    and a as the derivatives of phi (MSL's state2), not differentiate the input."""
    t = np.linspace(0.0, 1.0, 201)
    res = simulate(msl_fmus.inverse_inertia(J=2.2), stop_time=1.0, interval=0.01,
                   inputs={"phi": (t, np.sin(3 * t)), "w": (t, 3 * np.cos(3 * t)),
                           "a": (t, -9 * np.sin(3 * t))})
    np.testing.assert_allclose(res["tau"], -2.2 * 9 * np.sin(3 * res.time), atol=2e-3)
    np.testing.assert_allclose(res["inertia.w"], 3 * np.cos(3 * res.time), atol=1e-3)


def test_force_to_position_adaptor_outputs_derivatives():
    m = Model("pushed")
    m.mass = tr.Mass(m=2.0, s=0.0, v=0.0)
    m.adaptor = tr.GeneralForceToPositionAdaptor()
    m.f = RealInput(unit="N")
    connect(m.mass.flange_b, m.adaptor.flange)
    connect(m.f, m.adaptor.f)
    # flange.f = f is the cut force into the adaptor: the mass feels -f.
    res = simulate(m, stop_time=1.0, inputs={"f": -4.0})
    np.testing.assert_allclose(res["adaptor.pder2"], 2.0, rtol=1e-9)
    np.testing.assert_allclose(res["adaptor.pder"], 2.0 * res.time, atol=1e-6)
    np.testing.assert_allclose(res["adaptor.p"], res.time ** 2, atol=1e-6)


def test_fmus_given_as_a_list_are_named_by_their_models(fmus):
    res = cosimulate([fmus["m1"]], [], stop_time=0.05, step=0.01)
    assert "Mass1.mass.s" in res.names
