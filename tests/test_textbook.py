"""The textbook chapter's systems against their closed forms (../shared/seed/README.md).

Every comparison is a relative error: the largest deviation from the closed form divided by
the largest magnitude of the closed form, required to be <= 1e-6 with the integrator at
rtol 1e-9, atol 1e-12.
"""

import math

import numpy as np
import pytest
from scipy.integrate import cumulative_simpson
from scipy.interpolate import CubicHermiteSpline

from acausal import simulate
from library.examples import textbook

RTOL, ATOL = 1e-9, 1e-12
TOL = 1e-6


def run(model, **kwargs):
    """Simulate with the example's horizon and the tight test tolerances."""
    return model.experiment.run(model, **{"rtol": RTOL, "atol": ATOL, **kwargs})


def rel_error(value, exact):
    value, exact = np.asarray(value, dtype=float), np.asarray(exact, dtype=float)
    return float(np.max(np.abs(value - exact)) / np.max(np.abs(exact)))


def upward_zero_crossings(t, x, v):
    """Times where x crosses 0 upwards, from a cubic Hermite interpolant of (x, v)."""
    spline = CubicHermiteSpline(t, x, v)
    roots = spline.roots(extrapolate=False)
    return np.array([r for r in roots if spline(r, 1) > 0])


# -- 1: mass-spring-damper, Fig. 3-16 ---------------------------------------------------------

def test_damped_oscillator_matches_closed_form():
    x0 = 0.1
    res = run(textbook.damped_oscillator(m=0.1, b=0.4, k=4.0, x0=x0))
    t = res.time
    exact = x0 * np.exp(-2 * t) * (np.cos(6 * t) + np.sin(6 * t) / 3)
    assert rel_error(res["mass.s"], exact) <= TOL
    # v = dx/dt of the closed form: -x0 e^(-2t) (20/3) sin 6t
    assert rel_error(res["mass.v"], -x0 * np.exp(-2 * t) * 20 / 3 * np.sin(6 * t)) <= TOL


def test_damped_oscillator_parameter_change_without_rebuilding():
    model = textbook.damped_oscillator()
    run(model)
    built = model._reduced_cache[1]
    m, b, k, x0 = 0.2, 0.4, 4.0, 0.05
    res = run(model, parameters={"mass.m": m, "mass.s": x0})
    assert model._reduced_cache[1] is built
    zeta_wn = b / (2 * m)
    wd = math.sqrt(k / m - zeta_wn ** 2)
    t = res.time
    exact = x0 * np.exp(-zeta_wn * t) * (np.cos(wd * t) + zeta_wn / wd * np.sin(wd * t))
    assert rel_error(res["mass.s"], exact) <= TOL


# -- 2: undamped mass-spring, Fig. 3-11 -------------------------------------------------------

def test_undamped_oscillator_response_frequency_and_period():
    m, k, x0, v0 = 0.5, 8.0, 0.1, -0.3
    res = run(textbook.undamped_oscillator(m=m, k=k, x0=x0, v0=v0))
    wn = math.sqrt(k / m)
    t = res.time
    exact = x0 * np.cos(wn * t) + v0 / wn * np.sin(wn * t)
    assert rel_error(res["mass.s"], exact) <= TOL
    crossings = upward_zero_crossings(t, res["mass.s"], res["mass.v"])
    assert len(crossings) >= 4
    period = np.diff(crossings)
    assert np.max(np.abs(period - 2 * math.pi * math.sqrt(m / k))) <= TOL * period.mean()
    assert abs(1 / period.mean() - wn / (2 * math.pi)) <= TOL * wn / (2 * math.pi)


# -- 4, 5: springs in parallel and in series, Figs. 3-9, 3-10 ---------------------------------

@pytest.mark.parametrize("ks", [(3.0, 5.0), (1.0, 2.0, 4.5)])
def test_parallel_springs_add(ks):
    m, x0 = 2.0, 0.1
    res = run(textbook.parallel_springs(ks=ks, m=m, x0=x0))
    wn = math.sqrt(sum(ks) / m)
    assert rel_error(res["mass.s"], x0 * np.cos(wn * res.time)) <= TOL


