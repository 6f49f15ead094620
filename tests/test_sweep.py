"""sweep(): grids and samples of the textbook oscillator, failures recorded per run, the
default process pool, any concurrent.futures executor, and a real Dask LocalCluster."""

import concurrent.futures as cf
import threading

import numpy as np
import pytest

from acausal import Model, ModelError, ParameterError, connect, simulate, sweep
from acausal.reduced import reduced_model
from library import signals
from library import translational as tr

pd = pytest.importorskip("pandas")

OPTIONS = dict(stop_time=2.0, interval=1e-2, rtol=1e-8, atol=1e-10)
DAMPING = [0.1, 0.4, 1.0, 2.5]


def oscillator():
    m = Model("oscillator")
    m.fixed = tr.Fixed(s0=0.0)
    m.spring = tr.Spring(c=4.0)
    m.damper = tr.Damper(d=0.4)
    m.mass = tr.Mass(m=0.1, s=0.1, v=0.0)
    connect(m.fixed.flange, m.spring.flange_a)
    connect(m.spring.flange_b, m.mass.flange_a)
    connect(m.fixed.flange, m.damper.flange_a)
    connect(m.damper.flange_b, m.mass.flange_a)
    return m


@pytest.fixture(scope="module")
def model():
    return oscillator()


@pytest.fixture(scope="module")
def serial_table(model):
    return sweep(model, {"damper.d": DAMPING}, outputs=["mass.s", "mass.v"],
                 executor="serial", **OPTIONS)


def test_grid_equals_single_runs(model, serial_table):
    table = serial_table
    assert list(table.columns) == ["damper.d", "mass.s", "mass.v", "error"]
    assert list(table["damper.d"]) == DAMPING
    assert table["error"].isna().all()
    for d, row in zip(DAMPING, table.itertuples(index=False)):
        res = simulate(model, parameters={"damper.d": d}, **OPTIONS)
        assert abs(row[1] - res["mass.s"][-1]) <= 1e-12
        assert abs(row[2] - res["mass.v"][-1]) <= 1e-12


def test_full_grid_order_and_scalars(model):
    table = sweep(model, {"damper.d": [0.2, 0.4], "spring.c": [1.0, 4.0, 9.0], "mass.m": 0.2},
                  outputs="mass.s", executor="serial", **OPTIONS)
    assert len(table) == 6
    # The last name varies fastest; a scalar applies to every run.
    assert list(table["spring.c"]) == [1.0, 4.0, 9.0] * 2
    assert list(table["damper.d"]) == [0.2] * 3 + [0.4] * 3
    assert (table["mass.m"] == 0.2).all()


def test_samples_and_dataframe_fill_in_defaults(model):
    samples = [{"damper.d": 1.0}, {"spring.c": 9.0, "mass.s": 0.2}]
    table = sweep(model, samples, outputs=["mass.s"], executor="serial", **OPTIONS)
    assert list(table["damper.d"]) == [1.0, 0.4]
    assert list(table["spring.c"]) == [4.0, 9.0]
    assert list(table["mass.s"]) != [0.1, 0.2]       # the output column, not the start value
    # A DataFrame's NaN (an entry not given) keeps the model's value, as above.
    frame = sweep(model, pd.DataFrame(samples), outputs=["mass.s"], executor="serial",
                  **OPTIONS)
    pd.testing.assert_frame_equal(frame, table)


def test_failing_variant_is_recorded(model):
    table = sweep(model, {"mass.m": [0.1, -1.0, 0.3]}, outputs=["mass.s"],
                  executor="serial", **OPTIONS)
    ok = table["error"].isna()
    assert list(ok) == [True, False, True]
    message = table["error"].iloc[1]
    assert message.startswith("ParameterError") and "mass.m" in message and "-1" in message
    assert np.isnan(table["mass.s"].iloc[1])
    assert np.isfinite(table["mass.s"][ok]).all()


def test_default_process_pool(model, serial_table):
    table = sweep(model, {"damper.d": DAMPING}, outputs=["mass.s", "mass.v"], **OPTIONS)
    pd.testing.assert_frame_equal(table, serial_table)


def test_process_pool_records_failures(model):
    table = sweep(model, {"mass.m": [0.1, -1.0, 0.2, 0.3]}, outputs=["mass.s"],
                  max_workers=2, **OPTIONS)
    assert list(table["error"].isna()) == [True, False, True, True]
    assert "mass.m" in table["error"].iloc[1]


def test_process_pool_with_threads_alive(model, serial_table):
    # Forking with other threads alive can deadlock: the pool then uses a fork server.
    stop = threading.Event()
    thread = threading.Thread(target=stop.wait, daemon=True)
    thread.start()
    try:
        table = sweep(model, {"damper.d": DAMPING}, outputs=["mass.s", "mass.v"],
                      max_workers=2, show_progress=True, **OPTIONS)
    finally:
        stop.set()
        thread.join()
    pd.testing.assert_frame_equal(table, serial_table)


