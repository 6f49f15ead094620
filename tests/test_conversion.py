"""Rotational-translational couplings against closed-form solutions.

Simulations run with rtol=1e-9, atol=1e-11; results must match within 1e-6.
"""

import numpy as np

from acausal import Model, connect, simulate
from library import conversion, signals
from library import rotational as rot
from library import translational as tr

RTOL, ATOL, TOL = 1e-9, 1e-11, 1e-6


def run(model, stop_time=1.0):
    return simulate(model, stop_time=stop_time, interval=0.01, rtol=RTOL, atol=ATOL)


def close(actual, expected, tol=TOL):
    np.testing.assert_allclose(actual, expected, rtol=0, atol=tol)


def test_ideal_gear_r2t_rack_and_pinion():
    ratio, J, m, T = 20.0, 0.01, 2.0, 1.5      # ratio [rad/m]
    model = Model("rack")
    model.c = signals.Constant(k=T)
    model.torque = rot.Torque()
    model.pinion = rot.Inertia(J=J, phi=0.0, w=0.0)
    model.gear = conversion.IdealGearR2T(ratio=ratio)
    model.rack = tr.Mass(m=m)
    connect(model.c.y, model.torque.tau)
    connect(model.torque.flange, model.pinion.flange_a)
    connect(model.pinion.flange_b, model.gear.flangeR)
    connect(model.gear.flangeT, model.rack.flange_a)
    res = run(model)
    t = res.time
    # The mass reflects to the rotational side as m/ratio^2.
    alpha = T / (J + m / ratio**2)
    close(res["pinion.phi"], alpha * t**2 / 2)
    close(res["pinion.phi"], ratio * res["rack.s"])
    close(res["rack.a"], alpha / ratio)
    close(ratio * res["gear.flangeR.tau"] + res["gear.flangeT.f"], 0.0)
    close(res["gear.flangeT.f"], -m * alpha / ratio)


def test_ideal_rolling_wheel_pulled_by_a_force():
    radius, J, m, F = 0.3, 0.09, 4.0, 2.5
    model = Model("wheel")
    model.force = tr.ConstantForce(f_constant=F)
    model.body = tr.Mass(m=m, s=0.0, v=0.0)
    model.wheel = conversion.IdealRollingWheel(radius=radius)
    model.rim = rot.Inertia(J=J)
    connect(model.force.flange, model.body.flange_a)
    connect(model.body.flange_b, model.wheel.flangeT)
    connect(model.wheel.flangeR, model.rim.flange_a)
    res = run(model)
    t = res.time
    a = F / (m + J / radius**2)
    close(res["body.s"], a * t**2 / 2)
    close(res["rim.phi"] * radius, res["body.s"])
    close(res["rim.w"], a * t / radius)
    close(radius * res["wheel.flangeT.f"] + res["wheel.flangeR.tau"], 0.0)


def test_supports_offset_the_kinematics_and_take_the_reactions():
    radius = 0.5
    model = Model("supported")
    model.c = signals.Constant(k=1.0)
    model.torque = rot.Torque()
    model.rim = rot.Inertia(J=0.25, phi=0.2, w=0.0)
    model.wheel = conversion.IdealRollingWheel(radius=radius, use_support=True)
    model.fixed_r = rot.Fixed(phi0=0.2)
    model.fixed_t = tr.Fixed(s0=1.0)
    model.body = tr.Mass(m=1.0)
    connect(model.c.y, model.torque.tau)
    connect(model.torque.flange, model.rim.flange_a)
    connect(model.rim.flange_b, model.wheel.flangeR)
    connect(model.wheel.supportR, model.fixed_r.flange)
    connect(model.wheel.supportT, model.fixed_t.flange)
    connect(model.wheel.flangeT, model.body.flange_a)
    res = run(model)
    t = res.time
    alpha = 1.0 / (0.25 + 1.0 * radius**2)
    close(res["rim.phi"], 0.2 + alpha * t**2 / 2)
    close(res["body.s"], 1.0 + radius * alpha * t**2 / 2)
    close(res["wheel.supportR.tau"], -res["wheel.flangeR.tau"])
    close(res["wheel.supportT.f"], -res["wheel.flangeT.f"])


def test_support_options_are_independent():
    gear = conversion.IdealGearR2T(use_support_r=True)
    assert gear.use_support_r and not gear.use_support_t
    assert hasattr(gear, "supportR") and not hasattr(gear, "supportT")
    gear = conversion.IdealGearR2T(use_support=True, use_support_t=False)
    assert gear.use_support_r and not gear.use_support_t


def test_parameter_units():
    model = Model("units")
    model.gear = conversion.IdealGearR2T(ratio=2.0)
    model.wheel = conversion.IdealRollingWheel()
    model.fixed = rot.Fixed()
    model.fixed_t = tr.Fixed()
    connect(model.fixed.flange, model.gear.flangeR)
    connect(model.gear.flangeT, model.wheel.flangeT)
    res = run(model, 0.01)
    assert res.info["gear.ratio"].unit == "rad/m"
    assert res.info["wheel.radius"].unit == "m"
    close(res["wheel.flangeR.phi"], 0.0)
