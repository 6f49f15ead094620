"""fit(): least-squares parameter estimation with exact sensitivities through IPOPT."""

import numpy as np
import pytest

from acausal import AcausalError, Model, ParameterError, RealInput, connect, simulate
from acausal.estimation import DataError, IdentifiabilityError, OptimizationError, fit
from library import translational as tr

TRUE = {"spring.c": 4.0, "damper.d": 0.4, "mass.m": 0.1}
SIGMA = 1e-3


def oscillator(force=False, c=4.0, d=0.4, m=0.1, s=0.1):
    """The textbook oscillator; with ``force`` a known force from the top-level input."""
    model = Model("oscillator")
    model.fixed = tr.Fixed(s0=0.0)
    model.spring = tr.Spring(c=c)
    model.damper = tr.Damper(d=d)
    model.mass = tr.Mass(m=m, s=s, v=0.0)
    connect(model.fixed.flange, model.spring.flange_a)
    connect(model.spring.flange_b, model.mass.flange_a)
    connect(model.fixed.flange, model.damper.flange_a)
    connect(model.damper.flange_b, model.mass.flange_a)
    if force:
        model.force = tr.Force()
        model.f_in = RealInput("Known force", unit="N")
        connect(model.f_in, model.force.f)
        connect(model.force.flange, model.mass.flange_b)
    return model


def sample(model, t, name="mass.s", sigma=SIGMA, seed=0, **kw):
    # A fine output grid keeps the linear interpolation error (dt^2/8 * s'') below 1e-8.
    res = simulate(model, stop_time=t[-1], interval=1e-4, rtol=1e-11, atol=1e-13, **kw)
    y = np.interp(t, res.time, res[name])
    return y + sigma * np.random.default_rng(seed).standard_normal(len(t))


def check_recovery(est, truth, rel):
    for name, value in truth.items():
        assert abs(est.parameters[name] / value - 1) < rel, (name, est.parameters[name])
        lo, hi = est.confidence_intervals[name]
        assert lo < value < hi, (name, lo, hi)


@pytest.fixture(scope="module")
def free_data():
    t = np.linspace(0.0, 3.0, 200)
    return {"time": t, "mass.s": sample(oscillator(), t, seed=1)}


# -- the acceptance cases -------------------------------------------------------------------

def test_free_response_recovers_c_and_d(free_data):
    est = fit(oscillator(c=3.0, d=0.3), free_data, ["spring.c", "damper.d"],
              weights={"mass.s": 1 / SIGMA})
    check_recovery(est, {"spring.c": 4.0, "damper.d": 0.4}, 0.01)
    assert est.success and est.status in ("Solve_Succeeded", "Solved_To_Acceptable_Level")
    assert est.iterations < 20
    # With weights 1/sigma the residual variance estimate is close to 1.
    assert 0.8 < 2 * est.cost / (len(est.residuals) - 2) < 1.2
    for name in ("spring.c", "damper.d"):
        assert 0 < est.standard_errors[name] < 0.01 * TRUE[name]


def test_known_force_recovers_m_d_and_c():
    t = np.linspace(0.0, 4.0, 200)
    tt = np.linspace(0.0, 4.0, 201)     # a measured force table, 20 ms apart
    ff = 0.3 * np.sin(2.0 * tt) + 0.2 * np.sin(9.0 * tt) + 0.1 * (tt > 1.0)
    inputs = {"f_in": (tt, ff)}
    data = {"time": t, "mass.s": sample(oscillator(force=True), t, seed=2, inputs=inputs)}
    est = fit(oscillator(force=True), data,
              {"mass.m": 0.15, "damper.d": 0.3, "spring.c": 3.0}, inputs=inputs,
              weights={"mass.s": 1 / SIGMA})
    check_recovery(est, TRUE, 0.01)
    assert est.iterations < 30