def test_any_executor(model, serial_table):
    with cf.ThreadPoolExecutor(2) as pool:
        table = sweep(model, {"damper.d": DAMPING}, outputs=["mass.s", "mass.v"],
                      executor=pool, **OPTIONS)
    pd.testing.assert_frame_equal(table, serial_table)


def test_reducers(model):
    res = simulate(model, parameters={"damper.d": 0.4}, **OPTIONS)
    s = res["mass.s"]
    for reduce, expected in [("max", s.max()), ("min", s.min()),
                             ("mean", np.trapezoid(s, res.time) / 2.0)]:
        table = sweep(model, {"damper.d": [0.4]}, outputs=["mass.s"], reduce=reduce,
                      executor="serial", **OPTIONS)
        assert table["mass.s"].iloc[0] == pytest.approx(expected, rel=1e-12, abs=1e-15)
    table = sweep(model, {"damper.d": [0.4]}, outputs=["mass.s"], executor="serial",
                  reduce=lambda t, v: t[np.argmax(v < 0)], **OPTIONS)
    assert table["mass.s"].iloc[0] == res.time[np.argmax(s < 0)]


def test_trajectories(model):
    table, results = sweep(model, {"mass.m": [0.1, -1.0]}, outputs=["mass.s"],
                           trajectories=True, executor="serial", **OPTIONS)
    assert list(results) == [0]
    assert results[0]["mass.s"][-1] == table["mass.s"].iloc[0]
    _, shipped = sweep(model, {"mass.m": [0.1, 0.2]}, outputs=["mass.s"], trajectories=True,
                       max_workers=2, **OPTIONS)
    assert sorted(shipped) == [0, 1]
    np.testing.assert_array_equal(shipped[0].values, results[0].values)
    table, array = sweep(model, {"mass.m": [0.1, -1.0]}, outputs=["mass.s", "mass.v"],
                         trajectories="array", max_workers=2, **OPTIONS)
    grid = table.attrs["time"]
    assert array.shape == (2, len(grid), 2) and len(grid) == 201
    single = simulate(model, parameters={"mass.m": 0.1}, **OPTIONS)
    np.testing.assert_array_equal(array[0, :, 0], single["mass.s"])
    assert np.isnan(array[1]).all()


def test_bad_arguments_raise_before_running(model):
    with pytest.raises(ParameterError, match="spring.k"):
        sweep(model, {"spring.k": [1.0]}, executor="serial", **OPTIONS)
    with pytest.raises(ModelError, match="mass.q"):
        sweep(model, {"spring.c": [1.0]}, outputs=["mass.q"], executor="serial", **OPTIONS)
    with pytest.raises(ParameterError, match="interval"):
        sweep(model, {"spring.c": [1.0]}, interval=-1.0)
    with pytest.raises(TypeError, match="stop"):
        sweep(model, {"spring.c": [1.0]}, stop=1.0)
    with pytest.raises(ParameterError, match="reduce"):
        sweep(model, {"spring.c": [1.0]}, reduce="median")
    with pytest.raises(ParameterError, match="executor"):
        sweep(model, {"spring.c": [1.0, 2.0]}, executor="threads")


def test_dask_local_cluster(model, serial_table):
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster, \
            distributed.Client(cluster) as client:
        table = sweep(model, {"damper.d": DAMPING}, outputs=["mass.s", "mass.v"],
                      executor=client, **OPTIONS)
        failing = sweep(model, {"mass.m": [0.1, -1.0]}, outputs=["mass.s"],
                        executor=client, **OPTIONS)
    pd.testing.assert_frame_equal(table, serial_table)
    assert list(failing["error"].isna()) == [True, False]


def breakaway():
    m = Model("Breakaway")
    m.ramp = signals.Ramp(height=20.0, duration=10)
    m.force = tr.Force()
    m.block = tr.Mass(m=2.0, s=0.0, v=0.0)
    m.friction = tr.SupportFriction(f_pos=[[0, 3.0]], peak=1.5)
    connect(m.ramp.y, m.force.f)
    connect(m.force.flange, m.block.flange_a)
    connect(m.block.flange_b, m.friction.flange_a)
    return m


def test_hybrid_model_equals_single_runs():
    # Only the outputs are evaluated in the workers; a hybrid model's pre() sources must
    # survive that, and the event sequence with them.
    model = breakaway()
    options = dict(stop_time=4.0, interval=1e-2, rtol=1e-8, atol=1e-10)
    outputs = ["block.v", "friction.mode"]
    assert reduced_model(model).pre_sources
    masses = [1.0, 2.0, 4.0]
    table = sweep(model, {"block.m": masses}, outputs=outputs, max_workers=2, **options)
    _, array = sweep(model, {"block.m": masses}, outputs=outputs, trajectories="array",
                     executor="serial", **options)
    for k, mass in enumerate(masses):
        res = simulate(model, parameters={"block.m": mass}, **options)
        assert res.events
        assert table["block.v"].iloc[k] == res["block.v"][-1]
        assert table["friction.mode"].iloc[k] == res["friction.mode"][-1]
        grid = np.searchsorted(res.time, table.attrs["time"] + 1e-9, "right") - 1
        np.testing.assert_array_equal(array[k, :, 0], res["block.v"][grid])
