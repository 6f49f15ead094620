"""Causal signal blocks: outputs against their MSL definitions, time events, use as inputs.

Blocks without dynamics are evaluated exactly (errors ~1e-15); the driven-mass test runs
with rtol=1e-9, atol=1e-11 and must match within 1e-6.
"""

import math

import numpy as np
import pytest

from acausal import AcausalError, Model, build, connect, simulate
from library import signals
from library import translational as tr

TOL = 1e-12


def outputs(stop_time=3.0, interval=0.01, **blocks):
    """Simulate a model made of the given blocks; return the result."""
    model = Model("blocks")
    for name, block in blocks.items():
        model.add(name, block)
    return simulate(model, stop_time=stop_time, interval=interval)


def away_from(t, events, gap=1e-9):
    """Mask of the times not within `gap` of an event (where left/right limits differ)."""
    t = np.asarray(t)
    mask = np.ones(t.shape, dtype=bool)
    for e in events:
        mask &= np.abs(t - e) > gap
    return mask


def close(actual, expected, mask=None, tol=TOL):
    actual, expected = np.asarray(actual), np.broadcast_to(expected, np.shape(actual))
    if mask is not None:
        actual, expected = actual[mask], expected[mask]
    np.testing.assert_allclose(actual, expected, rtol=0, atol=tol)


def test_constant_step_ramp():
    res = outputs(const=signals.Constant(k=2.5),
                  step=signals.Step(height=2.0, offset=1.0, start_time=0.5),
                  ramp=signals.Ramp(height=-3.0, duration=1.2, offset=0.5, start_time=0.3))
    t = res.time
    close(res["const.y"], 2.5)
    m = away_from(t, [0.5, 0.3, 1.5])
    close(res["step.y"], np.where(t < 0.5, 1.0, 3.0), m)
    ramp = 0.5 - 3.0 * np.clip((t - 0.3) / 1.2, 0.0, 1.0)
    close(res["ramp.y"], ramp, tol=1e-12)


def test_time_events_of_step_ramp():
    assert tuple(signals.Step(start_time=0.5).time_event_values()) == (0.5,)
    assert tuple(signals.Ramp(duration=1.2, start_time=0.3).time_event_values()) == (0.3, 1.5)


def test_ramp_with_zero_duration_is_a_step():
    res = outputs(ramp=signals.Ramp(height=2.0, duration=0.0, start_time=1.0))
    t = res.time
    close(res["ramp.y"], np.where(t < 1.0, 0.0, 2.0), away_from(t, [1.0]))


@pytest.mark.parametrize("continuous", [False, True])
def test_sine_cosine_expsine(continuous):
    a, f, ph, off, t0 = 1.5, 2.0, 0.4, 0.2, 0.25
    res = outputs(sine=signals.Sine(amplitude=a, f=f, phase=ph, offset=off, start_time=t0,
                                    continuous=continuous),
                  cosine=signals.Cosine(amplitude=a, f=f, phase=ph, offset=off, start_time=t0,
                                        continuous=continuous),
                  exps=signals.ExpSine(amplitude=a, f=f, phase=ph, damping=1.5, offset=off,
                                       start_time=t0))
    t = res.time
    arg = 2 * math.pi * f * (t - t0) + ph
    m = away_from(t, [t0])
    before_s = a * math.sin(ph) if continuous else 0.0
    before_c = a * math.cos(ph) if continuous else 0.0
    close(res["sine.y"], off + np.where(t < t0, before_s, a * np.sin(arg)), m)
    close(res["cosine.y"], off + np.where(t < t0, before_c, a * np.cos(arg)), m)
    close(res["exps.y"],
          off + np.where(t < t0, 0.0, a * np.exp(-(t - t0) * 1.5) * np.sin(arg)), m)


def test_pulse_finite_periods_and_events():
    pulse = signals.Pulse(amplitude=3.0, width=30.0, period=0.4, n_period=3, offset=-1.0,
                          start_time=0.1)
    events = pulse.time_event_values()
    assert np.allclose(events, [0.1, 0.22, 0.5, 0.62, 0.9, 1.02, 1.3])
    res = outputs(stop_time=2.0, interval=0.005, pulse=pulse)
    t = res.time
    k = np.floor((t - 0.1) / 0.4)
    high = (t >= 0.1) & (k < 3) & (t - 0.1 - k * 0.4 < 0.12)
    close(res["pulse.y"], np.where(high, 2.0, -1.0), away_from(t, events))


