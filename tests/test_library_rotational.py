"""Rotational components, sources and sensors against closed-form solutions.

Simulations run with rtol=1e-9, atol=1e-11; results must match within 1e-6 (absolute, on
quantities of order 1) unless a line says otherwise.
"""

import math

import numpy as np
import pytest

from acausal import Model, ParameterError, connect, simulate
from library import rotational as rot
from library import signals

RTOL, ATOL, TOL = 1e-9, 1e-11, 1e-6


def run(model, stop_time, interval=0.01, **kwargs):
    return simulate(model, stop_time=stop_time, interval=interval, rtol=RTOL, atol=ATOL,
                    **kwargs)


def close(actual, expected, tol=TOL):
    np.testing.assert_allclose(actual, expected, rtol=0, atol=tol)


def driven_inertia(source, J=2.0, phi=0.0, w=0.0):
    model = Model("driven")
    model.src = source
    model.inertia = rot.Inertia(J=J, phi=phi, w=w)
    connect(model.src.flange, model.inertia.flange_a)
    return model


def test_constant_torque_on_inertia():
    res = run(driven_inertia(rot.ConstantTorque(tau_constant=3.0), J=2.0), 2.0)
    t = res.time
    close(res["inertia.phi"], 3.0 * t**2 / 4)
    close(res["inertia.w"], 1.5 * t)
    close(res["inertia.a"], 1.5)
    close(res["src.tau"], 3.0)
    close(res["src.flange.tau"], -3.0)
    close(res["src.w"], 1.5 * t)


def test_torque_step_and_its_time_event():
    src = rot.TorqueStep(step_torque=-2.0, offset_torque=1.0, start_time=0.4)
    assert tuple(src.time_event_values()) == (0.4,)
    res = run(driven_inertia(src, J=1.0), 1.0)
    t = res.time
    tau = np.maximum(t - 0.4, 0.0)
    close(res["inertia.phi"], np.where(t < 0.4, t**2 / 2, 0.08 + 0.4 * tau - tau**2 / 2))


def test_torque_input_with_support_and_torque2():
    model = Model("reaction")
    model.c = signals.Constant(k=2.0)
    model.torque = rot.Torque(use_support=True)
    model.housing = rot.Inertia(J=4.0, phi=0.0, w=0.0)
    model.rotor = rot.Inertia(J=1.0, phi=0.0, w=0.0)
    model.c2 = signals.Constant(k=1.0)
    model.torque2 = rot.Torque2()
    model.i1 = rot.Inertia(J=1.0, phi=0.0, w=0.0)
    model.i2 = rot.Inertia(J=0.5, phi=0.0, w=0.0)
    connect(model.c.y, model.torque.tau)
    connect(model.torque.flange, model.rotor.flange_a)
    connect(model.torque.support, model.housing.flange_a)
    connect(model.c2.y, model.torque2.tau)
    connect(model.i1.flange_b, model.torque2.flange_a)
    connect(model.torque2.flange_b, model.i2.flange_a)
    res = run(model, 1.0)
    t = res.time
    close(res["rotor.phi"], 2.0 * t**2 / 2)
    close(res["housing.phi"], -2.0 * t**2 / 8)
    close(res["torque.support.tau"], 2.0)
    close(res["i1.a"], -1.0)
    close(res["i2.a"], 2.0)


def test_ideal_gear_kinematics_and_torque_balance():
    ratio, J1, J2, T = 3.0, 0.5, 4.5, 2.0
    model = Model("gear")
    model.src = rot.ConstantTorque(tau_constant=T)
    model.motor = rot.Inertia(J=J1, phi=0.0, w=0.0)
    model.gear = rot.IdealGear(ratio=ratio)
    model.load = rot.Inertia(J=J2)
    connect(model.src.flange, model.motor.flange_a)
    connect(model.motor.flange_b, model.gear.flange_a)
    connect(model.gear.flange_b, model.load.flange_a)
    res = run(model, 1.0)
    t = res.time
    a_motor = T / (J1 + J2 / ratio**2)
    close(res["motor.phi"], a_motor * t**2 / 2)
    close(res["motor.w"], ratio * res["load.w"])
    close(res["gear.phi_a"], ratio * res["gear.phi_b"])
    close(ratio * res["gear.flange_a.tau"] + res["gear.flange_b.tau"], 0.0)
    close(res["load.a"], a_motor / ratio)


