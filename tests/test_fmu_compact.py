"""Compact code generation for FMUs: alike elements through one shared function in a loop."""

import os
import re
import shutil

import casadi as ca
import numpy as np
import pytest

from acausal import Model, RealInput, RealOutput, connect
from acausal.fmi import compact
from acausal.fmi.compact import compact_function, equal_at_random_points
from acausal.fmi.export import _CODEGEN_OPTIONS, _model_functions
from acausal.reduced import reduced_model
from library import translational as tr


def chain(n, c=1e4, d=1.0):
    """n masses of 1 kg tied by spring-dampers, the last one displaced by 5 cm."""
    model = Model(f"chain{n}")
    model.fixed = tr.Fixed()
    previous = model.fixed.flange
    for i in range(1, n + 1):
        spring = model.add(f"spring{i}", tr.SpringDamper(c=c, d=d))
        mass = model.add(f"mass{i}", tr.Mass(m=1.0, s=0.1 * i + (0.05 if i == n else 0.0),
                                             v=0.0))
        connect(previous, spring.flange_a)
        connect(spring.flange_b, mass.flange_a)
        previous = mass.flange_b
    return model


def mixed(n):
    """Segments alternating between a spring-damper and a parallel spring and damper, a
    force input on the last mass and its position as output."""
    model = Model(f"mixed{n}")
    model.fixed = tr.Fixed()
    previous = model.fixed.flange
    for i in range(1, n + 1):
        mass = model.add(f"mass{i}", tr.Mass(m=1.0 + 0.1 * (i % 3), s=0.1 * i, v=0.0))
        if i % 2:
            link = model.add(f"link{i}", tr.SpringDamper(c=1e3, d=2.0))
            connect(previous, link.flange_a)
            connect(link.flange_b, mass.flange_a)
        else:
            spring = model.add(f"spring{i}", tr.Spring(c=2e3))
            damper = model.add(f"damper{i}", tr.Damper(d=1.0))
            connect(previous, spring.flange_a)
            connect(previous, damper.flange_a)
            connect(spring.flange_b, mass.flange_a)
            connect(damper.flange_b, mass.flange_a)
        previous = mass.flange_b
    model.force = tr.Force()
    model.sensor = tr.PositionSensor()
    model.f = RealInput("Force on the last mass", unit="N")
    model.x = RealOutput("Position of the last mass", unit="m")
    connect(model.f, model.force.f)
    connect(model.force.flange, previous)
    connect(previous, model.sensor.flange)
    connect(model.sensor.s, model.x)
    return model


@pytest.fixture
def compact_everything(monkeypatch):
    """Compact every function with at least one instruction (small models included)."""
    monkeypatch.setattr(compact, "MIN_INSTRUCTIONS", 1)


@pytest.mark.parametrize("build", [lambda: chain(40), lambda: mixed(40)],
                         ids=["chain", "mixed"])
def test_compact_functions_equal_unrolled(build, compact_everything):
    rm = reduced_model(build())
    compacted = 0
    for fun in _model_functions(rm):
        if fun.n_instructions() == 0:
            continue
        comp = compact_function(fun, check=False)
        compacted += comp.is_a("MXFunction")
        # Same signature and output sparsity, so the runtime's tables stay valid.
        assert comp.name() == fun.name() and comp.n_in() == fun.n_in()
        for i in range(fun.n_out()):
            assert comp.sparsity_out(i) == fun.sparsity_out(i)
        # Values at random points to 1e-9 relative, and forward directional derivatives
        # through the map calls (casadi differentiates the shared functions).
        assert equal_at_random_points(fun, comp, points=3, seed=1)
        assert equal_at_random_points(fun.forward(1), comp.forward(1), points=2, seed=2)
    assert compacted >= 5


def test_mixed_model_groups_each_component_kind(compact_everything):
    """Both kinds of segment are mapped by a few shape functions; little stays unrolled."""
    rm = reduced_model(mixed(40))
    ode = next(f for f in _model_functions(rm) if f.name() == "am_ode")
    graph = compact._Graph(ode)
    plan = compact._plan(graph)
    mapped = sum(plan.mapped.values())
    assert mapped >= 0.8 * len(plan.roots)
    shapes = {plan.key[r] for r in plan.roots if plan.mapped[r]}
    assert 1 <= len(shapes) <= 10


