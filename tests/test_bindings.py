"""Parameters bound to a composite's parameters (Modelica's ``Spring spring(c=c)``).

A child's parameter given an expression of other parameters is calculated from them in every
run: the composite's parameter is the one runs, sweeps, fits and FMUs set.
"""

import shutil

import numpy as np
import pytest

from acausal import (
    Component,
    Model,
    ModelError,
    Parameter,
    ParameterError,
    ParameterTypeError,
    UnitError,
    build,
    connect,
    simulate,
    sweep,
)
from acausal.estimation import fit
from library import translational as tr
from library.translational.interfaces import Flange


class Strut(Component):
    """Spring and damper in parallel, their constants bound to the strut's own."""

    c = Parameter(1000.0, unit="N/m", min=0.0, description="Stiffness of the strut")
    d = Parameter(50.0, unit="N.s/m", min=0.0, description="Damping of the strut")

    def __init__(self, spring_c=None, damper_d=None, **kwargs):
        super().__init__(**kwargs)
        self.flange_a = Flange("Body side")
        self.flange_b = Flange("Wheel side")
        self.spring = tr.Spring(c=self.c if spring_c is None else spring_c(self))
        self.damper = tr.Damper(d=self.d if damper_d is None else damper_d(self))
        connect(self.flange_a, self.spring.flange_a)
        connect(self.spring.flange_b, self.flange_b)
        connect(self.flange_a, self.damper.flange_a)
        connect(self.damper.flange_b, self.flange_b)


def quarter(strut=None, m=0.1):
    q = Model("quarter")
    q.ground = tr.Fixed()
    q.strut = strut if strut is not None else Strut(c=4.0, d=0.4)
    q.body = tr.Mass(m=m, s=0.1, v=0.0)
    connect(q.ground.flange, q.strut.flange_a)
    connect(q.strut.flange_b, q.body.flange_a)
    return q


def textbook(t, c=4.0, d=0.4, m=0.1, s0=0.1):
    """Free response of the damped oscillator from rest (underdamped)."""
    delta, w0 = d / (2 * m), np.sqrt(c / m)
    wd = np.sqrt(w0**2 - delta**2)
    return s0 * np.exp(-delta * t) * (np.cos(wd * t) + delta / wd * np.sin(wd * t))


def test_bound_parameters_follow_the_composite():
    rm = build(quarter())
    assert "strut.c" in rm.parameter_names and "strut.d" in rm.parameter_names
    assert "strut.spring.c" not in rm.parameter_names
    assert rm.bindings == {"strut.spring.c": "strut.c", "strut.damper.d": "strut.d"}
    info = rm.info["strut.spring.c"]
    assert info.kind == "calculated parameter" and info.start == 4.0 and info.unit == "N/m"
    res = simulate(rm, stop_time=3.0, interval=1e-3, rtol=1e-10, atol=1e-12)
    assert np.max(np.abs(res["body.s"] - textbook(res.time))) < 1e-8
    assert np.all(res["strut.spring.c"] == 4.0) and np.all(res["strut.damper.d"] == 0.4)


def test_setting_the_composite_parameter_sets_the_bound_ones():
    """A run with strut.c = 9 is the model built with 9 (1e-12), reported as such."""
    rm = build(quarter())
    res = simulate(rm, stop_time=2.0, parameters={"strut.c": 9.0, "strut.d": 0.2},
                   rtol=1e-10, atol=1e-12)
    again = simulate(quarter(Strut(c=9.0, d=0.2)), stop_time=2.0, rtol=1e-10, atol=1e-12)
    assert np.max(np.abs(res["body.s"] - again["body.s"])) < 1e-12
    assert np.max(np.abs(res["body.s"] - textbook(res.time, c=9.0, d=0.2))) < 1e-8
    assert res["strut.spring.c"][0] == 9.0 and res.parameters["strut.c"] == 9.0


def test_a_binding_may_be_an_expression():
    """Spring constant 2*c: the oscillator's frequency is sqrt(2c/m)."""
    rm = build(quarter(Strut(c=2.0, d=0.4, spring_c=lambda s: 2 * s.c)))
    assert rm.bindings["strut.spring.c"] == "(2.*strut.c)"
    res = simulate(rm, stop_time=3.0, interval=1e-3, rtol=1e-10, atol=1e-12,
                   parameters={"strut.c": 3.0})
    assert np.max(np.abs(res["body.s"] - textbook(res.time, c=6.0))) < 1e-8


def test_bindings_through_two_levels():
    """A suspension's stiffness bound into its strut, bound into the strut's spring."""
    class Suspension(Component):
        k = Parameter(1.0, unit="N/m", min=0.0, description="Suspension stiffness")

        def __init__(self, **kwargs):
            super().__init__(**kwargs)
            self.flange_a, self.flange_b = Flange("Body"), Flange("Wheel")
            self.strut = Strut(c=self.k, d=0.4)
            connect(self.flange_a, self.strut.flange_a)
            connect(self.strut.flange_b, self.flange_b)

    rm = build(quarter(Suspension(k=4.0)))
    assert rm.bindings == {"strut.strut.c": "strut.k", "strut.strut.spring.c": "strut.k",
                           "strut.strut.damper.d": "strut.strut.d"}
    res = simulate(rm, stop_time=3.0, interval=1e-3, rtol=1e-10, atol=1e-12,
                   parameters={"strut.k": 5.0})
    assert np.max(np.abs(res["body.s"] - textbook(res.time, c=5.0))) < 1e-8