def test_ideal_gear_with_support_reaction():
    ratio = 2.0
    model = Model("gear_support")
    model.src = rot.ConstantTorque(tau_constant=1.0)
    model.motor = rot.Inertia(J=1.0, phi=0.0, w=0.0)
    model.gear = rot.IdealGear(ratio=ratio, use_support=True)
    model.load = rot.Inertia(J=4.0)
    model.fixed = rot.Fixed(phi0=0.3)
    connect(model.src.flange, model.motor.flange_a)
    connect(model.motor.flange_b, model.gear.flange_a)
    connect(model.gear.flange_b, model.load.flange_a)
    connect(model.gear.support, model.fixed.flange)
    # The housing angle offsets both shafts: phi_a = flange_a.phi - 0.3 = ratio*phi_b.
    res = run(model, 1.0)
    t = res.time
    a = 1.0 / (1.0 + 4.0 / ratio**2)
    close(res["motor.phi"], a * t**2 / 2)
    close(res["load.phi"], 0.3 + (a * t**2 / 2 - 0.3) / ratio)
    close(res["gear.support.tau"], -(res["gear.flange_a.tau"] + res["gear.flange_b.tau"]))
    # The housing takes tau_a*(ratio - 1): here flange_a.tau = T - J1*a.
    close(res["gear.support.tau"], -(1.0 - a) * (1 - ratio))


def test_ideal_planetary_with_fixed_ring():
    ratio, T, J = 2.5, 1.2, 3.0
    model = Model("planetary")
    model.src = rot.ConstantTorque(tau_constant=T)
    model.planetary = rot.IdealPlanetary(ratio=ratio)
    model.fixed = rot.Fixed()
    model.carrier = rot.Inertia(J=J, phi=0.0, w=0.0)
    model.sun_speed = rot.SpeedSensor()
    connect(model.src.flange, model.planetary.sun)
    connect(model.planetary.ring, model.fixed.flange)
    connect(model.planetary.carrier, model.carrier.flange_a)
    connect(model.sun_speed.flange, model.planetary.sun)
    res = run(model, 1.0)
    t = res.time
    a_carrier = (1 + ratio) * T / J
    close(res["carrier.phi"], a_carrier * t**2 / 2)
    close(res["sun_speed.w"], (1 + ratio) * res["carrier.w"])
    close(res["planetary.ring.tau"], ratio * T)
    close(res["planetary.carrier.tau"], -(1 + ratio) * T)


@pytest.mark.parametrize("kind", ["parallel", "SpringDamper"])
def test_damped_torsional_oscillator(kind):
    J, c, d, phi0 = 0.5, 20.0, 0.8, 0.1
    model = Model("torsion")
    model.fixed = rot.Fixed()
    model.inertia = rot.Inertia(J=J, phi=phi0, w=0.0)
    if kind == "parallel":
        model.spring = rot.Spring(c=c)
        model.damper = rot.Damper(d=d)
        for element in (model.spring, model.damper):
            connect(model.fixed.flange, element.flange_a)
            connect(element.flange_b, model.inertia.flange_a)
        loss = "damper.lossPower"
    else:
        model.sd = rot.SpringDamper(c=c, d=d)
        connect(model.fixed.flange, model.sd.flange_a)
        connect(model.sd.flange_b, model.inertia.flange_a)
        loss = "sd.lossPower"
    model.angle = rot.AngleSensor()
    model.speed = rot.SpeedSensor()
    model.acc = rot.AccSensor()
    for sensor in (model.angle, model.speed, model.acc):
        connect(sensor.flange, model.inertia.flange_b)
    res = run(model, 2.0)
    t = res.time
    delta, w0 = d / (2 * J), math.sqrt(c / J)
    wd = math.sqrt(w0**2 - delta**2)
    phi = phi0 * np.exp(-delta * t) * (np.cos(wd * t) + delta / wd * np.sin(wd * t))
    w = -phi0 * w0**2 / wd * np.exp(-delta * t) * np.sin(wd * t)
    close(res["angle.phi"], phi)
    close(res["speed.w"], w)
    close(res["acc.a"], -(c * phi + d * w) / J, tol=1e-5)
    close(res[loss], d * w**2)


