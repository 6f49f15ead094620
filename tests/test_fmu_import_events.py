"""Events of imported Model Exchange FMUs in simulate(): state events with state
re-initialization, time events (nextEventTime), terminateSimulation, and FMU events next
to native ones, against closed forms.

``tests/fmus/events_model.h`` holds two hand-written ME models (a bouncing ball with the
event indicator h, a step at the time event T or as a step event) that enforce the FMI
state machine, so an illegal call order of the importer fails the test; ``events.c`` and
``events3.c`` make FMI 2.0 and FMI 3.0 FMUs of them. FMUs exported by acausal (a bouncing
ball and a step) are imported back too.

Closed forms: a ball dropped from h0 hits the floor first at t1 = sqrt(2 h0 / g) with
speed g t1, and after each impact flies for 2 e^k g t1 / g; between impacts
h(t) = v_k (t - t_k) - g (t - t_k)^2 / 2.
"""

import math
import shutil
import subprocess
import zipfile
from pathlib import Path

import numpy as np
import pytest

from acausal import (Component, Model, Parameter, RealInput, RealOutput, Variable, connect,
                     der, export_fmu, import_fmu, simulate, time)
from acausal.fmi.build import platform_dirs
from library import signals

HERE = Path(__file__).parent / "fmus"
GUID = "{e7e27c0d-0000-4000-8000-b0a11e7e57ed}"
G, E, H0 = 9.81, 0.8, 1.0

VERSIONS = ("2.0", "3.0")

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None, reason="needs gcc")


def build_fmu(directory, model, version):
    """Compile the hand-written ``model`` ("ball" or "step") for FMI ``version`` and package
    it."""
    directory = Path(directory)
    fmi2_platform, fmi3_platform, suffix = platform_dirs()
    tag = "" if version == "2.0" else "3"
    lib = directory / f"{model}{tag}{suffix}"
    subprocess.run(["gcc", "-shared", "-fPIC", "-O1", "-fvisibility=hidden", "-Wall",
                    "-Werror", f"-D{model.upper()}", f'-DGUID="{GUID}"',
                    str(HERE / f"events{tag}.c"), "-o", str(lib), "-lm"], check=True,
                   capture_output=True)
    xml = (HERE / f"{model}{tag}.xml").read_text().replace("@GUID@", GUID).replace(
        "@ID@", model)
    path = directory / f"{model}{tag}.fmu"
    platform = fmi2_platform if version == "2.0" else fmi3_platform
    with zipfile.ZipFile(path, "w") as zf:
        zf.writestr("modelDescription.xml", xml)
        zf.write(lib, f"binaries/{platform}/{model}{suffix}")
    return path


class BouncingBall(Component):
    """The native ball (as in tests/test_fmu_hybrid.py)."""

    g = Parameter(G, unit="m/s2", description="Gravity")
    e = Parameter(E, min=0.0, max=1.0, description="Coefficient of restitution")
    h = Variable(unit="m", description="Height above the floor")
    v = Variable(unit="m/s", description="Velocity")

    def equations(self):
        hit = self.event(self.h < 0)
        self.when(hit, reinit=[(self.v, -self.e * self.v)])
        return [der(self.h) == self.v, der(self.v) == -self.g]


class Threshold(Component):
    """Records in ``t_below`` the last time its input fell below ``level`` (a native event
    on a signal)."""

    level = Parameter(0.5, unit="m")
    t_below = Variable(unit="s", description="Last time u < level became true")

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.u = RealInput("Watched signal", unit="m")

    def equations(self):
        below = self.event(self.u < self.level)
        self.when(below, reinit=[(self.t_below, time)])
        return [der(self.t_below) == 0]


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    root = tmp_path_factory.mktemp("event_fmus")
    built = {(m, v): build_fmu(root, m, v) for m in ("ball", "step") for v in VERSIONS}
    native_ball = Model("ball")
    native_ball.ball = BouncingBall(h=H0, v=0.0)
    step = Model("step")
    step.src = signals.Step(start_time=0.5, height=2.0)
    step.y = RealOutput("The step")
    connect(step.src.y, step.y)
    for version in VERSIONS:
        tag = version.replace(".", "")
        built["exported ball", version] = export_fmu(native_ball, root / f"nball{tag}.fmu",
                                                     fmi_version=version)
        built["exported step", version] = export_fmu(step, root / f"nstep{tag}.fmu",
                                                     fmi_version=version)
    return built


