"""The shortening of differences along chains of solved positions (structure.paths).

A link across a loop of a network with relative states measures the difference of two
chains of positions; rewritten, it depends on the states around its loop only.
"""

import sys
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

import acausal.reduced as reduced
from acausal import build
from acausal.structure.paths import shorten_differences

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
    new, rewritten = shorten_differences(v, vdef)
    assert rewritten == 1
    assert [ca.depends_on(new[4], s) for s in (x1, x2, x3, x4, L)] == [
        False, True, True, True, False]
    # Exact: the substituted definitions agree everywhere.
    old_full = ca.substitute_inplace([v], [vdef], [v], False)[1][0]
    new_full = ca.substitute_inplace([v], [new], [v], False)[1][0]
    f = ca.Function("f", [ca.vertcat(x1, x2, x3, x4, L)], [old_full - new_full])
    rng = np.random.default_rng(0)
    for _ in range(5):
        assert np.max(np.abs(np.array(f(rng.normal(size=5))))) < 1e-12


def test_links_with_sign_and_scaled_terms():
    """b := -(a) + x2/2 style links: signs accumulate, constant factors are kept."""
    x1, x2, x3 = (ca.SX.sym(n) for n in ("x1", "x2", "x3"))
    a, b, c, d = (ca.SX.sym(n) for n in "abcd")
    v = _column(a, b, c, d)
    vdef = _column(x1, x2 / 2 - a, b - 3 * x3, c - b)
    new, rewritten = shorten_differences(v, vdef)
    assert rewritten == 1 and not ca.depends_on(new[3], ca.vertcat(x1, x2))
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
    new, rewritten = shorten_differences(v, vdef)
    assert rewritten == 0 and new is vdef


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
    monkeypatch.setattr(reduced, "shorten_differences", lambda v, vdef: (vdef, 0))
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
    new, rewritten = shorten_differences(v, 2 * x)
    assert rewritten == 0
