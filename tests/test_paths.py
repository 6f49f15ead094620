"""The shortening of differences along chains of solved positions (structure.paths).

A link across a loop of a network with relative states measures the difference of two
chains of positions; rewritten, it depends on the states around its loop only.
"""

import sys
from dataclasses import replace
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

import acausal.reduced as reduced
import acausal.structure.paths as paths_module
from acausal import build, connect, simulate
from acausal.reduced import reduced_model
from acausal.inputs import InputSignals
from acausal.simulation import _setup
from library import translational as tr
from library.examples.textbook import HardeningSpring
from acausal.structure.paths import NO_DIFFERENCES, shorten_differences

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
from models import lattice  # noqa: E402


def _column(*exprs):
    return ca.vertcat(*exprs)


def test_difference_of_two_branches_keeps_only_their_paths():
    """a := x1 + L; b := a + x2; c := b + x3; e := a - x4; d := c - e  ->  x2 + x3 + x4."""
    x1, x2, x3, x4, L = (ca.SX.sym(n) for n in ("x1", "x2", "x3", "x4", "L"))
    a, b, c, e, d = (ca.SX.sym(n) for n in "abced")
    v = _column(a, b, c, e, d)
    vdef = _column(x1 + L, a + x2, b + x3, a - x4, c - e)
    new, differences = shorten_differences(v, vdef)
    assert differences.shortened == 1
    assert [ca.depends_on(new[4], s) for s in (x1, x2, x3, x4, L)] == [
        False, True, True, True, False]
    # Exact: the substituted definitions agree everywhere.
    old_full = ca.substitute_inplace([v], [vdef], [v], False)[1][0]
    new_full = ca.substitute_inplace([v], [new], [v], False)[1][0]
    f = ca.Function("f", [ca.vertcat(x1, x2, x3, x4, L)], [old_full - new_full])
    rng = np.random.default_rng(0)
    for _ in range(5):
        assert np.max(np.abs(np.array(f(rng.normal(size=5))))) < 1e-12


def test_a_difference_beyond_max_steps_is_read_not_rewritten():
    """a := x0; b_k := b_(k-1) + x_k (70 links); e := a - y; d := b_70 - e: the common
    part is 71 definitions up, beyond MAX_STEPS: d stays as written, and its combination
    (x_1 + ... + x_70 + y) is what Differences reports."""
    n = paths_module.MAX_STEPS + 6
    x, y = ca.SX.sym("x", n + 1), ca.SX.sym("y")
    b, e, d = ca.SX.sym("b", n + 1), ca.SX.sym("e"), ca.SX.sym("d")
    v = ca.vertcat(b, e, d)
    vdef = ca.vertcat(x[0], *[b[k - 1] + x[k] for k in range(1, n + 1)], b[0] - y, b[n] - e)
    new, differences = shorten_differences(v, vdef)
    assert differences.shortened == 0 and differences.rows == [n + 2]
    assert ca.is_equal(new[n + 2], vdef[n + 2])
    combination = ca.mtimes(differences.coefficients, differences.terms)
    point = np.arange(1.0, n + 3.0)
    f = ca.Function("f", [ca.vertcat(x, y)], [combination])
    assert float(f(point)) == pytest.approx(point[1:n + 1].sum() + point[-1], rel=1e-15)


def test_links_with_sign_and_scaled_terms():
    """b := -(a) + x2/2 style links: signs accumulate, constant factors are kept."""
    x1, x2, x3 = (ca.SX.sym(n) for n in ("x1", "x2", "x3"))
    a, b, c, d = (ca.SX.sym(n) for n in "abcd")
    v = _column(a, b, c, d)
    vdef = _column(x1, x2 / 2 - a, b - 3 * x3, c - b)
    new, differences = shorten_differences(v, vdef)
    assert differences.shortened == 1 and not ca.depends_on(new[3], ca.vertcat(x1, x2))
    assert float(ca.substitute(new[3], x3, 1.0)) == -3.0


@pytest.mark.parametrize("vdef_of", [
    # No common ancestor: nothing cancels.
    lambda x, v: [x[0], x[1], v[0] - v[1]],
    # A link through a nonlinear definition (2*a is linear, a*a is not).
    lambda x, v: [x[0], v[0] * v[0], v[1] - v[0]],
    # A product of the two ends is not a difference.
    lambda x, v: [x[0], v[0] + x[1], v[1] * v[0]],
])
def test_leaves_what_does_not_cancel(vdef_of):
    x, v = ca.SX.sym("x", 2), ca.SX.sym("v", 3)
    vdef = ca.vertcat(*vdef_of(x, v))
    new, differences = shorten_differences(v, vdef)
    assert differences.shortened == 0 and new is vdef


