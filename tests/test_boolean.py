"""Boolean signals (MSL Blocks.Sources/Logical/Math): Boolean connectors refuse Real ones,
the sources switch at exact time events, comparisons at located crossings, and a
BooleanPulse engages a clutch through BooleanToReal (lock and release times, speeds and the
heat of the slip in closed form)."""

import math

import numpy as np
import pytest

from acausal import BooleanInput, ConnectError, Model, connect, simulate
from library import rotational as rot, signals, thermal as th, translational as tr

RTOL, ATOL = 1e-10, 1e-12


def pushed_mass(source, m=2.0, stop_time=3.0, **run):
    """A Boolean source, through BooleanToReal(real_true=1 N), pushing a mass from rest:
    its speed is the time the signal was true divided by m."""
    model = Model("pushed")
    model.source = source
    model.to_real = signals.BooleanToReal(real_true=1.0, real_false=0.0)
    model.force = tr.Force()
    model.mass = tr.Mass(m=m, s=0.0, v=0.0)
    connect(model.source.y, model.to_real.u)
    connect(model.to_real.y, model.force.f)
    connect(model.force.flange, model.mass.flange_a)
    return simulate(model, stop_time=stop_time, interval=0.01, rtol=RTOL, atol=ATOL, **run)


def true_time(intervals, t):
    """How long, up to each time t, the signal was true on the given [a, b) intervals."""
    return sum(np.clip(t - a, 0.0, b - a) for a, b in intervals)


def test_a_boolean_output_is_not_connectable_to_a_real_input():
    m = Model("mixed")
    m.step = signals.BooleanStep(start_time=1.0)
    m.force = tr.Force()
    with pytest.raises(ConnectError, match=r"step\.y \(.*BooleanOutput.*\) to force\.f \("
                                           r".*RealInput"):
        connect(m.step.y, m.force.f)
    m.sine = signals.Sine()
    m.gate = signals.Not()
    with pytest.raises(ConnectError, match=r"sine\.y .*RealOutput.* to gate\.u .*BooleanInput"):
        connect(m.sine.y, m.gate.u)
    assert isinstance(m.gate.u, BooleanInput)


@pytest.mark.parametrize("start_value", [False, True])
def test_boolean_step_switches_at_an_exact_time_event(start_value):
    res = pushed_mass(signals.BooleanStep(start_time=0.7, start_value=start_value))
    t = res.time
    assert 0.7 in res.events
    on = [(0.7, np.inf)] if not start_value else [(0.0, 0.7)]
    np.testing.assert_allclose(res["mass.v"], true_time(on, t) / 2.0, rtol=0, atol=1e-9)
    after = t > 0.7
    assert np.all(res["source.y"][after] == (0.0 if start_value else 1.0))
    # At the event the result holds both limits: the value before, then after.
    at = np.flatnonzero(t == 0.7)
    assert list(res["source.y"][at]) == ([1.0, 0.0] if start_value else [0.0, 1.0])


def test_boolean_pulse_is_true_the_first_width_percent_of_each_period():
    res = pushed_mass(signals.BooleanPulse(width=30.0, period=0.8, start_time=0.2))
    on = [(0.2 + k * 0.8, 0.2 + k * 0.8 + 0.24) for k in range(4)]
    assert {round(e, 12) for e in res.events} >= {round(x, 12) for a, b in on[:3]
                                                  for x in (a, b)}
    np.testing.assert_allclose(res["mass.v"], true_time(on, res.time) / 2.0, rtol=0,
                               atol=1e-9)


@pytest.mark.parametrize("extrapolation, start_value, on", [
    ("HoldLastPoint", False, [(0.5, 1.0), (2.0, np.inf)]),
    ("HoldLastPoint", True, [(0.0, 0.5), (1.0, 2.0)]),
    # Period 1.5: true on [0.5, 1.0) + k*1.5, false on [1.0, 2.0) + k*1.5; before 0.5 the
    # pattern extends back ([-0.5, 0.0) is false, [0.0, 0.5) its end: false).
    ("Periodic", False, [(0.5, 1.0), (2.0, 2.5)]),
])
def test_boolean_table_toggles_at_its_instants(extrapolation, start_value, on):
    table = signals.BooleanTable(table=(0.5, 1.0, 2.0), start_value=start_value,
                                 extrapolation=extrapolation)
    res = pushed_mass(table)
    np.testing.assert_allclose(res["mass.v"], true_time(on, res.time) / 2.0, rtol=0,
                               atol=1e-9)


