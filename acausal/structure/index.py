"""Structural diagnosis, Pantelides index reduction and dummy-derivative state selection.

Works on the equations left after alias elimination. Unknowns are the variables and the
derivatives that appear; a variable whose derivative appears is a state candidate. The
Pantelides algorithm (1988) finds which equations must be differentiated so that every
equation can be matched to a highest derivative or algebraic variable; the differentiated
equations are formed symbolically with casadi afterwards, one call per differentiation
depth. Mattsson and Söderlind's dummy derivatives (1993) then demote as many derivatives to
algebraic variables as there are differentiated equations, choosing, among the candidates
that keep the Jacobian regular, those whose variables have the lowest state priority
(``StateSelect``). For the linear mechanics of this library that choice is static and made
once at build time.

Relative states make the structural choice fail in meshed networks: the links of a 2-D
lattice prefer their elongations ``s_rel`` as states, but only a spanning tree of them is
independent; keeping the elongations around a closed loop leaves the loop's constraints
(their sum is zero) singular. The choice is then made by sparse elimination on the
constraint Jacobian, level by level of state priority, which finds such a tree.
"""

import heapq
from dataclasses import dataclass, field

import casadi as ca
import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components, maximum_bipartite_matching

from ..errors import StructureError
from ..flat import LazyEquations, Origin, SymbolTable, join
from ..listing import listing, named_equation, quantity_listing as _names
from ..variable import quantity_of, time
from .diagnosis import (
    block_error,
    collapsed_matching,
    components_of,
    structure_error,
    variable_classes,
)

__all__ = ["IndexResult", "reduce_index", "structural_check"]


@dataclass
class IndexResult(LazyEquations):
    """Output of :func:`reduce_index`: an index-1 system with its states chosen.

    Attributes
    ----------
    residuals : casadi.SX
        Column of the original and differentiated equations (:attr:`equations` as a list).
    origins : list
        Their origins.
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
    incidence : (numpy.ndarray, numpy.ndarray)
        CSR structure ``(rowind, cols)`` of the equations in ``unknowns + states``.
    """

    residuals: ca.SX
    origins: list
    states: list
    state_derivatives: list
    unknowns: list
    dummies: list
    differentiated: int
    incidence: tuple = None
    _equations: list = field(default=None, repr=False)


def _column(items):
    return ca.vertcat(*items) if len(items) else ca.SX(0, 1)


def _incidence(equations, syms):
    """CSR incidence (rowind, cols) of an SX column of equations in a column of symbols,
    from casadi sparsity."""
    if not equations.numel():
        return np.zeros(1, dtype=np.int64), np.zeros(0, dtype=np.int64)
    sp = ca.jacobian_sparsity(equations, syms)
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


def structural_check(equations, origins, variables, incidence=None, aliases=None,
                     classes=None):
    """Raise StructureError when the system is structurally singular as a whole.

    ``variables`` are all unknowns including derivatives; a variable and its derivatives
    count as one unknown (Pantelides' algorithm terminates exactly when the equations can
    then be matched, Pryce 2001). An equation that cannot be matched over-determines the
    model; the message (:func:`~acausal.structure.diagnosis.structure_error`) names the
    over- and under-determined parts, their components and a fix. ``incidence`` is the CSR
    incidence ``(rowind, cols)`` when already known, ``aliases`` the alias elimination the
    equations come from, ``classes`` the
    :func:`~acausal.structure.diagnosis.variable_classes` of ``variables``.
    Returns ``(rowind, cols, match)``, ``match`` from equations to classes.
    """
    rowind, cols = incidence or _incidence(_column(equations),
                                           _column([q.sym for q in variables]))
    if classes is None:
        classes = variable_classes(variables)
    match = collapsed_matching(rowind, cols, classes)
    if (match < 0).any():
        raise structure_error(equations, origins, variables, (rowind, cols), aliases, match,
                              classes)
    return rowind, cols, match


class _Equations:
    """The equations of the graph: one SX column of those formed so far (the original ones,
    then each differentiation depth), indexed by equation number; None for an equation
    only known structurally (see :class:`_Graph`)."""

    def __init__(self, column):
        self.column = column
        self.where = list(range(column.numel()))   # equation -> position in column

    def __len__(self):
        return len(self.where)

    def __getitem__(self, r):
        k = self.where[r]
        return None if k < 0 else self.column[k]

    def append_pending(self):
        self.where.append(-1)

    def rows(self, rows):
        """SX column of the formed equations ``rows``."""
        return self.column[[self.where[r] for r in rows]] if len(rows) else ca.SX(0, 1)

    def add(self, rows, column):
        """Record the formed equations ``rows`` (in the order of ``column``)."""
        base = self.column.numel()
        self.column = join([self.column, column])
        for k, r in enumerate(rows):
            self.where[r] = base + k

    def all(self):
        """SX column of every equation in order (all formed)."""
        if self.where == list(range(self.column.numel())):
            return self.column
        return self.rows(range(len(self.where)))


