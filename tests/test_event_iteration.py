"""Modelica's event iteration for friction: the mixed system of held relations and discrete
values is solved at every event (acausal.events), so elements lock, break away and
release where MSL's mode machine does, and never loop at one instant.

Each simulation runs in a child process with a time limit (tests/bounded.py): before the
mixed system was solved, these cases flipped between modes forever at one instant.
"""

import numpy as np
import pytest

from acausal import Model, StateSelect, build, connect, simulate, start
from acausal.errors import InitializationError, SimulationError, StructureError
from acausal.events import (CHATTER_EVENTS, ChatterGuard, InconsistentModes,
                            consistent_conditions)
from library import rotational as rot
from library import signals
from library import translational as tr

from bounded import run_bounded
from hybrid_cases import bearings, brake_release, clutch, lossy_gear

LIMIT = 60.0   # seconds per run in its child process


def _energy_closes(res, kinetic, losses, work=(), rel=1e-6):
    """Initial kinetic energy + work of the sources = final kinetic energy + dissipated
    energy (trapezoid rule: every power here is piecewise linear or smooth on the grid, and
    events carry their left and right limits at one time)."""
    t = res.time
    e = [sum(0.5 * j * res[name] ** 2 for name, j in kinetic)]
    dissipated = sum(np.trapezoid(res[n], t) for n in losses)
    supplied = sum(np.trapezoid(res[n], t) for n in work)
    balance = e[0][0] + supplied - e[0][-1] - dissipated
    scale = max(abs(e[0][0]), abs(e[0][-1]), abs(dissipated), abs(supplied))
    assert abs(balance) <= rel * scale, (balance, scale)
    for n in losses:
        assert np.min(res[n]) >= -1e-9 * scale, n


def _run_clutch(J2, w2):
    res = simulate(clutch(J2, w2), stop_time=0.5, interval=1e-4, rtol=1e-8, atol=1e-10)
    return {n: res[n] for n in ("clutch.w_rel", "clutch.locked", "clutch.mode",
                                "clutch.lossPower", "inertia1.w", "inertia2.w")}, res.time, \
        res.events


@pytest.mark.parametrize("J2", [10.0, 1.5, 1.0, 0.1, 0.01, 1e-4])
@pytest.mark.parametrize("w2", [-1.0, 1.0])
def test_engaged_clutch_locks_once(J2, w2):
    values, t, events = run_bounded(_run_clutch, J2, w2, timeout=LIMIT)
    # Sliding decelerates w_rel at tau0_max (1/J1 + 1/J2) with tau0_max = mu*cgeo*fn = 5 N.m;
    # at w_rel = 0 the clutch locks for good (no torque acts on the pair).
    t_lock = 1.0 / (5.0 * (1.0 + 1.0 / J2))
    assert len(events) == 1 and events[0] == pytest.approx(t_lock, rel=1e-9)
    assert abs(values["clutch.w_rel"][-1]) <= 1e-6
    assert values["clutch.locked"][-1] == 1 and values["clutch.mode"][-1] == 0
    # Momentum is shared: w = J2*w2/(J1 + J2) after the lock.
    assert values["inertia1.w"][-1] == pytest.approx(J2 * w2 / (1 + J2), rel=1e-8)
    # The lock is located to 1e-14 s (1e-10 of the interval): w_rel may end up to
    # a_rel*1e-14 past 0, at 5 N.m of torque.
    assert np.min(values["clutch.lossPower"]) >= -5.0 * 5.0 * (1 + 1 / J2) * 2e-14


def test_clutch_lock_closes_the_energy_balance():
    res = simulate(clutch(0.1, -1.0), stop_time=0.1, interval=1e-5, rtol=1e-10,
                   atol=1e-12)
    _energy_closes(res, [("inertia1.w", 1.0), ("inertia2.w", 0.1)], ["clutch.lossPower"])


def _stop_mass():
    m = Model("stop_mass")
    m.b = tr.MassWithStopAndFriction(m=0.35, s=-0.46, v=-0.14, smin=-0.71, smax=-0.15,
                                     F_prop=0.85, F_Coulomb=1.5, F_Stribeck=1.8, fexp=2.66)
    res = simulate(m, stop_time=1.0, interval=1e-5, rtol=1e-10, atol=1e-12)
    return res.time, {n: res[n] for n in ("b.v", "b.lossPower", "b.mode")}


def test_block_sliding_to_rest_alone():
    t, r = run_bounded(_stop_mass, timeout=LIMIT)
    # F_Coulomb + F_Stribeck = 3.3 N decelerates it from 0.14 m/s at v = 0 (the Stribeck
    # term is largest there); it stops within 0.14*0.35/1.5 s and stays stuck.
    stopped = np.nonzero(r["b.mode"] == 0)[0]
    assert stopped.size and t[stopped[0]] < 0.14 * 0.35 / 1.5
    assert np.all(r["b.v"][stopped[0]:] == r["b.v"][stopped[0]])
    assert abs(r["b.v"][-1]) <= 1e-9
    ke0 = 0.5 * 0.35 * 0.14 ** 2
    assert np.trapezoid(r["b.lossPower"], t) == pytest.approx(ke0, rel=1e-6)


