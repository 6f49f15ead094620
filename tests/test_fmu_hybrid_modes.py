"""Friction modes in exported FMUs: the FMU's event iteration solves the same mixed system as
simulate() (acausal/events.py, ported to templates/acausal_fmu.c), so an engaged clutch
locks, a brake stops an inertia and is released, and two bearing frictions on a pre-loaded
spring stick, in the modes simulate() picks, in Model Exchange and Co-Simulation; where
several combinations of the relations are consistent (synthetic truth tables), the FMU's
search picks simulate()'s. A model that chatters makes a Co-Simulation step or a Model
Exchange event update fail with a message naming what flips; an event iteration that never
settles is an error in both interfaces.

Every FMU run is in a child process with a time limit (tests/bounded.py): before the port
the clutch and the bearings looped forever inside the FMU (the conditions and pre() values
were iterated together, and "start forward" and "start backward" implied each other).
"""

import functools
import itertools
import os
import shutil

import casadi as ca
import numpy as np
import pytest

fmpy = pytest.importorskip("fmpy")
if shutil.which(os.environ.get("CC", "cc")) is None and shutil.which("gcc") is None:
    pytest.skip("FMU export needs a C compiler", allow_module_level=True)

from fmpy import simulate_fmu  # noqa: E402

from acausal import (Component, Discrete, Model, Variable, connect, der, pre,  # noqa: E402
                     simulate)
from acausal.errors import SimulationError  # noqa: E402
from acausal.fmi import export_fmu  # noqa: E402
from acausal.fmi.check import compare_signals  # noqa: E402
from bounded import run_bounded  # noqa: E402
from hybrid_cases import bearings, clutch, lossy_gear  # noqa: E402
from hybrid_cases import brake_release as brake  # noqa: E402
from library import rotational as rot  # noqa: E402
from library import signals  # noqa: E402
from library.examples import msl_drives  # noqa: E402

#: Seconds per run in its child process (a run takes well under one).
LIMIT = 60.0
#: Agreement of every trajectory with simulate(), relative to the signal's range; measured
#: 6e-8 (clutch) .. 3e-6 (brake, ME) with the tolerances below.
TOLERANCE = 1e-5
RTOL = 1e-8
INTERVAL = 1e-3
INTERFACES = ["ModelExchange", "CoSimulation"]


# ------------------------------------------------------------------ models

class _Hypotheses(Component):
    """Held relations r = event(y > 0) that, once the clock has passed 0.5 s, imply the
    values R(r) of a truth table over the held ones (y = R(r) - 1/2; before, y = -1/2): the
    fixed-point iteration of the mixed system cycles and several combinations are
    consistent, so the one found shows the search's rules (fewest discrete changes, then
    closest to the start, then first in the order of itertools.product)."""

    clock = Variable(0.0, unit="s", description="Time, integrated")
    v = Discrete(0.0, description="A discrete copy of the relation WATCH (0 without)")
    m = Variable(description="The held relations as a binary number, the first highest")
    TABLE, WATCH = {}, None

    def equations(self):
        on = self.event(self.clock > 0.5)
        ys = self._implied()
        held = [self.event(y > 0) for y in ys]
        eqs = [der(self.clock) == 1.0]
        for i, y in enumerate(ys):
            implied = 0
            for key, value in self.TABLE.items():
                indicator = 1
                for bit, h in zip(key, held):
                    indicator = indicator * (h if bit else 1 - h)
                implied = implied + value[i] * indicator
            eqs.append(y == ca.if_else(on, implied - 0.5, -0.5))
        eqs.append(self.v == (held[self.WATCH] if self.WATCH is not None else 0.0))
        eqs.append(self.m == sum(2 ** (len(held) - 1 - i) * h for i, h in enumerate(held)))
        return eqs


class Pair(_Hypotheses):
    """a holds exactly when b does not, R(a, b) = (1 - b, 1 - a): 00 and 11 imply each
    other, 01 and 10 are consistent (01 first in order)."""

    ya = Variable()
    yb = Variable()
    TABLE = {k: (1 - k[1], 1 - k[0]) for k in itertools.product((0, 1), repeat=2)}

    def _implied(self):
        return [self.ya, self.yb]


class PairA(Pair):
    WATCH = 0   # v = a: 01 changes no discrete value


class PairB(Pair):
    WATCH = 1   # v = b: 10 changes none