def test_pulse_infinite_periods_reports_first_1000_edges():
    events = signals.Pulse(period=0.5, width=20.0).time_event_values()
    assert len(events) == 2 * signals.PULSE_EVENT_PERIODS + 1 == 1001
    assert events[:4] == (0.0, 0.1, 0.5, 0.6)
    res = outputs(stop_time=10.0, interval=0.01, pulse=signals.Pulse(period=0.5, width=20.0))
    t = res.time
    high = (t - 0.5 * np.floor(t / 0.5)) < 0.1
    close(res["pulse.y"], np.where(high, 1.0, 0.0), away_from(t, events))


def test_time_table_interpolates_jumps_and_extrapolates():
    table = [(0.0, 0.0), (1.0, 2.0), (1.0, 5.0), (2.0, 4.0)]
    tt = signals.TimeTable(table, offset=1.0, start_time=0.5)
    assert tt.time_event_values() == (0.5, 1.5, 2.5)
    res = outputs(stop_time=3.0, tt=tt)
    t = res.time
    tau = t - 0.5          # shift_time defaults to start_time
    value = np.where(tau < 1.0, 2.0 * tau, 5.0 - (tau - 1.0))
    close(res["tt.y"], np.where(t < 0.5, 1.0, 1.0 + value), away_from(t, [0.5, 1.5]))
    # After the last row MSL extrapolates the last interval: y(3) = 1 + 5 - 1.5.
    close(res["tt.y"][-1], 4.5)


def test_time_table_shift_single_row_and_errors():
    res = outputs(stop_time=1.0, a=signals.TimeTable([(0.0, 1.0), (1.0, 3.0)], shift_time=-0.5),
                  b=signals.TimeTable([(0.0, 7.0)]))
    close(res["a.y"], 1.0 + 2.0 * (res.time + 0.5))
    close(res["b.y"], 7.0)
    with pytest.raises(AcausalError, match="non-decreasing"):
        signals.TimeTable([(1.0, 0.0), (0.0, 1.0)])
    with pytest.raises(AcausalError, match="at least one"):
        signals.TimeTable([])


def test_gain_add_feedback():
    model = Model("math")
    model.sine = signals.Sine(amplitude=2.0, f=1.0)
    model.const = signals.Constant(k=0.5)
    model.gain = signals.Gain(k=-3.0)
    model.adder = signals.Add(k1=2.0, k2=-1.0)
    model.fb = signals.Feedback()
    connect(model.sine.y, model.gain.u)
    connect(model.gain.y, model.adder.u1)
    connect(model.const.y, model.adder.u2)
    connect(model.adder.y, model.fb.u1)
    connect(model.sine.y, model.fb.u2)
    res = simulate(model, stop_time=1.0, interval=0.01)
    s = 2.0 * np.sin(2 * math.pi * res.time)
    close(res["gain.y"], -3.0 * s)
    close(res["adder.y"], 2.0 * (-3.0 * s) - 0.5)
    close(res["fb.y"], 2.0 * (-3.0 * s) - 0.5 - s)


def kicked_mass(offset=0.0, hybrid=False):
    """A 0.5 kg mass pushed by a Step of height 2 at 0.3 s; with ``hybrid``, a contact far
    away makes the model hybrid without acting."""
    model = Model("kick")
    model.step = signals.Step(height=2.0, offset=offset, start_time=0.3)
    model.force = tr.Force()
    model.mass = tr.Mass(m=0.5, s=0.0, v=0.0)
    connect(model.step.y, model.force.f)
    connect(model.force.flange, model.mass.flange_a)
    if hybrid:
        model.fixed = tr.Fixed(s0=10.0)
        model.gap = tr.ElastoGap(c=1e3, d=1.0, s_rel0=0.0)
        connect(model.mass.flange_b, model.gap.flange_a)
        connect(model.gap.flange_b, model.fixed.flange)
    return model


def test_step_signal_drives_force_with_restart_at_the_event():
    model = kicked_mass()
    res = simulate(model, stop_time=1.0, interval=0.01, rtol=1e-9, atol=1e-11)
    assert 0.3 in res.events or np.isclose(res.events, 0.3).any()
    tau = np.maximum(res.time - 0.3, 0.0)
    np.testing.assert_allclose(res["mass.s"], 2.0 * tau**2, rtol=0, atol=1e-6)


