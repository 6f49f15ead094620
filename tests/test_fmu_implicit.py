"""FMU export of a model with a nonlinear algebraic loop (implicit algebraic variables):
results against the native simulation, and an FMU call that fails cleanly, naming the
loop's unknowns, where the loop has no solution."""

import os
import re
import shutil
import zipfile

import numpy as np
import pytest

fmpy = pytest.importorskip("fmpy")
if shutil.which(os.environ.get("CC", "cc")) is None and shutil.which("gcc") is None:
    pytest.skip("FMU export needs a C compiler", allow_module_level=True)

from fmpy import extract, read_model_description, simulate_fmu  # noqa: E402
from fmpy.fmi2 import FMU2Model  # noqa: E402

from acausal import Model, Parameter, connect, start  # noqa: E402
from acausal.fmi import check_fmu, export_fmu  # noqa: E402
from acausal.reduced import reduced_model  # noqa: E402
from library import translational as tr  # noqa: E402
from library.examples.textbook import HardeningSpring  # noqa: E402
from library.translational.interfaces import PartialCompliant  # noqa: E402
from loops import SaturatingSpring, pushed_node  # noqa: E402

C_SOFT, C, C3, M, S0 = 10.0, 4.0, 400.0, 1.0, 0.2


def series_hardening():
    """A mass on a hardening spring in series with a linear spring: the node between the
    springs has no mass, so its position solves ``C_SOFT*x1 = C*x2 + C3*x2**3`` (a cubic)
    at every instant."""
    m = Model("series_hardening")
    m.wall = tr.Fixed()
    m.soft = tr.Spring(c=C_SOFT)
    m.hard = HardeningSpring(c=C, c3=C3)
    m.mass = tr.Mass(m=M, s=S0, v=0.0)
    connect(m.wall.flange, m.soft.flange_a)
    connect(m.soft.flange_b, m.hard.flange_a)
    connect(m.hard.flange_b, m.mass.flange_a)
    return m


def saturating_loop():
    """A massless node held by a saturating spring and pushed by ``k`` times the position
    of a separate oscillator: the node's position solves ``f_max tanh(x/s_sat) = k s(t)``,
    which has no solution once ``|k s(t)| >= f_max``. The oscillator starts at s = 0 with
    v = 1 and w = 1 (amplitude 1), so for k > f_max the loop loses its solution at
    t = asin(f_max / k)."""
    return pushed_node("saturating_loop", SaturatingSpring(f_max=F_MAX), tr.Force(),
                        tr.Mass(m=1.0, s=0.0, v=1.0), k=0.5)


F_MAX = 1.0


class QuadraticSpring(PartialCompliant):
    """A spring that only pulls: ``f = c2 s_rel^2``."""

    c2 = Parameter(1.0, unit="N/m2", description="Quadratic coefficient")

    def equations(self):
        return super().equations() + [self.f == self.c2 * self.s_rel * self.s_rel]


def quadratic_loop():
    """The node of :func:`saturating_loop` held by a :class:`QuadraticSpring`, pushed by
    s(t) = 0.5 cos(t): ``x^2 = s(t)`` loses its solution at t = pi/2, where Newton's
    iterates for a negative right-hand side wander without diverging."""
    # The push's start is a guess away from the double root at 0.
    return pushed_node("quadratic_loop", QuadraticSpring(), tr.Force(s=start(0.5)),
                        tr.Mass(m=1.0, s=0.5, v=0.0), k=1.0)


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    out = tmp_path_factory.mktemp("implicit")
    built = {v: export_fmu(series_hardening(), out / f"series{v[0]}.fmu", fmi_version=v)
             for v in ("2.0", "3.0")}
    for v in ("2.0", "3.0"):
        built["saturating", v] = export_fmu(saturating_loop(), out / f"sat{v[0]}.fmu",
                                            fmi_version=v)
    built["quadratic", "2.0"] = export_fmu(quadratic_loop(), out / "quad2.fmu")
    return built