def test_disc_offsets_flanges_and_is_massless():
    model = Model("disc")
    model.src = rot.ConstantTorque(tau_constant=1.0)
    model.i1 = rot.Inertia(J=1.0, phi=0.0, w=0.0)
    model.disc = rot.Disc(delta_phi=0.25)
    model.i2 = rot.Inertia(J=3.0)
    model.rel = rot.RelAngleSensor()
    connect(model.src.flange, model.i1.flange_a)
    connect(model.i1.flange_b, model.disc.flange_a)
    connect(model.disc.flange_b, model.i2.flange_a)
    connect(model.rel.flange_a, model.i1.flange_a)
    connect(model.rel.flange_b, model.i2.flange_b)
    res = run(model, 1.0)
    t = res.time
    close(res["i1.phi"], t**2 / 8)
    close(res["rel.phi_rel"], 0.25)
    close(res["disc.phi"], t**2 / 8 + 0.125)


def test_relative_and_flow_sensors():
    model = Model("sensed")
    model.c = signals.Constant(k=2.0)
    model.torque2 = rot.Torque2()
    model.i1 = rot.Inertia(J=1.0, phi=0.0, w=0.5)
    model.i2 = rot.Inertia(J=2.0, phi=0.0, w=0.0)
    model.rel_w = rot.RelSpeedSensor()
    model.rel_a = rot.RelAccSensor()
    model.tsensor = rot.TorqueSensor()
    model.power = rot.PowerSensor()
    model.multi = rot.MultiSensor()
    connect(model.c.y, model.torque2.tau)
    # Torque2 drives i1 backwards and (through the three flow sensors) i2 forwards.
    connect(model.i1.flange_b, model.torque2.flange_a)
    connect(model.torque2.flange_b, model.tsensor.flange_a)
    connect(model.tsensor.flange_b, model.power.flange_a)
    connect(model.power.flange_b, model.multi.flange_a)
    connect(model.multi.flange_b, model.i2.flange_a)
    for sensor in (model.rel_w, model.rel_a):
        connect(sensor.flange_a, model.i1.flange_a)
        connect(sensor.flange_b, model.i2.flange_b)
    res = run(model, 1.0)
    t = res.time
    w2 = 1.0 * t
    close(res["rel_w.w_rel"], w2 - (0.5 - 2.0 * t))
    close(res["rel_a.a_rel"], 1.0 + 2.0)
    close(res["rel_a.phi_rel"], t**2 / 2 - (0.5 * t - t**2))
    close(res["tsensor.tau"], 2.0)
    close(res["multi.tau"], 2.0)
    close(res["multi.w"], w2)
    close(res["multi.power"], 2.0 * w2)
    close(res["power.power"], 2.0 * w2)