class _DerivativeOrigin(Origin):
    """Origin of a differentiated equation; its text is built when first needed (it
    prints the equation differentiated, and is read only to report an error)."""

    __slots__ = ("_base", "_equations", "_row")

    def __init__(self, base, equations, row):
        super().__init__(None)
        self._base, self._equations, self._row = base, equations, row

    @property
    def where(self):
        return self._base.where

    @property
    def text(self):
        base = named_equation(self._base, self._equations[self._row])
        return f"d/dt of ({base.removeprefix(self.where + ': ')})"


class _Graph:
    """Variables (with derivative links) and equations (with differentiation links).

    During Pantelides an equation to differentiate gets its structure only (``eqs`` holds
    None for it); :meth:`form_derivatives` then forms all of them symbolically, one casadi
    call per differentiation depth. ``table`` gives the symbols of the quantities.
    """

    def __init__(self, quantities, equations, origins, table):
        self.q = list(quantities)
        # Quantities by identity: cheaper than casadi's element hashes of their symbols.
        self.pos = {id(q): i for i, q in enumerate(self.q)}
        self.der = [-1] * len(self.q)
        self.base = [-1] * len(self.q)
        for i, q in enumerate(self.q):
            if q.used_derivative is not None and id(q.used_derivative) in self.pos:
                j = self.pos[id(q.used_derivative)]
                self.der[i], self.base[j] = j, i
        self.table = table
        self.syms = table.column(self.q)   # extended when derivatives are formed
        self.eqs = _Equations(equations)
        self.origins = list(origins)
        self.rowind, self.cols = _incidence(equations, self.syms)
        bounds = self.rowind.tolist()
        cols = self.cols.tolist()
        self.inc = [cols[bounds[r]:bounds[r + 1]] for r in range(len(self.eqs))]
        self.diffed = [-1] * len(self.eqs)
        self.diff_of = [-1] * len(self.eqs)

    def add_derivative_var(self, i):
        d = self.q[i].derivative()
        j = len(self.q)
        self.q.append(d)
        self.pos[id(d)] = j
        self.der.append(-1)
        self.base.append(i)
        self.der[i] = j
        return j

    def differentiate(self, r):
        """Add d/dt of equation r structurally: every variable of r with its derivative
        (Pantelides gives each of them one before the equation is used again)."""
        vs = self.inc[r]
        k = len(self.eqs)
        self.eqs.append_pending()
        self.origins.append(None)
        self.inc.append(sorted(set(vs) | {self.der[i] for i in vs}))
        self.diffed.append(-1)
        self.diff_of.append(r)
        self.diffed[r] = k
        return k

    def form_derivatives(self, rated):
        """Form the pending differentiated equations and their exact incidence.

        ``rated`` are the known quantities with a declared derivative (``Quantity.rate``).
        """
        if len(self.q) > self.syms.numel():
            self.syms = join([self.syms, self.table.column(self.q[self.syms.numel():])])
        pending = [k for k in range(len(self.eqs)) if self.eqs.where[k] < 0]
        while pending:
            ready = [k for k in pending if self.eqs.where[self.diff_of[k]] >= 0]
            self._form(ready, rated)
            done = set(ready)
            pending = [k for k in pending if k not in done]

    def _form(self, rows, rated):
        bases = [self.diff_of[k] for k in rows]
        eqs = self.eqs.rows(bases)
        used = sorted({i for r in bases for i in self.inc[r]})
        syms = [self.syms[used], time]
        rates = [self.syms[[self.der[i] for i in used]], ca.SX(1)]
        if rated:   # knowns with a declared derivative (top-level inputs driving adaptors)
            ids = {id(q) for q in rated}
            for s in ca.symvar(eqs):
                q = quantity_of(s)
                if q is not None and id(q) in ids and id(q) not in self.pos:
                    syms.append(s)
                    rates.append(q.rate)
        deqs = ca.jtimes(eqs, ca.vertcat(*syms), ca.vertcat(*rates))
        cand = sorted(set(used) | {self.der[i] for i in used})
        sp = ca.jacobian_sparsity(deqs, self.syms[cand])
        rowind, cols = sp.get_crs()
        self.eqs.add(rows, deqs)
        for n, (k, r) in enumerate(zip(rows, bases, strict=True)):
            self.origins[k] = _DerivativeOrigin(self.origins[r], self.eqs, r)
            self.inc[k] = [cand[c] for c in cols[rowind[n]:rowind[n + 1]]]


