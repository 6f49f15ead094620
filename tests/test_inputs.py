"""One input semantics (acausal.inputs): tables, extrapolation, jumps, time events and
functions of time, the same for simulate, sweep, fit and optimize."""

import casadi as ca
import numpy as np
import pytest

from acausal import (Model, ParameterError, RealInput, InputTable, connect, fit, optimize,
                     simulate, sweep)
from acausal.estimation import integral
from library import translational as tr

TIGHT = {"rtol": 1e-10, "atol": 1e-12}


def forced_mass(m=2.0):
    model = Model("forced")
    model.u = RealInput(unit="N")
    model.force = tr.Force()
    model.mass = tr.Mass(m=m, s=0.0, v=0.0)
    connect(model.u, model.force.f)
    connect(model.force.flange, model.mass.flange_a)
    return model


def driven_oscillator(d=0.4):
    """The spring-damper-mass of the issue, pushed by the input f."""
    model = Model("driven")
    model.f = RealInput(unit="N")
    model.fixed = tr.Fixed()
    model.spring = tr.Spring(c=4.0)
    model.damper = tr.Damper(d=d)
    model.mass = tr.Mass(m=0.1, s=0.0, v=0.0)
    model.force = tr.Force()
    connect(model.fixed.flange, model.spring.flange_a)
    connect(model.fixed.flange, model.damper.flange_a)
    connect(model.spring.flange_b, model.mass.flange_a)
    connect(model.damper.flange_b, model.mass.flange_a)
    connect(model.f, model.force.f)
    connect(model.force.flange, model.mass.flange_b)
    return model


RAMP = ([0.0, 1.0], [0.0, 1.0])


def test_fit_recovers_damping_from_data_simulated_with_the_same_table():
    """The issue's defect: simulate() held the table's last value, fit() extrapolated it
    (d = 6.38 came back for 0.4). Now both hold it: d = 0.4 within 1e-5."""
    res = simulate(driven_oscillator(0.4), stop_time=3.0, interval=1e-2,
                   inputs={"f": RAMP}, **TIGHT)
    assert res["force.f"][-1] == 1.0
    est = fit(driven_oscillator(0.4), {"time": res.time, "mass.s": res["mass.s"]},
              {"damper.d": 0.3}, inputs={"f": RAMP}, rtol=1e-10, atol=1e-12)
    assert abs(est.parameters["damper.d"] - 0.4) < 1e-5


def test_every_consumer_sees_the_same_signal():
    """simulate, sweep, fit (its fitted run) and optimize (its optimal run) turn one
    table with a jump into the same input signal, to rounding."""
    table = InputTable([0.0, 0.5, 1.0, 1.0, 2.0], [0.0, 1.0, 1.0, -2.0, 3.0],
                      extrapolation="LastTwoPoints")
    t = np.linspace(0.0, 3.0, 61)
    expected = table(t)
    assert expected[-1] == pytest.approx(3.0 + 5.0 * 1.0)   # last segment continued
    res = simulate(driven_oscillator(), stop_time=3.0, interval=0.05, inputs={"f": table},
                   **TIGHT)
    assert 1.0 in res.events

    def at(result):
        # Right limits at the event instant (the value after a jump).
        return result["force.f"][np.searchsorted(result.time, t, side="right") - 1]

    np.testing.assert_allclose(at(res), expected, rtol=0, atol=1e-12)
    _, runs = sweep(driven_oscillator(), {"damper.d": [0.4]}, outputs=["force.f"],
                    trajectories=True, executor="serial", stop_time=3.0, interval=0.05,
                    inputs={"f": table}, **TIGHT)
    np.testing.assert_allclose(at(runs[0]), expected, rtol=0, atol=1e-12)
    est = fit(driven_oscillator(), {"time": res.time, "mass.s": res["mass.s"]},
              {"damper.d": 0.3}, inputs={"f": table}, **TIGHT)
    best = optimize(driven_oscillator(), integral("mass.s**2"), ["damper.d"], stop_time=3.0,
                    bounds={"damper.d": (0.1, 5.0)}, inputs={"f": table}, **TIGHT)
    for run in (est.result, best.result):
        assert 1.0 in run.events
        off = run.time != 1.0   # one point at the event: compared on the grid around it
        np.testing.assert_allclose(run["force.f"][off], table(run.time[off]), rtol=0,
                                   atol=1e-12)


