"""Translational sources and sensors against closed-form solutions.

Simulations run with rtol=1e-9, atol=1e-11; results must match within 1e-6 (absolute, on
quantities of order 1) unless a line says otherwise.
"""

import math

import numpy as np
import pytest

from acausal import AcausalError, Model, build, connect, simulate
from library import signals
from library import translational as tr

RTOL, ATOL, TOL = 1e-9, 1e-11, 1e-6


def run(model, stop_time, interval=0.01):
    return simulate(model, stop_time=stop_time, interval=interval, rtol=RTOL, atol=ATOL)


def close(actual, expected, tol=TOL):
    np.testing.assert_allclose(actual, expected, rtol=0, atol=tol)


def driven_mass(source, m=2.0, signal=None, port=None, starts=None):
    """A mass driven by `source` at its flange_a, optionally fed by a signal block.

    `starts` are the mass's fixed start values (default s = 0, v = 0).
    """
    model = Model("driven")
    model.src = source
    model.mass = tr.Mass(m=m, **(dict(s=0.0, v=0.0) if starts is None else starts))
    connect(model.src.flange, model.mass.flange_a)
    if signal is not None:
        model.sig = signal
        connect(model.sig.y, getattr(model.src, port))
    return model


def test_constant_force_on_mass_is_uniform_acceleration():
    model = driven_mass(tr.ConstantForce(f_constant=3.0), m=2.0)
    res = run(model, 2.0)
    t = res.time
    close(res["mass.s"], 3.0 * t**2 / (2 * 2.0))
    close(res["mass.v"], 3.0 * t / 2.0)
    # MSL's PartialForce: f = flange.f, the cut force into the flange (-3 N accelerates).
    close(res["src.f"], -3.0)
    close(res["src.flange.f"], -3.0)
    close(res["src.s"], res["mass.s"])


def test_force_input_with_support_reacts_on_second_mass():
    model = Model("reaction")
    model.c = signals.Constant(k=4.0)
    model.force = tr.Force(use_support=True)
    model.m1 = tr.Mass(m=1.0, s=0.0, v=0.0)
    model.m2 = tr.Mass(m=2.0, s=1.0, v=0.0)
    connect(model.c.y, model.force.f)
    connect(model.force.support, model.m1.flange_b)
    connect(model.force.flange, model.m2.flange_a)
    res = run(model, 1.0)
    t = res.time
    close(res["m2.s"], 1.0 + 4.0 * t**2 / (2 * 2.0))
    close(res["m1.s"], -4.0 * t**2 / 2)
    close(res["force.support.f"], 4.0)
    close(res["force.s"], res["m2.s"] - res["m1.s"])


def test_force2_pushes_flanges_apart():
    model = Model("apart")
    model.c = signals.Constant(k=6.0)
    model.force = tr.Force2()
    model.m1 = tr.Mass(m=2.0, s=0.0, v=0.0)
    model.m2 = tr.Mass(m=3.0, s=0.5, v=0.0)
    model.rel_s = tr.RelPositionSensor()
    model.rel_v = tr.RelSpeedSensor()
    model.rel_a = tr.RelAccSensor()
    connect(model.c.y, model.force.f)
    connect(model.m1.flange_b, model.force.flange_a)
    connect(model.force.flange_b, model.m2.flange_a)
    for sensor in (model.rel_s, model.rel_v, model.rel_a):
        connect(sensor.flange_a, model.m1.flange_a)
        connect(sensor.flange_b, model.m2.flange_a)
    res = run(model, 1.0)
    t = res.time
    a_rel = 6.0 / 3.0 + 6.0 / 2.0
    close(res["m1.s"], -6.0 * t**2 / 4)
    close(res["m2.s"], 0.5 + 6.0 * t**2 / 6)
    close(res["rel_s.s_rel"], 0.5 + a_rel * t**2 / 2)
    close(res["rel_v.v_rel"], a_rel * t)
    close(res["rel_a.a_rel"], a_rel)
    close(res["rel_a.v_rel"], a_rel * t)