def _brake_release():
    m = brake_release()
    res = simulate(m, stop_time=1.0, interval=1e-5, rtol=1e-10, atol=1e-12)
    return res.time, res.events, {n: res[n] for n in ("inertia.w", "brake.lossPower",
                                                      "brake.mode")}


def test_brake_stops_an_inertia_and_releases_it():
    t, events, r = run_bounded(_brake_release, timeout=LIMIT)
    torque = 0.756 * 1.259 * 28.89
    t_stop = 1.67 * 0.1907 / torque
    assert t_stop < 0.163
    assert events[0] == pytest.approx(t_stop, rel=1e-9)
    assert abs(r["inertia.w"][-1]) <= 1e-9
    assert np.trapezoid(r["brake.lossPower"], t) == pytest.approx(
        0.5 * 0.1907 * 1.67 ** 2, rel=1e-6)


def _bearings():
    m = bearings()
    # Trapezoid rule on 1e-4 s: its error on the spring's power (frequency ~19 rad/s)
    # stays below 1e-7 of the energies.
    res = simulate(m, stop_time=2.0, interval=1e-4, rtol=1e-10, atol=1e-12)
    names = ("i1.w", "i2.w", "spring.phi_rel", "f1.lossPower", "f2.lossPower", "f1.mode",
             "f2.mode")
    return res.time, {n: res[n] for n in names}


def test_two_bearing_frictions_on_a_preloaded_spring():
    t, r = run_bounded(_bearings, timeout=LIMIT)
    spring = 0.5 * 75.56 * (r["spring.phi_rel"] + 0.00518) ** 2
    kinetic = 0.5 * 1.604 * r["i1.w"] ** 2 + 0.5 * 0.1994 * r["i2.w"] ** 2
    stored = spring + kinetic
    dissipated = np.trapezoid(r["f1.lossPower"] + r["f2.lossPower"], t)
    supplied = np.trapezoid(-1.539 * r["i1.w"], t)   # the constant torque's power
    balance = stored[0] + supplied - stored[-1] - dissipated
    assert abs(balance) <= 1e-6 * max(stored[0], dissipated, abs(supplied))
    assert min(r["f1.lossPower"].min(), r["f2.lossPower"].min()) >= -1e-12
    # Both end stuck, at rest, in a static equilibrium each bearing can hold: the drive
    # plus the spring's torque within 1.336 N.m on i1, the spring's within 1.881 on i2.
    assert r["f1.mode"][-1] == 0 and r["f2.mode"][-1] == 0
    assert max(abs(r["i1.w"][-1]), abs(r["i2.w"][-1])) <= 1e-12
    spring_torque = 75.56 * (r["spring.phi_rel"][-1] + 0.00518)
    assert abs(-1.539 + spring_torque) <= 1.336 and abs(spring_torque) <= 1.881


def test_speed_dependent_lossy_gear_table():
    m = lossy_gear()
    res = simulate(m, stop_time=3.0, interval=1e-3, rtol=1e-10, atol=1e-12)
    w = res["gear.w_a"]
    rolling = res["gear.mode"] == 1
    assert rolling[0] and np.all(w[rolling] >= -1e-12)   # the stop located to 1e-13 s
    # The table columns interpolated in |w_a| [rad/s]; the bearing torque in N.m.
    np.testing.assert_allclose(res["gear.eta_mf1"][rolling], 0.8 - 0.1 * w[rolling],
                               rtol=1e-12)
    np.testing.assert_allclose(res["gear.tau_bf1"][rolling], 1 + w[rolling], rtol=1e-12)
    # Losses exceed the drive: the gear sticks at w = 0 (at 1.73 s) and holds there.
    assert res.events and res.events[-1] < 2.0
    assert res["gear.mode"][-1] == 0 and abs(w[-1]) <= 1e-9
    assert np.min(res["gear.lossPower"]) >= -1e-12


def test_fixed_zero_start_is_exact():
    # Equal speeds: w_rel = 0.3 - 0.3 starts at 0 exactly, locked.
    res = simulate(clutch(J2=2.0, w2=0.3), stop_time=0.1, parameters={"inertia1.w": 0.3})
    assert res["clutch.w_rel"][0] == 0.0 and res["clutch.locked"][0] == 1
    assert np.all(res["clutch.w_rel"] == 0.0)