def _loop_states(rm, nx, ny):
    """For each link of the lattice, the tree links on the path between its two ends."""
    links = []
    for i in range(nx):
        for j in range(ny):
            links.append(((i, j), (i - 1, j) if i > 0 else None))
            if j > 0:
                links.append(((i, j), (i, j - 1)))
    tree = {int(n[4:-6]) for n in rm.state_names if n.endswith(".s_rel")}
    parent = {None: None}
    adjacent = {}
    for k in tree:
        b, a = links[k]
        adjacent.setdefault(a, []).append((b, k))
        adjacent.setdefault(b, []).append((a, k))
    stack = [None]
    while stack:
        node = stack.pop()
        for other, k in adjacent.get(node, []):
            if other not in parent:
                parent[other] = (node, k)
                stack.append(other)

    def up(node):
        path = []
        while parent[node] is not None:
            node, k = parent[node]
            path.append(k)
        return path

    loops = {}
    for k, (b, a) in enumerate(links):
        pb, pa = up(b), up(a)
        while pb and pa and pb[-1] == pa[-1]:
            pb.pop(), pa.pop()
        loops[k] = set(pb) | set(pa)
    return loops


def test_lattice_elongations_depend_on_their_loops_only():
    """Every link's elongation in the reduced model of a 5x4 lattice depends on the tree
    elongations around its loop and on nothing else among the states."""
    nx, ny = 5, 4
    rm = build(lattice(nx, ny))
    assert rm.statistics["shortened"] > 0
    loops = _loop_states(rm, nx, ny)
    index = {n: k for k, n in enumerate(rm.names)}
    state = {n: k for k, n in enumerate(rm.state_names)}
    for k, loop in loops.items():
        expr = rm.vars[index[f"link{k}.s_rel"]]
        uses = {int(n[4:-6]) for n in rm.state_names if n.endswith(".s_rel")
                and ca.depends_on(expr, rm.x[state[n]])}
        assert uses == loop, f"link{k}"


def test_lattice_dynamics_are_unchanged(monkeypatch):
    """The shortened model's rates equal those of the model built without the pass
    (to rounding) at random states, and its Jacobian has fewer nonzeros."""
    model = lattice(6, 5)
    short = build(model)
    monkeypatch.setattr(reduced, "shorten_differences", lambda v, vdef: (vdef, NO_DIFFERENCES))
    long = build(lattice(6, 5))
    assert short.state_names == long.state_names
    rng = np.random.default_rng(1)
    rates = [ca.Function("f", [rm.x, rm.p], [rm.ode]) for rm in (short, long)]
    for _ in range(5):
        x = rng.normal(scale=1e-2, size=short.nx)
        a, b = (np.array(f(x, short.parameter_values)).ravel() for f in rates)
        assert np.max(np.abs(a - b)) <= 1e-12 * (1 + np.max(np.abs(b)))
    nnz = [ca.jacobian_sparsity(rm.ode, rm.x).nnz() for rm in (short, long)]
    assert nnz[0] < nnz[1]


def test_definitions_using_no_solved_variable():
    x = ca.SX.sym("x", 3)
    v = ca.SX.sym("v", 3)
    new, differences = shorten_differences(v, 2 * x)
    assert len(differences) == 0


def _loopy(nx=6, ny=5):
    """A lattice with scaled relative states (``s_nominal``), a nonlinear gap across a loop
    (events, and a Jacobian that depends on the elongations) and a force step."""
    model = lattice(nx, ny)
    model.gap = tr.ElastoGap(c=5e3, d=2.0, s_rel0=-0.002, n=1.5, s_nominal=1e-3)
    connect(model.mass_0_0.flange_b, model.gap.flange_a)
    connect(model.gap.flange_b, getattr(model, f"mass_{nx - 1}_{ny - 1}").flange_a)
    model.push = tr.ForceStep(step_force=5.0, start_time=0.05)
    connect(model.push.flange, getattr(model, f"mass_{nx - 2}_{ny - 1}").flange_a)
    return model


def _implicit(nx=6, ny=5):
    """A lattice with a hardening spring in series with a linear one across it: the node
    between them has no mass, its position an implicit algebraic variable (idas)."""
    model = lattice(nx, ny)
    model.soft = tr.Spring(c=2e3)
    model.hard = HardeningSpring(c=1e3, c3=1e7)
    connect(model.mass_0_0.flange_b, model.soft.flange_a)
    connect(model.soft.flange_b, model.hard.flange_a)
    connect(model.hard.flange_b, getattr(model, f"mass_{nx - 1}_{ny - 1}").flange_a)
    return model


MODELS = [lambda: lattice(5, 4), _loopy, _implicit]
IDS = ["lattice", "gap", "implicit"]


