"""The drive-train examples of library.examples.msl_drives (MSL 4.0 hybrid examples), tested
by their physics.

Each example runs to its MSL stop time in a child process with a time limit
(tests/bounded.py), so a hang or an event iteration that never settles fails the test
instead of blocking the suite. Two kinds of runs:

- the example as registered, with its MSL experiment (stop time, output interval,
  tolerance 1e-6): it must finish;
- the physics runs: the same model with energy meters added (quadrature states
  ``der(E) = P`` of the sources' and the dissipative elements' powers, so that work and
  dissipation are integrated to the solver's tolerance, events included), at a tight
  tolerance ``TOL``. They check

  * the energy balance: initial stored energy + work of the sources = stored energy +
    dissipated energy, at every output point, to ``ENERGY_REL`` of the largest term;
  * every ``lossPower`` >= ``-LOSS_REL`` times its largest value;
  * locked (stuck) elements at zero relative speed (``|w| <= LOCKED_ABS``);
  * lock, release and mode times against a hand calculation: closed forms where the
    example has them, else an independent piecewise integration (scipy, rtol 1e-12) of
    the example's equations of motion written from first principles, whose mode changes
    are decided by the same Coulomb rules (stick while the constraint torque is within
    the breakaway torque).
"""

import math
import time

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from acausal import Component, Variable, der
from acausal.result import Result
from library.examples import msl_drives

from bounded import run_bounded

LIMIT = 30.0            # s per run (every example finishes in a few seconds)
LIMIT_PRELOAD = 60.0    # s for Translational.PreLoad (100 s of stiff contacts)
TOL = 1e-9              # relative tolerance of the physics runs (atol = TOL*1e-2)
ENERGY_REL = 1e-6       # energy balance, relative to the largest term
LOSS_REL = 1e-9         # lossPower >= -LOSS_REL * (its largest value)
LOCKED_ABS = 1e-9       # |relative speed| of a locked element [rad/s]
T_EVENT = 1e-6          # lock/release times vs the hand calculation [s]
W_ERR = 1e-8            # accuracy of the runs' speeds [rad/s] and torques [N.m]

#: builder -> (MSL name, StopTime, Interval) of the experiment annotation (no Tolerance
#: given: 1e-6).
EXPERIMENTS = {
    "rolling_wheel": ("Rotational.Examples.RollingWheel", 5.0, 1e-3),
    "lossy_gear_demo1": ("Rotational.Examples.LossyGearDemo1", 0.5, 1e-3),
    "lossy_gear_demo2": ("Rotational.Examples.LossyGearDemo2", 0.5, 1e-3),
    "lossy_gear_demo3": ("Rotational.Examples.LossyGearDemo3", 1.0, 1e-3),
    "one_way_clutch": ("Rotational.Examples.OneWayClutch", 2.0, 1e-3),
    "one_way_clutch_disengaged": ("Rotational.Examples.OneWayClutchDisengaged", 2.0, 1e-3),
    "rotational_friction": ("Rotational.Examples.Friction", 3.0, 1e-3),
    "simple_gear_shift": ("Rotational.Examples.SimpleGearShift", 5.0, 1e-2),
    "pre_load": ("Translational.Examples.PreLoad", 100.0, 0.1),
}


class Meter(Component):
    """Energy meter: ``der(E) = P`` for a power ``P`` of other components' variables."""

    E = Variable(0.0, unit="J", fixed=True, description="Integrated power")

    def __init__(self, power, **kwargs):
        super().__init__(**kwargs)
        self._power = power          # a callable giving the power expression

    def equations(self):
        return [der(self.E) == self._power()]


def _simulate(name, tolerance=None, meters=None):
    """Build the example (with meters), run its experiment; a picklable Result."""
    model = getattr(msl_drives, name)()
    for key, power in (meters(model) if meters else {}).items():
        model.add(key, Meter(power))
    start = time.perf_counter()
    res = model.experiment.run(model, tolerance=tolerance)
    elapsed = time.perf_counter() - start
    return Result(res.time, res.names, res.values, parameters=res.parameters,
                  events=res.events, statistics={"elapsed": elapsed,
                                                 "experiment": model.experiment})


def _physics_run(name, meters, limit=LIMIT, tolerance=TOL):
    res = run_bounded(_simulate, name, tolerance, meters, timeout=limit)
    stop = EXPERIMENTS[name][1]
    assert res.time[-1] == pytest.approx(stop, abs=1e-12)
    return res


# --- helpers ---------------------------------------------------------------------------------

def _energy_balance(res, stored, supplied, dissipated, rel=ENERGY_REL):
    """stored energy(0) + supplied work = stored energy + dissipated energy, at every point.

    ``stored`` is an array (kinetic + potential), ``supplied`` and ``dissipated`` meter
    names (their ``.E`` integrate the powers)."""
    work = sum(res[f"{n}.E"] for n in supplied)
    loss = sum(res[f"{n}.E"] for n in dissipated)
    residual = stored[0] + work - stored - loss
    scale = max(np.max(np.abs(stored)), np.max(np.abs(work)), np.max(np.abs(loss)))
    assert np.max(np.abs(residual)) <= rel * scale, (np.max(np.abs(residual)), scale)
    return scale


def _losses_nonnegative(res, names):
    """No element generates power. (At a lock the left limit is evaluated where the
    relative speed has just crossed zero, by the event tolerance, with the sliding torque
    still acting: a loss of -(torque)*(1e-11 rad/s) there.)"""
    for n in names:
        assert np.min(res[n]) >= -LOSS_REL * max(np.max(res[n]), 1.0), (n, np.min(res[n]))


