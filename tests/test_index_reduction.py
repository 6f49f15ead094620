"""Dummy-derivative selection: the greedy bases it relies on, and its errors.

The selection must return the best basis for the state priorities (the greedy optimum of a
matroid): for the transversal matroid (structural priority matching) and for the linear
matroid of the constraint Jacobian (sparse elimination by priority level, used when the
structural choice is numerically singular). Both are checked against their defining
property on random matrices: a basis is a greedy optimum exactly when every prefix of the
priority order contains as many basis columns as the rank of that prefix (for the sparse
elimination, whose order within a priority level is free: every level threshold).
"""

import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.sparse import csr_matrix, random as sparse_random
from scipy.sparse.csgraph import maximum_bipartite_matching

from acausal import Model, Parameter, StructureError, build, connect, simulate
from acausal.structure.index import _sparse_selection, priority_matching
from library import translational as tr
from library.translational.interfaces import PartialTwoFlanges

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
from models import lattice  # noqa: E402


def _loop_jacobian(rng, n_nodes, n_extra):
    """Constraints ``x_r = s_b - s_a`` (scaled) on the edges of a connected random graph
    whose node 0 is ground: columns are the positions of nodes 1.. (priority level 0), then
    one own column ``x_r`` per constraint (level 1). Keeping the own columns of a closed
    loop as states makes the block singular: the states must form a spanning tree."""
    edges = [(int(rng.integers(0, k)), k) for k in range(1, n_nodes)]
    edges += [tuple(int(v) for v in rng.choice(n_nodes, 2, replace=False))
              for _ in range(n_extra)]
    rows, cols, vals = [], [], []
    for r, (a, b) in enumerate(edges):
        scale = float(rng.choice([1.0, 2.0, 0.5]))
        for node, sign in ((b, 1.0), (a, -1.0)):
            if node > 0:
                rows.append(r)
                cols.append(node - 1)
                vals.append(sign * scale)
        rows.append(r)
        cols.append(n_nodes - 1 + r)
        vals.append(-scale)
    jac = csr_matrix((vals, (rows, cols)), shape=(len(edges), n_nodes - 1 + len(edges)))
    return jac, [0] * (n_nodes - 1) + [1] * len(edges), edges


def _greedy_for_every_level(dense, picked, levels):
    """Each priority threshold holds as many picked columns as the rank of its columns."""
    chosen = set(picked)
    for level in sorted(set(levels)):
        cut = [c for c in range(dense.shape[1]) if levels[c] <= level]
        if sum(c in chosen for c in cut) != np.linalg.matrix_rank(dense[:, cut]):
            return False
    return True


@pytest.mark.parametrize("seed", range(6))
def test_sparse_selection_is_the_greedy_basis_of_loops(seed):
    """Loops of relative positions (a lattice's structure, with scaled coefficients)."""
    rng = np.random.default_rng(seed)
    jac, levels, edges = _loop_jacobian(rng, n_nodes=9, n_extra=6)
    rank = list(rng.permutation(jac.shape[1]))
    picked = _sparse_selection(jac, levels, rank)
    dense = jac.toarray()
    assert picked is not None and len(picked) == jac.shape[0]
    assert np.linalg.matrix_rank(dense[:, picked]) == jac.shape[0]
    assert _greedy_for_every_level(dense, picked, levels)
    # All positions are dummies; the constraints whose own columns stay states form a
    # spanning tree of the graph.
    assert set(range(8)) <= set(picked)
    kept = [edges[r] for r in range(len(edges)) if 8 + r not in picked]
    root = list(range(9))

    def find(v):
        while root[v] != v:
            v = root[v]
        return v

    for a, b in kept:
        assert find(a) != find(b)   # no closed loop
        root[find(a)] = find(b)
    assert len(kept) == 8          # connects all 9 nodes


@pytest.mark.parametrize("seed", range(6))
def test_sparse_selection_on_random_dependent_columns(seed):
    """Columns that are combinations of lower-priority ones are never chosen when the
    lower ones suffice; the choice is a greedy optimum for every priority threshold."""
    rng = np.random.default_rng(100 + seed)
    m = 12
    base = sparse_random(m, 10, density=0.25, random_state=seed, format="csc").toarray()
    base += np.eye(m, 10)
    dependent = base[:, :4] @ rng.integers(-1, 2, size=(4, 5))
    dense = np.hstack([base, dependent, np.eye(m)[:, 8:]])
    levels = list(rng.integers(0, 3, size=dense.shape[1]))
    picked = _sparse_selection(csr_matrix(dense), levels, list(range(dense.shape[1])))
    assert np.linalg.matrix_rank(dense[:, picked]) == m
    assert _greedy_for_every_level(dense, picked, levels)


