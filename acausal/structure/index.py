"""Structural diagnosis, Pantelides index reduction and dummy-derivative state selection.

Works on the equations left after alias elimination. Unknowns are the variables and the
derivatives that appear; a variable whose derivative appears is a state candidate. The
Pantelides algorithm (1988) finds which equations must be differentiated so that every
equation can be matched to a highest derivative or algebraic variable; the differentiated
equations are formed symbolically with casadi. Mattsson and Söderlind's dummy derivatives
(1993) then demote as many derivatives to algebraic variables as there are differentiated
equations, choosing, among the candidates that keep the Jacobian regular, those whose
variables have the lowest state priority (``StateSelect``). For the linear mechanics of this
library that choice is static and made once at build time.
"""

from dataclasses import dataclass

import casadi as ca
import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import maximum_bipartite_matching

from ..errors import StructureError
from ..flat import Origin
from ..variable import quantity_of, time

__all__ = ["IndexResult", "reduce_index", "structural_check"]

_MAX_LIST = 12
#: Largest differentiated-constraint set for the dense (QR) fallback of dummy selection.
MAX_DENSE_SELECTION = 4000


@dataclass
class IndexResult:
    """Output of :func:`reduce_index`: an index-1 system with its states chosen.

    Attributes
    ----------
    equations, origins : list
        Original and differentiated equations.
    states : list of Quantity
        Variables integrated by the solver.
    state_derivatives : list of Quantity
        ``der`` of each state (itself a state when the model uses higher derivatives).
    unknowns : list of Quantity
        What the equations determine given states, inputs, parameters and time.
    dummies : list of Quantity
        Derivatives demoted to algebraic variables.
    differentiated : int
        How many equations index reduction differentiated.
    """

    equations: list
    origins: list
    states: list
    state_derivatives: list
    unknowns: list
    dummies: list
    differentiated: int


def _names(quantities):
    names = [q.path for q in quantities]
    more = len(names) - _MAX_LIST
    text = ", ".join(names[:_MAX_LIST])
    return text + (f" and {more} more" if more > 0 else "")


def _describe(equations, origins, rows):
    shown = [origins[r].describe(equations[r]) for r in rows[:_MAX_LIST]]
    more = len(rows) - _MAX_LIST
    return "; ".join(shown) + (f"; and {more} more" if more > 0 else "")


def _incidence(equations, syms):
    """CSR incidence (rowind, cols) of equations in syms, from casadi sparsity."""
    if not equations:
        return np.zeros(1, dtype=np.int64), np.zeros(0, dtype=np.int64)
    sp = ca.jacobian_sparsity(ca.vertcat(*equations), ca.vertcat(*syms))
    rowind, cols = sp.get_crs()
    return np.asarray(rowind, dtype=np.int64), np.asarray(cols, dtype=np.int64)


def _matching(rowind, cols, nrows, ncols, col_mask=None):
    """Maximum bipartite matching; col_mask restricts the usable columns."""
    data = np.ones(len(cols), dtype=np.int8)
    if col_mask is not None:
        data = col_mask[cols].astype(np.int8)
    graph = csr_matrix((data, cols, rowind), shape=(nrows, ncols))
    graph.eliminate_zeros()
    return np.asarray(maximum_bipartite_matching(graph, perm_type="column"))


def structural_check(equations, origins, variables):
    """Raise StructureError when the system is structurally singular as a whole.

    ``variables`` are all unknowns including derivatives. An equation that cannot be matched
    even when states and derivatives both count as unknowns over-determines the model; the
    variables that are then left without an equation are named too (the under-determined
    part). When the superfluous equations are the zero cut forces of unconnected connectors,
    the model is reported as under-determined: those connectors are what is missing.
    """
    n_eq, n_var = len(equations), len(variables)
    rowind, cols = _incidence(equations, [q.sym for q in variables])
    empty = [r for r in range(n_eq) if rowind[r + 1] == rowind[r]]
    if empty:
        _raise_singular(equations, origins, variables, rowind, cols, empty,
                        "these equations contain no unknown (they repeat what other "
                        "equations already fix)")
    match = _matching(rowind, cols, n_eq, n_var)
    unmatched_eqs = [r for r in range(n_eq) if match[r] < 0]
    if unmatched_eqs:
        _raise_singular(equations, origins, variables, rowind, cols, unmatched_eqs,
                        f"{len(unmatched_eqs)} equation(s) have no unknown left to determine")
    return rowind, cols, match