def _settled(res, name):
    """The values of ``name`` with the intermediate rows at events removed: for each time
    the last row (the right limit)."""
    t = res.time
    last = np.r_[t[1:] != t[:-1], True]
    return t[last], res[name][last]


def _changes(res, name):
    """[(time, new value)] of a discrete variable between right limits at events."""
    t, v = _settled(res, name)
    k = np.flatnonzero(v[1:] != v[:-1]) + 1
    return [(t[i], v[i]) for i in k]


def _between_events(res):
    """Rows at output times that are not event instants (an event's rows also hold the
    iterates of its event iteration)."""
    events = np.asarray(res.events, dtype=float)
    if events.size == 0:
        return np.ones(res.time.shape, dtype=bool)
    gap = np.min(np.abs(res.time[:, None] - events[None, :]), axis=1)
    return gap > 1e-12


def _locked_at_rest(res, speed, flag, value=1.0):
    """While ``flag == value`` (locked, or mode 0), ``|speed| <= LOCKED_ABS``."""
    locked = res[flag] == value
    assert np.any(locked)
    assert np.max(np.abs(res[speed][locked])) <= LOCKED_ABS, np.max(np.abs(res[speed][locked]))


def _kinetic(res, inertias):
    return sum(0.5 * j * res[f"{n}.w"] ** 2 for n, j in inertias)


# --- the examples as registered, with their MSL experiments -----------------------------------

@pytest.mark.parametrize("name", [n for n in EXPERIMENTS if n != "pre_load"])
def test_example_runs_its_msl_experiment(name):
    """The example as registered finishes its MSL experiment (pre_load: see its test)."""
    res = run_bounded(_simulate, name, timeout=LIMIT)
    experiment = res.statistics["experiment"]
    _, stop, interval = EXPERIMENTS[name]
    assert (experiment.stop_time, experiment.interval, experiment.tolerance) == (
        stop, interval, 1e-6)
    assert res.time[-1] == stop and np.all(np.diff(res.time) >= 0)
    assert np.all(np.isfinite(res.values))


def test_examples_are_registered():
    from library.examples import msl_compare

    assert set(msl_drives.__all__) == set(EXPERIMENTS)
    registered = {builder: key for key, (module, builder) in msl_compare.EXAMPLES.items()
                  if module == "msl_drives"}
    assert set(registered) == set(EXPERIMENTS)
    for builder, key in registered.items():
        assert EXPERIMENTS[builder][0].replace("Examples.", "") == key


# --- RollingWheel: v = 5 tanh(t - 0.1) --------------------------------------------------------

def _rolling_wheel_meters(m):
    return {"work": lambda: m.torqueStep.tau * m.inertia.w,
            "drag": lambda: m.quadraticSpeedDependentForce.f * m.mass.v}


def test_rolling_wheel_reaches_the_drag_equilibrium_in_closed_form():
    res = _physics_run("rolling_wheel", _rolling_wheel_meters)
    t = res.time
    # (J/R^2 + m) dv/dt = tau/R - 10 (v/5)^2 with J = m = R = 1, tau = 10 from t = 0.1:
    # dv/dt = 5 - v^2/5, so v = 5 tanh(t - 0.1), s = 5 ln cosh(t - 0.1).
    after = np.clip(t - 0.1, 0.0, None)
    assert np.max(np.abs(res["mass.v"] - 5 * np.tanh(after))) <= 1e-7
    assert np.max(np.abs(res["mass.s"] - 5 * np.log(np.cosh(after)))) <= 1e-7
    assert np.max(np.abs(res["inertia.w"] - res["mass.v"])) <= 1e-12
    assert res.events == pytest.approx([0.1], abs=1e-12)
    _energy_balance(res, _kinetic(res, [("inertia", 1.0)]) + 0.5 * res["mass.v"] ** 2,
                    ["work"], ["drag"])
    assert np.min(res["drag.E"]) >= 0


# --- LossyGearDemo1/2: piecewise reference ----------------------------------------------------