@pytest.mark.parametrize("hybrid", [False, True])
def test_time_event_reports_left_and_right_limits(hybrid):
    """At a Step's time event the result has two points of equal time, as Modelica tools
    write them: the left limit (before the step) and the right limit; the states agree."""
    res = simulate(kicked_mass(offset=0.5, hybrid=hybrid), stop_time=1.0, interval=0.01, rtol=1e-9, atol=1e-11)
    assert res.events == [0.3]
    at = np.nonzero(res.time == 0.3)[0]
    assert len(at) == 2 and at[1] == at[0] + 1
    assert res["step.y"][at].tolist() == [0.5, 2.5]
    assert res["mass.a"][at].tolist() == [1.0, 5.0]
    assert res["mass.s"][at[0]] == res["mass.s"][at[1]]
    assert np.all(np.diff(res.time) >= 0)
    assert np.count_nonzero(np.diff(res.time) == 0) == 1


@pytest.mark.parametrize("hybrid", [False, True])
def test_overriding_start_time_moves_the_time_event(hybrid):
    """A Step's start_time is a parameter: a run with another value has its event, both
    limits and the restart there (not at the built value)."""
    rm = build(kicked_mass(hybrid=hybrid))
    assert rm.time_events == [0.3] and rm.event_times(np.array(
        [0.55 if n == "step.start_time" else v
         for n, v in zip(rm.parameter_names, rm.parameter_values)])) == [0.55]
    res = simulate(rm, stop_time=1.0, interval=0.01, rtol=1e-9, atol=1e-11,
                   parameters={"step.start_time": 0.55})
    assert res.events == [0.55]
    at = np.nonzero(res.time == 0.55)[0]
    assert len(at) == 2 and res["step.y"][at].tolist() == [0.0, 2.0]
    tau = np.maximum(res.time - 0.55, 0.0)
    np.testing.assert_allclose(res["mass.s"], 2.0 * tau**2, rtol=0, atol=1e-7)


def test_time_events_must_be_parameter_expressions():
    class Bad(signals.Step):
        def time_events(self):
            return (self.y,)
    model = Model("bad")
    model.step = Bad()
    with pytest.raises(AcausalError, match="step: a time event depends on step.y; time events "
                       "are numbers or expressions of parameters"):
        build(model)


def test_trapezoid_rises_holds_falls_for_n_periods():
    trap = signals.Trapezoid(amplitude=2.0, rising=0.1, width=0.2, falling=0.15, period=0.6,
                             n_period=2, offset=0.5, start_time=0.2)
    events = trap.time_event_values()
    assert np.allclose(events, [0.2, 0.3, 0.5, 0.65, 0.8, 0.9, 1.1, 1.25, 1.4])
    res = outputs(stop_time=2.0, interval=0.005, trap=trap)
    t = res.time
    k = np.floor((t - 0.2) / 0.6)
    tau = t - 0.2 - k * 0.6
    shape = np.interp(tau, [0.0, 0.1, 0.3, 0.45, 0.6], [0.0, 2.0, 2.0, 0.0, 0.0])
    active = (t >= 0.2) & (k < 2)
    close(res["trap.y"], 0.5 + np.where(active, shape, 0.0), tol=1e-12)


def test_trapezoid_with_zero_rise_and_fall_is_a_pulse_train():
    res = outputs(stop_time=2.0, interval=0.01,
                  trap=signals.Trapezoid(amplitude=1.0, width=0.3, period=0.5))
    t = res.time
    events = signals.Trapezoid(width=0.3, period=0.5).time_event_values()
    close(res["trap.y"], np.where(t - 0.5 * np.floor(t / 0.5 + 1e-12) < 0.3, 1.0, 0.0),
          away_from(t, events))


def test_product_division_abs_limiter():
    m = Model("math")
    m.sine = signals.Sine(amplitude=3.0, f=0.5)
    m.ramp = signals.Ramp(height=2.0, duration=2.0, offset=1.0)
    m.product = signals.Product()
    m.division = signals.Division()
    m.abs = signals.Abs()
    m.limiter = signals.Limiter(uMax=2.0)
    m.asym = signals.Limiter(uMax=2.5, uMin=-0.5)
    for block in (m.product, m.division):
        connect(m.sine.y, block.u1)
        connect(m.ramp.y, block.u2)
    for block in (m.abs, m.limiter, m.asym):
        connect(m.sine.y, block.u)
    res = simulate(m, stop_time=2.0, interval=0.01)
    u1, u2 = 3.0 * np.sin(np.pi * res.time), 1.0 + res.time
    close(res["product.y"], u1 * u2)
    close(res["division.y"], u1 / u2)
    close(res["abs.y"], np.abs(u1))
    close(res["limiter.y"], np.clip(u1, -2.0, 2.0))   # uMin defaults to -uMax
    close(res["asym.y"], np.clip(u1, -0.5, 2.5))
    # uMin = -uMax is a binding, as MSL's default: it follows a changed uMax.
    changed = simulate(m, stop_time=2.0, interval=0.01, parameters={"limiter.uMax": 1.0})
    close(changed["limiter.y"], np.clip(u1, -1.0, 1.0))
    with pytest.raises(AcausalError, match="uMin = 3 is above uMax = 1"):
        signals.Limiter(uMax=1.0, uMin=3.0)