def test_free_response_cannot_determine_m_d_and_c(free_data):
    with pytest.raises(IdentifiabilityError) as info:
        fit(oscillator(), free_data, ["mass.m", "damper.d", "spring.c"])
    err = info.value
    assert isinstance(err, AcausalError) and isinstance(err, ValueError)
    assert set(err.parameters) == {"mass.m", "damper.d", "spring.c"}
    for name in err.parameters:
        assert name in str(err)
    # The null direction scales all three together (only d/m and c/m matter).
    (direction,) = err.directions
    assert np.allclose(list(direction.values()), 1.0, atol=1e-3)


# -- methods agree --------------------------------------------------------------------------

@pytest.mark.parametrize("options", [
    {"method": "multiple_shooting", "intervals": 8},
    {"hessian": "limited-memory", "sensitivity": "adjoint"},
    {"hessian": "limited-memory", "sensitivity": "forward"},
    {"sensitivity": "adjoint"},
])
def test_methods_agree_with_single_shooting_gauss_newton(free_data, options):
    guess = {"spring.c": 3.5, "damper.d": 0.35}
    ref = fit(oscillator(), free_data, guess)
    est = fit(oscillator(), free_data, guess, **options)
    for name in guess:
        assert est.parameters[name] == pytest.approx(ref.parameters[name], rel=1e-5)
        assert est.standard_errors[name] == pytest.approx(ref.standard_errors[name], rel=1e-3)


def test_multiple_shooting_converges_from_a_poor_guess(free_data):
    est = fit(oscillator(), free_data, {"spring.c": 1.0, "damper.d": 1.5},
              method="multiple_shooting", intervals=15)
    check_recovery(est, {"spring.c": 4.0, "damper.d": 0.4}, 0.01)


# -- several experiments, irregular grids, initial states, scaling --------------------------

def test_several_experiments_with_own_grids_inputs_and_initial_conditions():
    rng = np.random.default_rng(5)
    t1 = np.sort(rng.uniform(0.0, 3.0, 25))              # sparse, irregular
    t2 = np.concatenate([[0.0, 0.0], np.sort(rng.uniform(0.0, 2.0, 30))])  # repeated t0
    tt = np.array([0.0, 0.5, 0.5001, 2.0])
    inputs2 = {"f_in": (tt, [0.0, 0.0, 0.2, 0.2])}
    model = oscillator(force=True)
    y1 = sample(model, t1, sigma=0.0)
    y2 = sample(model, t2, name="mass.v", sigma=0.0, inputs=inputs2,
                parameters={"mass.s": 0.0})
    data = [{"time": t1, "mass.s": y1}, {"time": t2, "mass.v": y2}]
    est = fit(oscillator(force=True, c=3.0, d=0.5, m=0.12), data,
              ["spring.c", "damper.d", "mass.m"], inputs=[None, inputs2],
              overrides=[None, {"mass.s": 0.0}])
    for name, value in TRUE.items():
        assert est.parameters[name] == pytest.approx(value, rel=1e-5)
    assert len(est.results) == 2 and len(est.predictions[1]["mass.v"]) == len(t2)
    assert est.results[1].time[-1] == pytest.approx(t2[-1])


def test_estimates_an_initial_state_with_parameters():
    t = np.linspace(0.0, 2.0, 80)
    data = {"time": t, "mass.s": sample(oscillator(s=0.13), t, sigma=0.0)}
    est = fit(oscillator(), data, {"mass.s": 0.1, "spring.c": 3.0})
    assert est.parameters["mass.s"] == pytest.approx(0.13, rel=1e-6)
    assert est.parameters["spring.c"] == pytest.approx(4.0, rel=1e-6)


def test_scaling_handles_parameters_of_very_different_magnitudes():
    # m = 1000 kg, c = 4e4 N/m, d = 400 N.s/m, s0 = 0.1 m: five orders of magnitude.
    truth = {"spring.c": 4e4, "damper.d": 4e2, "mass.s": 0.1}
    t = np.linspace(0.0, 3.0, 60)
    data = {"time": t, "mass.s": sample(oscillator(c=4e4, d=4e2, m=1e3), t, sigma=0.0)}
    est = fit(oscillator(c=4e4, d=4e2, m=1e3), data,
              {"spring.c": 3.2e4, "damper.d": 5e2, "mass.s": 0.08})
    for name, value in truth.items():
        assert est.parameters[name] == pytest.approx(value, rel=1e-6)
    assert est.iterations < 25


