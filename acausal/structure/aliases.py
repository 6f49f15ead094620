"""Alias elimination: collapse ``x = ±y + c`` and ``x = c`` (c a parameter expression).

Connections produce long chains of such equations; eliminating them first shrinks the
system several-fold before matching. A union-find carrying sign and offset finds the classes;
each class keeps one representative, chosen by: derivative used, state priority, fixed start,
short name. Every eliminated variable stays observable through its alias expression.

Most equations of a large model are connection equations and copies of a few component
templates (see :class:`~acausal.flat.FlatModel`): their form is known without looking at
each one, so they are classified once per template and substituted as sparse matrices
(numpy/scipy); casadi inspects only the equations written one by one, and the few copies
whose form a substitution can change.
"""

from dataclasses import dataclass, field
from operator import attrgetter

import casadi as ca
import numpy as np
from scipy.sparse import csr_matrix

from ..flat import LazyEquations, join
from ..variable import initial as initial_flag, time

__all__ = ["AliasResult", "eliminate_aliases"]


@dataclass
class AliasResult(LazyEquations):
    """Output of :func:`eliminate_aliases`.

    Attributes
    ----------
    variables : list of Quantity
        Unknowns left (class representatives and variables in no alias class).
    residuals : casadi.SX
        Column of the equations left, with every alias substituted (:attr:`equations` as a
        list).
    origins : list
        Their origins.
    initial_equations : list of casadi.SX
        The flat model's initial equations, aliases substituted.
    substitution : (casadi.SX, casadi.SX)
        Symbols replaced (eliminated variables, then derivatives of eliminated variables)
        and their replacements.
    symbols : casadi.SX
        Column of the symbols of the flat model's variables.
    members, values, member_quantities
        Indices into the flat variables of the eliminated ones, their values (a column)
        and their Quantities; :attr:`aliases` pairs the last two.
    rows : numpy.ndarray
        The flat model's row of each equation left (the others were consumed as aliases).
    flat : FlatModel or None
        The flat model eliminated from; structural error messages trace the eliminated
        variables back to the equations and components that made them aliases.
    """

    variables: list
    residuals: ca.SX
    origins: list
    initial_equations: list
    substitution: tuple = (ca.SX(0, 1), ca.SX(0, 1))
    symbols: ca.SX = field(default_factory=lambda: ca.SX(0, 1))
    members: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    values: ca.SX = field(default_factory=lambda: ca.SX(0, 1))
    member_quantities: list = field(default_factory=list)
    rows: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    flat: object = field(default=None, repr=False)
    _aliases: list = field(default=None, repr=False)
    _equations: list = field(default=None, repr=False)

    @property
    def aliases(self):
        """Each eliminated variable and its value: list of (Quantity, casadi.SX)."""
        if self._aliases is None:
            values = ca.vertsplit(self.values) if self.members.size else []
            self._aliases = list(zip(self.member_quantities, values, strict=True))
        return self._aliases

    def reported(self):
        """Column of every flat variable's value: its symbol, or its alias value."""
        out = ca.SX(self.symbols)
        if self.members.size:
            out[self.members.tolist()] = self.values
        return out

    def substitute(self, exprs):
        """Apply the alias substitution to other expressions (list in, list out)."""
        old, new = self.substitution
        if not exprs or old.numel() == 0:
            return list(exprs)
        return ca.vertsplit(ca.substitute(ca.vertcat(*exprs), old, new))


def _offset_values(offsets):
    """(values, symbolic): the number of each constant offset, and which depend on symbols."""
    free = ca.symvar(offsets)
    if not free:
        return np.array(ca.evalf(offsets)).ravel().tolist(), np.zeros(offsets.numel(), bool)
    p = ca.vertcat(*free)
    symbolic = np.diff(np.asarray(ca.jacobian_sparsity(offsets, p).get_crs()[0])) > 0
    f = ca.Function("alias_offsets", [p], [offsets])
    return np.array(f(np.zeros(p.numel()))).ravel().tolist(), symbolic