def test_position_exact_and_filtered_steady_state():
    model = Model("pos")
    model.sine = signals.Sine(amplitude=0.3, f=2.0)
    model.exact = rot.Position(exact=True)
    model.i1 = rot.Inertia(J=0.5)
    model.ramp = signals.Ramp(height=1.0, duration=0.2, start_time=0.1)
    model.filtered = rot.Position(f_crit=20.0)
    model.i2 = rot.Inertia(J=0.5)
    connect(model.sine.y, model.exact.phi_ref)
    connect(model.exact.flange, model.i1.flange_a)
    connect(model.ramp.y, model.filtered.phi_ref)
    connect(model.filtered.flange, model.i2.flange_a)
    res = run(model, 1.5)
    t = res.time
    w = 2 * math.pi * 2.0
    close(res["i1.phi"], 0.3 * np.sin(w * t))
    close(res["exact.flange.tau"], 0.5 * 0.3 * w**2 * np.sin(w * t), tol=1e-5)
    # Filtered: starts at rest at phi_ref(0) = 0 and settles to the final reference value.
    assert res["filtered.phi"][0] == 0.0 and res["filtered.w"][0] == 0.0
    close(res["i2.phi"][-1], 1.0, tol=1e-9)


def test_speed_filtered_first_order_and_accelerate():
    model = Model("speed")
    model.c = signals.Constant(k=10.0)
    model.speed = rot.Speed(f_crit=1.0)
    model.i1 = rot.Inertia(J=1.0)
    model.ca = signals.Constant(k=3.0)
    model.acc = rot.Accelerate()
    model.i2 = rot.Inertia(J=2.0)
    connect(model.c.y, model.speed.w_ref)
    connect(model.speed.flange, model.i1.flange_a)
    connect(model.ca.y, model.acc.a_ref)
    connect(model.acc.flange, model.i2.flange_a)
    res = run(model, 1.0)
    t = res.time
    # Starts at w = w_ref (MSL's initial equation), so stays there.
    close(res["i1.w"], 10.0)
    close(res["speed.phi"], 10.0 * t)
    close(res["i2.phi"], 1.5 * t**2)
    close(res["acc.flange.tau"], -2.0 * 3.0)


def test_speed_exact_with_damper_load_and_constant_speed():
    model = Model("drive")
    model.c = signals.Constant(k=4.0)
    model.speed = rot.Speed(exact=True)
    model.damper = rot.Damper(d=0.5)
    model.fixed = rot.Fixed()
    model.cs = rot.ConstantSpeed(w_fixed=-2.0, phi=0.0)
    model.d2 = rot.Damper(d=1.5)
    connect(model.c.y, model.speed.w_ref)
    connect(model.speed.flange, model.damper.flange_b)
    connect(model.damper.flange_a, model.fixed.flange)
    connect(model.cs.flange, model.d2.flange_b)
    connect(model.d2.flange_a, model.fixed.flange)
    res = run(model, 1.0)
    close(res["speed.phi"], 4.0 * res.time)
    close(res["damper.tau"], 0.5 * 4.0)
    close(res["speed.flange.tau"], -0.5 * 4.0)   # cut torque = -(driving torque)
    close(res["cs.tau"], 1.5 * -2.0)
    close(res["d2.lossPower"], 1.5 * 4.0)


@pytest.mark.parametrize("torque_direction", [True, False])
def test_linear_speed_dependent_torque(torque_direction):
    src = rot.LinearSpeedDependentTorque(tau_nominal=-1.0, w_nominal=2.0,
                                         torque_direction=torque_direction)
    res = run(driven_inertia(src, J=0.25, w=3.0), 1.0)
    k = 1.0 / 2.0 / 0.25
    close(res["inertia.w"], 3.0 * np.exp(-k * res.time))


def test_quadratic_speed_dependent_torque_fan_load():
    J, tau_nominal, w_nominal, w0 = 0.2, -0.4, 10.0, 20.0
    src = rot.QuadraticSpeedDependentTorque(tau_nominal=tau_nominal, w_nominal=w_nominal,
                                            torque_direction=False)
    res = run(driven_inertia(src, J=J, w=w0), 1.0)
    k = -tau_nominal / w_nominal**2
    close(res["inertia.w"], w0 / (1 + k * w0 * res.time / J))