def test_absolute_and_flow_sensors_read_exact_values():
    model = Model("sensed")
    model.c = signals.Constant(k=3.0)
    model.force = tr.Force()
    model.multi = tr.MultiSensor()
    model.power = tr.PowerSensor()
    model.fsensor = tr.ForceSensor()
    model.mass = tr.Mass(m=1.5, s=0.2, v=1.0)
    model.pos = tr.PositionSensor()
    model.speed = tr.SpeedSensor()
    model.acc = tr.AccSensor()
    connect(model.c.y, model.force.f)
    connect(model.force.flange, model.multi.flange_a)
    connect(model.multi.flange_b, model.power.flange_a)
    connect(model.power.flange_b, model.fsensor.flange_a)
    connect(model.fsensor.flange_b, model.mass.flange_a)
    for sensor in (model.pos, model.speed, model.acc):
        connect(sensor.flange, model.mass.flange_b)
    res = run(model, 1.0)
    t = res.time
    a = 3.0 / 1.5
    v = 1.0 + a * t
    close(res["pos.s"], 0.2 + t + a * t**2 / 2)
    close(res["speed.v"], v)
    close(res["acc.a"], a)
    close(res["acc.v"], v)
    close(res["fsensor.f"], 3.0)
    close(res["multi.f"], 3.0)
    close(res["multi.v"], v)
    close(res["multi.power"], 3.0 * v)
    close(res["power.power"], 3.0 * v)


def test_force_step_restarts_at_start_time():
    src = tr.ForceStep(step_force=2.0, offset_force=1.0, start_time=0.5)
    assert tuple(src.time_event_values()) == (0.5,)
    res = run(driven_mass(src, m=1.0), 1.5)
    t = res.time
    tau = np.maximum(t - 0.5, 0.0)
    s = np.where(t < 0.5, t**2 / 2, 0.125 + 0.5 * tau + 3.0 * tau**2 / 2)
    close(res["mass.s"], s)
    before = t < 0.5
    before[np.nonzero(t == 0.5)[0][0]] = True   # the left limit at the event
    close(res["src.f"], -np.where(before, 1.0, 3.0))


def test_position_exact_follows_reference_and_needs_its_acceleration():
    model = driven_mass(tr.Position(exact=True), m=2.0,
                        signal=signals.Sine(amplitude=0.5, f=1.0), port="s_ref", starts={})
    # The position is prescribed: the model has no state, a fixed start would conflict.
    res = run(model, 1.0)
    t = res.time
    w = 2 * math.pi
    close(res["mass.s"], 0.5 * np.sin(w * t))
    close(res["mass.v"], 0.5 * w * np.cos(w * t))
    # The source supplies m*a through its flange: flange.f = -m*a.
    close(res["src.flange.f"], 2.0 * 0.5 * w**2 * np.sin(w * t), tol=1e-5)
    close(res["src.v"], 0.0)


def test_position_filtered_is_msl_critical_damping_filter():
    f_crit, height, t0 = 5.0, 0.2, 0.1
    model = Model("filtered")
    model.step = signals.Step(height=height, start_time=t0)
    model.pos = tr.Position(f_crit=f_crit)
    model.mass = tr.Mass(m=1.0)
    connect(model.step.y, model.pos.s_ref)
    connect(model.pos.flange, model.mass.flange_a)
    res = run(model, 2.0)
    t = res.time
    w, af, bf = 2 * math.pi * f_crit, 1.3617, 0.6180
    sigma = -af * w / (2 * bf)
    wd = w * math.sqrt(4 * bf - af**2) / (2 * bf)
    tau = np.maximum(t - t0, 0.0)
    s = height * (1 - np.exp(sigma * tau) * (np.cos(wd * tau) - sigma / wd * np.sin(wd * tau)))
    close(res["mass.s"], s)
    close(res["pos.s"], s)
    # Steady state: exact and filtered agree once the filter has settled.
    assert abs(res["mass.s"][-1] - height) < 1e-9


def test_speed_exact_and_filtered():
    exact = Model("speed_exact")
    exact.c = signals.Constant(k=1.5)
    exact.src = tr.Speed(exact=True)
    exact.mass = tr.Mass(m=1.0)      # no fixed starts: Speed fixes s(0) = 0, v follows v_ref
    connect(exact.c.y, exact.src.v_ref)
    connect(exact.src.flange, exact.mass.flange_a)
    res = run(exact, 1.0)
    close(res["mass.s"], 1.5 * res.time)
    close(res["src.a"], 0.0)

    f_crit, t0 = 2.0, 0.2
    model = Model("speed_filtered")
    model.step = signals.Step(height=1.0, offset=0.5, start_time=t0)
    model.speed = tr.Speed(f_crit=f_crit)
    model.mass = tr.Mass(m=1.0)
    connect(model.step.y, model.speed.v_ref)
    connect(model.speed.flange, model.mass.flange_a)
    res = run(model, 2.0)
    t = res.time
    w = 2 * math.pi * f_crit
    tau = np.maximum(t - t0, 0.0)
    close(res["speed.v"], 0.5 + (1 - np.exp(-w * tau)))
    close(res["speed.s"], 0.5 * t + tau - (1 - np.exp(-w * tau)) / w)