class _Pairs:
    """Three-term rows by (pair of unknowns with normalised coefficients, offset)."""

    def __init__(self):
        self.seen = {}    # key -> (row, third unknown, its normalised coefficient)
        self.keys = {}    # row -> its keys in `seen`

    def forget(self, rows):
        """Drop what was recorded for ``rows`` (their substituted form has changed)."""
        for row in self.keys.keys() & set(rows):
            for key in self.keys.pop(row):
                if self.seen.get(key, (None,))[0] == row:
                    del self.seen[key]

    def match(self, row, terms, off):
        """The two-term alias c*z - c'*z' = 0 of ``row`` with an earlier row, or None."""
        (c0, a0), (c1, a1), (c2, a2) = terms
        keys = {}
        # The pair without the third term, for each term as the third.
        for p, q, third in (((c1, a1), (c2, a2), (c0, a0)), ((c0, a0), (c2, a2), (c1, a1)),
                            ((c0, a0), (c1, a1), (c2, a2))):
            sign = p[1]   # normalise so the first coefficient of the pair is +1
            offset_key = keys.get(sign)
            if offset_key is None:
                offset_key = keys[sign] = _offset_key(off, sign)
            key = (p[0], q[0], q[1] * sign, offset_key)
            other = self.seen.get(key)
            if other is None:
                self.seen[key] = (row, third[0], third[1] * sign)
                self.keys.setdefault(row, []).append(key)
            elif other[1] != third[0]:
                # (row) - (other row), both normalised: c*z - c'*z' = 0.
                return [(third[0], third[1] * sign), (other[1], -other[2])]
        return None


def _offset_key(off, sign):
    """Hashable value of sign * off (a number, an :class:`_Offset` or a casadi expression)."""
    if isinstance(off, float):
        return off * sign
    if isinstance(off, _Offset):
        return ("linear",) + off.key(sign)
    return (sign, str(off))


def _unit_coefficients(jac):
    """Per nonzero of jac: +1 or -1 when the entry is that constant, else 0.

    Evaluated numerically at two random points (one call each) instead of inspecting every
    entry symbolically.
    """
    free = ca.symvar(jac)
    f = ca.Function("alias_coefficients", [ca.vertcat(*free)] if free else [ca.SX(0, 1)],
                    [ca.vec(jac.nz[:]) if jac.nnz() else ca.SX(0, 1)])
    rng = np.random.default_rng(1)
    a = np.array(f(rng.uniform(0.5, 2.0, len(free)))).ravel()
    b = np.array(f(rng.uniform(0.5, 2.0, len(free)))).ravel()
    return np.where((a == b) & (np.abs(a) == 1.0), a, 0.0)



# Row kinds. LINEAR: sum of numeric coefficients times variables plus a parameter offset,
# substituted as sparse matrices. INSPECT: looked at by casadi (written equations, and copies
# whose Jacobian depends on the variables), as every row was before templates. PARAMETRIC:
# copies linear in the variables with parameter coefficients; they can only become aliases
# when a variable with a non-unit coefficient becomes constant or two of their variables
# fall into one class, and are inspected then. FIXED: offset depends on time, derivatives or
# inputs, which no substitution removes: never an alias.
_LINEAR, _INSPECT, _PARAMETRIC, _FIXED = 0, 1, 2, 3
_MAX_ROUNDS = 10


class _Offset:
    """A constant plus a linear combination of symbolic parameter expressions ("atoms").

    Composing alias offsets with casadi arithmetic costs a Python-to-C call per operation;
    keeping them as coefficient dictionaries until the end costs almost nothing.
    """

    __slots__ = ("const", "terms")

    def __init__(self, const, terms):
        self.const = const
        self.terms = terms

    def _combine(self, other, sign):
        if isinstance(other, _Offset):
            terms = dict(self.terms)
            for k, v in other.terms.items():
                terms[k] = terms.get(k, 0.0) + sign * v
            return _Offset(self.const + sign * other.const, terms)
        return _Offset(self.const + sign * other, self.terms)

    def __add__(self, other):
        return self._combine(other, 1.0)

    __radd__ = __add__

    def __sub__(self, other):
        return self._combine(other, -1.0)

    def __rsub__(self, other):
        return (-self)._combine(other, 1.0)

    def __mul__(self, k):
        if k == 1.0:   # offsets are never changed in place: sharing is safe
            return self
        return _Offset(self.const * k, {a: v * k for a, v in self.terms.items()})

    __rmul__ = __mul__

    def __neg__(self):
        return self * -1.0

    def key(self, sign):
        """Hashable value of ``sign * self`` (zero terms dropped)."""
        return (self.const * sign,
                tuple(sorted((a, v * sign) for a, v in self.terms.items() if v != 0.0)))


