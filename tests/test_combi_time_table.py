"""signals.CombiTimeTable (MSL Blocks.Sources.CombiTimeTable) against its documented
values and closed forms; a table-driven model as an FMU.

Table values are exact (linear pieces of SX); integrated quantities are compared to
closed forms within 1e-9 (rtol=1e-10, atol=1e-12).
"""

import os
import shutil

import numpy as np
import pytest

from acausal import AcausalError, Model, SimulationError, connect, simulate
from library import signals
from library import thermal as th
from library import translational as tr

MSL_DOC_TABLE = [[0, 0], [1, 0], [1, 1], [2, 4], [3, 9], [4, 16]]


def probe(table, stop_time, interval=0.25, parameters=None, **options):
    """A model holding only the table (its outputs are results); the result."""
    m = Model("probe")
    m.tab = signals.CombiTimeTable(table=table, **options)
    return simulate(m, stop_time=stop_time, interval=interval, parameters=parameters,
                    rtol=1e-10, atol=1e-12)


def at(res, name, t, side="after"):
    """Value at time t: of the last output point at t (after an event) or the first."""
    times = res.time
    i = np.searchsorted(times, t, side="right") - 1 if side == "after" else \
        np.searchsorted(times, t, side="left")
    assert abs(times[i] - t) < 1e-12, (times[i], t)
    return res[name][i]


def test_the_example_of_msl_documentation():
    # MSL: time = 1.0: y = 0 before the event, 1 after; 1.5: 2.5; 2.0: 4.0; 5.0: 23.0
    # (extrapolation through the last two points), timeEvents = AtDiscontinuities.
    res = probe(MSL_DOC_TABLE, 5.0, time_events="AtDiscontinuities")
    assert at(res, "tab.y1", 1.0, "before") == 0.0 and at(res, "tab.y1", 1.0) == 1.0
    assert at(res, "tab.y1", 1.5) == 2.5 and at(res, "tab.y1", 2.0) == 4.0
    assert at(res, "tab.y1", 5.0) == pytest.approx(23.0, abs=1e-12)
    assert res.events == [1.0]


def test_several_columns_offset_start_shift_and_time_scale():
    table = [[0, 1, 10, -1], [2, 3, 20, -2], [4, 3, 0, -3]]
    res = probe(table, 12.0, interval=0.5, columns=[4, 2], offset=5.0, start_time=1.0,
                timeScale=2.0)
    t = res.time
    # Row k holds at shift_time + timeScale*t_k (shift_time = start_time = 1 s).
    tau = (t - 1.0) / 2.0
    col2 = np.interp(tau, [0, 2, 4], [1, 3, 3])
    col4 = np.where(tau > 4, -3 - 0.5 * (tau - 4), np.interp(tau, [0, 2, 4], [-1, -2, -3]))
    # At the start_time event the first of the two points is the left limit (offset).
    left = np.r_[np.diff(t) == 0, False]
    before = (t < 1.0) | ((t == 1.0) & left)
    np.testing.assert_allclose(res["tab.y1"], np.where(before, 5.0, 5.0 + col4), atol=1e-12)
    np.testing.assert_allclose(res["tab.y2"], np.where(before, 5.0, 5.0 + col2), atol=1e-12)
    # Events (time_events="Always"): start_time and every row.
    assert res.events == [1.0, 5.0, 9.0]
    assert "tab.y3" not in res.names
    # A run moves them with the parameters: shift_time 2 s, time scale 1 s.
    moved = probe(table, 12.0, interval=0.5, columns=[4, 2], offset=5.0, start_time=1.0,
                  timeScale=2.0, parameters={"tab.shift_time": 2.0, "tab.timeScale": 1.0})
    assert moved.events == [1.0, 2.0, 4.0, 6.0]


def test_constant_segments_hold_the_row_at_or_before_the_time():
    res = probe(MSL_DOC_TABLE, 6.0, smoothness="ConstantSegments", time_events="NoTimeEvents")
    assert at(res, "tab.y1", 0.5) == 0.0 and at(res, "tab.y1", 1.0) == 1.0
    assert at(res, "tab.y1", 2.75) == 4.0 and at(res, "tab.y1", 3.0) == 9.0
    assert at(res, "tab.y1", 4.0) == 16.0
    # Beyond the table MSL continues through the last two rows, for constant segments too.
    assert at(res, "tab.y1", 6.0) == pytest.approx(30.0, abs=1e-12)
    assert res.events == [1.0, 2.0, 3.0, 4.0]     # always events at every row (MSL)


def test_hold_last_point_and_periodic():
    table = [[1, 2], [2, 4], [3, 0]]
    held = probe(table, 5.0, extrapolation="HoldLastPoint")
    assert at(held, "tab.y1", 0.5) == 2.0 and at(held, "tab.y1", 4.5) == 0.0
    saw = probe([[0, 0], [1, 2]], 3.5, extrapolation="Periodic", time_events="AtDiscontinuities")
    assert saw.events == [1.0, 2.0, 3.0]          # the table's ends differ: jumps
    t = saw.time
    np.testing.assert_allclose(saw["tab.y1"][t < 1], 2 * t[t < 1], atol=1e-12)
    assert at(saw, "tab.y1", 2.5) == pytest.approx(1.0, abs=1e-12)
    assert at(saw, "tab.y1", 2.0, "before") == pytest.approx(2.0, abs=1e-12)
    assert at(saw, "tab.y1", 2.0) == pytest.approx(0.0, abs=1e-12)
    smooth = probe([[0, 0], [1, 2], [2, 0]], 3.0, extrapolation="Periodic",
                   time_events="AtDiscontinuities")
    assert smooth.events == []                    # a triangle wave: no discontinuity
    assert at(smooth, "tab.y1", 2.5) == pytest.approx(1.0, abs=1e-12)