def test_model_has_implicit_variables():
    assert reduced_model(series_hardening()).nz > 0


@pytest.mark.parametrize("version", ["2.0", "3.0"])
def test_implicit_fmu_matches_native(fmus, version):
    check = check_fmu(fmus[version], series_hardening(), stop_time=3.0, interval=0.01,
                      rtol=1e-10)
    assert check.problems == []
    for interface in ("ModelExchange", "CoSimulation"):
        name, err = check.worst(interface)
        assert err < 1e-5, (interface, name, err)


def test_implicit_fmu_conserves_energy(fmus):
    """Springs and a mass only: kinetic plus both springs' energies stay at the start value,
    with the loop's node solved inside the FMU at every step."""
    names = ["mass.v", "soft.f", "hard.U", "hard.s_rel", "soft.s_rel"]
    res = simulate_fmu(fmus["2.0"], fmi_type="CoSimulation", stop_time=3.0,
                       output_interval=0.01, relative_tolerance=1e-10, output=names)
    # The node is in equilibrium: both springs carry the same force.
    x2 = res["hard.s_rel"]
    assert np.max(np.abs(C_SOFT * res["soft.s_rel"] - (C * x2 + C3 * x2 ** 3))) < 1e-10
    energy = 0.5 * M * res["mass.v"] ** 2 + res["soft.f"] ** 2 / (2 * C_SOFT) + res["hard.U"]
    assert np.ptp(energy) < 1e-7 * energy[0]


def test_implicit_fmu_directional_derivatives(fmus, tmp_path):
    path = fmus["2.0"]
    md = read_model_description(path)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    order = reduced_model(series_hardening()).state_names   # of the continuous states
    states = [vr[n] for n in order]
    ders = [vr[f"der({n})"] for n in order] + [vr["hard.s_rel"]]
    fmu = FMU2Model(guid=md.guid, unzipDirectory=extract(path, tmp_path / "x"),
                    modelIdentifier=md.modelExchange.modelIdentifier, instanceName="d")
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    fmu.newDiscreteStates()
    fmu.enterContinuousTimeMode()
    base = np.array([0.3, 0.15]) if order[0] == "mass.v" else np.array([0.15, 0.3])

    def evaluate(x):
        fmu.setContinuousStates(np.ctypeslib.as_ctypes(np.array(x)), 2)
        return np.array(fmu.getReal(ders))

    for j in range(2):
        evaluate(base)
        seed = [1.0 if k == j else 0.0 for k in range(2)]
        ad = np.array(fmu.getDirectionalDerivative(ders, states, seed))
        up, down = base.copy(), base.copy()
        up[j] += 1e-6
        down[j] -= 1e-6
        fd = (evaluate(up) - evaluate(down)) / 2e-6
        assert np.allclose(ad, fd, rtol=1e-6, atol=1e-8), (j, ad, fd)
    fmu.terminate()
    fmu.freeInstance()


# ------------------------------------------------------------------ a loop without solution

def test_saturating_loop_is_implicit():
    rm = reduced_model(saturating_loop())
    assert rm.nz == 1 and rm.algebraic_names == ["push.s"]


@pytest.mark.parametrize("version", ["2.0", "3.0"])
@pytest.mark.parametrize("interface", ["ModelExchange", "CoSimulation"])
def test_solvable_loop_runs(fmus, version, interface):
    """k = 0.5 < f_max: the node follows x = s_sat atanh(k s / f_max) at every step."""
    res = simulate_fmu(fmus["saturating", version], fmi_type=interface, stop_time=6.0,
                       output_interval=0.01, relative_tolerance=1e-8,
                       output=["mass.s", "push.s"])
    x = 0.1 * np.arctanh(0.5 * res["mass.s"] / F_MAX)
    assert np.max(np.abs(res["push.s"] - x)) < 1e-9
    assert np.max(np.abs(res["mass.s"] - np.sin(res["time"]))) < 1e-4