def _lossy_gear_reference(bearing, t_end=0.5):
    """LossyGearDemo1 (bearing=False) / Demo2 from first principles.

    Inertia1 (J1 = 1) on flange_a, Inertia2 (J2 = 1.5) on flange_b of a gear with ratio
    i = 2, efficiency eta = 0.5 both ways, T1 = 10 sin(2 pi t) on Inertia1 (less the
    bearing friction 0.5 + 0.5|w| against the motion in Demo2), T2 = -10 + 2.5 t on
    Inertia2. With w = w_a (Inertia2 turns at w/2), rolling forward flange_a drives
    (torque loss (1 - eta) tau_a): 1.75 a = T1' + T2; rolling backward flange_b drives
    (loss (1 - 1/eta) tau_a): 4.75 a = 4 T1' + T2 (which side drives never changes in
    these runs: 0.75 T1' - T2 > 0 throughout). Stuck, the gear starts forward when
    T1 - f0 + T2 > 0 and backward when 4 (T1 + f0) + T2 < 0 (f0 = 0.5 with the bearing,
    else 0).

    Returns ([(time, mode)], w(t)) with mode 1, 0, -1.
    """
    f0, slope = (0.5, 0.5) if bearing else (0.0, 0.0)
    T1 = lambda t: 10 * np.sin(2 * np.pi * t)   # noqa: E731
    T2 = lambda t: -10 + 2.5 * t                # noqa: E731

    def acc(t, w, mode):
        if mode == 1:
            return (T1(t) - (f0 + slope * w) + T2(t)) / 1.75
        return (4 * (T1(t) + f0 - slope * w) + T2(t)) / 4.75

    def start(t):
        if T1(t) - f0 + T2(t) > 0:
            return 1
        return -1 if 4 * (T1(t) + f0) + T2(t) < 0 else 0

    breakaway = {1: lambda t, y: T1(t) - f0 + T2(t),
                 -1: lambda t, y: -(4 * (T1(t) + f0) + T2(t))}
    t, mode, segments, switches = 0.0, start(0.0), [], []
    switches.append((0.0, mode))
    while t < t_end:
        if mode == 0:
            events = list(breakaway.values())
            for e in events:
                e.terminal, e.direction = True, 1
            sol = solve_ivp(lambda tt, y: [0.0], (t, t_end), [0.0], events=events,
                            rtol=1e-12, atol=1e-14, max_step=1e-3, dense_output=True)
            hits = [(te[0], m) for te, m in zip(sol.t_events, breakaway) if te.size]
        else:
            stop = lambda tt, y: y[0]   # noqa: E731
            stop.terminal, stop.direction = True, -mode
            sol = solve_ivp(lambda tt, y, mode=mode: [acc(tt, y[0], mode)], (t, t_end), [0.0],
                            events=stop, rtol=1e-12, atol=1e-14, max_step=1e-3,
                            dense_output=True)
            hits = [(te, None) for te in sol.t_events[0][:1]]
        segments.append((t, sol.t[-1], sol.sol))
        if not hits:
            break
        t, new = min(hits)
        mode = new if new is not None else start(t)
        switches.append((t, mode))

    def w(times):
        out = np.zeros_like(times)
        for a, b, f in segments:
            k = (times >= a) & (times <= b)
            out[k] = f(times[k])[0]
        return out
    return switches, w


def _lossy_gear_meters(m):
    meters = {"work1": lambda: m.torque1.tau * m.Inertia1.w,
              "work2": lambda: m.torque2.tau * m.Inertia2.w,
              "gearLoss": lambda: m.gear.lossPower}
    if hasattr(m, "bearingFriction"):
        meters["bearingLoss"] = lambda: m.bearingFriction.lossPower
    return meters


def _check_lossy_gear(res, bearing):
    switches, w_ref = _lossy_gear_reference(bearing)
    t = res.time
    w = res["gear.w_a"]
    # The motion: w_a (= Inertia1.w, = 2 Inertia2.w) follows the reference throughout.
    assert np.max(np.abs(w - w_ref(t))) <= 1e-6
    assert np.max(np.abs(res["Inertia1.w"] - 2 * res["Inertia2.w"])) <= 1e-12
    # Stuck where the reference sticks, rolling in the reference's direction elsewhere.
    starts = [s for s, _ in switches] + [np.inf]
    for (a, mode), b in zip(switches, starts[1:]):
        inside = (t > a + T_EVENT) & (t < b - T_EVENT)
        if mode == 0:
            assert np.max(np.abs(w[inside])) <= LOCKED_ABS, (a, b)
        else:
            assert np.all(res["gear.mode"][inside] == mode), (a, b, mode)
            if bearing:
                assert np.all(res["bearingFriction.mode"][inside] == mode), (a, b, mode)
    # Every reference switch is an event of the run.
    for a, _ in switches[1:]:
        assert np.min(np.abs(np.asarray(res.events) - a)) <= T_EVENT, a
    losses = ["gear.lossPower"] + (["bearingFriction.lossPower"] if bearing else [])
    _losses_nonnegative(res, losses)
    # Mesh efficiency 0.5 while rolling: the gear loses half the power of the driving side.
    p_a = res["gear.flange_a.tau"] * w
    p_b = res["gear.flange_b.tau"] * res["Inertia2.w"]
    rolling = np.abs(w) > 1e-3
    driving = np.where(p_a > 0, p_a, p_b)[rolling]
    assert np.all(driving > 0)
    assert np.max(np.abs(res["gear.lossPower"][rolling] - 0.5 * driving)) <= 1e-9 * np.max(driving)
    assert np.max(np.abs(p_a + p_b - res["gear.lossPower"])) <= 1e-9 * np.max(np.abs(p_a))
    stored = _kinetic(res, [("Inertia1", 1.0), ("Inertia2", 1.5)])
    _energy_balance(res, stored, ["work1", "work2"],
                    ["gearLoss"] + (["bearingLoss"] if bearing else []))
    return switches


def test_lossy_gear_demo1_rolls_backward_sticks_and_rolls_forward_as_by_hand():
    res = _physics_run("lossy_gear_demo1", _lossy_gear_meters)
    switches = _check_lossy_gear(res, bearing=False)
    # Backward from the start, stuck, forward, stuck, backward (all modes, as MSL says).
    assert [m for _, m in switches] == [-1, 0, 1, 0, -1]
    _locked_at_rest(res, "gear.w_a", "gear.mode", 0.0)


def test_lossy_gear_demo2_with_bearing_friction_moves_as_by_hand():
    res = _physics_run("lossy_gear_demo2", _lossy_gear_meters)
    switches = _check_lossy_gear(res, bearing=True)
    assert [m for _, m in switches] == [-1, 0, 1, 0, -1]