def test_boolean_table_shift_and_start_time():
    table = signals.BooleanTable(table=(0.0, 1.0), start_value=True, start_time=0.4,
                                 shift_time=0.5)
    res = pushed_mass(table)   # false before 0.4, true until 0.5 (shifted 0), false, true
    np.testing.assert_allclose(res["mass.v"], true_time([(0.4, 0.5), (1.5, np.inf)],
                                                        res.time) / 2.0, rtol=0, atol=1e-9)
    with pytest.raises(ValueError, match="Unsuitable extrapolation"):
        signals.BooleanTable(extrapolation="LastTwoPoints")
    with pytest.raises(ValueError, match="strictly increasing"):
        signals.BooleanTable(table=(0.0, 1.0, 1.0))


def logic_model(block, a, b):
    """Block fed by the BooleanSteps a (true from 0.5) and b (true from 1.0, or false from
    1.5 when given as a negative time), pushing a mass."""
    m = Model("logic")
    m.a = signals.BooleanStep(start_time=a)
    m.b = signals.BooleanStep(start_time=abs(b), start_value=b < 0)
    m.block = block
    m.to_real = signals.BooleanToReal()
    m.force = tr.Force()
    m.mass = tr.Mass(m=1.0, s=0.0, v=0.0)
    if hasattr(block, "u1"):
        connect(m.a.y, block.u1)
        connect(m.b.y, block.u2)
    else:
        connect(m.a.y, block.u)
    connect(block.y, m.to_real.u)
    connect(m.to_real.y, m.force.f)
    connect(m.force.flange, m.mass.flange_a)
    return simulate(m, stop_time=2.0, interval=0.01, rtol=RTOL, atol=ATOL)


@pytest.mark.parametrize("block, on", [
    # a: true on [0.5, inf); b: true on [0, 1.5)
    (signals.And, [(0.5, 1.5)]),
    (signals.Or, [(0.0, np.inf)]),
    (signals.Xor, [(0.0, 0.5), (1.5, np.inf)]),
    (signals.Nand, [(0.0, 0.5), (1.5, np.inf)]),
    (signals.Nor, []),
    (signals.Not, [(0.0, 0.5)]),
])
def test_logical_blocks(block, on):
    res = logic_model(block(), 0.5, -1.5)
    np.testing.assert_allclose(res["mass.v"], true_time(on, res.time), rtol=0, atol=1e-9)


@pytest.mark.parametrize("block, on", [
    # sin(2 pi t) > 0.5 on [1/12, 5/12) of each period
    (signals.GreaterThreshold(threshold=0.5), [(1 / 12, 5 / 12), (13 / 12, 17 / 12)]),
    (signals.LessEqualThreshold(threshold=0.5),
     [(0.0, 1 / 12), (5 / 12, 13 / 12), (17 / 12, 1.5)]),
])
def test_threshold_comparisons_switch_at_the_located_crossing(block, on):
    m = Model("threshold")
    m.sine = signals.Sine(amplitude=1.0, f=1.0)
    m.block = block
    m.to_real = signals.BooleanToReal(real_true=3.0, real_false=-1.0)
    m.force = tr.Force()
    m.mass = tr.Mass(m=1.0, s=0.0, v=0.0)
    connect(m.sine.y, m.block.u)
    connect(m.block.y, m.to_real.u)
    connect(m.to_real.y, m.force.f)
    connect(m.force.flange, m.mass.flange_a)
    res = simulate(m, stop_time=1.5, interval=0.01, rtol=RTOL, atol=ATOL)
    up = true_time(on, res.time)
    # 3 N while true, -1 N while false.
    np.testing.assert_allclose(res["mass.v"], 3.0 * up - (res.time - up), rtol=0, atol=1e-8)


def test_switch_and_comparison_of_two_signals():
    m = Model("switch")
    m.ramp = signals.Ramp(height=2.0, duration=2.0)         # y = t on [0, 2]
    m.level = signals.Constant(k=0.75)
    m.greater = signals.Greater()                           # t > 0.75
    m.high, m.low = signals.Constant(k=2.0), signals.Constant(k=-1.0)
    m.switch = signals.Switch()
    m.force = tr.Force()
    m.mass = tr.Mass(m=1.0, s=0.0, v=0.0)
    connect(m.ramp.y, m.greater.u1)
    connect(m.level.y, m.greater.u2)
    connect(m.high.y, m.switch.u1)
    connect(m.greater.y, m.switch.u2)
    connect(m.low.y, m.switch.u3)
    connect(m.switch.y, m.force.f)
    connect(m.force.flange, m.mass.flange_a)
    res = simulate(m, stop_time=1.5, interval=0.01, rtol=RTOL, atol=ATOL)
    t = res.time
    np.testing.assert_allclose(res["mass.v"], np.where(t < 0.75, -t, -0.75 + 2 * (t - 0.75)),
                               rtol=0, atol=1e-8)