def test_no_extrapolation_stops_the_run_that_leaves_the_table():
    with pytest.raises(SimulationError, match=r"tab.*left the table"):
        probe([[0, 0], [1, 1]], 2.0, extrapolation="NoExtrapolation")
    res = probe([[0, 0], [2, 1]], 2.0, extrapolation="NoExtrapolation")
    assert at(res, "tab.y1", 2.0) == 1.0


def test_a_csv_file_gives_the_same_table(tmp_path):
    path = tmp_path / "table.csv"
    path.write_text("# t, y\n" + "\n".join(", ".join(str(v) for v in row)
                                           for row in MSL_DOC_TABLE) + "\n")
    from_file = probe(None, 5.0, file_name=path)
    from_array = probe(MSL_DOC_TABLE, 5.0)
    np.testing.assert_array_equal(from_file["tab.y1"], from_array["tab.y1"])
    with pytest.raises(AcausalError, match="cannot read the file"):
        signals.CombiTimeTable(file_name=tmp_path / "missing.csv")


def test_a_one_row_table_is_constant():
    res = probe([[0, 3, 4]], 1.0)
    assert np.all(res["tab.y1"] == 3.0) and np.all(res["tab.y2"] == 4.0)


@pytest.mark.parametrize("options, message", [
    (dict(table=[[0, 1], [1, 2]], columns=[1]), "columns must be within 2..2"),
    (dict(table=[[0, 1], [1, 2]], columns=[3]), "columns must be within 2..2"),
    (dict(table=[[1, 1], [0, 2]]), "non-decreasing"),
    (dict(table=[[0, 1], [1, 2], [1, 3], [1, 4]]), "not more"),
    (dict(table=[[0, 1]], extrapolation="Periodic"), "must span some time"),
    (dict(table=[[0, 1], [1, 2]], smoothness="MonotoneContinuousDerivative1"), "smoothness="),
    (dict(table=[[0, 1], [1, 2]], extrapolation="Hold"), "extrapolation="),
    (dict(table=[[0, 1], [1, 2]], time_events="Sometimes"), "time_events="),
    (dict(table=[[0], [1]]), "at least two columns"),
    (dict(), "either table= or file_name="),
    (dict(table=[[0, 1], [1, 2]], timeScale=0.0), "minimum"),
])
def test_bad_tables_and_options_are_refused(options, message):
    with pytest.raises(AcausalError, match=message):
        signals.CombiTimeTable(**options)


def table_driven():
    """A table drives a mass (force: column 2) and heats a capacitor (heat flow: column 3):
    force 0 -> 2 N over 1 s, held to 2 s, then -1 N; heat 5 W for 1 s, then 0."""
    m = Model("table_driven")
    m.tab = signals.CombiTimeTable(table=[[0, 0, 5], [1, 2, 5], [1, 2, 0], [2, 2, 0],
                                          [2, -1, 0], [3, -1, 0]],
                                   extrapolation="HoldLastPoint")
    m.force = tr.Force()
    m.mass = tr.Mass(m=2.0, s=0.0, v=0.0)
    m.heater = th.PrescribedHeatFlow()
    m.cap = th.HeatCapacitor(C=4.0, T=300.0)
    connect(m.tab.y1, m.force.f)
    connect(m.force.flange, m.mass.flange_a)
    connect(m.tab.y2, m.heater.Q_flow)
    connect(m.heater.port, m.cap.port)
    return m


def test_a_table_driven_model_follows_the_integrated_table():
    res = simulate(table_driven(), stop_time=4.0, interval=0.01, rtol=1e-10, atol=1e-12)
    t = res.time
    # a = f/m: v = t^2/2 for t < 1, 0.5 + (t - 1) to 2 s, then 1.5 - (t - 2)/2.
    v = np.where(t < 1, t**2 / 2, np.where(t < 2, 0.5 + (t - 1), 1.5 - (t - 2) / 2))
    np.testing.assert_allclose(res["mass.v"], v, rtol=0, atol=1e-9)
    np.testing.assert_allclose(res["cap.T"], 300.0 + 5.0 / 4.0 * np.minimum(t, 1.0),
                               rtol=1e-9)
    assert res.events == [1.0, 2.0, 3.0]


@pytest.mark.skipif(shutil.which(os.environ.get("CC", "cc")) is None
                    and shutil.which("gcc") is None, reason="FMU export needs a C compiler")
@pytest.mark.parametrize("version", ["2.0", "3.0"])
def test_the_table_driven_model_as_fmu(tmp_path, version):
    pytest.importorskip("fmpy")
    from acausal.fmi import check_fmu, export_fmu
    model = table_driven()
    path = export_fmu(model, tmp_path / f"table_driven{version[0]}.fmu", fmi_version=version)
    # The table jumps at 1 s and 2 s, on output points: there either limit is right.
    check = check_fmu(path, model, stop_time=4.0, interval=0.01, rtol=1e-11, tolerance=1e-5,
                      event_window=1e-9)
    assert check.problems == []
    for interface in ("ModelExchange", "CoSimulation"):
        assert check.runs[interface]["error"] is None, check.runs[interface]
        assert check.worst(interface)[1] < 1e-5, check.worst(interface)