def _pantelides(g, max_rounds, rated):
    n_eq0 = len(g.eqs)
    assign = {}   # var -> eq
    highest = np.array([d < 0 for d in g.der])
    match = _matching(g.rowind, g.cols, n_eq0, len(g.q), highest)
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
            raise _runaway(g, k, col_eqs, col_vars, max_rounds)
    g.form_derivatives(rated)
    return differentiated


def _runaway(g, k, col_eqs, col_vars, max_rounds):
    """The error when equation ``k`` still cannot be matched after ``max_rounds``
    differentiations; ``col_eqs`` and ``col_vars`` are the last (failed) search's
    equations, which would be differentiated once more, and their variables."""
    written = set()
    for r in col_eqs:
        while g.diff_of[r] >= 0:
            r = g.diff_of[r]
        written.add(r)
    rows = sorted(written)
    origins = [g.origins[r] for r in rows]
    listed = "; ".join(named_equation(o, g.eqs[r]) for o, r in zip(origins, rows, strict=True))
    names = _names([g.q[j] for j in col_vars]) or "none"
    comps = components_of(origins, [g.q[j] for j in col_vars])
    return StructureError(
        f"structurally singular: index reduction did not terminate: after {max_rounds} "
        f"differentiations of {named_equation(g.origins[k], g.eqs[k])} its highest "
        f"derivatives ({names}) are still claimed by other equations, and the equations "
        f"{listed} would need differentiating again (a differential index above "
        f"{max_rounds + 1}). Components involved: {listing(comps)}. Fix: a variable is "
        "prescribed (by a source, an exact=True reference or an equation of time) while "
        "the model needs more of its derivatives than that: prescribe it through a filter "
        "(exact=False sources) or put a compliant element between the source and the rest")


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
    return int(g.q[i].state_select)


def _numeric_jacobian(g, rows, cols, known):
    """Sparse d eqs[rows] / d q[cols] at the known values and the variables' start values.

    Variables without a start value get small distinct values, so that a nonlinear
    constraint is not evaluated at a degenerate point such as 0. Only the symbols that the
    Jacobian contains are inputs of its function (often none: linear constraints).
    """
    jac = ca.jacobian(g.eqs.rows(rows), g.syms[cols])
    used = ca.symvar(jac)
    given = None
    vals = []
    for s in used:
        q = quantity_of(s)
        k = g.pos.get(id(q)) if q is not None else None
        if k is None:
            if given is None:
                given = dict(zip((s.element_hash() for s in known[0]), known[1], strict=True))
            vals.append(given.get(s.element_hash(), 0.0))
        else:
            v = g.q[k].value
            vals.append(v if v is not None else 1e-3 * (1 + k % 7))
    arg = ca.vertcat(*used) if used else ca.SX(0, 1)
    value = ca.Function("dummy_jacobian", [arg], [jac])(vals)
    ri, ci = value.sparsity().get_triplet()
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
    indices, indptr = csc.indices.tolist(), csc.indptr.tolist()
    match_col = dict(initial or {})
    match_row = {r: c for c, r in match_col.items()}
    # Rows reached by a failed search are matched within a closed set that no later
    # augmenting path can leave; they are never searched again (linear total cost).
    dead = set()
    for c in order:
        parent, seen, stack, free = {}, set(), [c], None
        while stack and free is None:
            col = stack.pop()
            for r in indices[indptr[col]:indptr[col + 1]]:
                if r in seen or r in dead:
                    continue
                seen.add(r)
                parent[r] = col
                if r not in match_row:
                    free = r
                    break
                stack.append(match_row[r])
        if free is None:
            dead |= seen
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