@pytest.mark.parametrize("make", MODELS, ids=IDS)
def test_path_jacobian_is_the_jacobian(make):
    """The Jacobian by the chain rule through the differences has casadi's values (to
    rounding) at random states, and its sparsity less cancelled terms."""
    rm = build(make())
    assert rm.path_jacobian is not None
    y = ca.vertcat(rm.x, rm.z)
    ours = rm.path_jacobian.jacobians(y)
    theirs = [ca.jacobian(rm.ode, y), ca.jacobian(rm.alg, y)]
    args = [rm.t, rm.x, rm.z, rm.u, rm.p, rm.d]
    f = ca.Function("f", args, ours + theirs)
    rng = np.random.default_rng(2)
    for _ in range(4):
        point = [rng.uniform(0, 1), rng.normal(scale=3e-3, size=rm.nx), rng.normal(
            size=rm.nz), np.zeros(rm.u.numel()), rm.parameter_values, rm.d_start]
        values = [np.array(m.full()) for m in f(*point)]
        for a, b in zip(values[:2], values[2:]):
            assert np.max(np.abs(a - b), initial=0.0) <= 1e-12 * (
                1 + np.max(np.abs(b), initial=0.0))
    # Within casadi's: terms that cancel in a sum along two paths are no entries of ours.
    for a, b in zip(ours, theirs):
        assert a.sparsity().is_subset(b.sparsity()) and a.nnz() >= 0.99 * b.nnz()


def _served(rm):
    return [integrator.oracle is not None and integrator.oracle.served
            for setup in rm.services.entries("simulation set-ups")
            for integrator in setup.integrators.values()]


def _solver_daes(rm):
    """The DAE dicts simulate() gives its integrators: continuous (parameters as
    arguments; here also the discretes, held constant) and, for a hybrid model, over
    scaled time (parameters, discretes, t_a, h)."""
    setup = _setup(rm, InputSignals(rm))
    daes = [{"x": setup.xi, "z": rm.z, "p": ca.vertcat(rm.p, rm.d), "t": rm.t,
             "ode": setup.ode, "alg": setup.alg, "jac": setup.jacobian(rm)}]
    if setup.hybrid is not None:
        daes.append(dict(setup.hybrid.dae, z=rm.z, alg=setup.hybrid.dae.get("alg", rm.alg)))
    return daes


@pytest.mark.parametrize("make", MODELS, ids=IDS)
def test_solver_jacobians_are_the_jacobian(make):
    """The Jacobian blocks the integrators get (in the solver's order and scaling, over
    scaled time for hybrid runs) equal casadi's Jacobian of the dynamics they integrate,
    to rounding, at random points."""
    rm = reduced_model(make())
    simulate(rm, 0.1, interval=1e-2)   # builds the hybrid functions where there are events
    rng = np.random.default_rng(4)
    for dae in _solver_daes(rm):
        x, z = dae["x"], dae["z"]
        theirs = [ca.jacobian(e, v) for v in (x, z) for e in (dae["ode"], dae["alg"])]
        f = ca.Function("f", [dae["t"], x, z, dae["p"]], dae["jac"] + theirs)
        for _ in range(3):
            point = [rng.uniform(), rng.normal(scale=3e-3, size=x.numel()),
                     rng.normal(scale=1e-3, size=z.numel()),
                     rng.uniform(0.5, 2.0, size=dae["p"].numel())]
            values = [np.array(m.full()) for m in f(*point)]
            for a, b in zip(values[:4], values[4:]):
                assert np.max(np.abs(a - b), initial=0.0) <= 1e-12 * (
                    1 + np.max(np.abs(b), initial=0.0))


@pytest.mark.parametrize("make", MODELS, ids=IDS)
def test_integrators_take_the_path_jacobian(make):
    """cvodes (idas with implicit algebraics) takes its Jacobian from the reduced model's
    PathJacobian in continuous and hybrid runs, with parameters folded and as arguments,
    and simulates what it does with casadi's own Jacobian: to 1e-10 of the range where the
    two Jacobians agree bitwise (linear links), to the tolerances' order (rtol 1e-6) where
    rounding differs (a cubic spring's derivative)."""
    rm = reduced_model(make())
    own = replace(rm, path_jacobian=None)
    bound = 1e-5 if rm.nz else 1e-10
    for parameters in (None, {"link0.c": 2e3}, {"link0.c": 3e3}):  # the third: p as argument
        a, b = (simulate(m, 0.2, interval=1e-3, parameters=parameters) for m in (rm, own))
        for name in ("mass_0_0.s", "link3.s_rel", "mass_3_2.v"):
            assert np.max(np.abs(a[name] - b[name])) <= bound * (1 + np.ptp(b[name])), name
    served = _served(rm)
    assert len(served) >= 2 and all(served)
    assert not any(_served(own))