class _SignedUnionFind:
    """x_i = sign_i * x_parent + offset_i; node `zero` is the constant 0.

    Roots keep sign 1 and offset 0, so :meth:`arrays` can compose whole paths at once.
    """

    def __init__(self, n):
        self.parent = list(range(n + 1))
        self.sign = [1.0] * (n + 1)
        self.offset = [0.0] * (n + 1)
        self.symbolic = set()   # nodes whose offset is an _Offset
        self.zero = n

    def _set_offset(self, node, value):
        self.offset[node] = value
        if isinstance(value, _Offset):
            self.symbolic.add(node)

    def find(self, i):
        parent = self.parent
        p = parent[i]
        if p == i:
            return i, 1.0, 0.0
        if parent[p] == p:
            return p, self.sign[i], self.offset[i]
        path = []
        while self.parent[i] != i:
            path.append(i)
            i = self.parent[i]
        root = i
        # Compose from the node nearest the root outwards (path compression).
        for node in reversed(path):
            p = self.parent[node]
            if p != root:
                self._set_offset(node, self.sign[node] * self.offset[p] + self.offset[node])
                self.sign[node] = self.sign[node] * self.sign[p]
                self.parent[node] = root
        if not path:
            return root, 1.0, 0.0
        return root, self.sign[path[0]], self.offset[path[0]]

    def union(self, x, y, s, c):
        """Record x = s*y + c. False when x and y are already in one class."""
        rx, sx, cx = self.find(x)
        ry, sy, cy = self.find(y)
        if rx == ry:
            return False
        k = sx * s * sy
        off = sx * (s * cy + c - cx)
        if rx == self.zero:   # the constant stays the root of its class
            self.parent[ry], self.sign[ry] = rx, k
            self._set_offset(ry, -k * off)
        else:
            self.parent[rx], self.sign[rx] = ry, k
            self._set_offset(rx, off)
        return True

    def arrays(self, n_atoms):
        """(root, sign, constant, atom coefficients) of every node relative to its root.

        Vectorised path composition: each step jumps every node to its grandparent.
        """
        parent = np.array(self.parent, dtype=np.int64)
        sign = np.array(self.sign)
        offsets = list(self.offset)
        ri, ci, vi = [], [], []
        for i in self.symbolic:
            o = offsets[i]
            offsets[i] = o.const
            ri.extend([i] * len(o.terms))
            ci.extend(o.terms)
            vi.extend(o.terms.values())
        const = np.array(offsets, dtype=float)
        terms = csr_matrix((vi, (ri, ci)), shape=(len(parent), n_atoms))
        while True:
            grand = parent[parent]
            if np.array_equal(grand, parent):
                break
            const = sign * const[parent] + const
            terms = _scale_rows(terms[parent], sign) + terms
            sign = sign * sign[parent]
            parent = grand
        return parent, sign, const, terms.tocsr()


def _scale_rows(m, factors):
    m = m.tocsr(copy=True)
    m.data *= np.repeat(factors, np.diff(m.indptr))
    return m


class _Forms:
    """What is known about every flat equation before any substitution.

    ``kind`` per row; for linear rows their coefficients (``linear``, rows x variables),
    constant offsets and symbolic offset atoms; for parametric rows the variables whose
    coefficient is not a constant +-1 (``blocking``); for every row its variables
    (``incidence``).
    """

    def __init__(self, flat, xs, atoms):
        self.n_rows = n_rows = flat.residuals.numel()
        self.n = n = len(flat.variables)
        self.kind = np.full(n_rows, _INSPECT, dtype=np.int8)
        self.const = np.zeros(n_rows)
        self.atom = np.full(n_rows, -1, dtype=np.int64)
        lin, block, inc = ([], [], []), ([], []), ([], [])
        known = np.zeros(n_rows, dtype=bool)
        conn = flat.connections
        if conn is not None and len(conn.rows):
            rows = np.repeat(conn.rows, np.diff(conn.indptr))
            self.kind[conn.rows] = _LINEAR
            known[conn.rows] = True
            for part, values in zip(lin, (rows, conn.cols, conn.coefs), strict=True):
                part.append(values)
            inc[0].append(rows)
            inc[1].append(conn.cols)
        for tb in flat.templates:
            _template_forms(tb, self, lin, block, inc, atoms)
            known[tb.rows.ravel()] = True
        written = np.nonzero(~known)[0]
        if len(written) and n:
            ri, ci = ca.jacobian_sparsity(flat.residuals[written.tolist()], xs).get_triplet()
            inc[0].append(written[np.asarray(ri, dtype=np.int64)])
            inc[1].append(np.asarray(ci, dtype=np.int64))
        self.linear = _csr(lin, (n_rows, n))
        self.blocking = _csr(block + ([],), (n_rows, n), bool)
        self.incidence = _csr(inc + ([],), (n_rows, n), bool)
        self.rows_of = self.incidence.T.tocsr()


