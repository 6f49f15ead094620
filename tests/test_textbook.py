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


# -- 3: rotor in viscous bearings, Fig. 3-13 --------------------------------------------------

def test_rotor_in_bearings_decays_with_time_constant_J_over_b():
    J, b, w0 = 2.0, 0.5, 10.0
    res = run(textbook.rotor_in_bearings(J=J, b=b, w0=w0))
    t, w = res.time, res["rotor.w"]
    assert rel_error(w, w0 * np.exp(-t * b / J)) <= TOL
    tau = J / b
    k = int(np.argmin(np.abs(t - tau)))
    assert t[k] == pytest.approx(tau, rel=1e-12)
    assert w[k] / w0 == pytest.approx(math.exp(-1), rel=TOL)
    assert round(w[k] / w0, 3) == 0.368
    k4 = int(np.argmin(np.abs(t - 4 * tau)))
    assert w[k4] / w0 == pytest.approx(math.exp(-4), rel=TOL)
    assert round(w[k4] / w0, 3) == 0.018
    # The bearing dissipates exactly the kinetic energy the rotor loses.
    energy = textbook.stored_energy(res, inertias=["rotor"])
    dissipated = cumulative_simpson(res["bearing.lossPower"], x=t, initial=0.0)
    assert np.max(np.abs(energy[0] - energy - dissipated)) <= TOL * energy[0]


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


# -- 6: cylinder rolling on a flat surface, Fig. 3-7 -------------------------------------------

def test_rolling_cylinder_accelerates_at_two_thirds_F_over_m():
    m, R, F = 2.0, 0.25, 3.0
    res = run(textbook.rolling_cylinder(m=m, R=R, F=F))
    a = 2 * F / (3 * m)
    t = res.time
    assert rel_error(res["mass.a"], np.full_like(t, a)) <= TOL
    assert rel_error(res["mass.s"], a * t ** 2 / 2) <= TOL
    assert rel_error(res["mass.v"], a * t) <= TOL
    # Rolling without slip: w = v/R; the contact force is what the rotation takes, F/3.
    assert rel_error(res["inertia.w"], a * t / R) <= TOL
    assert rel_error(np.abs(res["wheel.flangeT.f"]), np.full_like(t, F / 3)) <= TOL
    # J about the contact line, J_c + m R^2 = 3/2 m R^2, gives the same: F R = J_contact a / R.
    j_contact = res["inertia.J"][0] + m * R ** 2
    assert j_contact == pytest.approx(1.5 * m * R ** 2, rel=1e-12)
    assert F * R / (j_contact / R) == pytest.approx(a, rel=1e-12)


# -- 7: torsional spring, Fig. 3-2 -------------------------------------------------------------

def test_torsional_spring_torque_is_k_times_twist():
    k, J1, J2, th1, th2 = 50.0, 1.0, 3.0, 0.02, 0.1
    res = run(textbook.torsional_spring(k=k, J1=J1, J2=J2, theta1=th1, theta2=th2))
    t = res.time
    twist = res["inertia2.phi"] - res["inertia1.phi"]
    assert rel_error(res["spring.tau"], k * twist) <= TOL
    w = math.sqrt(k * (J1 + J2) / (J1 * J2))
    assert rel_error(twist, (th2 - th1) * np.cos(w * t)) <= TOL
    # At each end the spring acts against the applied motion: the torques are opposite.
    assert rel_error(res["spring.flange_a.tau"], -res["spring.flange_b.tau"]) <= TOL
    assert rel_error(res["inertia2.a"] * J2, -k * twist) <= TOL
    # No external torque: angular momentum stays 0 and T + U stays constant.
    momentum = J1 * res["inertia1.w"] + J2 * res["inertia2.w"]
    assert np.max(np.abs(momentum)) <= TOL * J2 * np.max(np.abs(res["inertia2.w"]))
    energy = textbook.stored_energy(res, inertias=["inertia1", "inertia2"], springs=["spring"])
    assert energy[0] == pytest.approx(k * (th2 - th1) ** 2 / 2, rel=1e-12)
    assert np.max(np.abs(energy - energy[0])) <= TOL * energy[0]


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


def test_square_law_force_source_of_the_library_matches_the_closed_form():
    """The library's QuadraticSpeedDependentForce as square-law drag (f_nominal < 0)."""
    from acausal import Model, connect
    from library import translational as tr

    m, d, v0 = 2.0, 0.5, 3.0
    model = Model("drag")
    model.mass = tr.Mass(m=m, s=0.0, v=v0)
    model.drag = tr.QuadraticSpeedDependentForce(f_nominal=-d, v_nominal=1.0,
                                                 force_direction=False)
    connect(model.drag.flange, model.mass.flange_b)
    res = simulate(model, stop_time=10.0, interval=1e-2, rtol=RTOL, atol=ATOL)
    assert rel_error(res["mass.v"], v0 / (1 + d * v0 * res.time / m)) <= TOL