def test_many_bound_composites_in_a_loop():
    """Alike composites, each bound to its own parameters (no template shares them)."""
    model = Model("struts")
    model.ground = tr.Fixed()
    for k, c in enumerate([1.0, 4.0, 9.0]):
        strut = model.add(f"strut{k}", Strut(c=c, d=0.0))
        body = model.add(f"body{k}", tr.Mass(m=1.0, s=0.1, v=0.0))
        connect(model.ground.flange, strut.flange_a)
        connect(strut.flange_b, body.flange_a)
    res = simulate(model, stop_time=2.0, rtol=1e-10, atol=1e-12,
                   parameters={"strut2.c": 16.0})
    for k, c in enumerate([1.0, 4.0, 16.0]):
        assert np.max(np.abs(res[f"body{k}.s"] - 0.1 * np.cos(np.sqrt(c) * res.time))) < 1e-8


@pytest.mark.parametrize("call", [
    lambda rm: simulate(rm, parameters={"strut.spring.c": 3.0}),
    lambda rm: sweep(rm, parameters={"strut.spring.c": [1.0, 2.0]}, outputs=["body.s"]),
    lambda rm: fit(rm, {"time": [0.0, 1.0], "body.s": [0.1, 0.0]}, ["strut.spring.c"]),
], ids=["simulate", "sweep", "fit"])
def test_a_bound_parameter_cannot_be_set(call):
    with pytest.raises(ParameterError, match=r"strut\.spring\.c is bound to strut\.c .*set "
                                             "the parameters it depends on"):
        call(build(quarter()))


def test_bounds_of_a_bound_parameter_are_checked():
    with pytest.raises(ParameterError, match=r"strut\.spring\.c \(= \(strut\.c-10\)\) = -6 "
                                             "is below its minimum 0"):
        build(quarter(Strut(c=4.0, d=0.4, spring_c=lambda s: s.c - 10)))
    rm = build(quarter(Strut(c=14.0, d=0.4, spring_c=lambda s: s.c - 10)))
    with pytest.raises(ParameterError, match=r"strut\.spring\.c \(= \(strut\.c-10\)\) = -1"):
        simulate(rm, parameters={"strut.c": 9.0})


def test_binding_to_a_variable_is_refused():
    with pytest.raises(ParameterTypeError, match=r"Spring\.c is bound to .*depends on "
                                                 r"flange_a\.s: a parameter can depend on "
                                                 "parameters only"):
        quarter(Strut(c=4.0, spring_c=lambda s: 2 * s.flange_a.s))


def test_binding_of_another_unit_is_a_unit_error():
    with pytest.raises(UnitError, match=r"unit mismatch in strut\.spring: strut\.spring\.c = "
                                        r"strut\.d: .* kg/s2 and kg/s"):
        build(quarter(Strut(c=4.0, d=0.4, spring_c=lambda s: s.d)))


def test_binding_to_a_parameter_outside_the_model_is_refused():
    other = Strut(c=4.0)
    with pytest.raises(ModelError, match=r"strut\.spring\.c is bound to c, which uses "
                                         r"Strut\.c: not a parameter of quarter"):
        build(quarter(Strut(spring_c=lambda s: other.c)))


def test_constant_expression_is_a_value():
    import casadi as ca
    rm = build(quarter(Strut(c=4.0, d=0.4, spring_c=lambda s: ca.SX(6.0))))
    assert "strut.spring.c" in rm.parameter_names and "strut.spring.c" not in rm.bindings


def test_sweep_over_the_composite_parameter():
    rm = build(quarter())
    table = sweep(rm, parameters={"strut.c": [4.0, 9.0]}, outputs=["body.s"], stop_time=1.0,
                  reduce="final", executor="serial")
    for c, value in zip([4.0, 9.0], table["body.s"]):
        assert abs(value - textbook(1.0, c=c)) < 1e-5


def test_fit_estimates_the_composite_parameter():
    t = np.linspace(0.0, 3.0, 120)
    data = {"time": t, "body.s": textbook(t, c=6.0, d=0.3)}
    est = fit(quarter(), data, ["strut.c", "strut.d"])
    assert abs(est.parameters["strut.c"] / 6.0 - 1) < 1e-4
    assert abs(est.parameters["strut.d"] / 0.3 - 1) < 1e-4


def test_fit_keeps_bound_parameters_within_their_bounds():
    """The data grow (damping -0.1): they are fitted exactly by strut.d = 0.4, which gives
    the bound damper.d = strut.d - 0.5 the value -0.1, below its minimum 0. The fit stops
    at the bound instead, and the fitted values simulate."""
    t = np.linspace(0.0, 3.0, 120)
    data = {"time": t, "body.s": textbook(t, c=4.0, d=-0.1)}
    model = quarter(Strut(c=4.0, d=1.0, damper_d=lambda s: s.d - 0.5))
    est = fit(model, data, ["strut.d"])
    assert abs(est.parameters["strut.d"] - 0.5) < 1e-6
    assert est.results[0]["strut.damper.d"][0] >= 0.0
    simulate(model, stop_time=1.0, parameters=est.parameters)