class Triple(_Hypotheses):
    """000 and 111 imply each other, 100 and 011 are consistent (100 closer to 000, 011
    first in order), every other combination implies its complement."""

    y1 = Variable()
    y2 = Variable()
    y3 = Variable()
    TABLE = {k: tuple(1 - b for b in k) for k in itertools.product((0, 1), repeat=3)}
    TABLE.update({(1, 0, 0): (1, 0, 0), (0, 1, 1): (0, 1, 1)})

    def _implied(self):
        return [self.y1, self.y2, self.y3]


def hypotheses():
    m = Model("hypotheses")
    m.watch_b = PairB(clock=0.0)
    m.watch_a = PairA(clock=0.0)
    m.free = Pair(clock=0.0)
    m.triple = Triple(clock=0.0)
    return m


class Thermostat(Component):
    """An on/off heater without hysteresis: at the set point heating and cooling each drive
    the temperature straight back across it (an ideal relay's sliding mode), so the events
    follow each other ever closer."""

    T = Variable(295.0, unit="K", description="Room temperature")
    heating = Discrete(0.0, description="Heater on")

    def equations(self):
        return [self.heating == self.event(self.T < 293.15),
                der(self.T) == ca.if_else(self.heating, 1.0, -1.0)]


def thermostat():
    m = Model("thermostat")
    m.room = Thermostat(T=295.0)
    return m


class Counter(Component):
    """Counts while x > 1 instead of when it becomes true: n = pre(n) + 1 at every step of
    the event iteration, which therefore never settles."""

    x = Variable(description="Time, integrated")
    n = Discrete(0.0, description="Counter")

    def equations(self):
        return [der(self.x) == 1.0, self.n == pre(self.n) + self.event(self.x > 1)]


def counter():
    m = Model("counter")
    m.c = Counter(x=0.0)
    return m


CASES = {   # name: model, stop time, compared variables
    "clutch": (clutch, 0.5, ["inertia1.w", "inertia2.w", "inertia1.phi", "inertia2.phi",
                             "clutch.w_rel", "clutch.phi_rel", "clutch.tau", "clutch.mode",
                             "clutch.locked"]),
    "brake": (brake, 1.0, ["inertia.w", "inertia.phi", "brake.tau", "brake.mode",
                           "brake.locked", "brake.free"]),
    "bearings": (bearings, 2.0, ["i1.w", "i2.w", "spring.phi_rel", "f1.tau", "f2.tau",
                                 "f1.mode", "f2.mode", "f1.locked", "f2.locked"]),
    "lossy": (lossy_gear, 3.0, ["gear.w_a", "gear.eta_mf1", "gear.tauLoss", "gear.mode",
                                "gear.locked"]),
}
MODES = ("mode", "locked", "free")


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    out = tmp_path_factory.mktemp("mode_fmus")
    built = {}
    # The runtime is one for both versions: brake and bearings in one each.
    for key, make, versions in (("clutch", clutch, ("2.0", "3.0")),
                                ("brake", brake, ("2.0",)), ("bearings", bearings, ("3.0",)),
                                ("lossy", lossy_gear, ("2.0",)),
                                ("hypotheses", hypotheses, ("3.0",)),
                                ("thermostat", thermostat, ("2.0", "3.0")),
                                ("counter", counter, ("2.0", "3.0"))):
        for v in versions:
            built[key, v] = export_fmu(make(), out / f"{key}{v[0]}.fmu", fmi_version=v)
    return built


# ------------------------------------------------------------------ runs

def _fmu_run(path, fmi_type, stop_time, names, start_values, logging=False,
             interval=INTERVAL, rtol=RTOL):
    """fmpy's run in the child: (arrays by name, logged messages, the error or None)."""
    messages = []

    def log(*args):   # FMI 2.0 and 3.0 loggers: the message is the last argument
        text = args[-1]
        messages.append(text.decode() if isinstance(text, bytes) else str(text))
    try:
        res = simulate_fmu(path, fmi_type=fmi_type, stop_time=stop_time,
                           output_interval=interval, relative_tolerance=rtol,
                           output=names, start_values=start_values, debug_logging=logging,
                           logger=log)
    except Exception as exc:   # a failing FMU call: its status is in the message
        return None, messages, str(exc)
    return {n: np.asarray(res[n]) for n in res.dtype.names}, messages, None