@pytest.mark.parametrize("qd_max, coasts", [(0.8, True), (5.0, False)])
def test_kinematic_ptp_moves_by_deltaq_within_its_limits(qd_max, coasts):
    """KinematicPTP's acceleration integrated twice (rot.Accelerate) turns an inertia by
    deltaq = 2 rad from rest to rest; its speed peaks at qd_max if the limit is reached (the
    coasting phase), else at sqrt(deltaq qdd_max); closed-form times (1e-9)."""
    from library import rotational as rot

    deltaq, qdd_max, t0 = 2.0, 1.5, 0.3
    m = Model("ptp")
    m.ptp = signals.KinematicPTP(deltaq=deltaq, qd_max=qd_max, qdd_max=qdd_max, start_time=t0)
    m.drive = rot.Accelerate()
    m.inertia = rot.Inertia(J=1.0)
    connect(m.ptp.y, m.drive.a_ref)
    connect(m.drive.flange, m.inertia.flange_a)
    res = simulate(m, stop_time=5.0, interval=0.01, rtol=1e-11, atol=1e-13)
    if coasts:
        ta, tv = qd_max / qdd_max, deltaq / qd_max
        events, peak = (t0, t0 + ta, t0 + tv, t0 + tv + ta), qd_max
    else:
        t1 = np.sqrt(deltaq / qdd_max)
        events, peak = (t0, t0 + t1, t0 + t1, t0 + 2 * t1), np.sqrt(deltaq * qdd_max)
    assert np.allclose(m.ptp.time_event_values(), sorted(set(events)), rtol=0, atol=1e-12)
    close(res["inertia.phi"][-1], deltaq, tol=1e-9)
    close(res["inertia.w"][-1], 0.0, tol=1e-9)
    assert abs(res["inertia.w"].max() - peak) < 1e-9
    assert np.all(np.abs(res["ptp.y"]) <= qdd_max + 1e-12)
    # Accelerating phase: phi = qdd_max (t - t0)^2 / 2.
    t = res.time
    first = (t > t0) & (t < events[1] - 1e-9)
    close(res["inertia.phi"][first], qdd_max * (t[first] - t0) ** 2 / 2, tol=1e-9)


@pytest.mark.parametrize("qd_max", [0.8, 5.0])
def test_kinematic_ptp2_is_the_profile_and_its_integrals(qd_max):
    """KinematicPTP2's q drives a Position(exact=True) source: the flange's speed and
    acceleration (q differentiated by the index reduction) are its qd and qdd (1e-12),
    qdd is KinematicPTP's output, and q goes from q_begin to q_end."""
    from library import rotational as rot

    m = Model("ptp2")
    m.ptp2 = signals.KinematicPTP2(q_begin=0.5, q_end=-1.5, qd_max=qd_max, qdd_max=1.5,
                                   start_time=0.3)
    m.ptp = signals.KinematicPTP(deltaq=-2.0, qd_max=qd_max, qdd_max=1.5, start_time=0.3)
    m.position = rot.Position(exact=True)
    m.inertia = rot.Inertia(J=1.0)
    connect(m.ptp2.q, m.position.phi_ref)
    connect(m.position.flange, m.inertia.flange_a)
    res = simulate(m, stop_time=5.0, interval=0.01)
    close(res["inertia.w"], res["ptp2.qd"])
    close(res["inertia.a"], res["ptp2.qdd"], away_from(res.time, m.ptp2.time_event_values()))
    close(res["ptp2.qdd"], res["ptp.y"])
    close(res["ptp2.q"][0], 0.5)
    close(res["ptp2.q"][-1], -1.5)
    assert np.max(np.abs(res["ptp2.qd"])) <= qd_max + 1e-12
