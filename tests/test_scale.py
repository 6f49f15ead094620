"""Generated large networks: the fast paths keep the structure of small ones, and are right.

Models come from benchmarks/models.py (chains and 2-D lattices of masses with springs and
dampers), the same the benchmarks use.
"""

import sys
from pathlib import Path

import casadi as ca
import numpy as np
import pytest
from scipy.linalg import expm

from acausal import build, simulate

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
from models import chain, lattice  # noqa: E402


def _counts(rm):
    stats = rm.statistics
    return np.array([rm.nx, stats["equations"], stats["aliases"], stats["after_aliases"],
                     len(stats["dummies"]), stats["differentiated"]])


def test_chain_reduces_the_same_way_at_any_size():
    """Every added element adds the same states, equations, aliases and dummies."""
    small, step, large = (build(chain(n)) for n in (5, 6, 200))
    increment = _counts(step) - _counts(small)
    assert np.array_equal(_counts(large), _counts(small) + 195 * increment)
    # The same kind of state for every element: mass velocity and damper elongation.
    kinds = lambda rm: sorted({name.split(".", 1)[1] for name in rm.state_names})  # noqa
    assert kinds(small) == kinds(large) == ["s_rel", "v"]
    assert large.is_ode and all(kind == "explicit" for _, kind in large.statistics["blocks"])


def test_chain_ode_jacobian_is_sparse():
    """Each state derivative depends on a few neighbouring states only (the spring's
    elongation is recognised as the damper's, not recomputed from absolute positions)."""
    n = 300
    rm = build(chain(n))
    nnz = ca.jacobian_sparsity(rm.ode, rm.x).nnz()
    assert nnz <= 6 * rm.nx


def test_lattice_with_loops_matches_matrix_exponential():
    """A 4x3 lattice (closed loops of links: index reduction picks dummies numerically)."""
    nx, ny, c, d, m = 4, 3, 1e3, 1.0, 1.0
    res = simulate(lattice(nx, ny, c=c, d=d, m=m), stop_time=0.2, interval=0.01,
                   rtol=1e-10, atol=1e-12)
    cells = [(i, j) for i in range(nx) for j in range(ny)]
    idx = {cell: k for k, cell in enumerate(cells)}
    n = len(cells)
    stiffness, damping = np.zeros((n, n)), np.zeros((n, n))

    def link(a, b):
        for mat, value in ((stiffness, c), (damping, d)):
            mat[a, a] += value
            if b is not None:
                mat[b, b] += value
                mat[a, b] -= value
                mat[b, a] -= value

    for (i, j), k in idx.items():
        link(k, idx[i - 1, j] if i > 0 else None)
        if j > 0:
            link(k, idx[i, j - 1])
    a = np.block([[np.zeros((n, n)), np.eye(n)], [-stiffness / m, -damping / m]])
    x0 = np.zeros(2 * n)
    x0[idx[0, 0]] = 0.01
    worst = 0.0
    for k, t in enumerate(res.time):
        x = expm(a * t) @ x0
        worst = max(worst, max(abs(res[f"mass_{i}_{j}.s"][k] - x[idx[i, j]]) for i, j in cells))
    assert worst < 1e-9   # 1e-7 of the 0.01 m initial displacement
