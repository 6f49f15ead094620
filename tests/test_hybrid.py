"""Hybrid library elements against closed-form solutions: contact, stops, Coulomb friction.

Each model has one event sequence that can be worked out by hand: impact and lift-off
times of a mass bouncing on an ElastoGap, the impact of a mass with Coulomb friction on a
hard stop (reinit), the breakaway of a block under a ramp force (stick, then slip), and
the stopping time of an inertia braked by a constant normal force. Friction elements that
lock the same motion make a singular system, which must be reported by name.
"""

import math

import numpy as np
import pytest

from acausal import AcausalError, Model, connect, simulate
from library import rotational as rot
from library import signals
from library import translational as tr


def _first(res, name, predicate):
    """First output time at which predicate(res[name]) holds."""
    k = np.flatnonzero(predicate(res[name]))
    assert k.size, f"{name} never satisfies the condition"
    return res.time[k[0]]


def _at(res, name, t):
    """Value of ``name`` at the last output point at time <= t."""
    return res[name][np.searchsorted(res.time, t, side="right") - 1]


def test_mass_bounces_on_elasto_gap_with_half_period_contact():
    # A 2 kg mass at 0.3 m/s crosses a 0.1 m gap to an undamped ElastoGap (c = 800 N/m):
    # contact starts at t1 = 0.1/0.3 and lasts half a period pi*sqrt(m/c); it leaves with
    # the velocity reversed.
    m = Model("Bounce")
    m.fixed = tr.Fixed()
    m.gap = tr.ElastoGap(c=800, d=0, s_rel0=0.1)
    m.mass = tr.Mass(m=2, s=0.2, v=-0.3)
    connect(m.fixed.flange, m.gap.flange_a)
    connect(m.gap.flange_b, m.mass.flange_a)
    res = simulate(m, stop_time=1.0, interval=1e-3, rtol=1e-10, atol=1e-12)
    t1 = 0.1 / 0.3
    t2 = t1 + math.pi * math.sqrt(2 / 800)
    assert res.events == pytest.approx([t1, t2], abs=1e-8)
    assert _at(res, "gap.contact", 0.5 * (t1 + t2)) == 1
    assert _at(res, "gap.contact", 0.99) == 0
    assert _at(res, "mass.v", 0.99) == pytest.approx(0.3, rel=1e-7)
    # Deepest penetration v*sqrt(m/c) at mid-contact.
    assert res["gap.s_rel"].min() == pytest.approx(0.1 - 0.3 * math.sqrt(2 / 800), rel=1e-6)


def test_coulomb_mass_hits_its_stop_and_stays():
    # v0 = -3 m/s against Coulomb friction 2 N on 1 kg: s = -3t + t^2 reaches the left stop
    # s = -1 at t = (3 - sqrt(5))/2 with v = -sqrt(5); the stop resets v to 0 and the mass
    # stays there, stuck (no other force).
    m = Model("Stop")
    m.mass = tr.MassWithStopAndFriction(m=1, L=0, smin=-1, smax=1, F_prop=0, F_Coulomb=2,
                                        F_Stribeck=0, s=0.0, v=-3.0)
    res = simulate(m, stop_time=1.0, interval=1e-3, rtol=1e-10, atol=1e-12)
    t_hit = (3 - math.sqrt(5)) / 2
    assert res.events[0] == pytest.approx(t_hit, abs=1e-8)
    before = np.flatnonzero(res.time == res.events[0])
    assert res["mass.v"][before[0]] == pytest.approx(-math.sqrt(5), rel=1e-7)
    assert res["mass.v"][before[-1]] == 0.0
    assert res["mass.s"][before[-1]] == -1.0
    assert _at(res, "mass.mode", 0.5 * t_hit) == -1
    assert _at(res, "mass.stopped", 0.99) == -1
    assert _at(res, "mass.mode", 0.99) == 0
    assert res["mass.s"][-1] == -1.0 and res["mass.v"][-1] == 0.0


def test_block_under_ramp_force_sticks_then_slips():
    # A ramp force k*t on a 2 kg block with Coulomb friction 3 N and breakaway peak 1.5:
    # stuck (v = 0, friction = applied force) until k*t = 4.5 N, then sliding against 3 N:
    # v = (k/2*(t^2 - tb^2) - 3*(t - tb))/m.
    k, mass, fc, peak = 2.0, 2.0, 3.0, 1.5
    m = Model("Breakaway")
    m.ramp = signals.Ramp(height=k * 10, duration=10)
    m.force = tr.Force()
    m.block = tr.Mass(m=mass, s=0.0, v=0.0)
    m.friction = tr.SupportFriction(f_pos=[[0, fc]], peak=peak)
    connect(m.ramp.y, m.force.f)
    connect(m.force.flange, m.block.flange_a)
    connect(m.block.flange_b, m.friction.flange_a)
    res = simulate(m, stop_time=4.0, interval=1e-3, rtol=1e-10, atol=1e-12)
    tb = peak * fc / k
    assert _first(res, "friction.mode", lambda v: v == 1) == pytest.approx(tb, abs=1e-8)
    stuck = res.time < tb - 1e-6
    assert np.all(res["friction.mode"][stuck & (res.time > 0)] == 0)
    assert np.all(np.abs(res["block.v"][stuck]) < 1e-12)
    # While stuck the friction force balances the applied force.
    assert res["friction.f"][stuck] == pytest.approx(k * res.time[stuck], abs=1e-9)
    t = 4.0
    v = (k / 2 * (t ** 2 - tb ** 2) - fc * (t - tb)) / mass
    assert res["block.v"][-1] == pytest.approx(v, rel=1e-7)
    assert res["friction.f"][-1] == pytest.approx(fc, rel=1e-9)