# fmpy's CVode calls getDerivatives from a ctypes callback, which cannot propagate the
# FMICallException (Python reports it as unraisable); CVode then fails and fmpy raises.
@pytest.mark.filterwarnings("ignore::pytest.PytestUnraisableExceptionWarning")
@pytest.mark.parametrize("version", ["2.0", "3.0"])
@pytest.mark.parametrize("interface", ["ModelExchange", "CoSimulation"])
def test_loop_without_solution_fails_cleanly(fmus, version, interface, capsys):
    """k = 2 > f_max, set through fmpy: the loop loses its solution at t = asin(1/2); the FMU
    reports an error naming the loop's unknown instead of returning Newton's last iterate,
    and fmpy raises. (fmpy's default logger prints the FMU's messages; a logger passed to
    simulate_fmu would be freed while fmpy's FMI 2.0 log proxy still points at it.)"""
    with pytest.raises(Exception, match="status 3 \\(error\\)|right-hand side routine "
                                        "failed"):
        simulate_fmu(fmus["saturating", version], fmi_type=interface, stop_time=2.0,
                     output_interval=0.01, start_values={"gain.k": 2.0},
                     output=["push.s"])
    text = capsys.readouterr().out
    assert "[ERROR]" in text and "did not converge" in text and "push.s" in text, text
    t_fail = float(text.split("did not converge at t=")[1].split(":")[0])
    assert abs(t_fail - np.arcsin(0.5)) < 0.05, text


def test_loop_residual_above_tolerance_is_named(fmus, capsys):
    """Where Newton's iterates stay finite, the message gives the residual that failed."""
    with pytest.raises(Exception, match="fmi2DoStep failed"):
        simulate_fmu(fmus["quadratic", "2.0"], fmi_type="CoSimulation", stop_time=3.0,
                     output_interval=0.01, output=["push.s"])
    text = capsys.readouterr().out
    found = re.search(r"did not converge at t=(\S+): residual 1 of 1 \(an equation in "
                      r"push\.s\) is \S+, above its tolerance", text)
    assert found, text
    assert abs(float(found.group(1)) - np.pi / 2) < 1e-3, text


# ------------------------------------------------------------------ initialization messages

def test_initialization_failure_names_the_variable(fmus, capsys):
    """Started at s = 1 with k = 2 the loop has no solution already in the initial system:
    the error names the loop's unknown by its hierarchical name (the symbol alone is
    ``s``)."""
    with pytest.raises(Exception, match="ExitInitializationMode failed"):
        simulate_fmu(fmus["saturating", "2.0"], fmi_type="CoSimulation", stop_time=1.0,
                     start_values={"gain.k": 2.0, "mass.s": 1.0})
    text = capsys.readouterr().out
    assert re.search(r"initialization of saturating_loop failed: .*\bpush\.s\b", text), text


@pytest.mark.parametrize("model", ["series", "saturating"])
def test_initial_system_is_described_in_variable_names(fmus, model):
    """The runtime names the unknowns and equations of the initial system in its messages
    (acausal_model_data.c): every unknown is a variable of the FMU, every model equation
    says which variables it contains."""
    path = fmus["2.0"] if model == "series" else fmus["saturating", "2.0"]
    names = {v.name for v in read_model_description(path).modelVariables}
    with zipfile.ZipFile(path) as zf:
        data = zf.read("sources/acausal_model_data.c").decode()

    def strings(array):
        body = re.search(rf"{array}\[\d+\] = \{{(.*?)\}};", data, re.DOTALL).group(1)
        return re.findall(r'"((?:[^"\\]|\\.)*)"', body)
    unknowns = strings("am_init_cols")
    assert unknowns and set(unknowns) <= names, set(unknowns) - names
    for row in strings("am_init_rows"):
        if row.startswith("equation"):
            inside = re.fullmatch(r"equation \d+ of the initial system \(in (.*)\)", row)
            assert inside, row
            listed = inside.group(1).split(" and ")[0].split(", ")
            assert set(listed) <= names, row
