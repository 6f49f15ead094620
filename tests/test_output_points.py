"""A Result of simulate() computes a variable read alone from that variable's expression
only; its values are those of the whole table, at events too."""

import numpy as np

from acausal import Model, connect, simulate
from library import signals, translational as tr


def _kicked_chain(n):
    """n masses on springs, the last one pushed by a Step of 2 N at 0.3 s: a time event,
    so that the result holds the left and right limits there."""
    model = Model("kicked_chain")
    model.fixed = tr.Fixed()
    left = model.fixed.flange
    for i in range(n):
        spring = model.add(f"spring{i}", tr.Spring(c=50.0))
        mass = model.add(f"mass{i}", tr.Mass(m=1.0, s=0.0, v=0.0))
        connect(left, spring.flange_a)
        connect(spring.flange_b, mass.flange_a)
        left = mass.flange_b
    model.step = signals.Step(height=2.0, start_time=0.3)
    model.force = tr.Force()
    connect(model.step.y, model.force.f)
    connect(model.force.flange, left)
    return model


def test_columns_read_alone_equal_the_table():
    """Read one by one (as many as the Result computes alone: a hundredth of the
    variables), each column is bit-identical to the same column of ``values``; the step
    force's left limit at 0.3 s is 0, its right limit 2."""
    options = dict(stop_time=1.0, interval=0.05, rtol=1e-8, atol=1e-10)
    res = simulate(_kicked_chain(60), **options)
    names = ["force.f", "mass59.s", "spring0.f", "der(mass30.v)", "mass0.a", "spring59.s_rel"]
    assert len(res.names) >= 100 * len(names)
    alone = {n: res[n].copy() for n in names}
    assert callable(res._values)   # nothing else was computed
    table = simulate(_kicked_chain(60), **options)
    for n in names:
        assert np.array_equal(alone[n], table.values[:, table.names.index(n)])
    at = np.nonzero(res.time == 0.3)[0]
    assert len(at) == 2
    assert alone["force.f"][at[0]] == 0.0 and alone["force.f"][at[1]] == 2.0


def test_many_reads_compute_the_table_once():
    """Past the first few variables read alone, the Result computes all of them at once
    and reads every further one from that table."""
    res = simulate(_kicked_chain(2), stop_time=0.5, interval=0.05)
    first = [res[n].copy() for n in res.names[:4]]
    assert callable(res._values)
    later = res[res.names[5]]
    assert not callable(res._values)
    assert np.array_equal(later, res.values[:, 5])
    for k, column in enumerate(first):
        assert np.array_equal(column, res.values[:, k])


def _oscillator(m=0.1, c=4.0, d=0.4, s=0.1):
    model = Model("oscillator")
    model.fixed = tr.Fixed()
    model.spring = tr.Spring(c=c)
    model.damper = tr.Damper(d=d)
    model.mass = tr.Mass(m=m, s=s, v=0.0)
    for element in (model.spring, model.damper):
        connect(model.fixed.flange, element.flange_a)
        connect(element.flange_b, model.mass.flange_a)
    return model


def _free_oscillation(t, m=0.1, c=4.0, d=0.4, s=0.1):
    """s(t) of the damped oscillator released at rest from s."""
    zeta_w = d / (2 * m)
    wd = np.sqrt(c / m - zeta_w**2)
    return s * np.exp(-zeta_w * t) * (np.cos(wd * t) + zeta_w / wd * np.sin(wd * t))


def test_long_runs_integrate_window_after_window():
    """25,000 output points (2.5 windows): every point on the exact solution, to the
    tolerance; the integrators the run made have at most WINDOW points each, and the
    second run of the same length builds none."""
    from acausal.integrators import WINDOW
    from acausal.reduced import reduced_model

    rm = reduced_model(_oscillator())
    n = int(2.5 * WINDOW)
    res = simulate(rm, stop_time=5.0, interval=5.0 / n, rtol=1e-10, atol=1e-12)
    assert len(res.time) == n + 1
    assert np.max(np.abs(res["mass.s"] - _free_oscillation(res.time))) <= 2e-9
    setup, = rm.services.entries("simulation set-ups")
    made = dict(setup.integrators)
    assert made and all(fun.size_out(0)[1] <= WINDOW for fun in made.values())
    again = simulate(rm, stop_time=5.0, interval=5.0 / n, rtol=1e-10, atol=1e-12)
    assert setup.integrators.keys() == made.keys()
    assert np.array_equal(again["mass.s"], res["mass.s"])


def test_windows_after_a_time_event():
    """A step force at 0.3 s in a run of 30,000 points: the window that starts at the
    event is not one interval from its first point; the motion is 2 t^2 after it."""
    from acausal.integrators import WINDOW

    n = 3 * WINDOW
    model = Model("kick")
    model.step = signals.Step(height=2.0, start_time=0.3)
    model.force = tr.Force()
    model.mass = tr.Mass(m=0.5, s=0.0, v=0.0)
    connect(model.step.y, model.force.f)
    connect(model.force.flange, model.mass.flange_a)
    res = simulate(model, stop_time=1.0, interval=1.0 / n, rtol=1e-10, atol=1e-12)
    assert res.events == [0.3] and len(res.time) == n + 2
    tau = np.maximum(res.time - 0.3, 0.0)
    assert np.max(np.abs(res["mass.s"] - 2.0 * tau**2)) <= 1e-9