def test_fixed_starts_survive_newton_rounding(monkeypatch):
    """Newton meets a fixed start only to rounding (LossyGearDemo2's w = 0 came out as
    3e-16, enough to start the gear sliding): the initial state takes every fixed start
    of a state exactly, whatever Newton leaves."""
    from acausal import reduced
    from acausal.reduced import reduced_model

    rm = reduced_model(clutch(J2=2.0, w2=0.0))
    solve = reduced.newton

    def rounded(*args):
        sol, r = solve(*args)
        return sol + 3e-16, r
    monkeypatch.setattr(reduced, "newton", rounded)
    x0, _ = rm.initial_state(rm.parameter_values, rm.start_values, None, 0.0,
                             rm.d_start)
    rows, starts = rm.exact_starts()
    # The states that are fixed-start variables themselves (inertia2.phi, inertia2.w;
    # the relative states are solved from inertia1's starts).
    assert sorted(rm.state_names[k] for k in rows) == ["inertia2.phi", "inertia2.w"]
    assert np.array_equal(x0[rows], rm.start_values[starts])
    assert x0[rm.state_names.index("inertia2.w")] == 0.0
    others = np.setdiff1d(np.arange(rm.nx), rows)
    assert np.all(x0[others] != 0.0)   # what Newton left, rounding included


# -- the mixed system alone ----------------------------------------------------------------

def test_fixed_point_of_the_mixed_system():
    # c1 follows c0: one pass to the consistent state.
    def evaluate(c):
        return np.array([1.0, c[0]])
    np.testing.assert_array_equal(consistent_conditions(evaluate, np.zeros(2)), [1, 1])


def test_cycle_is_searched_for_the_consistent_combination():
    # Two start hypotheses that imply each other; only "neither" is consistent (a clutch
    # whose locked torque is within its breakaway torque).
    def evaluate(c):
        forward, backward = c
        if forward:
            return np.array([0.0, 1.0])
        if backward:
            return np.array([1.0, 0.0])
        return np.array([0.0, 0.0])
    np.testing.assert_array_equal(consistent_conditions(evaluate, np.array([1.0, 0.0])),
                                  [0, 0])


def test_search_prefers_fewest_discrete_changes():
    consistent = {(0.0, 1.0), (1.0, 0.0)}

    def evaluate(c):
        return c.copy() if tuple(c) in consistent else 1 - c
    found = consistent_conditions(evaluate, np.array([0.0, 0.0]),
                                  preference=lambda c: c[0])
    np.testing.assert_array_equal(found, [0, 1])


def test_no_consistent_modes_is_a_named_error():
    with pytest.raises(InconsistentModes, match="a.event0, a.event1"):
        consistent_conditions(lambda c: np.array([c[1], 1 - c[0]]), np.zeros(2),
                              names=["a.event0", "a.event1"])


def test_chattering_is_named():
    guard = ChatterGuard("m", window=1e-3)
    for k in range(CHATTER_EVENTS - 1):
        guard.event(1.0 + k * 1e-9, ["gap.contact"])
    with pytest.raises(SimulationError, match=r"chattering.*gap\.contact.*components gap"):
        guard.event(1.0 + CHATTER_EVENTS * 1e-9, ["gap.contact"])
    guard = ChatterGuard("m", window=1e-3)
    for k in range(3 * CHATTER_EVENTS):   # events spread over time are not chattering
        guard.event(k * 1e-2, ["gap.contact"])


def test_always_that_cannot_be_met_is_named():
    always = start(0.0, fixed=True, state_select=StateSelect.always)
    m = Model("rigid_pair")
    m.a = tr.Mass(m=1, s=0.0, v=always)
    m.b = tr.Mass(m=1, v=start(0.0, state_select=StateSelect.always))
    connect(m.a.flange_b, m.b.flange_a)
    with pytest.raises(StructureError, match=r"a\.v|b\.v"):
        build(m)


# -- assertions ----------------------------------------------------------------------------

def test_one_way_clutch_turning_backward_is_an_error():
    # MSL: "initial values have to be chosen such that the relative speed of the one-way
    # clutch >= 0. Otherwise, the configuration is physically not possible".
    m = Model("oneway")
    m.i1 = rot.Inertia(J=1, phi=0.0, w=0.0)
    m.c = rot.OneWayClutch(fn_max=10)
    m.i2 = rot.Inertia(J=1, phi=0.0, w=-1.0)
    m.engage = signals.Constant(k=1)
    connect(m.i1.flange_b, m.c.flange_a)
    connect(m.c.flange_b, m.i2.flange_a)
    connect(m.engage.y, m.c.f_normalized)
    with pytest.raises(InitializationError, match=r"t=0: c: .*one-way clutch"):
        simulate(m, stop_time=1.0)
    # Forward, it slides against the clutch and locks when w_rel reaches 0.
    res = simulate(m, stop_time=1.0, parameters={"i2.w": 1.0}, interval=1e-3)
    assert res["c.locked"][-1] == 1 and abs(res["c.w_rel"][-1]) <= 1e-9


class _Bounded(tr.Mass):
    """A mass that must stay left of s_max."""

    def equations(self):
        self.assert_(self.s < 0.5, "left the guide rail (s >= 0.5 m)")
        return super().equations()


def test_assertion_stops_the_run_where_it_fails():
    m = Model("rail")
    m.mass = _Bounded(m=1.0, s=0.0, v=1.0)
    with pytest.raises(SimulationError, match=r"failed at t=0\.5\d*: mass: left the guide"):
        simulate(m, stop_time=1.0, interval=1e-3)
    simulate(m, stop_time=0.4)