def fmu_run(path, fmi_type, stop_time, names, start_values=None, logging=False,
            interval=INTERVAL, rtol=RTOL):
    return run_bounded(_fmu_run, os.fspath(path), fmi_type, stop_time, names,
                       dict(start_values or {}), logging, interval, rtol, timeout=LIMIT)


def _native(key, parameters):
    make, stop, names = CASES[key]
    res = simulate(make(), stop_time=stop, interval=INTERVAL, rtol=RTOL, atol=1e-10,
                   parameters=dict(parameters))
    return res.time, {n: res[n] for n in names}, list(res.events)


@functools.lru_cache(maxsize=None)
def native(key, parameters=()):
    return run_bounded(_native, key, parameters, timeout=LIMIT)


def _native_values(make, stop_time, names, parameters):
    res = simulate(make(), stop_time=stop_time, interval=INTERVAL, parameters=parameters)
    return {n: res[n] for n in names}, list(res.events)


def _native_error(make, stop_time):
    try:
        simulate(make(), stop_time=stop_time, interval=0.01)
    except SimulationError as exc:
        return str(exc)
    return None


def deviations(key, fmu, parameters=()):
    """Largest deviation of each variable from simulate(), relative to its range, events
    allowed 1e-6 of the run apart (as check_fmu)."""
    _, stop, names = CASES[key]
    t, ref, _ = native(key, parameters)
    return {n: compare_signals(fmu["time"], fmu[n], t, ref[n], event_window=1e-6 * stop)
            for n in names}


def assert_as_native(key, fmu, parameters=()):
    dev = deviations(key, fmu, parameters)
    modes = {n: e for n, e in dev.items() if n.rsplit(".", 1)[1] in MODES}
    assert all(e == 0.0 for e in modes.values()), modes
    worst = max(dev, key=dev.get)
    assert dev[worst] < TOLERANCE, (worst, dev[worst])
    return dev


def fmu_event_times(messages, result, fmi_type):
    """CS: the events the FMU logs; ME: the instants fmpy records twice."""
    if fmi_type == "CoSimulation":
        return np.array([float(m.split(": event at t=")[1].split()[0]) for m in messages
                         if ": event at t=" in m])
    t = result["time"]
    return t[np.flatnonzero(np.diff(t) == 0)]


# ------------------------------------------------------------------ friction modes

@pytest.mark.parametrize("w2", [-1.0, 1.0])
@pytest.mark.parametrize("J2", [1.0, 0.01])
@pytest.mark.parametrize("fmi_type", INTERFACES)
@pytest.mark.parametrize("version", ["2.0", "3.0"])
def test_engaged_clutch_locks_as_native(fmus, version, fmi_type, J2, w2):
    params = (("inertia2.J", J2), ("inertia2.w", w2))
    fmu, messages, error = fmu_run(fmus["clutch", version], fmi_type, 0.5, CASES["clutch"][2],
                                   dict(params), logging=fmi_type == "CoSimulation")
    assert error is None, (error, messages[-3:])
    assert abs(fmu["clutch.w_rel"][-1]) <= 1e-6
    assert fmu["clutch.locked"][-1] == 1 and fmu["clutch.mode"][-1] == 0
    assert_as_native("clutch", fmu, params)
    # One event, the lock, where the native run has it: sliding decelerates w_rel at
    # tau0_max (1/J1 + 1/J2), tau0_max = 5 N.m.
    t_lock = 1.0 / (5.0 * (1.0 + 1.0 / J2))
    events = fmu_event_times(messages, fmu, fmi_type)
    assert native("clutch", params)[2] == pytest.approx([t_lock], rel=1e-9)
    assert len(events) == 1 and events[0] == pytest.approx(t_lock, rel=1e-6)
    # Momentum is shared once locked.
    assert fmu["inertia1.w"][-1] == pytest.approx(J2 * w2 / (1 + J2), rel=1e-6)


@pytest.mark.parametrize("fmi_type", INTERFACES)
def test_clutch_locked_from_the_start(fmus, fmi_type):
    # Equal speeds: the initial mixed system picks "locked", which holds for good.
    params = (("inertia1.w", 0.3), ("inertia2.w", 0.3))
    fmu, messages, error = fmu_run(fmus["clutch", "3.0"], fmi_type, 0.5, CASES["clutch"][2],
                                   dict(params))
    assert error is None, (error, messages[-3:])
    assert np.all(fmu["clutch.locked"] == 1) and np.all(fmu["clutch.w_rel"] == 0.0)
    assert fmu["inertia2.phi"][-1] == pytest.approx(0.15, rel=1e-9)
    assert_as_native("clutch", fmu, params)


