"""The FMU's Co-Simulation solver for continuous models (acausal/fmi/templates/acausal_fmu.c:
a variable-order BDF/NDF with CVODE's Newton iteration and Jacobian reuse): accuracy against
closed forms at the tolerance asked for, a stiff system in few steps, results independent
of the communication grid, inputs that change at every communication point, the
experiment's tolerance as the default, and the licence the FMU ships with."""

import math
import os
import shutil
import zipfile

import numpy as np
import pytest

fmpy = pytest.importorskip("fmpy")
if shutil.which(os.environ.get("CC", "cc")) is None and shutil.which("gcc") is None:
    pytest.skip("FMU export needs a C compiler", allow_module_level=True)

from fmpy import extract, read_model_description  # noqa: E402
from fmpy.fmi3 import FMU3Slave  # noqa: E402

from acausal import Experiment, Model, RealInput, connect, simulate  # noqa: E402
from acausal.fmi import export_fmu  # noqa: E402
from acausal.fmi.build import binary_problems  # noqa: E402
from library import translational as tr  # noqa: E402

# The damped oscillator m s'' + d s' + c s = 0 from s(0) = S0 at rest:
# s = exp(-SIGMA t) S0 (cos(OMEGA t) + SIGMA / OMEGA sin(OMEGA t)).
M, C, D, S0 = 0.1, 4.0, 0.4, 0.1
SIGMA = D / (2 * M)
OMEGA = math.sqrt(C / M - SIGMA**2)


def exact(t):
    return np.exp(-SIGMA * t) * S0 * (np.cos(OMEGA * t) + SIGMA / OMEGA * np.sin(OMEGA * t))


def oscillator(tolerance=None):
    model = Model("oscillator")
    model.fixed = tr.Fixed()
    model.spring = tr.SpringDamper(c=C, d=D)
    model.mass = tr.Mass(m=M, s=S0, v=0.0)
    connect(model.fixed.flange, model.spring.flange_a)
    connect(model.spring.flange_b, model.mass.flange_a)
    if tolerance is not None:
        model.experiment = Experiment(stop_time=5.0, interval=0.05, tolerance=tolerance)
    return model


def stiff():
    """A 1 kg mass on a 1 N/m spring pulled through a 1 N.s/m damper by a 1e-6 kg mass that
    a constant 1 N drives: eigenvalues near +-1j and -1e6 (an explicit method would need
    steps below 2e-6 s)."""
    model = Model("stiff")
    model.fixed = tr.Fixed()
    model.spring = tr.Spring(c=1.0)
    model.body = tr.Mass(m=1.0, s=0.0, v=0.0)
    model.damper = tr.Damper(d=1.0)
    model.light = tr.Mass(m=1e-6, s=0.0, v=0.0)
    model.force = tr.ConstantForce(f_constant=1.0)
    connect(model.fixed.flange, model.spring.flange_a)
    connect(model.spring.flange_b, model.body.flange_a)
    connect(model.body.flange_b, model.damper.flange_a)
    connect(model.damper.flange_b, model.light.flange_a)
    connect(model.light.flange_b, model.force.flange)
    return model


def driven():
    """A mass on a spring-damper pushed by the input force f."""
    model = Model("driven")
    model.fixed = tr.Fixed()
    model.spring = tr.SpringDamper(c=20.0, d=0.5)
    model.mass = tr.Mass(m=0.5, s=0.0, v=0.0)
    model.force = tr.Force()
    model.f = RealInput("Force on the mass", unit="N")
    connect(model.fixed.flange, model.spring.flange_a)
    connect(model.spring.flange_b, model.mass.flange_a)
    connect(model.force.flange, model.mass.flange_b)
    connect(model.f, model.force.f)
    return model


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    out = tmp_path_factory.mktemp("fmus")
    return {
        "oscillator": export_fmu(oscillator(), out / "oscillator.fmu", fmi_version="3.0"),
        "tight": export_fmu(oscillator(1e-10), out / "tight.fmu", fmi_version="3.0"),
        "stiff": export_fmu(stiff(), out / "stiff.fmu", fmi_version="3.0"),
        "driven": export_fmu(driven(), out / "driven.fmu", fmi_version="3.0"),
    }