def test_brake_stops_inertia_at_the_closed_form_time():
    # A constant normal force brakes J = 2 kg.m2 from 10 rad/s: the friction torque
    # mu*cgeo*fn = 0.4*0.05*100 = 2 N.m stops it at t = w0*J/(mu*fn*cgeo) = 10 s; then it
    # stays stuck.
    m = Model("Stopping")
    m.inertia = rot.Inertia(J=2, phi=0.0, w=10.0)
    m.brake = rot.Brake(mu_pos=[[0, 0.4]], cgeo=0.05, fn_max=100)
    m.engage = signals.Constant(k=1)
    connect(m.inertia.flange_b, m.brake.flange_a)
    connect(m.engage.y, m.brake.f_normalized)
    res = simulate(m, stop_time=12.0, interval=1e-2, rtol=1e-10, atol=1e-12)
    t_stop = 10.0 * 2 / (0.4 * 100 * 0.05)
    assert _first(res, "brake.mode", lambda v: v == 0) == pytest.approx(t_stop, abs=1e-7)
    assert _at(res, "brake.mode", 5.0) == 1
    assert _at(res, "inertia.w", 5.0) == pytest.approx(5.0, rel=1e-9)
    assert _at(res, "brake.locked", 11.0) == 1
    assert abs(res["inertia.w"][-1]) < 1e-9
    assert res["inertia.phi"][-1] == pytest.approx(0.5 * 10.0 * t_stop, rel=1e-7)


def test_brakes_that_lock_the_same_mass_are_named():
    # Two brakes on one mass: while sliding each takes its share, but once the mass stops
    # both hold it and their forces are undetermined (a singular system in that mode).
    m = Model("TwoBrakes")
    m.mass = tr.Mass(m=1, s=0.0, v=1.0)
    m.brake1 = tr.Brake(fn_max=1)
    m.brake2 = tr.Brake(fn_max=1)
    m.one = signals.Constant(k=1)
    connect(m.mass.flange_a, m.brake1.flange_a)
    connect(m.mass.flange_b, m.brake2.flange_a)
    connect(m.one.y, m.brake1.f_normalized)
    connect(m.one.y, m.brake2.f_normalized)
    with pytest.raises(AcausalError, match=r"t=1\b.*brake1, brake2.*singular") as info:
        simulate(m, stop_time=2.0, interval=1e-3)
    assert "brake1.sa" in str(info.value) and "brake2.sa" in str(info.value)


@pytest.mark.parametrize("element", [rot.ElastoBacklash, rot.ElastoBacklash2])
def test_undamped_backlash_contact_and_free_flight_times(element):
    # An inertia released at phi0 beyond the half backlash bMax swings on the spring for a
    # quarter period pi/(2w), w = sqrt(c/J), leaves contact at speed w*(phi0 - bMax),
    # crosses the gap 2*bMax freely and touches the other side.
    J, c, b, phi0 = 2.0, 800.0, 0.2, 0.15
    m = Model("Backlash")
    m.fixed = rot.Fixed()
    m.backlash = element(c=c, d=0, b=b)
    m.inertia = rot.Inertia(J=J, phi=phi0, w=0.0)
    connect(m.fixed.flange, m.backlash.flange_a)
    connect(m.backlash.flange_b, m.inertia.flange_a)
    res = simulate(m, stop_time=0.4, interval=1e-3, rtol=1e-10, atol=1e-12)
    w = math.sqrt(c / J)
    t1 = math.pi / (2 * w)
    t2 = t1 + b / (w * (phi0 - b / 2))
    assert res.events[:2] == pytest.approx([t1, t2], abs=1e-7)
    assert _at(res, "inertia.w", 0.5 * (t1 + t2)) == pytest.approx(-w * (phi0 - b / 2),
                                                                  rel=1e-7)
    assert _at(res, "backlash.tau", 0.5 * (t1 + t2)) == 0


def test_time_event_on_the_output_grid_of_a_hybrid_model_is_an_event():
    """A step at t = 0.3, an output point inside an integration window: the window ends
    there, the event is reported (two points at t = 0.3), and the motion it starts follows
    the closed form until the contact (a state event) at t = 1.3."""
    from library import signals
    m = Model("pushed")
    m.wall = tr.Fixed()
    m.gap = tr.ElastoGap(c=1e4, d=10.0, s_rel0=0.5)
    m.mass = tr.Mass(m=1.0, s=1.0, v=0.0)
    m.push = tr.Force()
    m.step = signals.Step(height=-1.0, start_time=0.3)
    connect(m.wall.flange, m.gap.flange_a)
    connect(m.gap.flange_b, m.mass.flange_a)
    connect(m.push.flange, m.mass.flange_b)
    connect(m.step.y, m.push.f)
    res = simulate(m, stop_time=1.5, interval=0.01, rtol=1e-10, atol=1e-12)
    assert 0.3 in res.events
    at = np.flatnonzero(res.time == 0.3)
    assert len(at) == 2 and res["push.f"][at[0] - 1] == 0.0 and res["push.f"][at[1]] == -1.0
    free = (res.time > 0.3) & (res.time < 1.3)
    exact = 1.0 - 0.5 * (res.time[free] - 0.3) ** 2
    assert np.max(np.abs(res["mass.s"][free] - exact)) < 1e-8
    assert np.min(np.abs(np.asarray(res.events) - 1.3)) < 1e-8