def _undetermined(variables, rowind, cols, n_eq, skip):
    """Unknowns (not states) that no equation outside ``skip`` can be matched to."""
    present = {q.sym.element_hash() for q in variables}
    highest = np.array([q._der is None or q._der.sym.element_hash() not in present
                        for q in variables])
    keep = np.ones(n_eq, dtype=bool)
    keep[list(skip)] = False
    counts = np.diff(rowind) * keep
    sub_rowind = np.concatenate([[0], np.cumsum(counts)])
    sub_cols = cols[np.repeat(keep, np.diff(rowind))]
    match = _matching(sub_rowind, sub_cols, n_eq, len(variables), highest)
    matched = set(int(c) for c in match if c >= 0)
    return [q for i, q in enumerate(variables) if highest[i] and i not in matched]


def _raise_singular(equations, origins, variables, rowind, cols, rows, what):
    free = _undetermined(variables, rowind, cols, len(equations), rows)
    listed = _describe(equations, origins, rows)
    loose = [origins[r].where for r in rows if origins[r].where.endswith("(unconnected)")]
    if free and len(loose) == len(rows):
        connectors = ", ".join(w[:-len(" (unconnected)")] for w in loose[:_MAX_LIST])
        raise StructureError(
            f"under-determined: {connectors} not connected, so no equation determines "
            f"{_names(free)}; connect it or remove the component (the zero cut force of "
            f"an unconnected flange, {listed}, then has nothing left to determine)")
    tail = f"; and no equation determines {_names(free)}" if free else ""
    label = "over-determined and structurally singular" if free else "over-determined"
    raise StructureError(f"{label}: {what}: {listed}{tail}")


class _Graph:
    """Variables (with derivative links) and equations (with differentiation links)."""

    def __init__(self, quantities, equations, origins):
        self.q = list(quantities)
        self.index = {q.sym.element_hash(): i for i, q in enumerate(self.q)}
        self.der = [-1] * len(self.q)
        self.base = [-1] * len(self.q)
        for i, q in enumerate(self.q):
            if q._der is not None and q._der.sym.element_hash() in self.index:
                j = self.index[q._der.sym.element_hash()]
                self.der[i], self.base[j] = j, i
        self.eqs = list(equations)
        self.origins = list(origins)
        rowind, cols = _incidence(self.eqs, [q.sym for q in self.q])
        self.inc = [cols[rowind[r]:rowind[r + 1]].tolist() for r in range(len(self.eqs))]
        self.diffed = [-1] * len(self.eqs)
        self.diff_of = [-1] * len(self.eqs)

    def add_derivative_var(self, i):
        d = self.q[i].derivative()
        j = len(self.q)
        self.q.append(d)
        self.index[d.sym.element_hash()] = j
        self.der.append(-1)
        self.base.append(i)
        self.der[i] = j
        return j

    def differentiate(self, r):
        e = self.eqs[r]
        vs = self.inc[r]
        syms = ca.vertcat(*[self.q[i].sym for i in vs])
        rates = ca.vertcat(*[self.q[self.der[i]].sym for i in vs])
        de = ca.jtimes(e, syms, rates) + ca.jacobian(e, time) + _known_rates(e, self.index)
        k = len(self.eqs)
        self.eqs.append(de)
        base = self.origins[r]
        self.origins.append(Origin(base.where, f"d/dt of ({base.describe(e)})"))
        cand = sorted(set(vs) | {self.der[i] for i in vs})
        sp = ca.jacobian_sparsity(de, ca.vertcat(*[self.q[i].sym for i in cand]))
        self.inc.append([cand[c] for c in sp.get_triplet()[1]])
        self.diffed.append(-1)
        self.diff_of.append(r)
        self.diffed[r] = k
        return k


def _known_rates(e, unknown_index):
    """Contribution of knowns with a declared derivative (top-level inputs, see
    :func:`acausal.variable.input_derivative`) to the time derivative of ``e``."""
    total = ca.SX(0)
    for s in ca.symvar(e):
        if s.element_hash() in unknown_index:
            continue
        q = quantity_of(s)
        if q is not None and q.rate is not None:
            total = total + ca.jacobian(e, s) * q.rate
    return total


def _pantelides(g, max_rounds):
    n_eq0 = len(g.eqs)
    assign = {}   # var -> eq
    highest = np.array([d < 0 for d in g.der])
    rowind = np.zeros(n_eq0 + 1, dtype=np.int64)
    rowind[1:] = np.cumsum([len(x) for x in g.inc])
    cols = np.array([c for row in g.inc for c in row], dtype=np.int64)
    match = _matching(rowind, cols, n_eq0, len(g.q), highest)
    for r, c in enumerate(match):
        if c >= 0:
            assign[int(c)] = r
    differentiated = 0
    for k in range(n_eq0):
        if match[k] >= 0:
            continue
        i = k
        for _ in range(max_rounds):
            ok, col_vars, col_eqs = _augment(g, assign, i)
            if ok:
                break
            for j in col_vars:
                g.add_derivative_var(j)
            for r in col_eqs:
                g.differentiate(r)
                differentiated += 1
            for j in col_vars:
                assign[g.der[j]] = g.diffed[assign[j]]
            i = g.diffed[i]
        else:
            raise StructureError(
                "structurally singular: index reduction did not terminate for "
                f"{g.origins[k].describe(g.eqs[k])}")
    return differentiated


