"""Top-level inputs given to simulate() as constants or (times, values) tables."""

import numpy as np
import pytest

from acausal import Model, ParameterError, RealInput, SimulationError, connect, simulate
from library import translational as tr


def forced_mass():
    m = Model("forced")
    m.u = RealInput(unit="N")
    m.force = tr.Force()
    m.mass = tr.Mass(m=2.0, s=0.0, v=0.0)
    connect(m.u, m.force.f)
    connect(m.force.flange, m.mass.flange_a)
    return m


def test_step_table_with_repeated_time():
    res = simulate(forced_mass(), stop_time=3.0, interval=0.01, rtol=1e-10, atol=1e-12,
                   inputs={"u": ([0.0, 1.0, 1.0, 3.0], [0.0, 0.0, 4.0, 4.0])})
    t = res.time
    np.testing.assert_allclose(res["mass.v"], np.where(t < 1.0, 0.0, 2.0 * (t - 1.0)),
                               rtol=0, atol=1e-9)


def test_long_table_is_interpolated_and_held_outside():
    tt = np.linspace(0.0, 2.0, 4001)
    res = simulate(forced_mass(), stop_time=3.0, interval=0.01, rtol=1e-10, atol=1e-12,
                   inputs={"u": (tt, 2.0 * np.sin(tt))})
    t = res.time
    inside = t <= 2.0
    # a = sin(t): v = 1 - cos(t) on the table, then a = sin(2) held after it.
    np.testing.assert_allclose(res["mass.v"][inside], 1 - np.cos(t[inside]), atol=1e-7)
    after = (1 - np.cos(2.0)) + np.sin(2.0) * (t[~inside] - 2.0)
    np.testing.assert_allclose(res["mass.v"][~inside], after, atol=1e-7)


def test_bad_tables_and_unknown_inputs_are_named():
    with pytest.raises(ParameterError, match="'u'"):
        simulate(forced_mass(), inputs={"u": ([0.0, 1.0, 0.5], [0.0, 1.0, 2.0])})
    with pytest.raises(ParameterError, match="not inputs"):
        simulate(forced_mass(), inputs={"w": 1.0})


def test_bad_solver_settings_are_project_errors():
    with pytest.raises(ParameterError, match="rtol and atol"):
        simulate(forced_mass(), stop_time=0.1, rtol=-1.0)
    with pytest.raises(SimulationError, match="'nosuch'"):
        simulate(forced_mass(), stop_time=0.1, integrator="nosuch")
