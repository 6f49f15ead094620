"""fit()'s forward sensitivity system (acausal.sensitivities) against independent
derivatives, and its statistics computed on first access without importing scipy.stats."""

import pickle
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from loops import SaturatingSpring, pushed_node
from test_fit import oscillator

from acausal import build, connect, simulate
from acausal.estimation import fit
from library import signals, translational as tr

ROOT = Path(__file__).resolve().parents[1]


def saturating_loop(f_max=0.08, s_sat=0.05):
    """A DAE (one algebraic unknown through the tanh spring, integrated by idas)."""
    return pushed_node("loop", SaturatingSpring(f_max=f_max, s_sat=s_sat), tr.Force(),
                       tr.Mass(m=1.0, s=0.1, v=0.0), 0.5)


def test_dae_sensitivities_agree_with_casadis_reverse_mode():
    t = np.linspace(0.0, 6.0, 61)
    truth = simulate(saturating_loop(), stop_time=6.0, interval=0.1, rtol=1e-11, atol=1e-13)
    data = {"time": t, "element.s_rel": truth["element.s_rel"], "mass.s": truth["mass.s"]}
    rm = build(saturating_loop(f_max=0.1, s_sat=0.04))
    assert rm.nz == 1 and not rm.is_ode
    guess = {"element.f_max": 0.1, "element.s_sat": 0.04, "mass.s": 0.09}
    fwd = fit(rm, data, guess)
    adj = fit(rm, data, guess, sensitivity="adjoint")
    # f_max and s_sat are weakly determined (smallest relative singular value ~0.01): the
    # data's 1e-8 differences from the fit's integration move them by ~1e-5.
    for name, true in {"element.f_max": 0.08, "element.s_sat": 0.05, "mass.s": 0.1}.items():
        assert fwd.parameters[name] == pytest.approx(true, rel=1e-4)
        assert fwd.parameters[name] == pytest.approx(adj.parameters[name], rel=1e-6)
    scale = np.max(np.abs(adj.jacobian), axis=0)
    assert np.max(np.abs(fwd.jacobian - adj.jacobian) / scale) < 1e-5


def test_sensitivities_in_the_solver_order_across_a_time_event_match_differences():
    # 16 masses (32 states) are integrated in the solver's reordered states; a force step at
    # 0.7 s splits the integration. Central differences of tight simulations are the check.
    sys.path.insert(0, str(ROOT / "benchmarks"))
    from models import chain

    def model():
        m = chain(16)
        m.force = tr.Force()
        m.step = signals.Step(height=2.0, start_time=0.7)
        connect(m.step.y, m.force.f)
        connect(m.force.flange, m.mass15.flange_b)
        return m

    rm = build(model())
    assert not np.array_equal(rm.services.jacobian.order, np.arange(rm.nx))
    t = np.linspace(0.0, 2.0, 41)
    names, signal = ["spring0.c", "damper0.d"], "mass15.s"
    theta = np.array([1e3, 1.0])

    def response(values):
        res = simulate(rm, stop_time=2.0, interval=0.05, rtol=1e-12, atol=1e-14,
                       parameters=dict(zip(names, values, strict=True)))
        return np.interp(t, res.time, res[signal])

    y = response(theta)
    est = fit(rm, {"time": t, signal: y}, dict(zip(names, 0.9 * theta, strict=True)),
              rtol=1e-10, atol=1e-12)
    assert est.success
    fitted = np.array([est.parameters[n] for n in names])
    for k in range(2):
        h = np.zeros(2)
        h[k] = 1e-4 * fitted[k]
        diff = (response(fitted + h) - response(fitted - h)) / (2 * h[k])
        assert np.max(np.abs(est.jacobian[:, k] - diff)) < 1e-5 * np.max(np.abs(diff))


def test_fit_path_does_not_import_scipy_stats():
    code = f"""
import sys
sys.path[:0] = [{str(ROOT)!r}, {str(ROOT / 'tests')!r}]
import numpy as np
from acausal import fit
from test_fit import oscillator
t = np.linspace(0.0, 3.0, 201)
y = 0.1 * np.exp(-2 * t) * (np.cos(6 * t) + np.sin(6 * t) / 3)
est = fit(oscillator(c=3.0, d=0.3), {{"time": t, "mass.s": y}}, ["spring.c", "damper.d"])
print(est.parameters["spring.c"], est.parameters["damper.d"], "scipy.stats" in sys.modules)
"""
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.split()
    # The data are the closed-form response of c = 4, d = 0.4 (w0^2 = 40, decay 2, w = 6).
    assert float(out[0]) == pytest.approx(4.0, rel=1e-6)
    assert float(out[1]) == pytest.approx(0.4, rel=1e-6)
    assert out[2] == "False"


def test_statistics_on_first_access_match_students_t():
    from scipy import stats

    t = np.linspace(0.0, 3.0, 120)
    rng = np.random.default_rng(3)
    res = simulate(oscillator(), stop_time=3.0, interval=3.0 / 119, rtol=1e-11, atol=1e-13)
    data = {"time": t, "mass.s": res["mass.s"] + 1e-3 * rng.standard_normal(len(t))}
    est = fit(oscillator(c=3.0, d=0.3), data, ["spring.c", "damper.d"], confidence=0.9)
    assert "confidence_intervals" not in vars(est)      # not computed until asked for
    J, r = est.jacobian, est.residuals
    cov = r @ r / (len(r) - 2) * np.linalg.inv(J.T @ J)
    np.testing.assert_allclose(est.covariance, cov, rtol=1e-10)
    tq = stats.t.ppf(0.95, len(r) - 2)
    for k, name in enumerate(["spring.c", "damper.d"]):
        se = np.sqrt(cov[k, k])
        assert est.standard_errors[name] == pytest.approx(se, rel=1e-10)
        lo, hi = est.confidence_intervals[name]
        assert lo == pytest.approx(est.parameters[name] - tq * se, rel=1e-12)
        assert hi == pytest.approx(est.parameters[name] + tq * se, rel=1e-12)
    assert est.correlation[0, 1] == pytest.approx(cov[0, 1] / np.sqrt(cov[0, 0] * cov[1, 1]))


def test_a_pickled_fit_result_carries_its_simulated_results():
    t = np.linspace(0.0, 3.0, 101)
    y = 0.1 * np.exp(-2 * t) * (np.cos(6 * t) + np.sin(6 * t) / 3)
    est = fit(oscillator(c=3.0, d=0.3), {"time": t, "mass.s": y}, ["spring.c", "damper.d"])
    back = pickle.loads(pickle.dumps(est))
    assert back.parameters == est.parameters
    assert back.confidence_intervals == est.confidence_intervals
    np.testing.assert_array_equal(back.result["mass.s"], est.result["mass.s"])
    assert back.result.parameters["spring.c"] == est.parameters["spring.c"]