class Run:
    """An initialized FMI 3.0 Co-Simulation instance; ``stats`` holds the solver's
    statistics logged at termination."""

    def __init__(self, path, tmp_path, tolerance, inputs=None):
        md = read_model_description(path)
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.log = []
        self.fmu = FMU3Slave(guid=md.instantiationToken,
                             unzipDirectory=extract(path, tmp_path / os.path.basename(path)),
                             modelIdentifier=md.coSimulation.modelIdentifier,
                             instanceName="cs")
        self.fmu.instantiate(loggingOn=True, logMessage=self._log)
        for name, value in (inputs or {}).items():
            self.fmu.setFloat64([self.vr[name]], [value])
        self.fmu.enterInitializationMode(tolerance=tolerance, startTime=0.0)
        self.fmu.exitInitializationMode()
        self.t = 0.0

    def _log(self, env, status, category, message):
        self.log.append(message.decode() if isinstance(message, bytes) else str(message))

    def step(self, h):
        self.fmu.doStep(self.t, h)
        self.t += h

    def get(self, *names):
        return np.array(self.fmu.getFloat64([self.vr[n] for n in names]))

    def finish(self):
        """Terminate and free; the statistics (steps, rejected, Jacobians, LUs, events)."""
        self.fmu.terminate()
        self.fmu.freeInstance()
        text = next(m for m in self.log if "Co-Simulation statistics" in m)
        numbers = [int(w) for w in text.replace("(", " ").split(":")[-1].split()
                   if w.isdigit()]
        return dict(zip(["steps", "rejected", "jacobians", "lus", "events"], numbers,
                        strict=True))


def _trajectory(path, tmp_path, tolerance, h=0.05, stop=5.0):
    run = Run(path, tmp_path, tolerance)
    got = []
    for _ in range(round(stop / h)):
        run.step(h)
        got.append(run.get("mass.s", "mass.v"))
    return np.array(got), run.finish()


@pytest.mark.parametrize("tolerance", [1e-4, 1e-6, 1e-8, 1e-10])
def test_closed_form_at_the_tolerance(fmus, tmp_path, tolerance):
    got, stats = _trajectory(fmus["oscillator"], tmp_path, tolerance)
    t = 0.05 * np.arange(1, len(got) + 1)
    err = np.max(np.abs(got[:, 0] - exact(t))) / S0
    # Global error (over five periods) within a small multiple of the local tolerance, as
    # cvodes' in simulate() (0.5 to 2x the FMU's), and not far below it (the step size
    # follows the tolerance, not a fixed fine grid).
    assert err < 20 * tolerance, err
    assert err > 1e-3 * tolerance, err
    assert stats["rejected"] <= stats["steps"] // 5
    # Higher orders at tighter tolerances: steps grow far slower than 1/tolerance.
    assert stats["steps"] < 150 * (1e-4 / tolerance) ** 0.2, stats


def test_stiff_system_in_few_steps(fmus, tmp_path):
    run = Run(fmus["stiff"], tmp_path, 1e-8)
    got = []
    for _ in range(100):
        run.step(0.1)
        got.append(run.get("body.s", "light.v"))
    stats = run.finish()
    native = simulate(stiff(), stop_time=10.0, interval=0.1, rtol=1e-11, atol=1e-13)
    got = np.array(got)
    # body.s spans 2 m over 1.6 periods; cvodes at the same tolerance is off by 3e-7.
    assert np.max(np.abs(got[:, 0] - native["body.s"][1:])) < 1.5e-6
    assert np.max(np.abs(got[:, 1] - native["light.v"][1:])) < 1.5e-6
    # Explicit stability would need 5e6 steps; the Jacobian and its LU are reused.
    assert stats["steps"] < 2000, stats
    assert stats["jacobians"] <= stats["steps"] // 10, stats
    assert stats["lus"] <= stats["steps"] // 3, stats


