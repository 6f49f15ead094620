"""FMU export of a model with a nonlinear algebraic loop (implicit algebraic variables)."""

import os
import shutil

import numpy as np
import pytest

fmpy = pytest.importorskip("fmpy")
if shutil.which(os.environ.get("CC", "cc")) is None and shutil.which("gcc") is None:
    pytest.skip("FMU export needs a C compiler", allow_module_level=True)

from fmpy import extract, read_model_description, simulate_fmu  # noqa: E402
from fmpy.fmi2 import FMU2Model  # noqa: E402

from acausal import Model, connect  # noqa: E402
from acausal.fmi import check_fmu, export_fmu  # noqa: E402
from acausal.simulate import reduced_model  # noqa: E402
from library import translational as tr  # noqa: E402
from library.examples.textbook import HardeningSpring  # noqa: E402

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


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    out = tmp_path_factory.mktemp("implicit")
    return {v: export_fmu(series_hardening(), out / f"series{v[0]}.fmu", fmi_version=v)
            for v in ("2.0", "3.0")}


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
