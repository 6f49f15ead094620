"""CombiTimeTable(smoothness="ContinuousDerivative"): MSL's Akima spline (its C code's
coefficients and end conditions) against scipy's independent Akima interpolator, inside the
table, through the LastTwoPoints and Periodic extrapolations, and integrated by a mass."""

import numpy as np
import pytest
from scipy.interpolate import Akima1DInterpolator

from acausal import Model, ParameterError, connect, simulate
from library import signals, translational as tr

# Column 2: the first rows collinear (Akima's weights vanish at row 1: the mean slope);
# column 3: no such degeneracy.
T = np.array([0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0])
Y1 = np.array([0.0, 1.0, 2.0, 3.0, 2.0, 2.5, 1.0])
Y2 = np.array([0.3, -0.2, 0.9, 1.7, 0.4, 0.8, 0.1])
TABLE = np.column_stack([T, Y1, Y2])
RUN = dict(interval=0.05, rtol=1e-10, atol=1e-12)


def probe(stop_time, **options):
    m = Model("akima")
    m.tab = signals.CombiTimeTable(table=TABLE, smoothness="ContinuousDerivative", **options)
    return simulate(m, stop_time=stop_time, **RUN)


def test_the_spline_is_akimas_inside_the_table():
    res = probe(6.0)
    for name, column in (("tab.y1", Y1), ("tab.y2", Y2)):
        reference = Akima1DInterpolator(T, column, method="akima")
        np.testing.assert_allclose(res[name], reference(res.time), rtol=0, atol=1e-12)
    # The degenerate node takes the mean of its neighbouring differences: 1.
    assert Akima1DInterpolator(T, Y1, method="akima")(1.0, 1) == pytest.approx(1.0, abs=1e-14)


def test_last_two_points_continues_the_end_slopes_and_periodic_repeats():
    res = probe(8.0)
    t = res.time
    for name, column in (("tab.y1", Y1), ("tab.y2", Y2)):
        spline = Akima1DInterpolator(T, column, method="akima")
        after = t > 6.0
        np.testing.assert_allclose(res[name][after], column[-1] + spline(6.0, 1) * (t[after] - 6.0),
                                   rtol=0, atol=1e-12)
    periodic = probe(14.0, extrapolation="Periodic")
    t = periodic.time
    spline = Akima1DInterpolator(T, Y2, method="akima")
    # At each period's end the output jumps from the last row's value to the first's: the
    # result holds both limits there (the left one first; every row is a time event).
    ends = np.flatnonzero((np.diff(t) == 0) & (np.mod(t[:-1], 6.0) == 0) & (t[:-1] > 0))
    assert list(t[ends]) == [6.0, 12.0]
    np.testing.assert_allclose(periodic["tab.y2"][ends], Y2[-1], rtol=0, atol=1e-12)
    rest = np.setdiff1d(np.arange(len(t)), ends)
    np.testing.assert_allclose(periodic["tab.y2"][rest], spline(np.mod(t[rest], 6.0)), rtol=0,
                               atol=1e-11)


def test_a_mass_pushed_by_the_spline_integrates_it():
    m = Model("pushed")
    m.tab = signals.CombiTimeTable(table=TABLE, columns=[3], smoothness="ContinuousDerivative",
                                   time_events="NoTimeEvents")
    m.force = tr.Force()
    m.mass = tr.Mass(m=2.0, s=0.0, v=0.0)
    connect(m.tab.y1, m.force.f)
    connect(m.force.flange, m.mass.flange_a)
    res = simulate(m, stop_time=6.0, **RUN)
    # C1 input: no time events needed for an accurate run.
    impulse = Akima1DInterpolator(T, Y2, method="akima").antiderivative()
    np.testing.assert_allclose(res["mass.v"], impulse(res.time) / 2.0, rtol=0, atol=1e-8)


def test_jumps_are_refused_and_two_rows_are_linear():
    with pytest.raises(ParameterError, match="strictly increasing"):
        signals.CombiTimeTable(table=[[0, 0], [1, 1], [1, 2], [2, 3]],
                               smoothness="ContinuousDerivative")
    m = Model("two_rows")
    m.tab = signals.CombiTimeTable(table=[[0.0, 1.0], [2.0, 3.0]],
                                   smoothness="ContinuousDerivative")
    res = simulate(m, stop_time=3.0, **RUN)
    np.testing.assert_allclose(res["tab.y1"], 1.0 + res.time, rtol=0, atol=1e-12)