def _csr(parts, shape, dtype=float):
    rows, cols = (np.concatenate(p) if p else np.zeros(0, dtype=np.int64) for p in parts[:2])
    if len(parts) > 2 and parts[2]:
        data = np.concatenate(parts[2])
    else:
        data = np.ones(len(rows), dtype=dtype)
    return csr_matrix((data, (rows.astype(np.int64), cols.astype(np.int64))), shape=shape)


def _template_forms(tb, forms, lin, block, inc, atoms):
    """Classify the rows of one template once and record them for all its copies."""
    var = tb.variables
    n_in = var.shape[1]
    varpos = np.nonzero(var[0] >= 0)[0]
    if not np.array_equal(var >= 0, np.broadcast_to(var[0] >= 0, var.shape)):
        return   # copies differ in which inputs are variables: inspected one by one
    x = ca.SX.sym("x", n_in)
    res = tb.function(x, time, initial_flag)
    m = res.numel()
    v = _pick(x, varpos.tolist())
    n_own = n_in - tb.derivatives
    derivs = ca.vertcat(_pick(x, range(n_own, n_in)), time, initial_flag)
    params = _pick(x, [k for k in range(n_own) if var[0, k] < 0])
    every = ca.vertcat(x, time, initial_flag)
    jac = ca.jacobian(res, v)
    pattern = ca.jacobian_sparsity(res, v)
    jr, jc = (np.asarray(a, dtype=np.int64) for a in jac.sparsity().get_triplet())
    pr, pc = (np.asarray(a, dtype=np.int64) for a in pattern.get_triplet())
    for k in range(m):
        inc_cols = pc[pr == k]
        inc[0].append(tb.rows[:, k].repeat(len(inc_cols)))
        inc[1].append(var[:, varpos[inc_cols]].ravel())
    entries = ca.vec(jac.nz[:]) if jac.nnz() else ca.SX(0, 1)
    nonlinear = _rows_depending(entries, v, jr, m)
    symbolic_entry = _rows_depending(entries, every, None, entries.numel())
    values = _at_zero(entries, every)
    unit_at_random = (_unit_coefficients(jac) != 0.0) if jac.nnz() else np.zeros(0, bool)
    offsets = ca.substitute(res, v, ca.DM.zeros(v.shape))
    fixed_offset = _rows_depending(offsets, derivs, None, m)
    symbolic_offset = _rows_depending(offsets, params, None, m)
    offset_values = _at_zero(offsets, every)
    sym_rows = []
    for k in range(m):
        at = np.nonzero(jr == k)[0]
        cols = jc[at]
        weird = (len(cols) != np.count_nonzero(pr == k)
                 or np.any(~symbolic_entry[at] & (values[at] == 0.0)))
        if nonlinear[k] or weird:
            continue   # _INSPECT
        rows = tb.rows[:, k]
        if fixed_offset[k]:
            forms.kind[rows] = _FIXED
        elif not symbolic_entry[at].any():
            forms.kind[rows] = _LINEAR
            lin[0].append(rows.repeat(len(cols)))
            lin[1].append(var[:, varpos[cols]].ravel())
            lin[2].append(np.tile(values[at], len(rows)))
            if symbolic_offset[k]:
                sym_rows.append(k)
            else:
                forms.const[rows] = offset_values[k]
        elif np.any(symbolic_entry[at] & unit_at_random[at]):
            continue   # a coefficient that evaluates to +-1: inspected, as written
        else:
            forms.kind[rows] = _PARAMETRIC
            stuck = cols[symbolic_entry[at] | (np.abs(values[at]) != 1.0)]
            block[0].append(rows.repeat(len(stuck)))
            block[1].append(var[:, varpos[stuck]].ravel())
    if sym_rows:
        f = ca.Function("offsets", [x, time, initial_flag], [offsets[sym_rows]])
        copies = tb.rows.shape[0]
        values_sx = ca.vec(f.map(copies)(tb.symbols, time, initial_flag))
        first = sum(a.numel() for a in atoms)
        atoms.append(values_sx)
        # atom of copy j, row sym_rows[i]: first + j * len(sym_rows) + i
        for i, k in enumerate(sym_rows):
            forms.atom[tb.rows[:, k]] = first + np.arange(copies) * len(sym_rows) + i