# --- LossyGearDemo3: both inertias stop at 500 rad/s2 -----------------------------------------

def _lossy_gear_demo3_meters(m):
    return {"work1": lambda: m.torque1.tau * m.Inertia1.w,
            "work2": lambda: m.torque2.tau * m.Inertia2.w,
            "gearLoss": lambda: m.gear.lossPower}


def test_lossy_gear_demo3_stops_at_0_02_s_and_stays_stuck():
    res = _physics_run("lossy_gear_demo3", _lossy_gear_demo3_meters)
    t = res.time
    # Rolling forward without drive, tau_bf_a = (0.625 - 2.5)/(0.25 - 4) = 0.5 N.m and
    # either driving side gives a = -500 rad/s2 (tau_eta = 0): w = 10 - 500 t until the
    # stop at t = 0.02 s; then stuck, also under the 1 N.m step at 0.5 s (breakaway
    # window [-2.5, 2.5] N.m at w = 0).
    w_ref = np.clip(10.0 - 500.0 * t, 0.0, None)
    for n in ("Inertia1.w", "Inertia2.w"):
        assert np.max(np.abs(res[n] - w_ref)) <= 1e-7, n
    assert np.min(np.abs(np.asarray(res.events) - 0.02)) <= 1e-9
    assert [v for _, v in _changes(res, "gear.mode")] == [0.0]
    _locked_at_rest(res, "gear.w_a", "gear.mode", 0.0)
    _losses_nonnegative(res, ["gear.lossPower"])
    # All the kinetic energy, 0.5*0.002*10^2 = 0.1 J, is dissipated by the gear.
    assert res["gearLoss.E"][-1] == pytest.approx(0.1, rel=1e-8)
    _energy_balance(res, _kinetic(res, [("Inertia1", 1e-3), ("Inertia2", 1e-3)]),
                    ["work1", "work2"], ["gearLoss"])


# --- OneWayClutch, OneWayClutchDisengaged: piecewise reference --------------------------------

def _one_way_clutch_reference(T_in, T_load, u, edges, t_end, w0=(-0.5, 0.0)):
    """Two unit inertias (in, out) with a freewheel and a clutch in parallel between them.

    Free or sliding (w_rel = w_out - w_in > 0): the clutch torque 1.5*u (mu 0.5, cgeo 1,
    fn_max 3, u the engagement) drags them together: a_in = T_in + 1.5 u, a_out =
    T_load - 1.5 u; it locks when w_rel reaches 0. Locked: a = (T_in + T_load)/2, the
    transmitted torque (T_load - T_in)/2 (= sa) releases it when it exceeds the breakaway
    torque, 25*1.5 engaged, 1e-4*1.5 disengaged. A lock where w_rel only grazes zero
    (its minimum within the solver's error) is found from the minima of w_rel.

    Returns ([(time, "lock" | "release", |rate|)], (w_in, w_out) at t_end); the rate is
    that of the function whose zero is the event (d w_rel/dt at a lock, d sa/dt at a
    release), which sets how well its time is determined.
    """
    limit = lambda t: 37.5 if u(t) > 0 else 1.5e-4   # noqa: E731

    def slope_sa(t, h=1e-7):
        return abs((T_load(t + h) - T_in(t + h)) - (T_load(t - h) - T_in(t - h))) / (4 * h)

    t, w, locked, log = 0.0, np.array(w0, float), False, []
    bounds = sorted(e for e in edges if 0 < e < t_end) + [t_end]
    while t < t_end - 1e-12:
        t_next = next(b for b in bounds if b > t + 1e-12)
        mid = 0.5 * (t + t_next)     # engagement is constant between its edges
        if locked:
            if (T_load(t) - T_in(t)) / 2 > limit(mid):
                locked = False
                log.append((t, "release", np.inf))
                continue
            rhs = lambda tt, y: [(T_in(tt) + T_load(tt)) / 2] * 2   # noqa: E731
            switch = lambda tt, y, mid=mid: (T_load(tt) - T_in(tt)) / 2 - limit(mid)  # noqa: E731
            switch.direction, switch.terminal = 1, True
            sol = solve_ivp(rhs, (t, t_next), w, events=switch, rtol=1e-12, atol=1e-14,
                            max_step=1e-3)
            t, w = sol.t[-1], sol.y[:, -1].copy()
            if sol.t_events[0].size:
                t, w = sol.t_events[0][0], sol.y_events[0][0].copy()
                locked = False
                log.append((t, "release", slope_sa(t)))
            continue
        a_rel = lambda tt, mid=mid: T_load(tt) - T_in(tt) - 3.0 * u(mid)   # noqa: E731
        rhs = lambda tt, y, mid=mid: [T_in(tt) + 1.5 * u(mid),   # noqa: E731
                                      T_load(tt) - 1.5 * u(mid)]
        lock = lambda tt, y: y[1] - y[0]   # noqa: E731
        lock.direction, lock.terminal = -1, True
        lowest = lambda tt, y, a_rel=a_rel: a_rel(tt)   # noqa: E731
        lowest.direction, lowest.terminal = 1, True
        sol = solve_ivp(rhs, (t, t_next), w, events=[lock, lowest], rtol=1e-12, atol=1e-14,
                        max_step=1e-3, dense_output=True)
        t, w = sol.t[-1], sol.y[:, -1].copy()
        w_rel = lambda tt, sol=sol: sol.sol(tt)[1] - sol.sol(tt)[0]   # noqa: E731
        if sol.t_events[0].size:
            t, w = sol.t_events[0][0], sol.y_events[0][0].copy()
        elif sol.t_events[1].size and w_rel(sol.t_events[1][0]) < 0:
            t_low = sol.t_events[1][0]       # grazed: the lock is just before the minimum
            h = 1e-9
            while w_rel(t_low - h) < 0:
                h *= 2
            t = brentq(w_rel, t_low - h, t_low, xtol=1e-15)
            w = sol.sol(t)
        else:
            continue
        locked = True
        w[:] = w[1]
        log.append((t, "lock", abs(a_rel(t))))
    return log, w