def test_bounds_are_respected(free_data):
    est = fit(oscillator(), free_data, {"spring.c": 4.5, "damper.d": 0.8},
              bounds={"damper.d": (0.5, 1.0)})
    assert 0.5 <= est.parameters["damper.d"] < 0.5 + 1e-6


# -- result object --------------------------------------------------------------------------

def test_result_predictions_residuals_and_plot(free_data, tmp_path):
    est = fit(oscillator(), free_data, ["spring.c", "damper.d"], weights={"mass.s": 2.0})
    pred = est.predictions[0]["mass.s"]
    assert np.allclose(est.residuals, 2.0 * (pred - free_data["mass.s"]))
    assert np.allclose(np.interp(free_data["time"], est.result.time, est.result["mass.s"]),
                       pred, atol=2e-5)   # linear interpolation on the 3 ms grid
    assert est.result.parameters["spring.c"] == est.parameters["spring.c"]
    assert est.covariance.shape == (2, 2)
    assert est.correlation[0, 0] == pytest.approx(1.0)
    assert "spring.c" in est.summary() and "spring.c" in repr(est)
    fig = est.plot(filename=str(tmp_path / "fit.png"))
    assert (tmp_path / "fit.png").stat().st_size > 0
    assert len(fig.axes) == 1


# -- errors ---------------------------------------------------------------------------------

def test_unknown_parameter_is_named(free_data):
    with pytest.raises(ParameterError, match=r"'spring\.k'.*did you mean spring\.c"):
        fit(oscillator(), free_data, ["spring.k"])


@pytest.mark.parametrize("data, match", [
    ({"time": [0.0, 1.0], "mass.x": [0.1, 0.0]}, r"'mass\.x' is not a variable"),
    ({"time": [0.0, 1.0], "spring.c": [4.0, 4.0]}, r"'spring\.c' is a parameter"),
    ({"time": [0.0, 1.0], "mass.s": [0.1, np.nan]}, r"'mass\.s' has 1 non-finite"),
    ({"time": [0.0, 1.0, 2.0], "mass.s": [0.1, 0.0]}, r"'mass\.s' has 2 values but 'time' has 3"),
    ({"mass.s": [0.1, 0.0]}, r"no 'time'"),
    ({"time": [0.0, 2.0, 1.0], "mass.s": [0.1, 0.0, 0.0]}, r"non-decreasing"),
    ({"time": [0.0, 1.0]}, r"no measured signal"),
    ({"time": [-1.0, 1.0], "mass.s": [0.1, 0.0]}, r"precedes the start time"),
])
def test_bad_data_are_reported(data, match):
    with pytest.raises(DataError, match=match) as info:
        fit(oscillator(), data, ["spring.c"])
    assert isinstance(info.value, ValueError)


def test_bad_options_are_reported(free_data):
    with pytest.raises(ParameterError, match=r"outside its bounds"):
        fit(oscillator(), free_data, {"spring.c": -1.0})
    with pytest.raises(ParameterError, match=r"cannot also be given in overrides"):
        fit(oscillator(), free_data, ["spring.c"], overrides={"spring.c": 3.0})
    with pytest.raises(DataError, match=r"weights given for \['mass\.v'\]"):
        fit(oscillator(), free_data, ["spring.c"], weights={"mass.v": 1.0})
    with pytest.raises(DataError, match=r"2 entries for 1 experiments"):
        fit(oscillator(), free_data, ["spring.c"], overrides=[{}, {}])
    with pytest.raises(ParameterError, match=r"method='newton'"):
        fit(oscillator(), free_data, ["spring.c"], method="newton")


def test_failed_solve_reports_ipopt_status(free_data):
    with pytest.raises(OptimizationError, match=r"Maximum_Iterations_Exceeded.*try") as info:
        fit(oscillator(), free_data, {"spring.c": 1.0, "damper.d": 1.0}, max_iter=1)
    assert info.value.status == "Maximum_Iterations_Exceeded"
    assert isinstance(info.value, AcausalError)