def _pick(x, indices):
    return ca.vertcat(*[x[k] for k in indices]) if len(indices) else ca.SX(0, 1)


def _at_zero(expr, syms):
    """Values of expr with every symbol at 0 (only read where expr is constant)."""
    if expr.numel() == 0:
        return np.zeros(0)
    f = ca.Function("at_zero", [syms], [expr])
    return np.array(f(np.zeros(syms.numel()))).ravel()


def _rows_depending(expr, syms, rows_of_entries, m):
    """Which of m rows depend on syms (entries of expr belong to rows_of_entries)."""
    out = np.zeros(m, dtype=bool)
    if expr.numel() == 0 or syms.numel() == 0:
        return out
    dep = np.diff(np.asarray(ca.jacobian_sparsity(expr, syms).get_crs()[0])) > 0
    if rows_of_entries is None:
        return dep
    out[rows_of_entries[dep]] = True
    return out


def _priorities(flat):
    """One integer per variable: derivative used, state priority, fixed start, short name."""
    variables, n = flat.variables, len(flat.variables)
    der = np.fromiter((q.used_derivative is not None for q in variables), dtype=np.int64, count=n)
    # map with attrgetter, bool and len loops in C (StateSelect is an IntEnum).
    select = np.fromiter(map(attrgetter("state_select"), variables), dtype=np.int64, count=n)
    fixed = np.fromiter(map(bool, map(attrgetter("fixed"), variables)), dtype=np.int64,
                        count=n)
    length = np.fromiter(map(len, flat.variable_paths), dtype=np.int64, count=n)
    return ((der * 8 + select) * 2 + fixed) * 1_000_000 - length


def _linear_candidates(forms, rows, state):
    """(row, terms, offset) of the linear rows that are aliases under the current map."""
    root, sign, const, terms = state
    n = forms.n
    a = forms.linear[rows]
    kept = root[:n] != n
    proj = csr_matrix((sign[:n][kept], (np.nonzero(kept)[0], root[:n][kept])), shape=(n, n))
    sub = (a @ proj).tocsr()
    sub.eliminate_zeros()
    sub.sort_indices()
    off_const = forms.const[rows] + a @ const[:n]
    off_terms = None
    if terms.shape[1]:
        own = forms.atom[rows]
        at = np.nonzero(own >= 0)[0]
        own = csr_matrix((np.ones(len(at)), (at, own[at])), shape=(len(rows), terms.shape[1]))
        off_terms = (own + a @ terms[:n]).tocsr()
    if off_terms is not None:
        off_terms.eliminate_zeros()
    counts = np.diff(sub.indptr)
    bad = np.zeros(len(rows), dtype=bool)
    row_of_nz = np.repeat(np.arange(len(rows)), counts)
    bad[row_of_nz[np.abs(sub.data) != 1.0]] = True
    take = np.nonzero((counts >= 1) & (counts <= 3) & ~bad)[0]
    indptr, cols, data = sub.indptr.tolist(), sub.indices.tolist(), sub.data.tolist()
    out = []
    rows_list = rows.tolist()
    oc = off_const.tolist()
    if off_terms is not None:
        tp, ti, tv = (off_terms.indptr.tolist(), off_terms.indices.tolist(),
                      off_terms.data.tolist())
    for k in take.tolist():
        start, end = indptr[k], indptr[k + 1]
        found = list(zip(cols[start:end], data[start:end], strict=True))
        off = oc[k]
        if off_terms is not None and tp[k + 1] > tp[k]:
            lo, hi = tp[k], tp[k + 1]
            off = _Offset(off, dict(zip(ti[lo:hi], tv[lo:hi], strict=True)))
        out.append((rows_list[k], found, off))
    return out