def _generated_c(fun, directory):
    cg = ca.CodeGenerator(f"{fun.name()}.c", dict(_CODEGEN_OPTIONS, verbose=False))
    cg.add(compact_function(fun))
    cg.generate(str(directory) + os.sep)
    with open(os.path.join(directory, f"{fun.name()}.c")) as f:
        return f.read()


def test_generated_c_grows_linearly(tmp_path, compact_everything):
    """The C of a chain has as many functions for 400 masses as for 100 (the ODE and its
    Jacobian: one per shape plus the loops), and every file grows at most linearly."""
    code = {}
    for n in (100, 400):
        directory = tmp_path / str(n)
        directory.mkdir()
        code[n] = {f.name(): _generated_c(f, directory)
                   for f in _model_functions(reduced_model(chain(n)))}
    for name in ("am_ode", "am_jac"):
        functions = [len(re.findall(r"^static int casadi_f\d+\(", code[n][name], re.M))
                     for n in (100, 400)]
        assert functions[0] == functions[1], name
    for name in code[100]:
        ratio = len(code[400][name]) / len(code[100][name])
        assert ratio < 4.4, (name, ratio)   # 4 x the masses: linear, with a constant part


def test_mismatch_falls_back_to_unrolled(monkeypatch, compact_everything):
    rm = reduced_model(chain(20))
    ode = _model_functions(rm)[0]
    monkeypatch.setattr(compact, "equal_at_random_points", lambda *a, **k: False)
    with pytest.warns(RuntimeWarning, match="differs from the unrolled one"):
        assert compact_function(ode) is ode


needs_fmu = pytest.mark.skipif(
    shutil.which(os.environ.get("CC", "cc")) is None and shutil.which("gcc") is None,
    reason="FMU export needs a C compiler")


@needs_fmu
def test_compact_chain_fmu_matches_native(tmp_path, compact_everything):
    """A chain exported with every function compacted simulates in fmpy (Model Exchange
    and Co-Simulation) within 1e-5 of each signal's range of the native simulation."""
    pytest.importorskip("fmpy")
    from acausal.fmi import check_fmu, export_fmu
    model = chain(30)
    path = export_fmu(model, tmp_path / "chain30.fmu")
    check = check_fmu(path, model=model, stop_time=0.5)
    assert check.ok, check.problems
    assert check.worst("ModelExchange")[1] < 1e-5
    assert check.worst("CoSimulation")[1] < 1e-5


def test_initial_dependencies_are_local():
    """Through the sparse initial system, the relative state of a spring depends on the
    start positions of its own two masses only (in x alone, every mass before it)."""
    from acausal.fmi.model_description import fmu_layout
    layout = fmu_layout(reduced_model(chain(6)))
    names = {v.vr: v.name for v in layout.variables}
    deps = {names[vr]: {names[d] for d in ds}
            for vr, ds in layout.initial_dependencies.items()}
    starts = {d for d in deps["spring5.s_rel"] if d.startswith("mass") and d.endswith(".s")}
    assert starts == {"mass4.s", "mass5.s"}
    assert deps["der(spring5.s_rel)"] == {"mass4.v", "mass5.v"}


@pytest.mark.parametrize("example", ["coupled_clutches", "friction", "elasto_gap"])
def test_compact_hybrid_functions_equal_unrolled(example, compact_everything, monkeypatch):
    """Event relations, if-else and held values (hybrid MSL examples) rewrite as well;
    groups of two already map, so that these small models exercise the rewrite."""
    from library.examples import msl_hybrid
    monkeypatch.setattr(compact, "MIN_GROUP", 2)
    rm = reduced_model(getattr(msl_hybrid, example)())
    compacted = 0
    for fun in _model_functions(rm):
        comp = compact_function(fun, check=False)
        compacted += comp.is_a("MXFunction")
        assert equal_at_random_points(fun, comp, points=3, seed=3), fun.name()
        assert equal_at_random_points(fun.forward(1), comp.forward(1), seed=4), fun.name()
    assert compacted >= 6


