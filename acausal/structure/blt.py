"""Block lower-triangular sorting of the index-1 system, and solving of its blocks.

casadi's ``Sparsity.btf`` (Dulmage-Mendelsohn, compiled) orders equations and unknowns so
that each block depends only on itself and on earlier blocks. A block that is linear in its
unknowns is solved symbolically (most blocks are scalar: one connection or element law); a
nonlinear block keeps its unknowns as algebraic variables for the DAE solver.
"""

from dataclasses import dataclass, field

import casadi as ca
import numpy as np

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
        ``(symbol, expression)`` in solving order; each expression uses knowns, earlier
        symbols and the implicit variables only.
    implicit : list of Quantity
        Unknowns of nonlinear blocks, left to the DAE solver.
    residuals : list of casadi.SX
        Equations of nonlinear blocks (``0 = r``), one per implicit unknown.
    blocks : list of (int, str)
        Size and kind ("explicit", "linear", "nonlinear") of each block, in order.
    """

    assignments: list
    implicit: list
    residuals: list
    blocks: list = field(default_factory=list)


def sort_and_solve(equations, origins, unknowns):
    """Sort the equations into blocks and solve each for its unknowns."""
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
    assignments, implicit, residuals, blocks = [], [], [], []
    for b in range(nb):
        rows = rowperm[rowblock[b]:rowblock[b + 1]]
        cols = colperm[colblock[b]:colblock[b + 1]]
        eqs = [equations[r] for r in rows]
        qs = [unknowns[c] for c in cols]
        kind = _solve_block(eqs, qs, [origins[r] for r in rows], assignments)
        if kind == "nonlinear":
            implicit.extend(qs)
            residuals.extend(eqs)
        blocks.append((len(rows), kind))
    return BLTResult(assignments, implicit, residuals, blocks)


def _solve_block(eqs, qs, origins, assignments):
    zs = ca.vertcat(*[q.sym for q in qs])
    ge = ca.vertcat(*eqs)
    jac = ca.jacobian(ge, zs)
    if ca.depends_on(jac, zs):
        return "nonlinear"
    if len(qs) > MAX_SYMBOLIC_BLOCK:
        return "nonlinear"
    rhs = -ca.substitute(ge, zs, ca.DM.zeros(zs.shape))
    if jac.is_constant():
        m = np.array(ca.DM(jac))
        if np.linalg.matrix_rank(m) < len(qs):
            raise StructureError(
                f"singular algebraic loop: the equations {_describe(eqs, origins, list(range(len(eqs))))} "
                f"do not determine {_names(qs)} (their Jacobian is singular)")
    if len(qs) == 1:
        sol = rhs / jac
        assignments.append((qs[0].sym, sol))
        return "explicit"
    sol = ca.solve(jac, rhs)
    for k, q in enumerate(qs):
        assignments.append((q.sym, sol[k]))
    return "linear"


def _singular(sp, equations, origins, unknowns):
    rowind, cols = sp.get_crs()
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import maximum_bipartite_matching
    n = len(unknowns)
    graph = csr_matrix((np.ones(len(cols)), cols, rowind), shape=(n, n))
    match = np.asarray(maximum_bipartite_matching(graph, perm_type="column"))
    rows = [r for r in range(n) if match[r] < 0]
    matched = set(int(c) for c in match if c >= 0)
    free = [unknowns[c] for c in range(n) if c not in matched]
    raise StructureError(
        "structurally singular after index reduction: "
        f"{_describe(equations, origins, rows)} cannot be solved; undetermined: {_names(free)}")