@pytest.mark.parametrize("fmi_type", INTERFACES)
def test_speed_dependent_lossy_gear_as_native(fmus, fmi_type):
    fmu, messages, error = fmu_run(fmus["lossy", "2.0"], fmi_type, 3.0, CASES["lossy"][2])
    assert error is None, (error, messages[-3:])
    # Starts rolling forward exactly at w_a = 1 (the fixed start), sticks at 1.73 s.
    assert fmu["gear.w_a"][0] == 1.0 and fmu["gear.mode"][0] == 1
    assert fmu["gear.mode"][-1] == 0 and abs(fmu["gear.w_a"][-1]) <= 1e-9
    assert_as_native("lossy", fmu)


@pytest.mark.parametrize("fmi_type", INTERFACES)
def test_brake_stops_an_inertia_and_is_released_as_native(fmus, fmi_type):
    fmu, messages, error = fmu_run(fmus["brake", "2.0"], fmi_type, 1.0, CASES["brake"][2],
                                   logging=fmi_type == "CoSimulation")
    assert error is None, (error, messages[-3:])
    assert_as_native("brake", fmu)
    t_stop = 1.67 * 0.1907 / (0.756 * 1.259 * 28.89)
    events = fmu_event_times(messages, fmu, fmi_type)
    assert events[0] == pytest.approx(t_stop, rel=1e-6)
    assert np.any(np.abs(events - 0.163) < 1e-12)          # the release, a time event
    t = fmu["time"]
    assert np.all(fmu["brake.locked"][(t > t_stop + 1e-6) & (t < 0.163 - 1e-9)] == 1)
    assert np.all(fmu["brake.free"][t > 0.163 + 1e-9] == 1)
    assert abs(fmu["inertia.w"][-1]) <= 1e-9


@pytest.mark.parametrize("fmi_type", INTERFACES)
def test_two_bearing_frictions_on_a_preloaded_spring_as_native(fmus, fmi_type):
    fmu, messages, error = fmu_run(fmus["bearings", "3.0"], fmi_type, 2.0,
                                   CASES["bearings"][2], logging=fmi_type == "CoSimulation")
    assert error is None, (error, messages[-3:])
    assert_as_native("bearings", fmu)
    # Every event of the FMU is one of the native run's (which has one more: a relation on
    # i2.w flipping at 1e-19 rad/s while both are locked).
    events, ref = fmu_event_times(messages, fmu, fmi_type), np.array(native("bearings")[2])
    assert len(events) >= 7
    assert all(np.min(np.abs(ref - e)) < 1e-6 for e in events), (events, ref)
    # Both slide and stick more than once before they hold for good.
    for f in ("f1", "f2"):
        mode = fmu[f"{f}.mode"]
        assert np.count_nonzero(np.diff(mode)) >= 2, f
        assert mode[-1] == 0
    assert abs(fmu["i1.w"][-1]) <= 1e-6 and abs(fmu["i2.w"][-1]) <= 1e-6


@pytest.mark.parametrize("at", ["event", "initialization"])
@pytest.mark.parametrize("fmi_type", INTERFACES)
def test_search_picks_the_modes_native_picks(fmus, fmi_type, at):
    # All 9 relations of the pairs and the triple cycle together (512 combinations, 16
    # consistent): the winner has watch_b = 10 and watch_a = 01 (no discrete value
    # changes), triple = 100 (closest to the start 000), free = 01 (the first of equals).
    # At t = 0.5 s in the event iteration, or with the clocks starting past 0.5 s in the
    # initial mixed system (an initial system solved per combination).
    names = ["watch_b.m", "watch_a.m", "free.m", "triple.m", "watch_b.v", "watch_a.v"]
    start = {} if at == "event" else {f"{c}.clock": 1.0
                                      for c in ("watch_b", "watch_a", "free", "triple")}
    fmu, messages, error = fmu_run(fmus["hypotheses", "3.0"], fmi_type, 1.0, names, start)
    assert error is None, (error, messages[-3:])
    ref, events = run_bounded(_native_values, hypotheses, 1.0, names, start, timeout=LIMIT)
    assert events == ([pytest.approx(0.5)] if at == "event" else [])
    expected = {"watch_b.m": 2, "watch_a.m": 1, "free.m": 1, "triple.m": 4,
                "watch_b.v": 0, "watch_a.v": 0}
    for name, value in expected.items():
        assert ref[name][-1] == value and fmu[name][-1] == value, name
        k = fmu["time"] > 0.5 + 1e-9 if at == "event" else slice(None)
        assert np.all(fmu[name][k] == value), name