def test_rotational_first_spring_and_damper():
    msl_rotational = pytest.importorskip("library.examples.msl_rotational")
    res = simulate(msl_rotational.first(), stop_time=1.0, interval=1e-4, rtol=1e-11,
                   atol=1e-13)
    t = np.linspace(0.0, 1.0, 201)
    data = {"time": t, **{n: np.interp(t, res.time, res[n])
                          for n in ("inertia2.w", "inertia3.w")}}
    # 10 % off: the fit of an oscillation frequency is not convex, and from 20 % off
    # Gauss-Newton ends in a neighbouring local minimum (spring.c ~ 8190).
    est = fit(msl_rotational.first(), data, {"spring.c": 9e3, "damper.d": 11.0})
    assert est.parameters["spring.c"] == pytest.approx(1e4, rel=1e-3)
    assert est.parameters["damper.d"] == pytest.approx(10.0, rel=1e-3)


def test_model_with_state_events_is_refused():
    """fit() integrates smoothly between time events: a bouncing contact is refused, named,
    instead of being fitted as if the contact did not exist."""
    from acausal import ModelError
    from library.examples import msl_hybrid
    model = msl_hybrid.elasto_gap()
    t = np.linspace(0.0, 1.0, 11)
    with pytest.raises(ModelError, match="ElastoGap.*state events"):
        fit(model, data={"time": t, "mass1.s": np.zeros_like(t)},
            parameters=["mass1.m"])


def test_parameters_that_move_a_time_event_are_refused_but_fixed_ones_are_used():
    """fit() integrates between event instants fixed before the run: estimating a Step's
    start_time is refused by name; an overridden start_time moves the event and the fit
    still recovers the damping."""
    from acausal import ModelError
    from library import signals

    def kicked(start_time=0.5):
        model = oscillator()
        model.step = signals.Step(height=0.3, start_time=start_time)
        model.force = tr.Force()
        connect(model.step.y, model.force.f)
        connect(model.force.flange, model.mass.flange_b)
        return model

    t = np.linspace(0.0, 3.0, 300)
    data = {"time": t, "mass.s": sample(kicked(1.2), t, sigma=1e-4, seed=3)}
    with pytest.raises(ModelError, match=r"step\.start_time moves a time event"):
        fit(kicked(), data, ["step.start_time"])
    est = fit(kicked(), data, ["damper.d"], overrides={"step.start_time": 1.2},
              bounds={"damper.d": (0.01, 2.0)})
    assert abs(est.parameters["damper.d"] / 0.4 - 1) < 1e-2


def test_large_model_integrated_in_solver_order_recovers_its_parameter(monkeypatch):
    """From SMALL_SYSTEM states on, fit() integrates in the Jacobian service's state order with a sparse
    LU and maps the states back: a 20-mass chain (40 states) gives the estimate of the
    model-order integration to 1e-9, near the true damping."""
    import sys
    from pathlib import Path
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
    from models import chain

    from acausal import services
    from acausal.reduced import reduced_model

    order = reduced_model(chain(20)).services.jacobian.order
    assert not np.array_equal(order, np.arange(40))
    res = simulate(chain(20), stop_time=0.5, interval=1e-4, rtol=1e-11, atol=1e-13,
                   parameters={"damper5.d": 2.0})
    t = np.linspace(0.0, 0.5, 51)
    data = {"time": t, **{n: np.interp(t, res.time, res[n]) for n in ("mass0.s", "mass19.s")}}

    def estimate():
        est = fit(chain(20), data, ["damper5.d"], bounds={"damper5.d": (0.1, 10.0)})
        return est.parameters["damper5.d"]

    reordered = estimate()
    monkeypatch.setattr(services, "SMALL_SYSTEM", 10**6)   # the model's order, casadi's QR
    assert abs(reordered - estimate()) < 1e-9
    assert abs(reordered - 2.0) < 1e-2
