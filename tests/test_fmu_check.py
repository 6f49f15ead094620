"""check_fmu on a model with a time event (issue #22, point 1) and on a real mismatch."""

import os
import shutil

import pytest

fmpy = pytest.importorskip("fmpy")
if shutil.which(os.environ.get("CC", "cc")) is None and shutil.which("gcc") is None:
    pytest.skip("FMU export needs a C compiler", allow_module_level=True)

from acausal import Model, connect  # noqa: E402
from acausal.fmi import check_fmu, export_fmu  # noqa: E402
from library import signals, translational as tr  # noqa: E402

pytestmark = pytest.mark.slow

STEP_TIME = 0.3137      # not on the 4 ms output grid of a 2 s run


def stepped_oscillator(c=4.0):
    """Mass-spring-damper at rest pushed by a 1 N step force at t = STEP_TIME."""
    m = Model("stepped_oscillator")
    m.fixed = tr.Fixed(s0=0.0)
    m.spring = tr.Spring(c=c)
    m.damper = tr.Damper(d=0.4)
    m.mass = tr.Mass(m=0.1, s=0.0, v=0.0)
    m.step = signals.Step(height=1.0, start_time=STEP_TIME)
    m.force = tr.Force()
    connect(m.fixed.flange, m.spring.flange_a)
    connect(m.spring.flange_b, m.mass.flange_a)
    connect(m.fixed.flange, m.damper.flange_a)
    connect(m.damper.flange_b, m.mass.flange_a)
    connect(m.step.y, m.force.f)
    connect(m.force.flange, m.mass.flange_b)
    return m


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    out = tmp_path_factory.mktemp("fmus")
    return {v: export_fmu(stepped_oscillator(), out / f"stepped{v}.fmu", fmi_version=v)
            for v in ("2.0", "3.0")}


@pytest.mark.parametrize("version", ["2.0", "3.0"])
def test_time_event_passes_in_me_and_cs(fmus, version):
    # Before: ME compared the FMU's value after the step with the native one before it at
    # t = STEP_TIME (error 1.0 of range on the force) and failed.
    check = check_fmu(fmus[version], stepped_oscillator(), stop_time=2.0)
    assert check.ok, str(check)
    assert check.runs["ModelExchange"]["points"] == 503       # 501 + both sides of the step
    for interface in ("ModelExchange", "CoSimulation"):
        assert check.worst(interface)[1] < 1e-6, (interface, check.worst(interface))
        assert check.errors[interface]["force.f"] == 0.0      # the step itself, exactly
    assert "check passed" in str(check)


def test_real_mismatch_names_signal_and_time(fmus):
    # The FMU's spring is 4 N/m, the model's 4.4 N/m: the responses part after the step.
    check = check_fmu(fmus["2.0"], stepped_oscillator(c=4.4), stop_time=2.0)
    assert not check.ok
    for interface in ("ModelExchange", "CoSimulation"):
        name, err = check.worst(interface)
        assert err > 1e-2, (interface, name, err)
        at = check.times[interface][name]
        # Nothing moves before the step; the difference grows with the response.
        assert STEP_TIME < at <= 2.0
        assert check.errors[interface]["step.y"] == 0.0
    report = str(check)
    name, err = check.worst("ModelExchange")
    at = check.times["ModelExchange"][name]
    assert f"({name} at t = {at:.6g} s) > 0.0001" in report
    assert "simulate ModelExchange: FAILED" in report and report.endswith("check FAILED")


def test_parameters_reach_both_runs(fmus):
    # The same deliberate difference given as a parameter to both runs is no mismatch.
    check = check_fmu(fmus["3.0"], stepped_oscillator(), stop_time=2.0,
                      parameters={"spring.c": 4.4}, interfaces=("CoSimulation",))
    assert check.ok, str(check)


@pytest.mark.parametrize("version", ["2.0", "3.0"])
def test_exported_header_and_display_units_pass_fmpy(version, tmp_path):
    from fmpy import read_model_description
    from fmpy.util import fmu_info
    from fmpy.validation import validate_fmu

    from library.examples import msl_rotational
    model = msl_rotational.first()
    model.description, model.author = "Motor, gear and elastic load", "A. Tester"
    path = export_fmu(model, tmp_path / "first.fmu", fmi_version=version)
    assert validate_fmu(str(path)) == []
    md = read_model_description(str(path))
    assert (md.description, md.author) == ("Motor, gear and elastic load", "A. Tester")
    shown = {v.name: v.displayUnit for v in md.modelVariables}
    assert shown["inertia1.phi"] == "deg" and shown["inertia1.w"] == "rpm"
    info = fmu_info(str(path))
    assert "Description        Motor, gear and elastic load" in info
    assert "Generation Tool    acausal " in info