def impacts(n, h0=H0, e=E, g=G):
    """Impact times t_k and the speeds v_k just after them (closed form)."""
    t = math.sqrt(2 * h0 / g)
    v = g * t
    times, speeds = [], []
    for _ in range(n):
        v *= e
        times.append(t)
        speeds.append(v)
        t += 2 * v / g
    return np.array(times), np.array(speeds)


def height(t, h0=H0, e=E, g=G, n=40):
    """Closed-form height of the ball at the times t."""
    tk, vk = impacts(n, h0, e, g)
    h = h0 - g * t ** 2 / 2
    for k in range(n):
        after = t >= tk[k]
        h = np.where(after, vk[k] * (t - tk[k]) - g * (t - tk[k]) ** 2 / 2, h)
    return h


def first_of_pairs(events):
    """Each impact is two events (the indicator h reaches 0, and becomes positive again
    just after, once the ball climbs): the first of each pair."""
    ev = np.asarray(events)
    return ev[np.r_[True, np.diff(ev) > 1e-6]]


def ball_model(path, **parameters):
    m = Model("with_ball")
    m.ball = import_fmu(path, **parameters)
    return m


# ------------------------------------------------------------------ state events

@pytest.mark.parametrize("version", VERSIONS)
def test_ball_fmu_bounces_at_the_closed_form_times(fmus, version):
    res = simulate(ball_model(fmus["ball", version]), stop_time=3.0, interval=0.01, rtol=1e-10,
                   atol=1e-12)
    tk, vk = impacts(6)
    hits = first_of_pairs(res.events)
    assert len(hits) == 6
    # Measured at rtol 1e-10: bounce times 6e-10 s, heights 9e-10 m, velocities 4e-10
    # relative off the closed form.
    np.testing.assert_allclose(hits, tk, rtol=0, atol=1e-8)
    # Height everywhere (grid points and event points) on the closed-form parabolas.
    assert np.max(np.abs(res["ball.h"] - height(res.time))) < 1e-8
    # The FMU re-initialized its velocity: -e times the impact speed, just after each impact.
    after = [np.flatnonzero(res.time == t)[-1] for t in hits]
    np.testing.assert_allclose(res["ball.v"][after], vk, rtol=1e-8)
    assert np.all(res["ball.height"] == res["ball.h"])