def _augment(g, assign, start):
    """Search an augmenting path from equation `start` over highest derivatives.

    On success the matching `assign` (var -> eq) is updated; on failure the coloured
    variables and equations are returned (Pantelides' differentiation set).
    """
    col_eqs, col_vars = {start}, set()
    stack = [[start, 0]]
    path = []   # path[k]: the variable leading from stack[k] to stack[k + 1]
    while stack:
        frame = stack[-1]
        eq, pos = frame
        row = g.inc[eq]
        if pos == 0:
            free = next((j for j in row if g.der[j] < 0 and j not in assign), None)
            if free is not None:
                assign[free] = eq
                for k, j in enumerate(path):
                    assign[j] = stack[k][0]
                return True, None, None
        advanced = False
        while pos < len(row):
            j = row[pos]
            pos += 1
            if g.der[j] < 0 and j not in col_vars:
                col_vars.add(j)
                frame[1] = pos
                nxt = assign[j]
                col_eqs.add(nxt)
                path.append(j)
                stack.append([nxt, 0])
                advanced = True
                break
        if not advanced:
            stack.pop()
            if path:
                path.pop()
    return False, sorted(col_vars), sorted(col_eqs)


def _base_priority(g, i):
    while g.base[i] >= 0:
        i = g.base[i]
    return int(g.q[i].decl.state_select)


def _numeric_jacobian(g, rows, cols, known):
    """Sparse d eqs[rows] / d q[cols] at the known values and the variables' start values.

    Variables without a start value get small distinct values, so that a nonlinear
    constraint is not evaluated at a degenerate point such as 0.
    """
    ksyms, kvals = known
    syms = [q.sym for q in g.q] + list(ksyms)
    vals = [q.value if q.value is not None else 1e-3 * (1 + k % 7)
            for k, q in enumerate(g.q)] + list(kvals)
    jac = ca.jacobian(ca.vertcat(*[g.eqs[r] for r in rows]),
                      ca.vertcat(*[g.q[j].sym for j in cols]))
    f = ca.Function("dummy_jacobian", [ca.vertcat(*syms)], [jac], {"allow_free": True})
    value = f(vals)
    sp = value.sparsity()
    ri, ci = sp.get_triplet()
    m = csr_matrix((np.array(value.nonzeros()), (ri, ci)), shape=(len(rows), len(cols)))
    m.eliminate_zeros()
    return m


def priority_matching(jac, order, initial=None):
    """Match rows to columns, trying columns in `order` (greedy on the transversal matroid:
    the matched column set is the best basis for that order).

    ``initial`` is a matching ``{column: row}`` to start from (its rows stay matched).
    Returns ``{column: row}``; every row is matched when the structure allows it.
    """
    csc = jac.tocsc()
    match_col = dict(initial or {})
    match_row = {r: c for c, r in match_col.items()}
    for c in order:
        parent, seen, stack, free = {}, set(), [c], None
        while stack and free is None:
            col = stack.pop()
            for r in csc.indices[csc.indptr[col]:csc.indptr[col + 1]]:
                if r in seen:
                    continue
                seen.add(r)
                parent[r] = col
                if r not in match_row:
                    free = r
                    break
                stack.append(match_row[r])
        r = free
        while r is not None:   # flip the alternating path
            col = parent[r]
            previous = match_col.get(col)
            match_row[r], match_col[col] = col, r
            r = previous
        if len(match_row) == jac.shape[0]:
            break
    return match_col


def _regular(square):
    from scipy.sparse.linalg import splu
    try:
        lu = splu(square.tocsc())
    except RuntimeError:
        return False
    d = np.abs(lu.U.diagonal())
    return d.size == 0 or d.min() > 1e-10 * max(1.0, d.max())


def _dense_selection(jac, levels, nrows):
    """Fallback when the structural choice is numerically singular (cancellations, e.g.
    dummies chosen along a closed loop of a lattice): QR with column pivoting on columns
    scaled by state priority, so that low-priority derivatives are pivoted first and the
    choice is numerically sound.
    """
    from scipy.linalg import qr

    levels = np.asarray(levels, dtype=float)
    scale = 10.0 ** (3.0 * (levels.max() - levels))
    _, r, piv = qr(jac.toarray() * scale, mode="economic", pivoting=True)
    diag = np.abs(np.diag(r))
    if diag.size < nrows or diag[nrows - 1] <= 1e-9 * max(diag[0], 1e-300):
        return None
    picked = sorted(int(c) for c in piv[:nrows])
    return picked if _regular(jac[:, picked]) else None