def test_sparse_selection_without_enough_independent_columns():
    """Three constraints on two positions, one of them twice: no regular block."""
    dense = np.array([[1.0, -1.0, 0.0], [2.0, -2.0, 0.0], [0.0, 1.0, 1.0]])
    assert _sparse_selection(csr_matrix(dense), [0, 0, 1], [0, 1, 2]) is None


@pytest.mark.parametrize("seed", range(6))
def test_priority_matching_is_the_greedy_transversal(seed):
    """Every prefix of the order has as many matched columns as its maximum matching."""
    rng = np.random.default_rng(200 + seed)
    m, n = 14, 30
    jac = sparse_random(m, n, density=0.12, random_state=seed, format="csr")
    jac.data[:] = 1.0
    order = [int(c) for c in rng.permutation(n)]
    match = priority_matching(jac, order)
    rows = list(match.values())
    assert len(set(rows)) == len(rows)
    assert all(jac[r, c] != 0 for c, r in match.items())
    csc = jac.tocsc()
    for k in range(1, n + 1):
        prefix = csc[:, order[:k]].tocsr()
        size = int((maximum_bipartite_matching(prefix, perm_type="column") >= 0).sum())
        assert sum(c in match for c in order[:k]) == size


class _Coupling(PartialTwoFlanges):
    """A rigid constraint ``k*(s_b - s_a) = 0`` transmitting a force (not an alias)."""

    k = Parameter(1.0, unit="1")

    def equations(self):
        return [self.k * (self.flange_b.s - self.flange_a.s) == 0,
                self.flange_a.f + self.flange_b.f == 0]


def _coupled_masses(**coupling):
    model = Model("coupled")
    model.fixed = tr.Fixed()
    model.m1 = tr.Mass(m=1.0, s=0.1, v=0.0)
    model.m2 = tr.Mass(m=3.0)
    model.spring = tr.Spring(c=10.0)
    model.coupling = _Coupling(**coupling)
    connect(model.fixed.flange, model.spring.flange_a)
    connect(model.spring.flange_b, model.m1.flange_a)
    connect(model.m1.flange_b, model.coupling.flange_a)
    connect(model.coupling.flange_b, model.m2.flange_a)
    return model


def test_rigid_coupling_keeps_one_position_state():
    """Two masses coupled rigidly through a non-alias constraint: one body of 4 kg on a
    spring (index 3: the constraint is differentiated twice, each mass's ``v = der(s)``
    once)."""
    model = _coupled_masses(k=2.0)
    rm = build(model)
    assert rm.statistics["differentiated"] == 4 and rm.nx == 2
    res = simulate(model, stop_time=1.0, interval=0.01, rtol=1e-10, atol=1e-12)
    omega = np.sqrt(10.0 / 4.0)
    assert np.allclose(res["m2.s"], 0.1 * np.cos(omega * res.time), atol=1e-8)
    assert np.allclose(res["m1.s"], res["m2.s"], atol=1e-12)


def test_numerically_void_constraint_is_named():
    """k = 0: the constraint is structurally there, but no choice of dummy derivatives
    solves it; the error names it and the derivatives it should determine."""
    with pytest.raises(StructureError) as info:
        build(_coupled_masses(k=0.0))
    text = str(info.value)
    assert text.startswith("singular: the constraints coupling: d/dt of")
    assert "der(der(m1.s))" in text and "der(der(m2.s))" in text
    assert "coefficients are zero" in text


def _add_chain(model, n):
    """n masses tied to a second wall and to each other by springs and dampers."""
    left = model.add("wall", tr.Fixed()).flange
    for i in range(n):
        mass = model.add(f"cm{i}", tr.Mass(m=1.0, s=0.01 if i == 0 else 0.0, v=0.0))
        for part in (model.add(f"cs{i}", tr.Spring(c=50.0)), model.add(f"cd{i}", tr.Damper(d=0.5))):
            connect(left, part.flange_a)
            connect(part.flange_b, mass.flange_a)
        left = mass.flange_b


def test_loops_in_one_part_leave_the_states_of_others_alone():
    """Constraint blocks are independent: a lattice (closed loops, numeric choice) next to
    a chain (structural choice) keeps the states each has alone."""
    combined = lattice(4, 3)
    _add_chain(combined, 5)
    chain_alone = Model("chain_alone")
    _add_chain(chain_alone, 5)
    expected = set(build(lattice(4, 3)).state_names) | set(build(chain_alone).state_names)
    assert set(build(combined).state_names) == expected