# -- a BooleanPulse engaging a clutch ------------------------------------------------------
J1, J2, W0, TAU_LOAD = 1.0, 2.0, 10.0, 1.0
FN_MAX, CGEO, MU = 100.0, 0.1, 0.5
T_ON, T_OFF, STOP = 0.5, 2.1, 2.4       # BooleanPulse(width=80, period=2, start_time=0.5)
C_HEAT, T_START = 10.0, 300.0


def clutch_model():
    m = Model("pulsed_clutch")
    m.pulse = signals.BooleanPulse(width=80.0, period=2.0, start_time=T_ON)
    m.to_real = signals.BooleanToReal()
    m.driver = rot.Inertia(J=J1, phi=0.0, w=W0)
    m.clutch = rot.Clutch(mu_pos=((0.0, MU),), fn_max=FN_MAX, cgeo=CGEO, use_heat_port=True)
    m.load = rot.Inertia(J=J2, phi=0.0, w=0.0)
    m.torque = rot.ConstantTorque(tau_constant=TAU_LOAD)
    m.heat = th.HeatCapacitor(C=C_HEAT, T=T_START)
    connect(m.pulse.y, m.to_real.u)
    connect(m.to_real.y, m.clutch.f_normalized)
    connect(m.driver.flange_b, m.clutch.flange_a)
    connect(m.clutch.flange_b, m.load.flange_a)
    connect(m.torque.flange, m.load.flange_b)
    connect(m.clutch.heatPort, m.heat.port)
    return m


def clutch_closed_form(t):
    """Speeds of driver and load: free until T_ON (the load torque accelerates the load),
    sliding with the friction torque MU*CGEO*FN_MAX until the speeds meet, locked until
    T_OFF, free again."""
    tau_f = MU * CGEO * FN_MAX
    w2_on = TAU_LOAD / J2 * T_ON
    slide = (W0 - w2_on) / (tau_f / J1 + (tau_f + TAU_LOAD) / J2)
    t_lock = T_ON + slide
    w_lock = W0 - tau_f / J1 * slide
    w_off = w_lock + TAU_LOAD / (J1 + J2) * (T_OFF - t_lock)
    w1 = np.select([t < T_ON, t < t_lock, t < T_OFF],
                   [W0, W0 - tau_f / J1 * (t - T_ON), w_lock + TAU_LOAD / (J1 + J2) * (t - t_lock)],
                   w_off)
    w2 = np.select([t < T_ON, t < t_lock, t < T_OFF],
                   [TAU_LOAD / J2 * t, w2_on + (tau_f + TAU_LOAD) / J2 * (t - T_ON),
                    w1], w_off + TAU_LOAD / J2 * (t - T_OFF))
    heat = tau_f * (W0 - w2_on) * slide / 2      # friction torque times the mean slip
    return w1, w2, t_lock, heat


def test_boolean_pulse_engages_a_clutch_lock_release_and_heat():
    res = simulate(clutch_model(), stop_time=STOP, interval=1e-3, rtol=RTOL, atol=ATOL)
    t = res.time
    w1, w2, t_lock, heat = clutch_closed_form(t)
    assert t_lock == pytest.approx(1.71875, abs=1e-12)
    assert T_ON in res.events and T_OFF in res.events
    locked = res["clutch.locked"] > 0.5
    lock_at = t[np.argmax(locked)]
    assert lock_at == pytest.approx(t_lock, abs=1e-7)
    assert np.all(locked[(t > t_lock + 1e-6) & (t < T_OFF)])
    assert not np.any(locked[t > T_OFF])                       # released at the falling edge
    assert np.all(res["clutch.free"][t > T_OFF] == 1) and np.all(res["clutch.free"][t < T_ON] == 1)
    near = np.abs(t - t_lock) < 1e-6                           # the located instant itself
    np.testing.assert_allclose(res["driver.w"][~near], w1[~near], rtol=0, atol=1e-7)
    np.testing.assert_allclose(res["load.w"][~near], w2[~near], rtol=0, atol=1e-7)
    # The slip's heat, all of it in the capacitor: 5 N.m * 9.75 rad/s * 1.21875 s / 2.
    assert heat == pytest.approx(29.70703125, abs=1e-12)
    assert res["heat.T"][-1] - T_START == pytest.approx(heat / C_HEAT, rel=1e-7)
    # First law: kinetic energy gained + heat = work of the load torque.
    work = TAU_LOAD * res["load.phi"][-1]
    kinetic = 0.5 * J1 * (res["driver.w"][-1] ** 2 - W0**2) + 0.5 * J2 * res["load.w"][-1] ** 2
    assert kinetic + C_HEAT * (res["heat.T"][-1] - T_START) == pytest.approx(work, abs=1e-6)