def _pulse(t):
    return 1.0 if t >= 0.3 and (t - 0.3) % 1.3 < 0.65 else 0.0


def _one_way_clutch_meters(m):
    meters = {"work": lambda: m.torque.tau * m.inertiaIn.w,
              "clutchLoss": lambda: m.oneWayClutch.lossPower}
    if hasattr(m, "torqueLoad"):
        meters["load"] = lambda: m.torqueLoad.tau * m.inertiaOut.w
    return meters


def _check_one_way_clutch(res, log, w_end, supplied):
    locks = [(t, "lock" if new == 1 else "release")
             for t, new in _changes(res, "oneWayClutch.locked")]
    assert [k for _, k in locks] == [k for _, k, _ in log]
    for (t, kind), (t_ref, _, rate) in zip(locks, log):
        # A zero crossed at a small rate is located less well: the run's speeds and torques
        # are accurate to W_ERR, which moves the zero by W_ERR/rate.
        assert abs(t - t_ref) <= max(T_EVENT, W_ERR / rate), (kind, t, t_ref, rate)
    assert res["inertiaIn.w"][-1] == pytest.approx(w_end[0], abs=1e-6)
    assert res["inertiaOut.w"][-1] == pytest.approx(w_end[1], abs=1e-6)
    _locked_at_rest(res, "oneWayClutch.w_rel", "oneWayClutch.locked")
    # The freewheel never lets inertiaIn overtake inertiaOut.
    assert np.min(res["oneWayClutch.w_rel"]) >= -LOCKED_ABS
    _losses_nonnegative(res, ["oneWayClutch.lossPower"])
    _energy_balance(res, _kinetic(res, [("inertiaIn", 1.0), ("inertiaOut", 1.0)]), supplied,
                    ["clutchLoss"])


def test_one_way_clutch_locks_and_releases_as_by_hand():
    res = _physics_run("one_way_clutch", _one_way_clutch_meters)
    log, w_end = _one_way_clutch_reference(lambda t: 10 * np.sin(6 * np.pi * t),
                                           lambda t: 0.0, _pulse, [0.3, 0.95, 1.6, 2.25], 2.0)
    # First lock in closed form: w_rel = 0.5 - (10/(6 pi))(1 - cos(6 pi t)) = 0.
    assert log[0][0] == pytest.approx(math.acos(1 - 0.3 * math.pi) / (6 * math.pi), abs=1e-10)
    # Released by the tiny breakaway torque just after the drive reverses (t = 1/6),
    # locked again by the engaged clutch, released when it disengages at 0.95 s.
    # ... and once more where w_rel only grazes zero (at 1.5 s, after exactly one period
    # of the drive since the release: its minimum is -2.4e-10 rad/s), released at once.
    assert [k for _, k, _ in log] == ["lock", "release", "lock", "release", "lock", "release",
                                     "lock", "release", "lock"]
    assert log[6][0] == pytest.approx(1.5, abs=3e-6)
    assert log[3][0] == pytest.approx(0.95, abs=1e-12)
    _check_one_way_clutch(res, log, w_end, ["work"])
    # Engaged and sliding, the clutch transmits its sliding torque mu*cgeo*fn = 1.5 N.m.
    sliding = ((res["oneWayClutch.free"] == 0) & (res["oneWayClutch.stuck"] == 0)
               & _between_events(res))
    assert np.any(sliding)
    assert np.max(np.abs(res["oneWayClutch.tau"][sliding] - 1.5)) <= 1e-12


def test_one_way_clutch_disengaged_is_a_freewheel_as_by_hand():
    res = _physics_run("one_way_clutch_disengaged", _one_way_clutch_meters)
    log, w_end = _one_way_clutch_reference(lambda t: 0.3 + 10 * np.sin(4 * np.pi * t),
                                           lambda t: -0.3, lambda t: 0.0, [], 2.0)
    assert [k for _, k, _ in log] == ["lock", "release"] * 4
    _check_one_way_clutch(res, log, w_end, ["work", "load"])
    # Disengaged it transmits no torque unless locked.
    free = (res["oneWayClutch.locked"] == 0) & _between_events(res)
    assert np.max(np.abs(res["oneWayClutch.tau"][free])) <= 1e-12


# --- Rotational.Friction: clutch and brake, piecewise reference -------------------------------