def _map_of(cols, state, xs, atom_column):
    """(old, new): the variables ``cols`` that are not roots, and their values."""
    root, sign, const, terms = state
    cols = np.asarray(cols, dtype=np.int64)
    members = cols[root[cols] != cols]
    if len(members) == 0:
        return ca.SX(0, 1), ca.SX(0, 1)
    zero = len(root) - 1
    to_var = root[members] != zero
    m, n = len(members), xs.numel()
    at = np.nonzero(to_var)[0]
    proj = ca.DM.triplet(at.tolist(), root[members][at].tolist(),
                         ca.DM(sign[members][at]), m, n)
    new = ca.mtimes(proj, xs) + ca.DM(const[members])
    if terms.shape[1]:
        coef = terms[members].tocoo()
        if coef.nnz:
            c = ca.DM.triplet(coef.row.tolist(), coef.col.tolist(), ca.DM(coef.data), m,
                              atom_column.numel())
            new = new + ca.mtimes(c, atom_column)
    return xs[members.tolist()], new


def _inspected_candidates(g0, rows, forms, state, xs, atom_column, not_constant):
    """(row, terms, offset) of the rows that casadi finds to be aliases under the map."""
    if len(rows) == 0:
        return []
    root = state[0]
    cols = np.unique(forms.incidence[rows].indices)
    old, new = _map_of(cols, state, xs, atom_column)
    g = g0[rows.tolist()]
    current = ca.substitute(g, old, new) if old.numel() else g
    present = np.unique(root[cols])
    present = present[present < forms.n]
    return _affine_rows(current, rows, xs, present, not_constant)


def _affine_rows(g, ids, xs, present, not_constant):
    """Rows of g of the form a*x + b*y + c*z + e with a, b, c in {-1, +1}, e a parameter
    expression, as (flat row, [(col, coeff), ...], offset); ``present`` are the variables
    (indices into xs) that g can contain.

    The filtering runs on whole vectors (numpy, one casadi call per step); only the rows that
    pass it are visited in Python.
    """
    if g.numel() == 0 or len(present) == 0:
        return []
    u = xs[present.tolist()]
    sp = ca.jacobian_sparsity(g, u)
    rowind = np.asarray(sp.get_crs()[0])
    counts = np.diff(rowind)
    rows = np.nonzero((counts >= 1) & (counts <= 3))[0]
    if len(rows) == 0:
        return []
    gc = g[rows.tolist()]
    jac = ca.jacobian(gc, u)
    offsets = ca.substitute(gc, u, ca.DM.zeros(u.shape))
    ok = np.ones(len(rows), dtype=bool)
    if not_constant.numel():
        ok &= np.diff(np.asarray(
            ca.jacobian_sparsity(offsets, not_constant).get_crs()[0])) == 0
    unit = _unit_coefficients(jac)
    jrow, jcol = (np.asarray(a, dtype=np.int64) for a in jac.sparsity().get_triplet())
    # A coefficient that depends on the variables is no alias, though it may be +-1 at the
    # random points: y = |u| has coefficient sign(u), 1 for every positive u.
    ok &= ~_rows_depending(ca.vec(jac.nz[:]) if jac.nnz() else ca.SX(0, 1), u, jrow,
                           len(rows))
    ok &= np.bincount(jrow, minlength=len(rows)) == counts[rows]
    ok &= np.bincount(jrow, weights=unit == 0.0, minlength=len(rows)) == 0
    numeric, symbolic = _offset_values(offsets)
    # Terms of each row by increasing column (triplets come column by column).
    order = np.lexsort((jcol, jrow))
    jrow, jcol, unit = jrow[order], present[jcol[order]], unit[order]
    start = np.searchsorted(jrow, np.arange(len(rows) + 1))
    jcol, unit = jcol.tolist(), unit.tolist()
    out = []
    for k in np.nonzero(ok)[0].tolist():
        terms = [(jcol[i], unit[i]) for i in range(start[k], start[k + 1])]
        out.append((int(ids[rows[k]]), terms, offsets[k] if symbolic[k] else numeric[k]))
    return out