@pytest.mark.slow
def test_the_boolean_driven_clutch_exports_an_fmu_that_passes_check_fmu(tmp_path):
    pytest.importorskip("fmpy")
    from acausal.fmi import check_fmu, export_fmu

    model = clutch_model()
    path = export_fmu(model, tmp_path / "pulsed_clutch.fmu")
    check = check_fmu(path, model, stop_time=STOP, interval=0.01, rtol=1e-10,
                      names=["driver.w", "load.w", "heat.T", "clutch.locked"])
    assert check.problems == []
    for interface in ("ModelExchange", "CoSimulation"):
        assert check.runs[interface]["error"] is None, check.runs[interface]
        assert check.worst(interface)[1] < 1e-5, check.worst(interface)


def test_boolean_constant_and_real_to_boolean():
    res = pushed_mass(signals.BooleanConstant(k=True), stop_time=1.0)
    np.testing.assert_allclose(res["mass.v"], res.time / 2.0, rtol=0, atol=1e-12)
    m = Model("to_bool")
    m.ramp = signals.Ramp(height=1.0, duration=1.0)
    m.to_bool = signals.RealToBoolean(threshold=0.25)
    m.to_real = signals.BooleanToReal()
    m.force = tr.Force()
    m.mass = tr.Mass(m=1.0, s=0.0, v=0.0)
    connect(m.ramp.y, m.to_bool.u)
    connect(m.to_bool.y, m.to_real.u)
    connect(m.to_real.y, m.force.f)
    connect(m.force.flange, m.mass.flange_a)
    res = simulate(m, stop_time=1.0, interval=0.01, rtol=RTOL, atol=ATOL)
    np.testing.assert_allclose(res["mass.v"], np.clip(res.time - 0.25, 0, None), rtol=0,
                               atol=1e-8)
    assert math.isclose(res["mass.s"][-1], 0.75**2 / 2, abs_tol=1e-8)


@pytest.mark.parametrize("controller, on", [
    # sin(2 pi t): on above 0.5 (t = 1/12 + k), off below -0.5 (t = 7/12 + k)
    ("hysteresis", [(1 / 12, 7 / 12), (13 / 12, np.inf)]),
    ("hysteresis started on", [(0.0, 7 / 12), (13 / 12, np.inf)]),
    # reference 0, bandwidth 1: on below -0.5, off above 0.5
    ("on_off", [(7 / 12, 13 / 12)]),
])
def test_hysteresis_and_on_off_controller_hold_between_their_thresholds(controller, on):
    m = Model("hysteresis")
    m.sine = signals.Sine(amplitude=1.0, f=1.0)
    if controller.startswith("hysteresis"):
        m.block = signals.Hysteresis(uLow=-0.5, uHigh=0.5, pre_y_start=controller != "hysteresis")
        connect(m.sine.y, m.block.u)
    else:
        m.block = signals.OnOffController(bandwidth=1.0)
        m.reference = signals.Constant(k=0.0)
        connect(m.reference.y, m.block.reference)
        connect(m.sine.y, m.block.u)
    m.to_real = signals.BooleanToReal()
    m.force = tr.Force()
    m.mass = tr.Mass(m=1.0, s=0.0, v=0.0)
    connect(m.block.y, m.to_real.u)
    connect(m.to_real.y, m.force.f)
    connect(m.force.flange, m.mass.flange_a)
    res = simulate(m, stop_time=1.5, interval=0.01, rtol=RTOL, atol=ATOL)
    np.testing.assert_allclose(res["mass.v"], true_time(on, res.time), rtol=0, atol=1e-8)
    with pytest.raises(ValueError, match="uHigh = 0 must be above uLow = 1"):
        signals.Hysteresis(uLow=1.0, uHigh=0.0)