# ------------------------------------------------------------------ no hang

@pytest.mark.parametrize("version", ["2.0", "3.0"])
def test_chattering_fails_the_cosimulation_step(fmus, version):
    assert "chattering" in run_bounded(_native_error, thermostat, 5.0, timeout=LIMIT)
    fmu, messages, error = fmu_run(fmus["thermostat", version], "CoSimulation", 5.0,
                                   ["room.T", "room.heating"])
    assert fmu is None and f"fmi{version[0]}DoStep failed with status 3" in error, error
    # T reaches the set point after (295 - 293.15) K / (1 K/s).
    text = messages[-1]
    assert text.startswith("thermostat: chattering: 100 events in a row between t=1.85 "), \
        text
    assert ("(less than the communication step 0.001); changing at each: room.event0, "
            "room.heating (components room)") in text, text


@pytest.mark.parametrize("version", ["2.0", "3.0"])
def test_chattering_fails_the_model_exchange_event_update(fmus, version):
    # fmpy's CVode would step on between events 2e-10 s apart (the indicators' hysteresis
    # over |der(T)| = 1 K/s) for ever; the guard's window is 1/500 of the 5 s experiment.
    fmu, messages, error = fmu_run(fmus["thermostat", version], "ModelExchange", 5.0,
                                   ["room.T", "room.heating"])
    call = "NewDiscreteStates" if version == "2.0" else "UpdateDiscreteStates"
    assert fmu is None and f"fmi{version[0]}{call} failed with status 3" in error, error
    text = messages[-1]
    assert text.startswith("thermostat: chattering: 100 events in a row between t=1.85 "), \
        text
    assert ("(less than 1/500 of the experiment, 0.01); changing at each: room.event0, "
            "room.heating (components room)") in text, text


@pytest.mark.parametrize("fmi_type", INTERFACES)
@pytest.mark.parametrize("version", ["2.0", "3.0"])
def test_event_iteration_that_never_settles_is_an_error(fmus, version, fmi_type):
    assert "did not converge within 50 iterations" in run_bounded(_native_error, counter, 2.0,
                                                                 timeout=LIMIT)
    fmu, messages, error = fmu_run(fmus["counter", version], fmi_type, 2.0, ["c.n"])
    call = ("DoStep" if fmi_type == "CoSimulation" else
            "NewDiscreteStates" if version == "2.0" else "UpdateDiscreteStates")
    assert fmu is None and f"fmi{version[0]}{call} failed with status 3" in error, error
    assert messages[-1] == ("counter: the event iteration at t=1 did not converge within 50 "
                            "iterations (changing at each: c.n)"), messages


# ------------------------------------------------------------------ MSL drive examples

#: The compared signals of each example of library/examples/msl_drives.py: speeds (or the
#: spool's position and speed), then mode signals.
MSL = {
    "rolling_wheel": ["inertia.w", "mass.v"],
    "lossy_gear_demo1": ["Inertia1.w", "Inertia2.w", "gear.mode", "gear.locked"],
    "lossy_gear_demo2": ["Inertia1.w", "Inertia2.w", "gear.mode", "gear.locked",
                         "bearingFriction.mode", "bearingFriction.locked"],
    "lossy_gear_demo3": ["Inertia1.w", "Inertia2.w", "gear.mode", "gear.locked"],
    "one_way_clutch": ["inertiaIn.w", "inertiaOut.w", "oneWayClutch.locked",
                       "oneWayClutch.free"],
    "one_way_clutch_disengaged": ["inertiaIn.w", "inertiaOut.w", "oneWayClutch.locked",
                                  "oneWayClutch.free"],
    "rotational_friction": ["inertia1.w", "inertia2.w", "inertia3.w", "clutch.mode",
                            "brake.mode"],
    "simple_gear_shift": ["engine.w", "load.w", "clutch.mode", "brake.mode"],
    "pre_load": ["spool.s", "spool.v", "innerContactA.contact", "outerContactA.contact"],
}
MSL_MODES = MODES + ("contact",)
#: FMI 3.0 as well for these (the runtime is the same; the wrapper differs).
MSL_FMI3 = ("lossy_gear_demo3", "one_way_clutch_disengaged", "rotational_friction")
#: Agreement of the continuous signals with simulate(), relative to the signal's range, with
#: different integrators (fmpy's CVode for Model Exchange, the FMU's Rodas3 for
#: Co-Simulation, simulate()'s IDAS), all at the experiment's absolute tolerance: measured at
#: most 3.5e-5 (OneWayClutchDisengaged, ME and CS), the others 1e-14 .. 2.2e-5.
MSL_TOLERANCE = 1e-4
#: Mode signals must be equal at every output point except within this many seconds (per
#: second of the experiment) of an event: the event times of the runs differ by up to
#: 2.1e-6 s (OneWayClutchDisengaged, ME, over 2 s) and 1.2e-5 s over PreLoad's 100 s.
MSL_EVENT_WINDOW = 1e-5