def _parametric_to_inspect(forms, rows, state):
    """Parametric rows whose form the current map can have changed: a variable with a
    non-unit coefficient has become constant, or two variables share a class."""
    if len(rows) == 0:
        return rows
    root = state[0]
    n = forms.n
    zero = np.zeros(n)
    zero[root[:n] == n] = 1.0
    blocked = forms.blocking[rows].astype(float) @ zero > 0
    inc = forms.incidence[rows].tocsr()
    vars_in = inc.indices
    keep = root[vars_in] != n
    per_row = np.repeat(np.arange(len(rows)), np.diff(inc.indptr))
    pairs = np.unique(np.stack([per_row[keep], root[vars_in][keep]]), axis=1)
    distinct = np.bincount(pairs[0], minlength=len(rows)) if pairs.size else np.zeros(
        len(rows), dtype=np.int64)
    shared = distinct < np.bincount(per_row[keep], minlength=len(rows))
    return rows[blocked | shared]


def eliminate_aliases(flat):
    """Eliminate alias equations of a :class:`~acausal.flat.FlatModel`."""
    variables = flat.variables
    n = len(variables)
    xs = flat.symbols
    g0 = flat.residuals
    not_constant = join([ca.vertcat(time, initial_flag), flat.symbol_table.column(
        flat.inputs + flat.derivatives() + flat.pres()),
        ca.vertcat(*[c.sym for c in flat.conditions])])
    atoms = []   # SX columns of symbolic offsets (parameter expressions), one index each
    forms = _Forms(flat, xs, atoms)
    uf = _SignedUnionFind(n)
    consumed = np.zeros(forms.n_rows, dtype=bool)
    pairs = _Pairs()
    live = np.arange(forms.n_rows)
    n_atoms = sum(a.numel() for a in atoms)
    state = uf.arrays(n_atoms)
    first = True
    # Substituting aliases exposes new ones (s_rel = flange_b.s - flange_a.s has three
    # unknowns until flange_a.s is known to be constant): repeat until nothing changes.
    for _ in range(_MAX_ROUNDS):
        live = live[~consumed[live]]
        pairs.forget(live.tolist())
        kind = forms.kind[live]
        inspect = live[kind == _INSPECT]
        if not first:
            inspect = np.union1d(inspect, _parametric_to_inspect(
                forms, live[kind == _PARAMETRIC], state))
        atom_column = ca.vertcat(*atoms) if atoms else ca.SX(0, 1)
        candidates = (_linear_candidates(forms, live[kind == _LINEAR], state)
                      + _inspected_candidates(g0, inspect, forms, state, xs, atom_column,
                                              not_constant))
        candidates.sort(key=lambda c: c[0])
        done = []
        for row, terms, off in candidates:
            if len(terms) == 3:
                terms = pairs.match(row, terms, off)
                if terms is None:
                    continue
                off = 0.0
            elif isinstance(off, ca.SX):
                atoms.append(off)
                off = _Offset(0.0, {n_atoms: 1.0})
                n_atoms += 1
            if len(terms) == 1:
                (c, a), = terms
                ok = uf.union(c, uf.zero, 1.0, -a * off)
            else:
                (c1, a1), (c2, a2) = terms
                ok = uf.union(c1, c2, -a2 * a1, -off * a1)
            if ok:
                done.append(row)
        consumed[done] = True
        first = False
        before, state = state[0], uf.arrays(n_atoms)
        changed = np.nonzero(state[0] != before)[0]
        changed = changed[changed < n]
        if len(changed) == 0:
            break
        live = np.unique(forms.rows_of[changed].indices)

    atom_column = ca.vertcat(*atoms) if atoms else ca.SX(0, 1)
    members, best, keep = _representatives(flat, state, n)
    root, sign, const, terms = state
    # q = s*R + c and best = sb*R + cb  =>  q = s*sb*best + (c - s*sb*cb)
    to_var = best >= 0
    b = np.where(to_var, best, n)
    sb = np.where(to_var, sign[b], 1.0)
    k = sign[members] * sb
    offs = const[members] - k * np.where(to_var, const[b], 0.0)
    m = len(members)
    if m:
        proj = ca.DM.triplet(np.nonzero(to_var)[0].tolist(), best[to_var].tolist(),
                             ca.DM(k[to_var]), m, n)
        new = ca.mtimes(proj, xs) + ca.DM(offs)
        if n_atoms:
            coef = (terms[members] - _scale_rows(terms[b], k * to_var)).tocoo()
            coef.eliminate_zeros()
            if coef.nnz:
                new = new + ca.mtimes(ca.DM.triplet(coef.row.tolist(), coef.col.tolist(),
                                                    ca.DM(coef.data), m, n_atoms), atom_column)
        old = xs[members.tolist()]
    else:
        old, new = ca.SX(0, 1), ca.SX(0, 1)
    values = new
    old, new = _with_derivatives(flat, members, best, k, old, new)
    live = np.nonzero(~consumed)[0].tolist()
    remaining = g0[live] if live else ca.SX(0, 1)
    equations = ca.substitute(remaining, old, new) if old.numel() else remaining
    initial = list(flat.initial_equations)
    if initial and old.numel():
        initial = ca.vertsplit(ca.substitute(ca.vertcat(*initial), old, new))
    return AliasResult([variables[i] for i in keep], equations,
                       [flat.origins[r] for r in live], initial, (old, new), xs, members,
                       values, [variables[i] for i in members.tolist()],
                       np.asarray(live, dtype=np.int64), flat)


