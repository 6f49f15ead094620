"""simulate(compile=True): the dynamics as compiled C, cached on disk by structure."""

import os
import shutil
import sys
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

if shutil.which(os.environ.get("CC", "cc")) is None and shutil.which("gcc") is None:
    pytest.skip("compile=True needs a C compiler", allow_module_level=True)

from acausal import SimulationError, simulate  # noqa: E402
from acausal import compiled as compiled_module  # noqa: E402
from acausal.compiled import compiled_dae  # noqa: E402
from acausal.integrator_oracle import JACOBIAN_OUTPUTS  # noqa: E402
from acausal.reduced import reduced_model  # noqa: E402
from library.examples import msl_hybrid, msl_rotational  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
from models import lattice  # noqa: E402


@pytest.fixture(autouse=True)
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv("ACAUSAL_CACHE", str(tmp_path / "cache"))
    return tmp_path / "cache" / "compiled"


def _dae():
    """x' = (x1, -p0 x0 - p1 x1, sin(t) x2^2) in casadi's integrator scheme."""
    t, x, z, p, u = (ca.SX.sym(n, k) for n, k in (("t", 1), ("x", 3), ("z", 0), ("p", 2),
                                                   ("u", 0)))
    empty = ca.SX(0, 1)
    ode = ca.vertcat(x[1], -p[0] * x[0] - p[1] * x[1], ca.sin(t) * x[2] ** 2)
    return ca.Function("rhs", [t, x, z, p, u], [ode, empty, empty, empty], ca.dyn_in(),
                       ca.dyn_out())


def test_compiled_dae_answers_the_integrators_requests_from_its_library(cache):
    """casadi's integrators ask the DAE for daeF and jacF: the compiled DAE has them as
    compiled functions (not wrapped in MX), equal to the DAE and its Jacobian; one
    library in the cache."""
    f = _dae()
    g = compiled_dae(f)
    names = ca.dyn_in()
    rates = g.factory("daeF", names, ["ode", "alg"])
    jac = g.factory("jacF", names, list(JACOBIAN_OUTPUTS))
    assert rates.class_name() == jac.class_name() == "External"
    t, x, z, p, u = f.sx_in()
    exact = ca.Function("exact", [t, x, p], [ca.jacobian(f(t, x, z, p, u)[0], x)])
    rng = np.random.default_rng(1)
    for _ in range(3):
        t0, x0, p0 = rng.normal(), rng.normal(size=3), rng.normal(size=2)
        args = [t0, x0, [], p0, []]
        for out in (g(*args)[0], rates(*args)[0]):
            assert np.allclose(np.array(out), np.array(f(*args)[0]), rtol=1e-14, atol=0)
        assert np.allclose(np.array(jac(*args)[0]), np.array(exact(t0, x0, p0)),
                           rtol=1e-14, atol=0)
    assert len(list(cache.glob("*.so"))) == 1


def test_compiled_dae_integrates_as_the_original(cache):
    """An integrator over the compiled x' = -p x integrates it exactly."""
    t, x, z, p, u = (ca.SX.sym(n, k) for n, k in (("t", 1), ("x", 2), ("z", 0), ("p", 1),
                                                   ("u", 0)))
    empty = ca.SX(0, 1)
    dae = ca.Function("dae", [t, x, z, p, u], [-p * x, empty, empty, empty], ca.dyn_in(),
                      ca.dyn_out())
    F = ca.integrator("F", "cvodes", compiled_dae(dae), 0.0, [1.0],
                      {"abstol": 1e-12, "reltol": 1e-12})
    assert np.allclose(np.array(F(x0=[1.0, -2.0], p=0.5)["xf"]).ravel(),
                       np.array([1.0, -2.0]) * np.exp(-0.5), rtol=1e-9)


def test_second_use_loads_the_cached_library(cache, monkeypatch):
    compiled_dae(_dae())
    monkeypatch.setattr(compiled_module, "_build",
                        lambda *a: pytest.fail("compiled again instead of loading the cache"))
    compiled_dae(_dae())


@pytest.mark.parametrize("make", [msl_rotational.first, msl_hybrid.brake])
def test_simulate_compiled_equals_the_virtual_machine(make, cache):
    model = make()
    exp = model.experiment
    options = dict(stop_time=exp.stop_time, interval=exp.interval, rtol=1e-8, atol=1e-10)
    ref = simulate(model, **options)
    res = simulate(model, compile=True, **options)
    assert np.array_equal(ref.time, res.time)
    for name in ref.names:
        assert np.allclose(res[name], ref[name], rtol=1e-9, atol=1e-12), name
    assert list(cache.glob("*.so"))


def test_missing_compiler_is_a_simulation_error(monkeypatch):
    monkeypatch.setenv("CC", "no-such-compiler-here")
    with pytest.raises(SimulationError, match="compile=True needs a C compiler"):
        simulate(msl_rotational.first(), stop_time=0.1, compile=True)


def test_failed_compile_leaves_nothing_in_the_cache(cache, monkeypatch):
    monkeypatch.setattr(compiled_module, "FLAGS", ("-fPIC", "-shared", "--no-such-flag"))
    with pytest.raises(SimulationError, match="compiling rhs failed"):
        compiled_dae(_dae())
    assert not list(cache.glob("*.so")) and not list(cache.iterdir())


def test_reduced_model_pickles_without_its_run_caches(cache):
    """A sweep ships the reduced model to workers: after compiled runs (whose external
    functions do not pickle) it still pickles, and the copy simulates the same."""
    import pickle

    from acausal.reduced import reduced_model
    rm = reduced_model(msl_rotational.first())
    ref = simulate(rm, stop_time=0.5, compile=True)
    with ca.global_pickle_context():
        payload = pickle.dumps(rm)
    with ca.global_unpickle_context():
        copy = pickle.loads(payload)
    assert "services" not in copy.__dict__
    assert np.array_equal(simulate(copy, stop_time=0.5)["inertia1.w"], ref["inertia1.w"])


def test_corrupt_cached_library_is_a_simulation_error(cache):
    compiled_dae(_dae())
    (library,) = cache.glob("*.so")
    library.write_bytes(b"not a shared library")
    with pytest.raises(SimulationError, match="cannot load the compiled rhs.*delete it"):
        compiled_dae(_dae())


def test_compiled_lattice_equals_the_virtual_machine(cache):
    """A lattice in MSL's relative states, compiled with the Jacobian through its
    differences of chains (acausal.structure.paths.PathJacobian)."""
    model = lattice(6, 5)
    assert reduced_model(model).path_jacobian is not None
    ref = simulate(model, stop_time=0.2, interval=1e-3)
    res = simulate(model, stop_time=0.2, interval=1e-3, compile=True)
    for name in ("mass_0_0.s", "link3.s_rel", "mass_5_4.v"):
        assert np.allclose(res[name], ref[name], rtol=1e-9, atol=1e-12), name