@needs_fmu
def test_compact_hybrid_fmu_matches_native(tmp_path, compact_everything, monkeypatch):
    """The MSL brake with every function compacted (groups of two) agrees with simulate()
    in Model Exchange and Co-Simulation within 3e-5 of each signal's range (the hybrid
    export's own tolerance: events may lie 1e-6 * stop_time apart)."""
    pytest.importorskip("fmpy")
    from acausal.fmi import check_fmu, export_fmu
    from library.examples import msl_hybrid
    monkeypatch.setattr(compact, "MIN_GROUP", 2)
    model = msl_hybrid.brake()
    path = export_fmu(model, tmp_path / "brake.fmu")
    check = check_fmu(path, model, stop_time=2.0, interval=5e-4, tolerance=3e-5)
    assert check.problems == []
    for interface in ("ModelExchange", "CoSimulation"):
        assert check.worst(interface)[1] < 3e-5, interface


def test_chain_recurrences_become_mapaccum_calls(compact_everything):
    """The absolute positions summed along a chain are found as recurrences (no component
    names involved): little of the chain's variables stays unrolled, and the compact
    function equals the unrolled one, derivatives included."""
    rm = reduced_model(chain(60))
    for fun in _model_functions(rm):
        if fun.name() not in ("am_vars", "am_vars_fwd"):
            continue
        plan = compact._plan(compact._Graph(fun))
        assert plan.units and all(len(u.steps) >= compact.MIN_GROUP for u in plan.units)
        unrolled = [r for r in plan.roots if not plan.mapped[r] and r not in plan.unit_of]
        assert len(unrolled) < 0.05 * len(plan.roots), fun.name()
        comp = compact_function(fun, check=False)
        assert equal_at_random_points(fun, comp, points=3, seed=5), fun.name()
        assert equal_at_random_points(fun.forward(1), comp.forward(1), seed=6), fun.name()


def _recurrence(n):
    """x_k = x_{k-1} * a_k + b_k and y_k = sin(x_k) + y_{k-1} (two trees per step), and a
    Fibonacci-like z_k = z_{k-1} + z_{k-2} / a_k that reads two steps back."""
    a, b = ca.SX.sym("a", n), ca.SX.sym("b", n)
    x, y, z = [ca.SX(0.5)], [ca.SX(0.0)], [ca.SX(1.0), ca.SX(1.0)]
    for k in range(n):
        x.append(x[-1] * a[k] + b[k])
        y.append(ca.sin(x[-1]) + y[-1] * 0.9)
        z.append(z[-1] + z[-2] / a[k])
    return ca.Function("rec", [a, b], [ca.vertcat(*x[1:]), ca.vertcat(*y[1:]),
                                       ca.vertcat(*z[2:])])


def test_recurrence_equals_unrolled(compact_everything):
    """x and y become one unit each (y uses x but does not feed it); z, reading two steps
    back, stays unrolled; the result is the unrolled function's."""
    fun = _recurrence(200)
    plan = compact._plan(compact._Graph(fun))
    assert len(plan.units) == 2 and all(len(u.steps) >= 190 for u in plan.units)
    comp = compact_function(fun, check=False)
    assert comp.is_a("MXFunction")
    assert equal_at_random_points(fun, comp, points=3, seed=7)
    assert equal_at_random_points(fun.forward(1), comp.forward(1), seed=8)


def test_gather_slices_and_interleaved_runs():
    """Gathers (runs, a period of interleaved runs, reversed, irregular and repeated
    indices, several sources) give the values at their references."""
    rng = np.random.default_rng(0)
    data = [rng.uniform(size=500), rng.uniform(size=300)]
    sources = [ca.MX(ca.DM(d)) for d in data]
    cases = [
        [(0, k) for k in range(400)],
        [(k % 3 == 2, (7 * (k // 3) + k % 3) % 300) for k in range(900)],
        [(0, 499 - k) for k in range(100)] + [(1, 5)] * 40 + [(1, 3 * k) for k in range(50)],
        [(int(s), int(k)) for s, k in zip(rng.integers(0, 2, 300), rng.integers(0, 300, 300))],
    ]
    for refs in cases:
        expected = [data[s][k] for s, k in refs]
        got = ca.evalf(compact._gather(sources, refs)).full().ravel()
        assert np.array_equal(got, expected)