def _select_dummies(g, known):
    """Mattsson-Söderlind dummy derivative selection.

    At each differentiation level, among the candidate derivatives choose as many dummies as
    there are differentiated equations so that their Jacobian block is regular, preferring
    derivatives of variables with the lowest state priority.
    """
    dummies = set()
    rows = [r for r in range(len(g.eqs)) if g.diff_of[r] >= 0 and g.diffed[r] < 0]
    cands = None
    while rows:
        if cands is None:
            cset = set()
            for r in rows:
                cset.update(j for j in g.inc[r] if g.base[j] >= 0 and g.der[j] < 0)
        else:
            cset = cands
        cols = sorted(cset)
        jac = _numeric_jacobian(g, rows, cols, known)
        order = sorted(range(len(cols)),
                       key=lambda c: (_base_priority(g, cols[c]), -len(g.q[cols[c]].path)))
        match = priority_matching(jac, order)
        picked = sorted(match) if len(match) == len(rows) else None
        if picked is None or not _regular(jac[:, picked]):
            levels = [_base_priority(g, j) for j in cols]
            if len(rows) > MAX_DENSE_SELECTION:
                raise StructureError(
                    f"state selection: {len(rows)} differentiated constraints (closed loops "
                    "of rigidly related positions, e.g. a large lattice) have no numerically "
                    "regular structural choice of dummy derivatives, and the dense fallback "
                    f"is limited to {MAX_DENSE_SELECTION} constraints; first of them: "
                    f"{_describe(g.eqs, g.origins, rows[:3])}")
            picked = _dense_selection(jac, levels, len(rows))
        if picked is None:
            raise StructureError(
                "structurally singular: the constraints "
                f"{_describe(g.eqs, g.origins, rows)} cannot be solved for any choice of "
                f"{_names([g.q[j] for j in cols])}")
        chosen = [cols[c] for c in picked]
        dummies.update(chosen)
        rows = [g.diff_of[r] for r in rows if g.diff_of[g.diff_of[r]] >= 0]
        cands = {g.base[j] for j in chosen if g.base[g.base[j]] >= 0}
    return dummies


def reduce_index(equations, origins, variables, known, max_rounds=8):
    """Pantelides + dummy derivatives.

    Parameters
    ----------
    equations, origins : list
        Residuals after alias elimination and their origins.
    variables : list of Quantity
        Unknown variables (not derivatives); their ``der`` quantities are added as needed.
    known : (list of casadi.SX, list of float)
        Parameters (and time, inputs) with values, at which dummy selection evaluates
        Jacobians together with the variables' start values.
    """
    quantities = list(variables)
    for q in variables:
        d = q._der
        while d is not None:
            quantities.append(d)
            d = d._der
    g = _Graph(quantities, equations, origins)
    structural_check(g.eqs, g.origins, g.q)
    n_unknown = sum(1 for d in g.der if d < 0)
    if len(g.eqs) != n_unknown:
        _count_error(g, n_unknown)
    differentiated = _pantelides(g, max_rounds)
    dummies = _select_dummies(g, known) if differentiated else set()
    states, sders = [], []
    for i, q in enumerate(g.q):
        if g.der[i] >= 0 and g.der[i] not in dummies:
            states.append(i)
            sders.append(g.der[i])
    state_set = set(states)
    unknowns = [g.q[i] for i in range(len(g.q)) if i not in state_set]
    return IndexResult(
        equations=g.eqs, origins=g.origins,
        states=[g.q[i] for i in states], state_derivatives=[g.q[i] for i in sders],
        unknowns=unknowns, dummies=[g.q[i] for i in sorted(dummies)],
        differentiated=differentiated)


def _count_error(g, n_unknown):
    rowind = np.zeros(len(g.eqs) + 1, dtype=np.int64)
    rowind[1:] = np.cumsum([len(x) for x in g.inc])
    cols = np.array([c for row in g.inc for c in row], dtype=np.int64)
    highest = np.array([d < 0 for d in g.der])
    match = _matching(rowind, cols, len(g.eqs), len(g.q), highest)
    if len(g.eqs) < n_unknown:
        matched = set(int(c) for c in match if c >= 0)
        free = [g.q[i] for i in range(len(g.q)) if highest[i] and i not in matched]
        raise StructureError(
            f"under-determined: {n_unknown} unknowns but {len(g.eqs)} equations; "
            f"no equation determines: {_names(free)}. Is a flange or signal left "
            "unconnected, or a component missing an equation?")
    extra = [r for r in range(len(g.eqs)) if match[r] < 0]
    raise StructureError(
        f"over-determined: {len(g.eqs)} equations but {n_unknown} unknowns; "
        f"superfluous or conflicting: {_describe(g.eqs, g.origins, extra)}")
