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
from ..listing import MAX_LISTED, named_equation, quantity_listing
from .diagnosis import block_error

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
    loops : list of (list of int, list of int)
        Equations and unknowns (indices into the arguments) of each nonlinear block, in the
        order of ``residuals`` (for messages about them).
    switched : list of (casadi.SX, list of int, list of int)
        Solved blocks whose Jacobian depends on the ``watch`` symbols of
        :func:`sort_and_solve` (values held between events, e.g. friction modes): the
        Jacobian (over knowns and earlier unknowns), its equations and its unknowns (indices
        into the arguments). Such a block can be regular in one mode and singular in
        another, which only shows at run time.
    """

    assignments: list
    implicit: list
    residuals: list
    blocks: list = field(default_factory=list)
    switched: list = field(default_factory=list)
    loops: list = field(default_factory=list)


def sort_and_solve(equations, origins, unknowns, watch=None, symbols=None, incidence=None):
    """Sort the equations into blocks and solve each for its unknowns.

    Scalar blocks (the vast majority) are solved together: for ``g_i`` linear in its unknown
    ``z_i`` with pivot ``a_i = dg_i/dz_i``, ``z_i = -g_i(z_i = 0) / a_i``. Solved blocks whose
    Jacobian depends on ``watch`` (a column of symbols) are listed in
    :attr:`BLTResult.switched`. ``equations`` is a list of scalar SX or one SX column;
    ``symbols``, when given, is the column of the unknowns' symbols, and ``incidence`` the
    CSR structure ``(rowind, cols)`` of the equations, where columns from ``len(unknowns)``
    on (knowns, such as the states) are ignored.
    """
    n = len(unknowns)
    g = equations if isinstance(equations, ca.SX) else _column(equations)
    if g.numel() != n:
        raise StructureError(f"internal: {g.numel()} equations for {n} unknowns")
    if n == 0:
        return BLTResult([], [], [], [])
    equations = g
    z = symbols if symbols is not None else ca.vertcat(*[q.sym for q in unknowns])
    sp = ca.jacobian_sparsity(g, z) if incidence is None else _sparsity(incidence, n)
    if ca.sprank(sp) < n:
        _singular(sp, equations, origins, unknowns)
    nb, rowperm, colperm, rowblock, colblock, _, _ = sp.btf()
    rowblock = np.asarray(rowblock, dtype=np.int64)
    gp, zp = g[rowperm], z[colperm]
    rowind, cols = _permuted(sp, rowperm, colperm)
    sizes = np.diff(rowblock)
    single = rowblock[:-1][sizes == 1]
    groups = _colour_groups(rowind, cols, single)
    # Pivots a_i = dg_i/dz_i of the one-row blocks, a directional derivative per group
    # (the full Jacobian of a large model costs several times more).
    pivots = _gather(gp.numel(), groups, [
        ca.jtimes(gp[group], zp[group], ca.DM.ones(len(group))) for group in groups])
    nonlinear_pivot = np.zeros(n, dtype=bool)
    ri, ci = (np.asarray(a, dtype=np.int64) for a in
              ca.jacobian_sparsity(pivots, zp).get_triplet())
    nonlinear_pivot[ri[ri == ci]] = True
    is_scalar = (sizes == 1) & ~nonlinear_pivot[rowblock[:-1]]
    scalar = rowblock[:-1][is_scalar].astype(np.int64)
    position = np.full(n, -1, dtype=np.int64)
    position[scalar] = np.arange(len(scalar))
    structural = np.zeros(n, dtype=bool)
    at = np.repeat(np.arange(n), np.diff(rowind))
    structural[at[cols == at]] = True
    solved = (-_own_unknown_zeroed(gp, zp, groups, scalar) / pivots[scalar.tolist()]
              if len(scalar) else None)

    # Rows whose pivot (diagonal Jacobian entry) depends on the watched symbols: only their
    # blocks can switch between regular and singular.
    switching = np.zeros(n, dtype=bool)
    if watch is not None and watch.numel():
        rows = ca.jacobian_sparsity(pivots, watch).get_triplet()[0]
        switching[np.asarray(rows, dtype=np.int64)] = True
    assignments, implicit, residuals, blocks, switched, loops = [], [], [], [], [], []
    run = None   # (first row, first index into solved) of consecutive scalar blocks
    for b in range(nb):
        a, e = int(rowblock[b]), int(rowblock[b + 1])
        if is_scalar[b]:
            if not structural[a]:
                _singular_block(equations, origins, unknowns, rowperm[a:e], colperm[a:e])
            if run is None:
                run = (a, position[a])
            blocks.append((1, "explicit"))
            if switching[a]:
                switched.append((pivots[a], [int(rowperm[a])], [int(colperm[a])]))
            continue
        if run is not None:
            assignments.append((run[0], a, solved[int(run[1]):int(position[a - 1]) + 1]))
            run = None
        jac = ca.jacobian(gp[a:e], zp[a:e])
        kind = _solve_block(gp[a:e], zp[a:e], jac, assignments, a, e)
        if kind == "singular":
            _singular_block(equations, origins, unknowns, rowperm[a:e], colperm[a:e])
        if kind == "nonlinear":
            implicit.extend(unknowns[c] for c in colperm[a:e])
            residuals.append(gp[a:e])
            loops.append(([int(r) for r in rowperm[a:e]], [int(c) for c in colperm[a:e]]))
        elif watch is not None and watch.numel() and ca.depends_on(jac, watch):
            switched.append((jac, [int(r) for r in rowperm[a:e]],
                             [int(c) for c in colperm[a:e]]))
        blocks.append((e - a, kind))
    if run is not None:
        assignments.append((run[0], n, solved[int(run[1]):]))
    merged = _merge(assignments)
    v = ca.vertcat(*[zp[a:e] for a, e, _ in merged])
    vdef = ca.vertcat(*[d for _, _, d in merged])
    return BLTResult([(v, vdef)] if v.numel() else [], implicit,
                     residuals and [ca.vertcat(*residuals)], blocks, switched, loops)


def _column(items):
    return ca.vertcat(*items) if items else ca.SX(0, 1)


def _sparsity(incidence, n):
    """casadi Sparsity (n x n) of a CSR structure, columns from n on dropped."""
    rowind, cols = incidence
    rows = np.repeat(np.arange(len(rowind) - 1), np.diff(rowind))
    keep = cols < n
    return ca.Sparsity.triplet(n, n, rows[keep].tolist(), cols[keep].tolist())


def _permuted(sp, rowperm, colperm):
    """CSR pattern ``(rowind, cols)`` of ``sp[rowperm, colperm]``, columns sorted per row."""
    rowind, cols = (np.asarray(a, dtype=np.int64) for a in sp.get_crs())
    inverse = np.empty(len(colperm), dtype=np.int64)
    inverse[np.asarray(colperm, dtype=np.int64)] = np.arange(len(colperm))
    rowperm = np.asarray(rowperm, dtype=np.int64)
    counts = np.diff(rowind)[rowperm]
    starts = rowind[rowperm]
    new_rowind = np.concatenate([[0], np.cumsum(counts)])
    take = np.repeat(starts - new_rowind[:-1], counts) + np.arange(new_rowind[-1])
    new_cols = inverse[cols[take]]
    row_of = np.repeat(np.arange(len(rowperm)), counts)
    order = np.lexsort((new_cols, row_of))
    return new_rowind, new_cols[order]


def _colour_groups(rowind, cols, rows):
    """Groups of ``rows`` (of a block lower-triangular pattern, each a one-row block) in which
    no row depends on another member's own unknown.

    Within a group, a directional derivative along the members' unknowns gives each row's
    pivot, and one substitution sets each row's own unknown to zero.
    """
    colour = {}
    groups = []
    rowind, cols = rowind.tolist(), cols.tolist()
    for i in rows.tolist():
        # Rows depend on earlier unknowns only (block triangular order): the members
        # coloured so far are all this row can conflict with.
        taken = {colour.get(j) for j in cols[rowind[i]:rowind[i + 1]] if j != i}
        c = 0
        while c in taken:
            c += 1
        colour[i] = c
        if c == len(groups):
            groups.append([])
        groups[c].append(i)
    return groups


def _gather(n, groups, parts):
    """Column of length n with the entries of ``parts[k]`` at the rows ``groups[k]`` (zero
    elsewhere)."""
    out = ca.SX.zeros(n, 1)
    if groups:
        concatenated = np.concatenate([np.asarray(g, dtype=np.int64) for g in groups])
        out[concatenated.tolist()] = ca.vertcat(*parts)
    return out


def _own_unknown_zeroed(gp, zp, groups, rows):
    """g_i with z_i = 0 for each row i in `rows` (other unknowns kept), one substitution
    per group of :func:`_colour_groups` that contains them."""
    keep = np.zeros(gp.numel(), dtype=bool)
    keep[rows] = True
    groups = [[i for i in group if keep[i]] for group in groups]
    groups = [group for group in groups if group]
    parts = [ca.substitute(gp[group], zp[group], ca.DM.zeros(len(group))) for group in groups]
    return _gather(gp.numel(), groups, parts)[rows.tolist()]


def _merge(assignments):
    """Join consecutive solved ranges so the substitution gets few, long vectors."""
    merged = []
    for a, e, d in assignments:
        if merged and merged[-1][1] == a:
            merged[-1][1] = e
            merged[-1][2].append(d)
        else:
            merged.append([a, e, [d]])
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
    rows = list(rows)
    listed = "; ".join(named_equation(origins[r], equations[r]) for r in rows[:MAX_LISTED])
    free = [unknowns[c] for c in cols]
    raise block_error(f"singular algebraic loop: the equations {listed} do not determine "
                      f"{quantity_listing(free)} (their Jacobian is singular)",
                      [origins[r] for r in rows], free, "redundant")


def _singular(sp, equations, origins, unknowns):
    rowind, cols = sp.get_crs()
    n = len(unknowns)
    graph = csr_matrix((np.ones(len(cols)), cols, rowind), shape=(n, n))
    match = np.asarray(maximum_bipartite_matching(graph, perm_type="column"))
    rows = [r for r in range(n) if match[r] < 0]
    matched = set(int(c) for c in match if c >= 0)
    free = [unknowns[c] for c in range(n) if c not in matched]
    listed = "; ".join(named_equation(origins[r], equations[r]) for r in rows[:MAX_LISTED])
    raise block_error(f"structurally singular after index reduction: {listed} cannot be "
                      f"solved; undetermined: {quantity_listing(free)}",
                      [origins[r] for r in rows], free, "redundant")