def _sparse_selection(jac, levels, rank):
    """Columns of ``jac`` forming a regular square block, by sparse Gaussian elimination.

    The greedy choice on the linear matroid of the columns, level by level: the columns of
    the lowest ``levels`` value are pivoted first (as far as they are independent), then
    those of the next level against the rows still unpivoted, and so on. Within a level the
    pivot column is one of fewest remaining entries (ties broken by ``rank``), the pivot row
    the shortest among those within a threshold of the column's largest entry; entries that
    cancel (closed loops of rigidly related positions) are dropped, so a column without
    entries left depends on the pivots before it. Returns the sorted column indices, or
    None when fewer independent columns than rows exist.
    """
    m = jac.shape[0]
    csr = jac.tocsr()
    data, indices, indptr = csr.data.tolist(), csr.indices.tolist(), csr.indptr.tolist()
    rows = [dict(zip(indices[indptr[r]:indptr[r + 1]], data[indptr[r]:indptr[r + 1]], strict=True))
            for r in range(m)]
    at = [set() for _ in range(jac.shape[1])]   # column -> unpivoted rows containing it
    for r, row in enumerate(rows):
        for c in row:
            at[c].add(r)
    tol = 1e-10 * max(1.0, float(np.abs(csr.data).max(initial=0.0)))
    by_level = {}
    for c, level in enumerate(levels):
        by_level.setdefault(level, []).append(c)
    picked = []
    for level in sorted(by_level):
        heap = [(len(at[c]), rank[c], c) for c in by_level[level]]
        heapq.heapify(heap)
        while heap and len(picked) < m:
            count, _, c = heapq.heappop(heap)
            if count != len(at[c]):   # stale: fill or pivots changed the count
                heapq.heappush(heap, (len(at[c]), rank[c], c))
                continue
            if not count:
                continue
            big = max(abs(rows[r][c]) for r in at[c])
            pivot = min((r for r in at[c] if abs(rows[r][c]) >= 0.1 * big),
                        key=lambda r: (len(rows[r]), r))
            prow = rows[pivot]
            for k in prow:
                at[k].discard(pivot)
            a = prow[c]
            for r in list(at[c]):
                row = rows[r]
                f = row.pop(c) / a
                at[c].discard(r)
                for k, v in prow.items():
                    if k == c:
                        continue
                    new = row.get(k, 0.0) - f * v
                    if abs(new) > tol:
                        if k not in row:
                            at[k].add(r)
                        row[k] = new
                    elif k in row:
                        del row[k]
                        at[k].discard(r)
            rows[pivot] = None
            picked.append(c)
    return sorted(picked) if len(picked) == m else None


def _blockwise_selection(jac, match, levels, rank):
    """Dummy choice per connected block of constraints and candidates: the structural
    choice ``match`` where its block is regular, :func:`_sparse_selection` where not.

    The blocks are independent (the column matroid is their direct sum), so a closed loop
    in one part of a model does not change the states chosen elsewhere. Returns
    ``(columns, None, None)``, or ``(None, rows, columns)`` of a block without a regular
    choice.
    """
    m, n = jac.shape
    coo = jac.tocoo()
    graph = csr_matrix((np.ones(coo.nnz), (coo.row, m + coo.col)), shape=(m + n, m + n))
    _, label = connected_components(graph, directed=False)
    by_block = {}
    for k, b in enumerate(label.tolist()):
        by_block.setdefault(b, ([], []))[k >= m].append(k if k < m else k - m)
    csr = jac.tocsr()
    picked = []
    for block_rows, block_cols in by_block.values():
        if not block_rows:
            continue
        mine = [c for c in block_cols if c in match]
        if len(mine) == len(block_rows) == 1:   # most blocks: one constraint
            if abs(csr[block_rows[0], mine[0]]) > 1e-10:
                picked.extend(mine)
                continue
        sub = csr[block_rows][:, block_cols]
        if len(mine) == len(block_rows) > 1 and _regular(csr[block_rows][:, mine]):
            picked.extend(mine)
            continue
        local = _sparse_selection(sub, [levels[c] for c in block_cols],
                                  [rank[c] for c in block_cols])
        if local is None or not _regular(sub[:, local]):
            return None, block_rows, block_cols
        picked.extend(block_cols[k] for k in local)
    return sorted(picked), None, None