def msl_rtol(experiment, fmi_type):
    """The tolerance to give fmpy so that the FMU is integrated to simulate()'s absolute
    tolerance (the experiment's tolerance * atol_factor, 1e-2 in these examples): the FMU's
    Rodas3 takes 1e-2 of the tolerance times each state's nominal (FMI's recommendation);
    fmpy's CVode takes rtol * nominal, so it gets 1e-2 of the tolerance. At the tolerance
    itself CVode is 100 times looser: PreLoad's outer contact opens 15 ms early (its
    deflection approaches s_rel0 at ~1e-5 m/s, so 1e-7 m of error moves the event that
    far) and LossyGearDemo2's gear sticks 49 us early (speeds off by 3.5e-4 of range)."""
    if fmi_type == "CoSimulation":
        return experiment.tolerance
    return experiment.tolerance * experiment.atol_factor


def _msl_export(name, version, path):
    return export_fmu(getattr(msl_drives, name)(), path, fmi_version=version)


@pytest.fixture(scope="module")
def msl_fmus(tmp_path_factory):
    """Every example as FMI 2.0, a few as 3.0, exported two at a time (each export is one
    process's work: casadi, then a compiler per file)."""
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor
    out = tmp_path_factory.mktemp("msl_fmus")
    jobs = [(n, "2.0") for n in MSL] + [(n, "3.0") for n in MSL_FMI3]
    with ProcessPoolExecutor(2, mp_context=multiprocessing.get_context("fork")) as pool:
        paths = pool.map(_msl_export, *zip(*[(n, v, os.fspath(out / f"{n}{v[0]}.fmu"))
                                              for n, v in jobs]))
        return dict(zip(jobs, paths))


def _msl_native(name):
    m = getattr(msl_drives, name)()
    res = simulate(m, **m.experiment.options())
    return res.time, {n: res[n] for n in MSL[name]}, list(res.events)


@functools.lru_cache(maxsize=None)
def msl_native(name):
    return run_bounded(_msl_native, name, timeout=LIMIT)


def _msl_cases():
    for name in MSL:
        for version in ("2.0", "3.0") if name in MSL_FMI3 else ("2.0",):
            for fmi_type in INTERFACES:
                yield pytest.param(name, version, fmi_type, id=f"{name}-{version}-{fmi_type}")


@pytest.mark.parametrize("name, version, fmi_type", list(_msl_cases()))
def test_msl_drive_example_as_native(msl_fmus, name, version, fmi_type):
    experiment = getattr(msl_drives, name)().experiment
    stop = experiment.stop_time
    fmu, messages, error = fmu_run(msl_fmus[name, version], fmi_type, stop, MSL[name],
                                   interval=experiment.interval,
                                   rtol=msl_rtol(experiment, fmi_type))
    assert error is None, (error, messages[-3:])
    t, ref, _ = msl_native(name)
    window = MSL_EVENT_WINDOW * stop
    dev = {n: compare_signals(fmu["time"], fmu[n], t, ref[n], event_window=window)
           for n in MSL[name]}
    modes = {n: e for n, e in dev.items() if n.rsplit(".", 1)[1] in MSL_MODES}
    assert all(e == 0.0 for e in modes.values()), modes
    worst = max(dev, key=dev.get)
    assert dev[worst] < MSL_TOLERANCE, (worst, dev[worst], dev)