def _with_derivatives(flat, members, best, k, old, new):
    """The substitution ``old -> new`` extended by ``der(member) -> k * der(best)`` (0 for a
    member of the constant's class) for the members whose derivative appears."""
    variables = flat.variables
    members, best = members.tolist(), best.tolist()
    at = [t for t, i in enumerate(members) if variables[i].used_derivative is not None]
    if not at:
        return old, new
    to_var = [t for t in at if best[t] >= 0]
    # Creates der(best) where only a member's derivative was used.
    targets = [variables[best[t]].derivative() for t in to_var]
    table = flat.symbol_table
    der_old = table.column([variables[members[t]].used_derivative for t in at])
    der_new = ca.SX.zeros(len(at), 1)
    if to_var:
        row = {t: r for r, t in enumerate(at)}
        proj = ca.DM.triplet([row[t] for t in to_var], list(range(len(to_var))),
                             ca.DM(k[to_var]), len(at), len(to_var))
        der_new = ca.densify(ca.mtimes(proj, table.column(targets)))
    return join([old, der_old]), join([new, der_new])


def _representatives(flat, state, n):
    """Eliminated variables (in class order), the representative each is expressed in
    (-1: the constant), and the variables kept (singletons first, then representatives).

    Classes come in the order of their first non-root member, the root first within its
    class; the representative is the member of highest priority, the root winning ties,
    then the lowest index (the order of the union-find this replaces).
    """
    root = state[0][:n]
    idx = np.arange(n)
    nonroot = root != idx
    has_members = np.zeros(n + 1, dtype=bool)
    has_members[root[nonroot]] = True
    single = np.nonzero(~nonroot & ~has_members[:n])[0]
    if not nonroot.any():
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64), single
    first_member = np.full(n + 1, n + 1, dtype=np.int64)
    np.minimum.at(first_member, root[nonroot], idx[nonroot])
    in_class = nonroot | has_members[:n]
    cls = np.where(nonroot, root, idx)[in_class]
    elems = idx[in_class]
    is_root = ~nonroot[in_class]
    prio = _priorities(flat)[elems]
    # Within a class: root first, then by index.
    order = np.lexsort((elems, ~is_root, first_member[cls]))
    cls, elems, is_root, prio = cls[order], elems[order], is_root[order], prio[order]
    starts = np.nonzero(np.r_[True, cls[1:] != cls[:-1]])[0]
    ends = np.r_[starts[1:], len(cls)]
    # Highest priority; among equals the first in class order (root, then lowest index).
    rank = np.lexsort((np.arange(len(cls)), -prio, cls))   # sorted by class, best first
    best_at = np.empty(len(starts), dtype=np.int64)
    group_of = np.repeat(np.arange(len(starts)), ends - starts)
    first_in_rank = np.r_[True, cls[rank][1:] != cls[rank][:-1]]
    best_at[group_of[rank[first_in_rank]]] = rank[first_in_rank]
    best = elems[best_at]
    best[cls[starts] == n] = -1      # the constant's class keeps no variable
    best_of = np.repeat(best, ends - starts)
    drop = np.ones(len(cls), dtype=bool)
    drop[best_at[cls[starts] != n]] = False
    members = elems[drop]
    kept = best[best >= 0]
    return members, best_of[drop], np.concatenate([single, kept])