def _select_dummies(g, known):
    """Mattsson-Söderlind dummy derivative selection.

    At each differentiation level, among the candidate derivatives choose as many dummies as
    there are differentiated equations so that their Jacobian block is regular, preferring
    derivatives of variables with the lowest state priority. The structural choice (priority
    matching) is kept when its block is numerically regular: it is then also the best basis
    of the Jacobian's columns. Otherwise :func:`_blockwise_selection` finds that basis.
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
            rank = np.empty(len(cols), dtype=np.int64)
            rank[order] = np.arange(len(cols))
            picked, bad_rows, bad_cols = _blockwise_selection(
                jac, match, [_base_priority(g, j) for j in cols], rank.tolist())
            if picked is None:
                raise _selection_error(g, [rows[r] for r in bad_rows],
                                       [cols[c] for c in bad_cols], cset)
        chosen = [cols[c] for c in picked]
        dummies.update(chosen)
        rows = [g.diff_of[r] for r in rows if g.diff_of[g.diff_of[r]] >= 0]
        cands = {g.base[j] for j in chosen if g.base[g.base[j]] >= 0}
    return dummies


def _selection_error(g, bad, bad_cols, cset):
    """The error of a block of differentiated constraints without a regular choice of
    dummy derivatives: ``bad`` its equations, ``bad_cols`` the candidates (none when its
    coefficients vanish at the parameter and start values)."""
    origins = [g.origins[r] for r in bad]
    listed = "; ".join(named_equation(o, g.eqs[r]) for o, r in zip(origins, bad, strict=True))
    if bad_cols:
        free = [g.q[j] for j in bad_cols]
        return block_error(f"structurally singular: the constraints {listed} cannot be solved "
                           f"for any choice of {_names(free)}", origins, free, "redundant")
    named = [g.q[j] for j in sorted({j for r in bad for j in g.inc[r] if j in cset})]
    return block_error(f"singular: the constraints {listed} do not depend on {_names(named)} "
                       "at the parameter and start values (their coefficients are zero there)",
                       origins, named, "zero")


def reduce_index(equations, origins, variables, known, max_rounds=8, rated=(),
                 symbols=None, aliases=None):
    """Pantelides + dummy derivatives.

    Parameters
    ----------
    equations : list of casadi.SX, or casadi.SX
        Residuals after alias elimination (scalars, or one column).
    origins : list
        Their origins.
    variables : list of Quantity
        Unknown variables (not derivatives); their ``der`` quantities are added as needed.
    known : (list of casadi.SX, list of float)
        Parameters (and time, inputs) with values, at which dummy selection evaluates
        Jacobians together with the variables' start values.
    rated : list of Quantity
        Knowns with a declared time derivative (``Quantity.rate``: top-level inputs that
        drive adaptors), used when equations with them are differentiated.
    symbols : SymbolTable, optional
        Where to take the quantities' symbols from.
    aliases : AliasResult, optional
        The alias elimination ``equations`` come from: structural errors then trace the
        eliminated variables to the components that made them aliases.
    """
    if not isinstance(equations, ca.SX):
        equations = _column(equations)
    quantities = list(variables)
    for q in variables:
        d = q.used_derivative
        while d is not None:
            quantities.append(d)
            d = d.used_derivative
    g = _Graph(quantities, equations, origins, symbols or SymbolTable())
    classes = variable_classes(g.q, g.base)
    _, _, match = structural_check(g.eqs, g.origins, g.q, (g.rowind, g.cols), aliases,
                                   classes)
    if len(g.eqs) != sum(1 for d in g.der if d < 0):   # fewer equations than unknowns
        raise structure_error(g.eqs, g.origins, g.q, (g.rowind, g.cols), aliases, match,
                              classes)
    differentiated = _pantelides(g, max_rounds, rated)
    dummies = _select_dummies(g, known) if differentiated else set()
    states, sders = [], []
    for i in range(len(g.q)):
        if g.der[i] >= 0 and g.der[i] not in dummies:
            states.append(i)
            sders.append(g.der[i])
    state_set = set(states)
    _check_always(g, state_set)
    others = [i for i in range(len(g.q)) if i not in state_set]
    column = np.empty(len(g.q), dtype=np.int64)
    column[others + states] = np.arange(len(g.q))
    return IndexResult(
        residuals=g.eqs.all(), origins=g.origins,
        states=[g.q[i] for i in states], state_derivatives=[g.q[i] for i in sders],
        unknowns=[g.q[i] for i in others], dummies=[g.q[i] for i in sorted(dummies)],
        differentiated=differentiated, incidence=(
            np.concatenate([[0], np.cumsum([len(row) for row in g.inc])]).astype(np.int64),
            column[np.fromiter((c for row in g.inc for c in row), dtype=np.int64)]))


def _check_always(g, state_set):
    """StateSelect.always is a requirement (Modelica 4.9.7.1): such a variable whose
    derivative appears must be a state, else the structure is an error naming it."""
    lost = [g.q[i] for i in range(len(g.q)) if g.base[i] < 0 and g.der[i] >= 0
            and int(g.q[i].state_select) == 4 and i not in state_set]
    if lost:
        raise StructureError(
            f"{_names(lost)} with StateSelect.always cannot be a state: the constraints "
            "that tie it to other states make its derivative a dummy; relax it to prefer "
            "or remove the constraint")