def test_accelerate_integrates_twice():
    model = Model("acc")
    model.c = signals.Constant(k=-0.8)
    model.acc = tr.Accelerate()
    model.mass = tr.Mass(m=3.0)
    connect(model.c.y, model.acc.a_ref)
    connect(model.acc.flange, model.mass.flange_a)
    res = run(model, 1.0)
    t = res.time
    close(res["mass.s"], -0.8 * t**2 / 2)
    close(res["acc.v"], -0.8 * t)
    close(res["acc.flange.f"], 3.0 * 0.8)


@pytest.mark.parametrize("force_direction", [True, False])
def test_linear_speed_dependent_force_decays_exponentially(force_direction):
    src = tr.LinearSpeedDependentForce(f_nominal=-2.0, v_nominal=0.5,
                                       force_direction=force_direction)
    model = Model("linear")
    model.src = src
    model.mass = tr.Mass(m=4.0, s=0.0, v=1.0)
    connect(model.src.flange, model.mass.flange_a)
    res = run(model, 2.0)
    t = res.time
    k = 2.0 / 0.5 / 4.0
    close(res["mass.v"], np.exp(-k * t))
    close(res["mass.s"], (1 - np.exp(-k * t)) / k)
    close(res["src.v"], res["mass.v"])


@pytest.mark.parametrize("v0", [2.0, -2.0])
def test_quadratic_speed_dependent_force_is_square_law_drag(v0):
    m, f_nominal, v_nominal = 1.5, -0.6, 2.0
    model = Model("drag")
    model.src = tr.QuadraticSpeedDependentForce(f_nominal=f_nominal, v_nominal=v_nominal,
                                                force_direction=False)
    model.mass = tr.Mass(m=m, s=0.0, v=v0)
    connect(model.src.flange, model.mass.flange_a)
    res = run(model, 3.0)
    t = res.time
    k = -f_nominal / v_nominal**2
    close(res["mass.v"], v0 / (1 + k * abs(v0) * t / m))
    close(res["mass.s"], math.copysign(m / k, v0) * np.log(1 + k * abs(v0) * t / m))


def test_quadratic_force_same_direction_accelerates_both_ways():
    model = Model("quad")
    model.src = tr.QuadraticSpeedDependentForce(f_nominal=-1.0, v_nominal=1.0)
    model.mass = tr.Mass(m=1.0, s=0.0, v=-1.0)
    connect(model.src.flange, model.mass.flange_a)
    res = run(model, 0.5)
    # m dv/dt = -v^2 for either sign of v: v = v0/(1 + v0 t) with v0 = -1.
    close(res["mass.v"], -1.0 / (1 - res.time))


def test_constant_speed_supplies_the_damping_force():
    model = Model("conveyor")
    model.src = tr.ConstantSpeed(v_fixed=0.7)
    model.mass = tr.Mass(m=2.0, s=0.1)
    model.damper = tr.Damper(d=3.0)
    model.fixed = tr.Fixed()
    connect(model.src.flange, model.mass.flange_a)
    connect(model.mass.flange_b, model.damper.flange_b)
    connect(model.damper.flange_a, model.fixed.flange)
    res = run(model, 1.0)
    close(res["mass.s"], 0.1 + 0.7 * res.time)
    close(res["src.f"], -3.0 * 0.7)
    close(res["damper.lossPower"], 3.0 * 0.7**2)


def test_sign_force_brakes_at_constant_rate_away_from_zero():
    model = Model("brake")
    model.src = tr.SignForce(f_nominal=-2.0, v0=0.01)
    model.mass = tr.Mass(m=1.0, s=0.0, v=1.0)
    connect(model.src.flange, model.mass.flange_a)
    res = run(model, 0.4)
    t = res.time
    close(res["mass.v"], 1.0 - 2.0 * t)
    close(res["mass.s"], t - t**2)