def test_sign_torque_constant_braking():
    res = run(driven_inertia(rot.SignTorque(tau_nominal=-0.5, w0=0.01), J=1.0, w=1.0), 1.5)
    t = res.time
    close(res["inertia.w"], 1.0 - 0.5 * t)


def test_parameters_have_units_and_bounds():
    model = driven_inertia(rot.ConstantTorque(), J=1.0)
    info = run(model, 0.01).info
    assert info["inertia.J"].unit == "kg.m2" and info["inertia.J"].min == 0.0
    assert info["src.tau_constant"].unit == "N.m"
    assert info["inertia.w"].unit == "rad/s"
    with pytest.raises(ParameterError, match="inertia.J"):
        run(model, 0.01, parameters={"inertia.J": -1.0})
    assert rot.Torque().tau.unit == "N.m"


def test_relative_states_between_two_inertias():
    """RelativeStates between two inertias makes their relative angle and speed states
    (MSL's phi_nominal 1 rad for them) and adds no torque: a free rotor pair with a
    torsional spring keeps its mean speed and twists harmonically, closed form (1e-8)."""
    from acausal import build

    m = Model("rotor_pair")
    m.inertia1 = rot.Inertia(J=2.0, phi=0.0, w=3.0)
    m.spring = rot.Spring(c=800.0)
    m.inertia2 = rot.Inertia(J=0.5)
    m.rel = rot.RelativeStates(phi_rel=0.01, w_rel=0.0)
    connect(m.inertia1.flange_b, m.spring.flange_a)
    connect(m.spring.flange_b, m.inertia2.flange_a)
    connect(m.inertia1.flange_b, m.rel.flange_a)
    connect(m.rel.flange_b, m.inertia2.flange_a)
    rm = build(m)
    assert {"rel.phi_rel", "rel.w_rel"} <= set(rm.state_names)
    assert rm.info["rel.phi_rel"].nominal == 1.0
    res = run(rm, 1.0)
    # Twist q = phi2 - phi1: q'' = -c (1/J1 + 1/J2) q from q = 0.01 at rest; the centre of
    # mass turns at the initial mean speed (both start at 3 rad/s).
    w = np.sqrt(800.0 * (1 / 2.0 + 1 / 0.5))
    twist = 0.01 * np.cos(w * res.time)
    close(res["rel.phi_rel"], twist, 1e-8)
    close(res["inertia1.phi"] * 2.0 + res["inertia2.phi"] * 0.5,
          2.5 * 3.0 * res.time + 0.5 * 0.01, 1e-8)
    close(res["rel.a_rel"], -w**2 * res["rel.phi_rel"], 1e-9)
    assert np.all(res["rel.tau"] == 0.0)


def test_initialize_flange_sets_angle_speed_and_acceleration():
    """Two inertias on a torsional spring, the second initialized by angle, speed and
    acceleration signals, the first at rest (w = 0 fixed): the acceleration fixes the
    first's initial angle, phi1 = phi2 + a J2 / c; the pair then follows its closed form."""
    m = Model("initialized_pair")
    m.inertia1 = rot.Inertia(J=2.0, w=0.0)
    m.spring = rot.Spring(c=800.0)
    m.inertia2 = rot.Inertia(J=0.5)
    m.init = rot.InitializeFlange()
    connect(m.inertia1.flange_b, m.spring.flange_a)
    connect(m.spring.flange_b, m.inertia2.flange_a)
    connect(m.init.flange, m.inertia2.flange_b)
    for name, value in (("phi_start", 0.3), ("w_start", 0.0), ("a_start", 16.0)):
        setattr(m, name, signals.Constant(k=value))
        connect(getattr(m, name).y, getattr(m.init, name))
    res = run(m, 0.5)
    twist0 = 16.0 * 0.5 / 800.0                      # phi1 - phi2 at the start
    close(res["inertia1.phi"][:1], [0.3 + twist0], 1e-10)
    w = np.sqrt(800.0 * (1 / 2.0 + 1 / 0.5))
    close(res["inertia1.phi"] - res["inertia2.phi"], twist0 * np.cos(w * res.time), 1e-8)
    close(res["inertia2.a"][:1], [16.0], 1e-8)