@pytest.mark.parametrize("ks", [(3.0, 6.0), (2.0, 5.0, 10.0)])
def test_series_springs_add_compliances(ks):
    m, x0 = 2.0, 0.1
    model = textbook.series_springs(ks=ks, m=m, x0=x0)
    res = run(model)
    k_eq = 1 / sum(1 / k for k in ks)
    x = res["mass.s"]
    assert rel_error(x, x0 * np.cos(math.sqrt(k_eq / m) * res.time)) <= TOL
    # The massless nodes: the same force in every spring, each stretched by f/k_i.
    f = k_eq * x
    stretched = 0.0
    for i, k in enumerate(ks, start=1):
        assert rel_error(res[f"spring{i}.f"], f) <= TOL
        stretched = stretched + f / k
        assert rel_error(res[f"spring{i}.flange_b.s"], stretched) <= TOL
    # Two springs: the node sits at x k2/(k1+k2), the chapter's elimination of y.
    if len(ks) == 2:
        assert rel_error(res["spring1.flange_b.s"], x * ks[1] / sum(ks)) <= TOL


# -- 8: energy, Sect. 3.4 ---------------------------------------------------------------------

def test_energy_balance_of_damped_oscillator():
    """Initial energy - current energy = work dissipated in the damper, to 1e-6."""
    res = run(textbook.damped_oscillator(), interval=2e-4)
    energy = textbook.stored_energy(res, masses=["mass"], springs=["spring"])
    dissipated = cumulative_simpson(res["damper.lossPower"], x=res.time, initial=0.0)
    # lossPower is the chapter's b v_rel^2.
    assert rel_error(res["damper.lossPower"], 0.4 * res["damper.v_rel"] ** 2) <= TOL
    e0 = energy[0]
    assert e0 == pytest.approx(0.5 * 4.0 * 0.1 ** 2, rel=1e-12)
    assert np.max(np.abs(e0 - energy - dissipated)) <= TOL * e0
    assert energy[-1] < 1e-3 * e0   # nearly all of it is gone after 3 s


def test_conservative_system_keeps_total_energy():
    res = run(textbook.undamped_oscillator(m=0.5, k=8.0, x0=0.1, v0=-0.3))
    energy = textbook.stored_energy(res, masses=["mass"], springs=["spring"])
    assert energy[0] == pytest.approx(0.5 * 0.5 * 0.3 ** 2 + 0.5 * 8.0 * 0.1 ** 2, rel=1e-12)
    assert np.max(np.abs(energy - energy[0])) <= TOL * energy[0]
    # Energy method: T_max = U_max, so the amplitude A satisfies k A^2/2 = E and m (wn A)^2/2 = E.
    amplitude = math.sqrt(2 * energy[0] / 8.0)
    assert np.max(np.abs(res["mass.s"])) == pytest.approx(amplitude, rel=1e-3)


# -- 9: nonlinear spring and square-law friction, Figs. 3-3, 3-5 -------------------------------

def test_hardening_spring_conserves_energy_and_stiffens():
    m, c, c3 = 1.0, 4.0, 400.0
    periods = []
    for x0 in (0.05, 0.1):
        res = run(textbook.hardening_spring_oscillator(m=m, c=c, c3=c3, x0=x0))
        energy = textbook.stored_energy(res, masses=["mass"]) + res["spring.U"]
        e0 = c * x0 ** 2 / 2 + c3 * x0 ** 4 / 4
        assert energy[0] == pytest.approx(e0, rel=1e-12)
        assert np.max(np.abs(energy - e0)) <= TOL * e0
        crossings = upward_zero_crossings(res.time, res["mass.s"], res["mass.v"])
        periods.append(np.diff(crossings).mean())
    linear = 2 * math.pi * math.sqrt(m / c)
    assert linear > periods[0] > periods[1]


def test_square_law_friction_coasting():
    m, d, v0 = 2.0, 0.5, 3.0
    res = run(textbook.square_law_coasting(m=m, d=d, v0=v0))
    t = res.time
    assert rel_error(res["mass.v"], v0 / (1 + d * v0 * t / m)) <= TOL
    assert rel_error(res["mass.s"], m / d * np.log1p(d * v0 * t / m)) <= TOL
    # The friction force grows with the square of the speed, against the motion.
    assert rel_error(res["fluid.f"], d * res["mass.v"] ** 2) <= TOL


def test_examples_carry_their_experiment():
    model = textbook.damped_oscillator()
    assert model.experiment.stop_time == 3.0
    res = simulate(model, **model.experiment.options())
    assert res.time[-1] == pytest.approx(3.0)
    assert len(res.time) == 3001