def test_results_do_not_depend_on_the_communication_grid(fmus, tmp_path):
    ends = []
    for n in (1, 10, 160):   # steps of 2.5, 0.25 and 2**-6 s: the same end time exactly
        run = Run(fmus["oscillator"], tmp_path / str(n), 1e-8)
        for _ in range(n):
            run.step(2.5 / n)
        ends.append(run.get("mass.s", "mass.v"))
        run.finish()
    # The internal steps pass the communication points; only the interpolation differs,
    # and at the shared end point not even that.
    assert np.array_equal(ends[0], ends[1]) and np.array_equal(ends[0], ends[2])


def test_inputs_changing_at_each_communication_point(fmus, tmp_path):
    h, stop = 0.01, 1.0
    times = h * np.arange(round(stop / h))
    values = np.sin(7.0 * times) + 0.5
    run = Run(fmus["driven"], tmp_path, 1e-9, inputs={"f": values[0]})
    got = []
    for value in values:
        run.fmu.setFloat64([run.vr["f"]], [value])
        run.step(h)
        got.append(run.get("mass.s")[0])
    stats = run.finish()
    # The same zero-order hold natively: a table with a jump at each communication point.
    table = (np.repeat(np.append(times, stop), 2)[1:-1], np.repeat(values, 2))
    native = simulate(driven(), stop_time=stop, interval=h, rtol=1e-11, atol=1e-13,
                      inputs={"f": table})
    # The result has both limits at each jump; the position is continuous.
    ref = np.interp(times + h, native.time, native["mass.s"])
    # mass.s spans 0.2 m; cvodes with the same table at the same tolerance is off by 2.5e-8.
    assert np.max(np.abs(np.array(got) - ref)) < 2e-8
    # At such short communication steps Rodas3 integrates (a BDF restarts at order 1).
    assert stats["steps"] < 40 * len(values), stats


def test_default_tolerance_is_the_experiments(fmus, tmp_path):
    loose, _ = _trajectory(fmus["oscillator"], tmp_path / "a", None)
    tight, _ = _trajectory(fmus["tight"], tmp_path / "b", None)
    t = 0.05 * np.arange(1, len(tight) + 1)
    assert np.max(np.abs(tight[:, 0] - exact(t))) / S0 < 2e-9      # the experiment's 1e-10
    assert 1e-7 < np.max(np.abs(loose[:, 0] - exact(t))) / S0 < 1e-5   # the default 1e-6


def test_licence_and_standalone_binary(fmus, tmp_path):
    with zipfile.ZipFile(fmus["stiff"]) as zf:
        text = zf.read("documentation/licenses/license.txt").decode()
        library = next(n for n in zf.namelist()
                       if n.startswith("binaries/") and n.endswith((".so", ".dylib")))
        zf.extract(library, tmp_path)
    assert "BSD-3-Clause" in text and "BDF" in text and "CasADi" in text
    # The solver adds no dependency: libc and libm only, fmi3* the only exports.
    assert binary_problems(str(tmp_path / library), "fmi3") == []


def test_time_events_of_a_table(tmp_path):
    # A continuous model whose table jumps at 1, 2 and 3 s: steps end on each jump and
    # restart after it; the points before a jump come from the step that ends there.
    from test_combi_time_table import table_driven
    path = export_fmu(table_driven(), tmp_path / "table.fmu", fmi_version="3.0")
    run = Run(path, tmp_path / "x", 1e-8)
    got = []
    for _ in range(400):
        run.step(0.01)
        got.append(run.get("mass.s", "mass.v"))
    run.finish()
    native = simulate(table_driven(), stop_time=4.0, interval=0.01, rtol=1e-11, atol=1e-13)
    t = 0.01 * np.arange(1, 401)
    for k, name in enumerate(("mass.s", "mass.v")):
        err = np.max(np.abs(np.array(got)[:, k] - np.interp(t, native.time, native[name])))
        assert err < 1e-6, (name, err)   # mass.s spans 3 m
