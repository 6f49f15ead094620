"""Block lower-triangular sorting of the index-1 system, and solving of its blocks.

casadi's ``Sparsity.btf`` (Dulmage-Mendelsohn, compiled) orders equations and unknowns so
that each block depends only on itself and on earlier blocks. A block that is linear in its
unknowns is solved symbolically (most blocks are scalar: one connection or element law); a
nonlinear block keeps its unknowns as algebraic variables for the DAE solver.
"""

from dataclasses import dataclass, field

import casadi as ca
import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import maximum_bipartite_matching

from ..errors import StructureError
from .index import _describe, _names

__all__ = ["BLTResult", "sort_and_solve"]

#: Linear blocks up to this size are solved by symbolic elimination.
MAX_SYMBOLIC_BLOCK = 60


@dataclass
class BLTResult:
    """Output of :func:`sort_and_solve`.

    Attributes
    ----------
    assignments : list of (casadi.SX, casadi.SX)
        ``(symbols, expressions)`` vectors in solving order: each expression uses knowns,
        earlier symbols and the implicit variables only.
    implicit : list of Quantity
        Unknowns of nonlinear blocks, left to the DAE solver.
    residuals : list of casadi.SX
        Equations of nonlinear blocks (``0 = r``) as one vector (or an empty list).
    blocks : list of (int, str)
        Size and kind ("explicit", "linear", "nonlinear") of each block, in order.
    """

    assignments: list
    implicit: list
    residuals: list
    blocks: list = field(default_factory=list)


def sort_and_solve(equations, origins, unknowns):
    """Sort the equations into blocks and solve each for its unknowns.

    Scalar blocks (the vast majority) share one Jacobian evaluation: for ``g_i`` linear in
    its unknown ``z_i`` with pivot ``a_i = dg_i/dz_i``, ``z_i = -g_i(z_i = 0) / a_i``.
    """
    n = len(unknowns)
    if len(equations) != n:
        raise StructureError(f"internal: {len(equations)} equations for {n} unknowns")
    if n == 0:
        return BLTResult([], [], [], [])
    g = ca.vertcat(*equations)
    z = ca.vertcat(*[q.sym for q in unknowns])
    sp = ca.jacobian_sparsity(g, z)
    if ca.sprank(sp) < n:
        _singular(sp, equations, origins, unknowns)
    nb, rowperm, colperm, rowblock, colblock, _, _ = sp.btf()
    gp, zp = g[rowperm], z[colperm]
    jac = ca.jacobian(gp, zp)
    pivots = ca.diag(jac)
    sizes = np.diff(rowblock)
    nonlinear_pivot = np.zeros(n, dtype=bool)
    ri, ci = (np.asarray(a, dtype=np.int64) for a in
              ca.jacobian_sparsity(pivots, zp).get_triplet())
    nonlinear_pivot[ri[ri == ci]] = True
    scalar = [int(rowblock[b]) for b in range(nb)
              if sizes[b] == 1 and not nonlinear_pivot[rowblock[b]]]
    # g_i with its own unknown set to 0 (one small substitution per scalar block).
    offsets = ca.vertcat(*[ca.substitute(gp[i], zp[i], 0) for i in scalar]) if scalar else None
    scalar_solution = {i: k for k, i in enumerate(scalar)}
    solved = -offsets / pivots[scalar] if scalar else None

    assignments, implicit, residuals, blocks = [], [], [], []
    for b in range(nb):
        a, e = int(rowblock[b]), int(rowblock[b + 1])
        if sizes[b] == 1 and not nonlinear_pivot[a]:
            pivot = pivots[a]
            if pivot.is_constant() and float(pivot) == 0.0:
                _singular_block(equations, origins, unknowns, rowperm[a:e], colperm[a:e])
            assignments.append((a, e, solved[scalar_solution[a]]))
            blocks.append((1, "explicit"))
            continue
        kind = _solve_block(gp[a:e], zp[a:e], jac[a:e, a:e], assignments, a, e)
        if kind == "singular":
            _singular_block(equations, origins, unknowns, rowperm[a:e], colperm[a:e])
        if kind == "nonlinear":
            implicit.extend(unknowns[c] for c in colperm[a:e])
            residuals.append(gp[a:e])
        blocks.append((e - a, kind))
    v = ca.vertcat(*[zp[a:e] for a, e, _ in _merge(assignments)])
    vdef = ca.vertcat(*[d for _, _, d in _merge(assignments)])
    return BLTResult([(v, vdef)] if v.numel() else [], implicit,
                     residuals and [ca.vertcat(*residuals)], blocks)


def _merge(assignments):
    """Join consecutive solved ranges so the substitution gets few, long vectors."""
    merged = []
    for a, e, d in assignments:
        if merged and merged[-1][1] == a:
            pa, _, pd = merged[-1]
            merged[-1] = (pa, e, pd + [d])
        else:
            merged.append((a, e, [d]))
    return [(a, e, ca.vertcat(*d)) for a, e, d in merged]


def _solve_block(ge, zs, jac, assignments, a, e):
    if ca.depends_on(jac, zs) or e - a > MAX_SYMBOLIC_BLOCK:
        return "nonlinear"
    if jac.is_constant() and np.linalg.matrix_rank(np.array(ca.DM(jac))) < e - a:
        return "singular"
    rhs = -ca.substitute(ge, zs, ca.DM.zeros(zs.shape))
    assignments.append((a, e, ca.solve(jac, rhs)))
    return "linear"


def _singular_block(equations, origins, unknowns, rows, cols):
    raise StructureError(
        f"singular algebraic loop: the equations {_describe(equations, origins, list(rows))} "
        f"do not determine {_names([unknowns[c] for c in cols])} (their Jacobian is singular)")


def _singular(sp, equations, origins, unknowns):
    rowind, cols = sp.get_crs()
    n = len(unknowns)
    graph = csr_matrix((np.ones(len(cols)), cols, rowind), shape=(n, n))
    match = np.asarray(maximum_bipartite_matching(graph, perm_type="column"))
    rows = [r for r in range(n) if match[r] < 0]
    matched = set(int(c) for c in match if c >= 0)
    free = [unknowns[c] for c in range(n) if c not in matched]
    raise StructureError(
        "structurally singular after index reduction: "
        f"{_describe(equations, origins, rows)} cannot be solved; undetermined: {_names(free)}")