def test_optimize_keeps_bound_parameters_within_their_bounds():
    """Least damping wanted: strut.d would go to its own minimum 0, but the bound
    damper.d = strut.d - 0.5 must stay at or above 0."""
    from acausal.estimation import integral, optimize
    model = quarter(Strut(c=4.0, d=1.0, damper_d=lambda s: s.d - 0.5))
    opt = optimize(model, -1000 * integral("body.s**2"), ["strut.d"], stop_time=2.0)
    assert abs(opt.parameters["strut.d"] - 0.5) < 1e-6


def test_fit_refuses_a_guess_that_puts_a_bound_parameter_outside():
    t = np.linspace(0.0, 1.0, 20)
    data = {"time": t, "body.s": textbook(t)}
    model = quarter(Strut(c=4.0, d=1.0, damper_d=lambda s: s.d - 0.5))
    with pytest.raises(ParameterError, match=r"strut\.damper\.d \(= \(strut\.d-0\.5\)\) = "
                                             "-0.3 is below its minimum 0"):
        fit(model, data, {"strut.d": 0.2})


@pytest.mark.skipif(shutil.which("gcc") is None and shutil.which("cc") is None,
                    reason="FMU export needs a C compiler")
@pytest.mark.parametrize("version", ["2.0", "3.0"])
def test_fmu_exposes_bound_parameters_as_calculated(tmp_path, version):
    from fmpy import read_model_description, simulate_fmu
    from fmpy.validation import validate_fmu

    from acausal.fmi import export_fmu

    path = export_fmu(quarter(), tmp_path / "quarter.fmu", fmi_version=version)
    assert validate_fmu(str(path)) == []
    variables = {v.name: v for v in read_model_description(str(path)).modelVariables}
    bound = variables["strut.spring.c"]
    assert (bound.causality, bound.variability) == ("calculatedParameter", "tunable")
    assert variables["strut.c"].causality == "parameter"
    res = simulate_fmu(str(path), stop_time=2.0, output_interval=1e-3,
                       relative_tolerance=1e-10, start_values={"strut.c": 9.0},
                       output=["body.s", "strut.spring.c"])
    assert np.all(res["strut.spring.c"] == 9.0)
    assert np.max(np.abs(res["body.s"] - textbook(res["time"], c=9.0))) < 1e-6
    with pytest.raises(Exception, match="SetReal failed|SetFloat64 failed"):
        simulate_fmu(str(path), stop_time=0.1, start_values={"strut.spring.c": 9.0})


def test_info_lists_the_calculated_parameters(capsys, monkeypatch):
    from types import SimpleNamespace

    from acausal import cli

    info = cli.model_info(quarter())
    assert info["bindings"] == {"strut.spring.c": "strut.c", "strut.damper.d": "strut.d"}
    assert "strut.spring.c" not in info["parameters"] and "strut.c" in info["parameters"]
    monkeypatch.setattr(cli, "load_model", lambda spec: quarter())
    cli._cmd_info(SimpleNamespace(model="quarter", json=False))
    out = capsys.readouterr().out
    assert "calculated parameters:\n  strut.spring.c = strut.c\n" in out


def test_bound_time_table_start_shifts_it():
    """TimeTable's shift_time defaults to start_time, also when start_time is bound."""
    from acausal import Parameter as P, RealOutput
    from library import signals

    class Delayed(Component):
        delay = P(0.5, unit="s", description="When the table starts")

        def __init__(self, **kwargs):
            super().__init__(**kwargs)
            self.y = RealOutput("Output")
            self.table = signals.TimeTable([(0.0, 0.0), (1.0, 2.0)],
                                           start_time=self.delay)
            connect(self.table.y, self.y)

    m = Model("delayed")
    m.d = Delayed()
    m.y = RealOutput("Output")
    connect(m.d.y, m.y)
    rm = build(m)
    assert rm.bindings == {"d.table.start_time": "d.delay", "d.table.shift_time": "d.delay"}
    res = simulate(rm, stop_time=2.0, interval=0.25, parameters={"d.delay": 0.75})
    # The table shifted to start at 0.75 s (extrapolated linearly past its end, as MSL's).
    expected = np.where(res.time < 0.75, 0.0, 2.0 * (res.time - 0.75))
    assert np.max(np.abs(res["y"] - expected)) < 1e-12


def test_bound_pulse_period_count_is_refused():
    from library import signals

    class Pulses(Component):
        n = Parameter(2.0, description="Number of pulses")

        def __init__(self, **kwargs):
            super().__init__(**kwargs)
            self.pulse = signals.Pulse(n_period=self.n)

    m = Model("pulses")
    m.p = Pulses()
    with pytest.raises(ModelError, match=r"p\.pulse: n_period fixes the number of time "
                                         "events and cannot be bound"):
        build(m)