def test_built_reduced_model_carries_the_fmu_events(fmus):
    """build() collects the event handlers too: simulate(build(model)) bounces as well."""
    from acausal import build
    rm = build(ball_model(fmus["ball", "2.0"]))
    assert len(rm.event_handlers) == 1
    res = simulate(rm, stop_time=3.0, interval=0.01, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(first_of_pairs(res.events), impacts(6)[0], rtol=0, atol=1e-8)


@pytest.mark.parametrize("version", VERSIONS)
def test_parameters_reach_the_fmu_and_runs_are_independent(fmus, version):
    m = ball_model(fmus["ball", version])
    res = simulate(m, stop_time=2.0, interval=0.01, rtol=1e-10, atol=1e-12,
                   parameters={"ball.e": 0.5})
    tk, _ = impacts(4, e=0.5)
    np.testing.assert_allclose(first_of_pairs(res.events)[:4], tk, rtol=0, atol=1e-8)
    # The FMU is reset for every run: the same run again gives the same result.
    again = simulate(m, stop_time=2.0, interval=0.01, rtol=1e-10, atol=1e-12,
                     parameters={"ball.e": 0.5})
    np.testing.assert_array_equal(again.time, res.time)
    np.testing.assert_array_equal(again["ball.h"], res["ball.h"])
    # One initial event iteration, then one per event instant.
    assert res["ball.events"][-1] == again["ball.events"][-1] == len(res.events) + 1


@pytest.mark.parametrize("version", ["2.0", "3.0"])
def test_exported_ball_fmu_imported_back(fmus, version):
    res = simulate(ball_model(fmus["exported ball", version]), stop_time=3.0, interval=0.01,
                   rtol=1e-10, atol=1e-12)
    tk, vk = impacts(6)
    np.testing.assert_allclose(first_of_pairs(res.events)[:6], tk, rtol=0, atol=1e-8)
    assert np.max(np.abs(res["ball.ball.h"] - height(res.time))) < 1e-8


# ------------------------------------------------------------------ time events

@pytest.mark.parametrize("version", VERSIONS)
def test_step_fmu_time_event_is_exact(fmus, version):
    m = Model("with_step")
    m.step = import_fmu(fmus["step", version])
    res = simulate(m, stop_time=1.0, interval=0.01)
    assert res.events == [0.5]
    k = np.flatnonzero(res.time == 0.5)
    assert len(k) == 2                                # before and after the event
    assert res["step.y"][k[0]] == 0.0 and res["step.y"][k[1]] == 1.0
    assert np.all(res["step.y"][res.time < 0.5] == 0.0)
    assert np.all(res["step.y"][res.time > 0.5] == 1.0)
    # x integrates the step: x = max(0, t - 0.5).
    assert np.max(np.abs(res["step.x"] - np.maximum(0.0, res.time - 0.5))) < 1e-10


@pytest.mark.parametrize("version", VERSIONS)
def test_step_fmu_time_event_off_the_output_grid(fmus, version):
    m = Model("with_step")
    m.step = import_fmu(fmus["step", version], T=0.123456789)
    res = simulate(m, stop_time=1.0, interval=0.1)
    assert res.events == [0.123456789]
    assert np.max(np.abs(res["step.x"] - np.maximum(0.0, res.time - 0.123456789))) < 1e-10


@pytest.mark.parametrize("version", VERSIONS)
def test_terminate_simulation_ends_the_run(fmus, version):
    m = Model("with_step")
    m.step = import_fmu(fmus["step", version], t_stop=0.75)
    res = simulate(m, stop_time=1.0, interval=0.01)
    assert res.time[-1] == 0.75 and res.events == [0.5, 0.75]
    assert res.statistics["terminated"] == {"time": 0.75, "by": m.step.fmu_events.name}
    assert res["step.x"][-1] == pytest.approx(0.25, abs=1e-10)


@pytest.mark.parametrize("version", VERSIONS)
def test_step_event_requested_by_completed_integrator_step(fmus, version):
    m = Model("with_step")
    m.step = import_fmu(fmus["step", version], T=10.0, t_poll=0.3)
    res = simulate(m, stop_time=1.0, interval=0.01)
    # The first output point at or after 0.3 s (0.01 * 30 rounds to just above 0.3).
    t_event = res.time[np.searchsorted(res.time, 0.3)]
    assert res.events == [t_event] and t_event - 0.3 < 1e-15
    assert np.all(res["step.y"][res.time > t_event] == 1.0)
    assert np.all(res["step.y"][res.time < t_event] == 0.0)
    assert np.max(np.abs(res["step.x"] - np.maximum(0.0, res.time - t_event))) < 1e-10


@pytest.mark.parametrize("version", ["2.0", "3.0"])
def test_exported_step_fmu_time_event(fmus, version):
    m = Model("with_step")
    m.step = import_fmu(fmus["exported step", version])
    res = simulate(m, stop_time=1.0, interval=0.01)
    assert res.events == [0.5]
    expected = np.where(res.time < 0.5, 0.0, 2.0)
    at_event = np.nonzero(res.time == 0.5)[0]
    assert len(at_event) == 2
    expected[at_event[0]] = 0.0   # the left limit, before the FMU's time event
    np.testing.assert_array_equal(res["step.y"], expected)


# ------------------------------------------------------------------ with native events

@pytest.mark.parametrize("version", VERSIONS)
def test_fmu_events_next_to_native_events(fmus, version):
    """An imported ball (h0 = 1 m), a native ball (h0 = 0.6 m) and a native threshold
    watching the imported ball's height: every event is located, and the FMU is in event
    mode at every event of the model, its own or not."""
    m = Model("mixed")
    m.ball = import_fmu(fmus["ball", version])
    m.native = BouncingBall(h=0.6, v=0.0)
    m.watch = Threshold(t_below=-1.0)
    connect(m.ball.height, m.watch.u)
    # (The native ball's impacts accumulate at 9 sqrt(2 h0 / g) = 3.15 s.)
    res = simulate(m, stop_time=2.5, interval=0.01, rtol=1e-10, atol=1e-12)
    assert np.max(np.abs(res["ball.h"] - height(res.time))) < 1e-8
    assert np.max(np.abs(res["native.h"] - height(res.time, h0=0.6))) < 1e-8
    events = np.array(res.events)
    for h0 in (1.0, 0.6):
        tk, _ = impacts(12, h0=h0)
        tk = tk[tk < 2.5]
        nearest = events[np.abs(events[:, None] - tk[None, :]).argmin(axis=0)]
        np.testing.assert_allclose(nearest, tk, rtol=0, atol=1e-8)
    # The native event on the FMU's output: the ball first falls below 0.5 m at
    # sqrt(2 (h0 - 0.5) / g).
    first = math.sqrt(2 * (H0 - 0.5) / G)
    k = np.searchsorted(res.time, first + 0.01)
    assert res["watch.t_below"][k] == pytest.approx(first, abs=1e-8)
    assert res["ball.events"][-1] == len(res.events) + 1


# ------------------------------------------------------------------ co-simulation master

@pytest.mark.parametrize("version", VERSIONS)
def test_ball_fmu_bounces_under_the_cosimulation_master(fmus, version):
    """The master integrates a Model Exchange FMU with its events (CVode roots of the
    indicator, the FMU's event iteration re-initializing v): heights at the communication
    points on the closed-form parabolas."""
    from acausal.fmi.cosim import cosimulate
    res = cosimulate({"ball": fmus["ball", version]}, [], stop_time=3.0, step=0.01,
                     interfaces={"ball": "me"}, tolerance=1e-10)
    # Measured 2.1e-7 m (fmpy's CVode: absolute tolerance rtol * nominal, roots located
    # to its own tolerance).
    assert np.max(np.abs(res["ball.h"] - height(res.time))) < 1e-6
    # One event iteration per impact (and none else) in the 3 s: six impacts, each seen
    # as the root and as the indicator leaving zero.
    assert res["ball.events"][-1] == 2 * len(impacts(6)[0][impacts(6)[0] < 3.0])


@pytest.mark.parametrize("version", VERSIONS)
def test_step_fmu_time_event_under_the_cosimulation_master(fmus, version):
    """nextEventTime inside a communication step: the output steps there and its integral
    x grows from exactly T."""
    from acausal.fmi.cosim import cosimulate
    res = cosimulate({"step": fmus["step", version]}, [], stop_time=1.0, step=0.1,
                     interfaces={"step": "me"}, tolerance=1e-10,
                     parameters={"step.T": 0.4321})
    assert np.all(res["step.y"][res.time < 0.4321] == 0.0)
    assert np.all(res["step.y"][res.time > 0.4321] == 1.0)
    after = res.time > 0.4321
    np.testing.assert_allclose(res["step.x"][after], res.time[after] - 0.4321, atol=1e-9)


# ------------------------------------------------------------------ sweeps

def test_sweep_of_a_model_with_an_event_fmu(fmus):
    """An imported FMU lives in this process: sweep() runs it here, one run after another
    (saying so), each run as simulate() gives it; other processes are refused by name."""
    import concurrent.futures as cf

    from acausal import ParameterError, sweep

    model = ball_model(fmus["ball", "2.0"])
    with pytest.warns(UserWarning, match="ball.*one after another here"):
        table = sweep(model, parameters={"ball.e": [0.5, 0.8]}, outputs=["ball.v"],
                      stop_time=1.0, interval=0.01, rtol=1e-10, atol=1e-12, reduce="max")
    assert list(table["error"]) == [None, None]
    for e, value in zip([0.5, 0.8], table["ball.v"]):
        # The largest velocity: just after the first impact, e times the impact speed.
        assert abs(value - e * impacts(1)[1][0] / E) < 1e-6
    with cf.ThreadPoolExecutor(2) as pool, pytest.raises(
            ParameterError, match="calls .*fmu_Ball.* cannot be shipped to other processes"):
        sweep(model, parameters={"ball.e": [0.5, 0.8]}, outputs=["ball.v"], executor=pool)


def _watcher(directory):
    """A Co-Simulation FMU integrating its input (x' = u): something to couple to."""
    class Integrate(Component):
        x = Variable(0.0, fixed=True, unit="m.s", description="Integral of the input")

        def __init__(self, **kwargs):
            super().__init__(**kwargs)
            self.u = RealInput("Input", unit="m")

        def equations(self):
            return [der(self.x) == self.u]
    m = Model("watch")
    m.integrate = Integrate()
    m.u = RealInput("Watched signal", unit="m")
    connect(m.u, m.integrate.u)
    return export_fmu(m, Path(directory) / "watch.fmu")


def _ball_with_output(directory):
    """The native ball exported with its height as an output (its FMU can get and set its
    state)."""
    class Ball(BouncingBall):
        def __init__(self, **kwargs):
            super().__init__(**kwargs)
            self.height = RealOutput("Height above the floor", unit="m")

        def equations(self):
            return super().equations() + [self.height == self.h]
    m = Model("oball")
    m.ball = Ball(h=H0, v=0.0)
    m.y = RealOutput("Height", unit="m")
    connect(m.ball.height, m.y)
    return export_fmu(m, Path(directory) / "oball.fmu")


def test_step_rejection_around_the_events_of_model_exchange_fmus(fmus, tmp_path):
    """Steps near the floor change the height by more than the tolerance and are redone.
    The exported ball restores its whole FMU state; the hand-written one (no FMU state)
    only its continuous states, so a step in which it had an event is kept (counted), not
    redone with the event counted twice."""
    from acausal.fmi.cosim import cosimulate
    watcher = _watcher(tmp_path)
    options = dict(stop_time=3.0, step=0.01, tolerance=1e-10, rejection_tolerance=0.5,
                   max_halvings=3)
    kept = cosimulate({"ball": fmus["ball", "2.0"], "watch": watcher},
                      [("ball.height", "watch.u")], interfaces={"ball": "me"}, **options)
    assert kept.statistics["rejected"] > 0 and kept.statistics["not_rejected"] > 0
    hits = impacts(6)[0]
    assert kept["ball.events"][-1] == 2 * len(hits[hits < 3.0])
    assert np.max(np.abs(kept["ball.h"] - height(kept.time))) < 1e-6
    redone = cosimulate({"ball": _ball_with_output(tmp_path), "watch": watcher},
                        [("ball.y", "watch.u")], interfaces={"ball": "me"}, **options)
    assert redone.statistics["rejected"] > 0 and redone.statistics["not_rejected"] == 0
    assert np.max(np.abs(redone["ball.ball.h"] - height(redone.time))) < 1e-6