def _friction_reference(t_end=3.0, t_step=0.5):
    """The drive train of Rotational.Examples.Friction from first principles.

    J3 a3 = T + tc, J2 a2 = ts - tc, J1 a1 = -ts - tb with the spring torque
    ts = 160 phi + (w1 - w2) (phi = phi1 - phi2), the clutch torque tc (80 sign(w2 - w3)
    sliding; while stuck w2 = w3 and |tc| <= 80), the brake torque tb (0 before t_step,
    800 sign(w1) sliding, while stuck w1 = 0 and |tb| <= 800) and T = 200 sin(100 t)
    before t_step.

    Returns ([(time, "clutch" | "brake", new mode)], (w1, w2, w3, phi) at t_end).
    """
    J1, J2, J3, c, d, tc_max, tb_max = 1.0, 0.05, 1.0, 160.0, 1.0, 80.0, 800.0
    T = lambda t: 200 * np.sin(100 * t) if t < t_step else 0.0   # noqa: E731

    def torques(t, y, mc, mb):
        w1, w2, w3, phi = y
        ts = c * phi + d * (w1 - w2)
        tc = (J3 * ts - J2 * T(t)) / (J2 + J3) if mc == 0 else tc_max * mc
        tb = 0.0 if mb == 2 else (-ts if mb == 0 else tb_max * mb)
        return ts, tc, tb

    def rhs(t, y, mc, mb):
        ts, tc, tb = torques(t, y, mc, mb)
        a3 = (T(t) + tc) / J3
        a2 = a3 if mc == 0 else (ts - tc) / J2
        a1 = 0.0 if mb == 0 else (-ts - tb) / J1
        return [a1, a2, a3, y[0] - y[1]]

    t, y, mc, mb, log = 0.0, np.array([90.0, 90.0, 100.0, 0.0]), -1, 2, []
    while t < t_end - 1e-12:
        t_next = t_step if t < t_step else t_end
        if mc == 0:
            clutch = lambda tt, yy, mb=mb: abs(torques(tt, yy, 0, mb)[1]) - tc_max  # noqa: E731
            clutch.direction = 1
        else:
            clutch = lambda tt, yy: yy[1] - yy[2]   # noqa: E731
            clutch.direction = -mc
        if mb == 0:
            brake = lambda tt, yy, mc=mc: abs(torques(tt, yy, mc, 0)[2]) - tb_max  # noqa: E731
            brake.direction = 1
        elif mb == 2:
            brake = lambda tt, yy: 1.0   # noqa: E731
        else:
            brake = lambda tt, yy: yy[0]   # noqa: E731
            brake.direction = -mb
        clutch.terminal = brake.terminal = True
        sol = solve_ivp(lambda tt, yy, mc=mc, mb=mb: rhs(tt, yy, mc, mb), (t, t_next), y,
                        events=[clutch, brake], rtol=1e-12, atol=1e-12, max_step=2e-4)
        hits = [(te[0], k) for k, te in enumerate(sol.t_events) if te.size]
        if not hits:
            t, y = sol.t[-1], sol.y[:, -1].copy()
            if mb == 2 and t >= t_step:
                mb = 1 if y[0] > 0 else -1
                log.append((t, "brake", mb))
            continue
        t, k = min(hits)
        y = sol.y_events[k][0].copy()
        if k == 0:
            if mc == 0:
                mc = 1 if torques(t, y, 0, mb)[1] > 0 else -1
            else:
                y[1] = y[2]
                tc = torques(t, y, 0, mb)[1]
                mc = 0 if abs(tc) <= tc_max else (1 if tc > 0 else -1)
            log.append((t, "clutch", mc))
        else:
            if mb == 0:
                mb = 1 if torques(t, y, mc, 0)[2] > 0 else -1
            else:
                y[0] = 0.0
                tb = torques(t, y, mc, 0)[2]
                mb = 0 if abs(tb) <= tb_max else (1 if tb > 0 else -1)
            log.append((t, "brake", mb))
    return log, y


def _friction_meters(m):
    return {"work": lambda: m.torque.tau * m.inertia3.w,
            "clutchLoss": lambda: m.clutch.lossPower,
            "brakeLoss": lambda: m.brake.lossPower,
            "springLoss": lambda: m.spring.lossPower}


def test_rotational_friction_clutch_and_brake_lock_as_by_hand():
    res = _physics_run("rotational_friction", _friction_meters)
    log, y_end = _friction_reference()
    # Clutch: sliding backward, locks, slips backward, locks, slips when the brake bites,
    # locks for good; brake: engaged at 0.5 s sliding forward, sticks.
    assert [(e, m) for _, e, m in log] == [
        ("clutch", 0), ("clutch", -1), ("clutch", 0), ("brake", 1), ("clutch", -1),
        ("brake", 0), ("clutch", 0)]
    for element in ("clutch", "brake"):
        ref = [(t, m) for t, e, m in log if e == element]
        got = _changes(res, f"{element}.mode")
        assert [m for _, m in got] == [m for _, m in ref], element
        for (t, _), (t_ref, _) in zip(got, ref):
            assert abs(t - t_ref) <= T_EVENT, (element, t, t_ref)
    for n, v in zip(("inertia1.w", "inertia2.w", "inertia3.w", "spring.phi_rel"), y_end):
        assert res[n][-1] == pytest.approx(v, abs=1e-6), n
    _locked_at_rest(res, "clutch.w_rel", "clutch.mode", 0.0)
    _locked_at_rest(res, "brake.w", "brake.mode", 0.0)
    # Stuck, the friction torques stay within their breakaway torques.
    assert np.max(np.abs(res["clutch.tau"][res["clutch.mode"] == 0])) <= 80 * (1 + 1e-9)
    assert np.max(np.abs(res["brake.tau"][res["brake.mode"] == 0])) <= 800 * (1 + 1e-9)
    _losses_nonnegative(res, ["clutch.lossPower", "brake.lossPower", "spring.lossPower"])
    stored = (_kinetic(res, [("inertia1", 1.0), ("inertia2", 0.05), ("inertia3", 1.0)])
              + 0.5 * 160 * res["spring.phi_rel"] ** 2)
    _energy_balance(res, stored, ["work"], ["clutchLoss", "brakeLoss", "springLoss"])