@pytest.mark.parametrize("reg", ["Exp", "Sine", "Linear", "CoSine"])
def test_sign_force_regularisations_match_msl(reg):
    v0, f_nominal = 0.1, -1.0
    model = Model("reg")
    model.src = tr.SignForce(f_nominal=f_nominal, v0=v0, reg=reg)
    model.mass = tr.Mass(m=1.0, s=0.0, v=0.3)
    connect(model.src.flange, model.mass.flange_a)
    res = run(model, 0.5)
    v = res["src.v"]
    expected = {
        "Exp": 2 / (1 + np.exp(-v / (0.01 * v0))) - 1,
        "Sine": np.where(abs(v) >= v0, np.sign(v), np.sin(math.pi / 2 * v / v0)),
        "Linear": np.where(abs(v) >= v0, np.sign(v), v / v0),
        "CoSine": np.where(abs(v) >= v0, np.sign(v),
                           np.sign(v) * (1 - np.cos(math.pi / 2 * v / v0))),
    }[reg]
    close(res["src.f"], -f_nominal * expected, tol=1e-12)
    # The mass passes through the regularised band: v reaches well below v0.
    assert v.min() < v0 / 2


def test_unknown_regularisation_is_an_acausal_error():
    with pytest.raises(AcausalError, match="reg='Tanh'"):
        tr.SignForce(reg="Tanh")


def test_sources_and_sensors_are_exported():
    for name in ("Position", "Speed", "Accelerate", "Force", "Force2", "ConstantForce",
                 "ForceStep", "LinearSpeedDependentForce", "QuadraticSpeedDependentForce",
                 "ConstantSpeed", "SignForce", "PositionSensor", "SpeedSensor", "AccSensor",
                 "RelPositionSensor", "RelSpeedSensor", "RelAccSensor", "ForceSensor",
                 "PowerSensor", "MultiSensor", "Mass", "Spring", "RelativeStates"):
        assert name in tr.__all__ and hasattr(tr, name)


def test_parameter_metadata_follows_msl():
    info = run(driven_mass(tr.SignForce(), m=1.0), 0.01).info
    assert info["src.v0"].unit == "m/s" and info["src.v0"].min > 0
    assert info["src.f_nominal"].unit == "N"
    src = tr.Position()
    assert src.s_ref.unit == "m" and tr.Force().f.unit == "N"


def test_msl_nominal_arguments_of_relative_states():
    """MSL's s_nominal / phi_nominal set the nominal of s_rel / phi_rel (the state's scale in
    the error test); the oscillator's response does not depend on it (rtol 1e-10)."""
    from acausal import ParameterError, build
    from library import rotational as rot

    def oscillator(**damper):
        m = Model("osc")
        m.fixed = tr.Fixed()
        m.damper = tr.Damper(d=0.4, **damper)
        m.spring = tr.Spring(c=4.0)
        m.mass = tr.Mass(m=0.1, s=0.1, v=0.0)
        for c in (m.damper, m.spring):
            connect(m.fixed.flange, c.flange_a)
            connect(c.flange_b, m.mass.flange_a)
        return m
    scaled = build(oscillator(s_nominal=1e-4))
    assert scaled.info["damper.s_rel"].nominal == 1e-4
    assert build(oscillator()).info["damper.s_rel"].nominal is None
    a = simulate(scaled, stop_time=2.0, rtol=1e-10, atol=1e-12)
    b = simulate(oscillator(), stop_time=2.0, rtol=1e-10, atol=1e-12)
    assert np.max(np.abs(a["mass.s"] - b["mass.s"])) < 1e-9
    assert rot.SpringDamper(c=1.0, d=1.0)._quantities["phi_rel"].nominal == 1e-4
    assert rot.SpringDamper(c=1.0, d=1.0, phi_nominal=0.01)._quantities["phi_rel"].nominal == 0.01
    with pytest.raises(ParameterError, match="nominal of Damper.s_rel must be positive"):
        tr.Damper(d=1.0, s_nominal=-1.0)