@pytest.mark.parametrize("extrapolation, after", [
    ("HoldLastPoint", lambda t: np.full_like(t, 2.0)),
    ("LastTwoPoints", lambda t: 2.0 * t),
    ("Periodic", lambda t: 2.0 * (t - 1.0)),
])
def test_extrapolation_closed_form(extrapolation, after):
    """u = 2t on [0, 1], then as named; the mass (m = 2) gets v = int u / 2."""
    table = InputTable([0.0, 1.0], [0.0, 2.0], extrapolation=extrapolation)
    res = simulate(forced_mass(), stop_time=1.9, interval=0.01, inputs={"u": table},
                   **TIGHT)
    t = res.time
    later = t > 1.0
    # At t = 1 the value before (2) and, for the periodic table, after its jump (0).
    np.testing.assert_allclose(res["force.f"][t == 1.0], [2.0, 0.0] if extrapolation
                               == "Periodic" else [2.0], rtol=0, atol=1e-15)
    early = t < 1.0
    np.testing.assert_allclose(res["force.f"][early], 2.0 * t[early], atol=1e-12)
    np.testing.assert_allclose(res["force.f"][later], after(t[later]), atol=1e-12)
    v_after = {"HoldLastPoint": 0.5 + (t - 1.0), "LastTwoPoints": t**2 / 2,
               "Periodic": 0.5 + (t - 1.0) ** 2 / 2}[extrapolation]
    np.testing.assert_allclose(res["mass.v"], np.where(later, v_after, t**2 / 2), atol=1e-9)
    if extrapolation == "Periodic":
        assert res.events == [1.0]   # the ends differ: a jump every period


def test_no_extrapolation_refuses_a_run_that_leaves_the_table():
    table = InputTable([0.0, 1.0], [0.0, 1.0], extrapolation="NoExtrapolation")
    simulate(forced_mass(), stop_time=1.0, inputs={"u": table})
    with pytest.raises(ParameterError, match="'u'.*NoExtrapolation"):
        simulate(forced_mass(), stop_time=1.5, inputs={"u": table})
    with pytest.raises(ParameterError, match="NoExtrapolation"):
        fit(forced_mass(), {"time": [0.0, 1.5], "mass.s": [0.0, 0.1]}, {"mass.m": 1.0},
            inputs={"u": table})


def test_a_jump_is_a_time_event_with_both_limits():
    res = simulate(forced_mass(), stop_time=3.0, interval=0.5,
                   inputs={"u": ([0.0, 1.2, 1.2, 3.0], [0.0, 0.0, 4.0, 4.0])}, **TIGHT)
    assert res.events == [1.2]
    k = int(np.flatnonzero(res.time == 1.2)[0])
    assert (res["force.f"][k], res["force.f"][k + 1]) == (0.0, 4.0)
    t = res.time
    np.testing.assert_allclose(res["mass.v"], np.where(t < 1.2, 0.0, 2.0 * (t - 1.2)),
                               atol=1e-12)


def test_time_events_always_makes_every_point_an_event():
    tt = [0.0, 0.3, 0.7, 1.0]
    table = InputTable(tt, [0.0, 1.0, -1.0, 0.5], time_events="Always")
    res = simulate(forced_mass(), stop_time=2.0, interval=0.1, inputs={"u": table})
    assert res.events == [0.3, 0.7, 1.0]
    off = InputTable(tt, [0.0, 1.0, -1.0, 0.5], time_events="NoTimeEvents")
    assert simulate(forced_mass(), stop_time=2.0, interval=0.1, inputs={"u": off}).events == []


def test_a_function_of_time():
    res = simulate(forced_mass(), stop_time=3.0, interval=0.01,
                   inputs={"u": lambda t: 2.0 * ca.sin(t)}, **TIGHT)
    np.testing.assert_allclose(res["mass.v"], 1.0 - np.cos(res.time), atol=1e-9)


def test_bad_specs_are_named():
    with pytest.raises(ParameterError, match="'u'.*casadi operations"):
        simulate(forced_mass(), inputs={"u": lambda t: float(t)})
    with pytest.raises(ParameterError, match="'u'.*scalar"):
        simulate(forced_mass(), inputs={"u": lambda t: ca.vertcat(t, t)})
    with pytest.raises(ParameterError, match="'u'.*number, \\(times, values\\)"):
        simulate(forced_mass(), inputs={"u": "fast"})
    with pytest.raises(ParameterError, match="twice"):
        InputTable([0.0, 1.0, 1.0, 1.0], [0.0, 1.0, 2.0, 3.0])
    with pytest.raises(ParameterError, match="extrapolation='Hold'"):
        InputTable([0.0, 1.0], [0.0, 1.0], extrapolation="Hold")
    with pytest.raises(ParameterError, match="finite"):
        InputTable([0.0, 1.0], [0.0, np.nan])