# --- SimpleGearShift: closed forms and the shift by hand --------------------------------------

W_NOMINAL = 10.471975511966   # 100 rpm


def _gear_shift_reference():
    """SimpleGearShift from first principles (sun = engine J 1, carrier = load J 10,
    ring massless, i = 1.5; load torque -20 (w_l/w_nominal)^2; clutch and brake with
    breakaway = sliding torque 100 f_normalized, ramp r from 2 s to 2.1 s).

    Ring held: 16.25 a_l = 50 + 2.5 tc + tq (tc = -100 r the backward-slipping clutch),
    brake torque -(1.5 tau + tc) with the sun torque tau = (20 + tc - tq/4)/1.625; it
    breaks away when that exceeds 100 (1 - r). Then (brake sliding forward with 100 (1 - r),
    free from 2.1 s) the ring balance gives tau = -(tc + tb)/1.5 and engine and load
    accelerate apart until the clutch locks (ring speed = engine speed); locked, the train
    turns as one: 11 a = 20 + tq.

    Returns (breakaway time, clutch lock time, w_l(t) on [0.5, 2], w(t) after the lock).
    """
    r = lambda t: min(max((t - 2.0) / 0.1, 0.0), 1.0)   # noqa: E731
    tq = lambda wl: -20.0 * (wl / W_NOMINAL) ** 2       # noqa: E731

    def held(t, y):
        return [(50.0 + 2.5 * (-100.0 * r(t)) + tq(y[0])) / 16.25]

    def brake_excess(t, y):
        tc = -100.0 * r(t)
        tau = (20.0 + tc - 0.25 * tq(y[0])) / 1.625
        return -(1.5 * tau + tc) - 100.0 * (1 - r(t))
    brake_excess.terminal, brake_excess.direction = True, 1
    W = W_NOMINAL * math.sqrt(2.5)
    k = W * 20.0 / (16.25 * W_NOMINAL ** 2)
    w_held = lambda t: W * np.tanh(k * np.clip(t - 0.5, 0.0, None))   # noqa: E731
    s2 = solve_ivp(held, (2.0, 2.1), [w_held(2.0)], events=brake_excess, rtol=1e-12,
                   atol=1e-14)
    t_break = s2.t_events[0][0]
    wl = s2.y_events[0][0][0]

    def apart(t, y):
        we, wl = y
        tc = -100.0 * r(t)
        tb = 100.0 * (1 - r(t)) if t < 2.1 else 0.0
        tau = -(tc + tb) / 1.5
        return [20.0 - tau + tc, (2.5 * tau + tq(wl)) / 10.0]

    def lock(t, y):
        return (2.5 * y[1] - y[0]) / 1.5 - y[0]
    lock.terminal, lock.direction = True, 1
    s3 = solve_ivp(apart, (t_break, 2.1), [2.5 * wl, wl], events=lock, rtol=1e-12,
                   atol=1e-14)
    assert not s3.t_events[0].size
    s4 = solve_ivp(apart, (2.1, 3.0), s3.y[:, -1], events=lock, rtol=1e-12, atol=1e-14)
    t_lock, w0 = s4.t_events[0][0], s4.y_events[0][0][0]
    w_locked = lambda t: W_NOMINAL * np.tanh(   # noqa: E731
        np.arctanh(w0 / W_NOMINAL) + 20.0 / (11.0 * W_NOMINAL) * (t - t_lock))
    return t_break, t_lock, w_held, w_locked


def _gear_shift_meters(m):
    return {"work": lambda: m.torqueStep.tau * m.engine.w,
            "loadWork": lambda: m.quadraticSpeedDependentTorque.tau * m.load.w,
            "clutchLoss": lambda: m.clutch.lossPower,
            "brakeLoss": lambda: m.brake.lossPower}


def test_simple_gear_shift_shifts_from_1_to_2_5_to_direct_drive_as_by_hand():
    res = _physics_run("simple_gear_shift", _gear_shift_meters)
    t_break, t_lock, w_held, w_locked = _gear_shift_reference()
    t = res.time
    first = t <= 2.0
    # First gear: ring held by the brake, carrier = sun/2.5, w_l = W tanh(k (t - 0.5)).
    assert np.max(np.abs(res["load.w"][first] - w_held(t[first]))) <= 1e-7
    assert np.max(np.abs(res["engine.w"][first] - 2.5 * res["load.w"][first])) <= 1e-9
    assert np.max(np.abs(res["brake.w"][t < t_break])) <= LOCKED_ABS
    # The shift: the brake breaks away, is released at 2.1 s, the clutch locks.
    brake = _changes(res, "brake.mode")
    clutch = _changes(res, "clutch.mode")
    assert [m for _, m in brake] == [1.0, 2.0] and [m for _, m in clutch] == [-1.0, 0.0]
    assert brake[0][0] == pytest.approx(t_break, abs=T_EVENT)
    assert brake[1][0] == pytest.approx(2.1, abs=1e-12)
    assert clutch[0][0] == pytest.approx(2.0, abs=1e-12)
    assert clutch[1][0] == pytest.approx(t_lock, abs=T_EVENT)
    # Direct drive: everything at one speed, 11 a = 20 - 20 (w/w_nominal)^2.
    direct = t > t_lock + T_EVENT
    for n in ("engine.w", "load.w"):
        assert np.max(np.abs(res[n][direct] - w_locked(t[direct]))) <= 1e-6, n
    _locked_at_rest(res, "clutch.w_rel", "clutch.mode", 0.0)
    _locked_at_rest(res, "brake.w", "brake.mode", 0.0)
    _losses_nonnegative(res, ["clutch.lossPower", "brake.lossPower"])
    stored = _kinetic(res, [("engine", 1.0), ("load", 10.0)])
    _energy_balance(res, stored, ["work", "loadWork"], ["clutchLoss", "brakeLoss"])