def test_relative_states_between_two_masses():
    """RelativeStates between two masses makes their relative position and velocity states
    (given their start values there) and adds no force: the two-mass oscillator
    m x'' = -K x follows its matrix exponential (1e-8)."""
    from scipy.linalg import expm

    m = Model("two_masses")
    m.fixed = tr.Fixed()
    m.spring1 = tr.Spring(c=40.0)
    m.mass1 = tr.Mass(m=1.0, s=0.0, v=0.0)
    m.spring2 = tr.Spring(c=10.0)
    m.mass2 = tr.Mass(m=0.5)
    m.rel = tr.RelativeStates(s_rel=0.05, v_rel=0.0)
    connect(m.fixed.flange, m.spring1.flange_a)
    connect(m.spring1.flange_b, m.mass1.flange_a)
    connect(m.mass1.flange_b, m.spring2.flange_a)
    connect(m.spring2.flange_b, m.mass2.flange_a)
    connect(m.mass1.flange_b, m.rel.flange_a)
    connect(m.rel.flange_b, m.mass2.flange_a)
    assert {"rel.s_rel", "rel.v_rel"} <= set(build(m).state_names)
    res = run(m, 2.0)
    k = np.array([[50.0, -10.0], [-10.0, 10.0]])
    a = np.block([[np.zeros((2, 2)), np.eye(2)], [-k / np.array([[1.0], [0.5]]), np.zeros((2, 2))]])
    x0 = np.array([0.0, 0.05, 0.0, 0.0])
    expected = np.array([expm(a * t) @ x0 for t in res.time])
    close(res["mass1.s"], expected[:, 0], 1e-8)
    close(res["mass2.s"], expected[:, 1], 1e-8)
    close(res["rel.s_rel"], expected[:, 1] - expected[:, 0], 1e-8)
    rates = expected @ a.T
    close(res["rel.a_rel"], rates[:, 3] - rates[:, 2], 1e-6)
    assert np.all(res["rel.f"] == 0.0)


def _initialized_oscillator(starts, **use):
    """A mass on a spring (c = 4 N/m, m = 1 kg) whose free start values an InitializeFlange
    sets from constant signals ``starts`` (name -> value)."""
    m = Model("initialized")
    m.fixed = tr.Fixed()
    m.spring = tr.Spring(c=4.0)
    m.mass = tr.Mass(m=1.0)
    m.init = tr.InitializeFlange(**use)
    connect(m.fixed.flange, m.spring.flange_a)
    connect(m.spring.flange_b, m.mass.flange_a)
    connect(m.init.flange, m.mass.flange_b)
    for name, value in starts.items():
        setattr(m, f"{name}_signal", signals.Constant(k=value))
        connect(getattr(m, f"{name}_signal").y, getattr(m.init, name))
    return m


def test_initialize_flange_sets_position_and_speed_from_signals():
    """s(0) = 0.2, v(0) = -1 from the inputs: s = 0.2 cos 2t - 0.5 sin 2t (1e-8); the
    element adds no force."""
    res = run(_initialized_oscillator({"s_start": 0.2, "v_start": -1.0}, use_a_start=False),
              1.0)
    close(res["mass.s"], 0.2 * np.cos(2 * res.time) - 0.5 * np.sin(2 * res.time), 5e-8)
    close(res["init.v_flange"], res["mass.v"], 1e-12)
    assert np.all(res["init.flange.f"] == 0.0)


def test_initialize_flange_with_an_acceleration_the_model_fixes_is_a_conflict():
    """With MSL's default use_a_start, a mass on a spring gets three initial conditions for
    two states: a consistent acceleration (-0.8 = -c s0 / m) passes, another is refused
    naming the initial equation."""
    from acausal import InitializationError

    starts = {"s_start": 0.2, "v_start": -1.0}
    res = run(_initialized_oscillator({**starts, "a_start": -0.8}), 0.5)
    close(res["mass.a"][:1], [-0.8], 1e-10)
    with pytest.raises(InitializationError, match=r"conflicting initial conditions: init, "
                                                  r"initial equation 3: 0 = \(der\(v_flange\)"
                                                  r"-a_start\) does not hold \(residual -1\.1\)"):
        run(_initialized_oscillator({**starts, "a_start": 0.3}), 0.5)


def test_eddy_current_brake_and_inverse_force_on_a_mass():
    """The translational pair: an eddy current brake decelerates a mass (m (ln v + v^2/(2
    v_n^2)) + 2 f_n t / v_n constant, 1e-7); a force reciprocal to speed delivers constant
    power (m v v' = f_n v_n: v^2 = v(0)^2 + 2 f_n v_n t / m)."""
    brake = run(driven_mass(tr.EddyCurrentForce(f_nominal=2.0, v_nominal=1.0), m=0.5,
                            starts=dict(s=0.0, v=3.0)), 1.0)
    v = brake["mass.v"]
    invariant = 0.5 * (np.log(v) + v**2 / 2) + 2 * 2.0 * brake.time
    close(invariant, invariant[0], 1e-7)
    close(brake["src.lossPower"], brake["src.f"] * brake["src.v"], 1e-12)
    power = run(driven_mass(tr.InverseSpeedDependentForce(f_nominal=2.0, v_nominal=1.0),
                            m=0.5, starts=dict(s=0.0, v=1.0)), 1.0)
    close(power["mass.v"], np.sqrt(1.0 + 2 * 2.0 * power.time / 0.5), 1e-7)