def test_eddy_current_brake_decelerates_an_inertia():
    """J w' = -2 tau_n (w/w_n)/(1 + (w/w_n)^2) separates: J (ln w + w^2/(2 w_n^2)) +
    2 tau_n t / w_n stays constant (1e-7); at 80 degC with alpha20 = 0.004 the nominal speed
    shifts by 1.24, and half the excitation (an input) gives a quarter of the torque."""
    J, tau_n, w_n = 0.5, 2.0, 1.0
    m = driven_inertia(rot.EddyCurrentTorque(tau_nominal=tau_n, w_nominal=w_n), J=J, w=3.0)
    res = run(m, 1.0)
    w = res["inertia.w"]
    invariant = J * (np.log(w) + w**2 / (2 * w_n**2)) + 2 * tau_n * res.time / w_n
    close(invariant, invariant[0], 1e-7)
    close(res["src.lossPower"], res["src.tau"] * res["src.w"], 1e-12)

    m = driven_inertia(rot.EddyCurrentTorque(tau_nominal=tau_n, w_nominal=w_n, alpha20=0.004,
                                             T=353.15, use_excitation_input=True), J=J, w=3.0)
    m.excitation = signals.Constant(k=0.5)
    connect(m.excitation.y, m.src.excitation)
    res = run(m, 1.0)
    w_norm = res["inertia.w"] / (w_n * 1.24)
    close(res["src.tau"], 2 * tau_n * 0.25 * w_norm / (1 + w_norm**2), 1e-12)
    assert res["inertia.w"][-1] < 3.0


def test_inverse_speed_dependent_torque_is_constant_power():
    """From rest the regularized torque tau_n w_n / w0 accelerates the inertia until
    w = w0 (at t1 = J w0^2/(tau_n w_n)); then J w w' = tau_n w_n: w^2 = w0^2 +
    2 tau_n w_n (t - t1)/J (1e-7)."""
    J, tau_n, w_n, w0 = 0.5, 2.0, 1.0, 0.2
    m = driven_inertia(rot.InverseSpeedDependentTorque(tau_nominal=tau_n, w_nominal=w_n, w0=w0),
                       J=J, w=0.0)
    res = run(m, 1.0)
    t = res.time
    t1 = J * w0**2 / (tau_n * w_n)
    expected = np.where(t < t1, tau_n * w_n / w0 * t / J,
                        np.sqrt(w0**2 + 2 * tau_n * w_n * np.maximum(t - t1, 0) / J))
    close(res["inertia.w"], expected, 1e-7)


def test_inverse_speed_dependent_torque_without_torque_direction_jumps_at_w0():
    """torque_direction=False: below w0 the torque is tau_n w/w0, so from w = 0.05 the speed
    grows as 0.05 exp(tau_n t/(w0 J)) until w0, where the torque jumps (an event) to the
    constant power law (1e-7)."""
    J, tau_n, w_n, w0, start = 0.5, 2.0, 1.0, 0.2, 0.05
    m = driven_inertia(rot.InverseSpeedDependentTorque(tau_nominal=tau_n, w_nominal=w_n,
                                                       w0=w0, torque_direction=False),
                       J=J, w=start)
    res = run(m, 1.0)
    t = res.time
    t1 = w0 * J / tau_n * np.log(w0 / start)
    assert any(abs(e - t1) < 1e-8 for e in res.events)
    after = t > t1
    close(res["inertia.w"][~after], start * np.exp(tau_n * t[~after] / (w0 * J)), 1e-7)
    close(res["inertia.w"][after], np.sqrt(w0**2 + 2 * tau_n * w_n * (t[after] - t1) / J),
          1e-7)