# --- Translational.PreLoad: the spool holds until the force exceeds the preload ---------------

C_CONTACT, C_SPRING, D_FRICTION = 1e6, 2e4, 2500.0
#: Preload of the spring on the closed contacts (each carries half): with the plates
#: pushed out by a (F = 0, spool at rest), 2 c_contact a = c_spring (0.0015 - 2 a).
F_PRELOAD = C_CONTACT * C_SPRING * 0.0015 / (C_CONTACT + C_SPRING)


def _spool_quasi_static(f):
    """Spool position [m] for the net force f on it (applied less viscous friction), from
    the geometry: closed, the four contacts hold it (stiffness c_contact, s = 0.01475 +
    f/c_contact); open (|f| > preload) it moves with the spring and two contacts in series
    from 0.01325 (f > 0) or 0.01625 (f < 0)."""
    series = 2 / C_CONTACT + 1 / C_SPRING
    return np.where(f > F_PRELOAD, 0.01325 + f * series,
                    np.where(f < -F_PRELOAD, 0.01625 + f * series, 0.01475 + f / C_CONTACT))


def _pre_load_meters(m):
    meters = {"work": lambda: m.force.f * m.spool.v,
              "frictionLoss": lambda: m.friction.lossPower}
    for n in ("innerContactA", "innerContactB", "outerContactA", "outerContactB"):
        meters[f"{n}Loss"] = lambda n=n: getattr(m, n).lossPower
    return meters


def test_pre_load_holds_the_spool_up_to_the_preload():
    # Stop time and interval of the MSL experiment; tolerance 1e-8 (the energy balance at
    # 1e-6 needs the integrals to better than the MSL tolerance).
    res = _physics_run("pre_load", _pre_load_meters, limit=LIMIT_PRELOAD, tolerance=1e-8)
    t = res.time
    force = res["force.f"]
    net = force - D_FRICTION * res["spool.v"]
    settled = t >= 0.5
    # Quasi-static: the spool sits where the geometry puts it for the net force (to 1e-7
    # m: the inertial force of spool and plate, ~5e-4 N, times the compliance 5.2e-5 m/N).
    assert np.max(np.abs(res["spool.s"] - _spool_quasi_static(net))[settled]) <= 1e-7
    # After the initial settling (the plates pushed onto the contacts within 1 ms) the
    # contacts open and close in pairs where the net force passes the preload (29.41 N):
    # innerContactB and outerContactA while it pushes the spool right, innerContactA and
    # outerContactB while it pulls.
    contacts = ("innerContactA", "innerContactB", "outerContactA", "outerContactB")
    changes = {n: [(tc, v) for tc, v in _changes(res, f"{n}.contact") if tc > 0.5]
               for n in contacts}
    for n in contacts:
        assert [v for _, v in changes[n]] == [0.0, 1.0], (n, changes[n])
        for tc, _ in changes[n]:
            i = np.flatnonzero(t == tc)[-1]
            # to 2e-3 N: the inertia of spool and plate (0.16 kg at ~3e-3 m/s2 as the
            # spool takes up speed) and the contacts' damping are below 1e-3 N each.
            assert abs(abs(net[i]) - F_PRELOAD) <= 2e-3, (n, tc, net[i])
    for a, b in (("innerContactB", "outerContactA"), ("innerContactA", "outerContactB")):
        for (ta, _), (tb, _) in zip(changes[a], changes[b]):
            assert abs(ta - tb) <= 1e-3, (a, b, ta, tb)
    assert changes["innerContactB"][0][0] < 25 < changes["innerContactB"][1][0] < 50
    assert 50 < changes["innerContactA"][0][0] < 75 < changes["innerContactA"][1][0]
    losses = [f"{n}.lossPower" for n in contacts] + ["friction.lossPower"]
    _losses_nonnegative(res, losses)
    kinetic = sum(0.5 * mass * res[f"{n}.v"] ** 2 for n, mass in
                  (("spool", 0.15), ("springPlateA", 0.01), ("springPlateB", 0.01)))
    potential = 0.5 * C_SPRING * (res["spring.s_rel"] - 0.025) ** 2
    for n, s0 in (("innerContactA", 0.001), ("innerContactB", 0.001),
                  ("outerContactA", 0.0015), ("outerContactB", 0.0015)):
        potential = potential + 0.5 * C_CONTACT * np.clip(s0 - res[f"{n}.s_rel"], 0, None) ** 2
    _energy_balance(res, kinetic + potential, ["work"],
                    ["frictionLoss"] + [f"{n}Loss" for n in contacts])
