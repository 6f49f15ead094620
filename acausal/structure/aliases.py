"""Alias elimination: collapse ``x = ±y + c`` and ``x = c`` (c a parameter expression).

Connections produce long chains of such equations; eliminating them first shrinks the
system several-fold before matching. A union-find carrying sign and offset finds the classes;
each class keeps one representative, chosen by: derivative used, state priority, fixed start,
short name. Every eliminated variable stays observable through its alias expression.
"""

from dataclasses import dataclass, field

import casadi as ca
import numpy as np
from scipy.sparse import csr_matrix

from ..variable import initial as initial_flag, time

__all__ = ["AliasResult", "eliminate_aliases"]


@dataclass
class AliasResult:
    """Output of :func:`eliminate_aliases`.

    Attributes
    ----------
    variables : list of Quantity
        Unknowns left (class representatives and variables in no alias class).
    equations, origins : list
        Equations left, with every alias substituted.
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
    """

    variables: list
    equations: list
    origins: list
    initial_equations: list
    substitution: tuple = (ca.SX(0, 1), ca.SX(0, 1))
    symbols: ca.SX = field(default_factory=lambda: ca.SX(0, 1))
    members: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    values: ca.SX = field(default_factory=lambda: ca.SX(0, 1))
    member_quantities: list = field(default_factory=list)
    _aliases: list = field(default=None, repr=False)

    @property
    def aliases(self):
        """Each eliminated variable and its value: list of (Quantity, casadi.SX)."""
        if self._aliases is None:
            values = ca.vertsplit(self.values) if self.members.size else []
            self._aliases = list(zip(self.member_quantities, values))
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


def _priority(q):
    return (q._der is not None, int(q.decl.state_select), q.fixed, -len(q.path))


def _affine_rows(g, ids, u, not_constant, pairs):
    """Rows of g of the form a*x + b*y + c with a, b in {-1, +1}, c a parameter expression.

    Also finds pairs of rows a*x + b*y + c*z + e = 0 and a*x + b*y + c'*z' + e = 0 (the
    same combination of two unknowns defines two variables, e.g. the s_rel of a spring and
    of a damper between the same flanges): their difference c*z - c'*z' = 0 is an alias,
    returned as that two-term row in place of the second row. ``ids`` name the rows of g
    (their indices in the flat model); ``pairs`` (a :class:`_Pairs`) holds the three-term
    rows seen so far, also those of earlier rounds.

    The filtering runs on whole vectors (numpy, one casadi call per step); only the rows that
    pass it are visited in Python. Returns a list of (row, [(col, coeff), ...], offset).
    """
    if g.numel() == 0:
        return []
    sp = ca.jacobian_sparsity(g, u)
    rowind, cols = (np.asarray(a) for a in sp.get_crs())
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
    ok &= np.bincount(jrow, minlength=len(rows)) == counts[rows]
    ok &= np.bincount(jrow, weights=unit == 0.0, minlength=len(rows)) == 0
    numeric, symbolic = _offset_values(offsets)
    # Terms of each row by increasing column (triplets come column by column).
    order = np.lexsort((jcol, jrow))
    jrow, jcol, unit = jrow[order], jcol[order], unit[order]
    start = np.searchsorted(jrow, np.arange(len(rows) + 1))
    jcol, unit = jcol.tolist(), unit.tolist()
    out = []
    for k in np.nonzero(ok)[0].tolist():
        terms = [(jcol[i], unit[i]) for i in range(start[k], start[k + 1])]
        row = int(rows[k])
        off = offsets[k] if symbolic[k] else numeric[k]
        if len(terms) <= 2:
            out.append((row, terms, off))
        else:
            alias = pairs.match(ids[row], terms, off)
            if alias is not None:
                out.append((row, alias, 0.0))
    return out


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

    def forget(self, row):
        """Drop what was recorded for ``row`` (its substituted form has changed)."""
        for key in self.keys.pop(row, ()):
            if self.seen.get(key, (None,))[0] == row:
                del self.seen[key]

    def match(self, row, terms, off):
        """The two-term alias c*z - c'*z' = 0 of ``row`` with an earlier row, or None."""
        for third in range(3):
            pair = [t for i, t in enumerate(terms) if i != third]
            sign = pair[0][1]   # normalise so the first coefficient of the pair is +1
            key = (pair[0][0], pair[1][0], pair[1][1] * sign,
                   off * sign if isinstance(off, float) else (sign, str(off)))
            other = self.seen.get(key)
            if other is None:
                self.seen[key] = (row, terms[third][0], terms[third][1] * sign)
                self.keys.setdefault(row, []).append(key)
            elif other[1] != terms[third][0]:
                # (row) - (other row), both normalised: c*z - c'*z' = 0.
                return [(terms[third][0], terms[third][1] * sign), (other[1], -other[2])]
        return None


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
        return _Offset(self.const * k, {a: v * k for a, v in self.terms.items()})

    __rmul__ = __mul__

    def __neg__(self):
        return self * -1.0


class _SignedUnionFind:
    """x_i = sign_i * x_parent + offset_i; node `zero` is the constant 0."""

    def __init__(self, n):
        self.parent = list(range(n + 1))
        self.sign = [1.0] * (n + 1)
        self.offset = [0.0] * (n + 1)
        self.zero = n

    def find(self, i):
        path = []
        while self.parent[i] != i:
            path.append(i)
            i = self.parent[i]
        root = i
        # Compose from the node nearest the root outwards (path compression).
        for node in reversed(path):
            p = self.parent[node]
            if p != root:
                self.offset[node] = self.sign[node] * self.offset[p] + self.offset[node]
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
            self.parent[ry], self.sign[ry], self.offset[ry] = rx, k, -k * off
        else:
            self.parent[rx], self.sign[rx], self.offset[rx] = ry, k, off
        return True


_MAX_ROUNDS = 10


def _alias_substitution(members, targets, signs, offsets, xs, atoms):
    """Vectors (old, new) with new = sign * x[target] + offset (target -1: the constant)."""
    n = xs.numel()
    m = len(members)
    if m == 0:
        return ca.SX(0, 1), ca.SX(0, 1)
    rows = [k for k, t in enumerate(targets) if t >= 0]
    # DM.triplet places each value at its (row, col); DM(Sparsity, values) would take the
    # values in column-major order and permute the signs.
    proj = ca.DM.triplet(rows, [targets[k] for k in rows], ca.DM([signs[k] for k in rows]),
                         m, n)
    numeric = [o.const if isinstance(o, _Offset) else o for o in offsets]
    new = ca.mtimes(proj, xs) + ca.DM(numeric)
    ri, ci, vi = [], [], []
    for k, o in enumerate(offsets):
        if isinstance(o, _Offset):
            for a, v in o.terms.items():
                if v != 0.0:
                    ri.append(k)
                    ci.append(a)
                    vi.append(v)
    if ri:
        coef = ca.DM.triplet(ri, ci, ca.DM(vi), m, len(atoms))
        new = new + ca.mtimes(coef, ca.vertcat(*atoms))
    return xs[members], new


def _current_map(uf, xs, atoms):
    members, targets, signs, offsets = [], [], [], []
    for i in range(uf.zero):
        root, s, c = uf.find(i)
        if root != i:
            members.append(i)
            targets.append(-1 if root == uf.zero else root)
            signs.append(s)
            offsets.append(c)
    return _alias_substitution(members, targets, signs, offsets, xs, atoms)


def eliminate_aliases(flat):
    """Eliminate alias equations of a :class:`~acausal.flat.FlatModel`."""
    variables = flat.variables
    n = len(variables)
    xs = ca.vertcat(*[q.sym for q in variables])
    g0 = flat.residuals
    not_constant = ca.vertcat(time, initial_flag, *[q.sym for q in flat.inputs],
                              *[d.sym for d in flat.derivatives()],
                              *[q.sym for q in flat.pres()],
                              *[c.sym for c in flat.conditions])
    uf = _SignedUnionFind(n)
    atoms = []   # symbolic offsets (parameter expressions) met in alias equations
    consumed = np.zeros(g0.numel(), dtype=bool)
    pairs = _Pairs()
    # Which rows contain each variable: after the first round only the rows containing a
    # variable whose class changed can take a new form.
    ri, ci = ((np.asarray(a, dtype=np.int64) for a in
               ca.jacobian_sparsity(g0, xs).get_triplet()) if n and g0.numel() else ([], []))
    rows_of = csr_matrix((np.ones(len(ri), dtype=bool), (ci, ri)), shape=(n, g0.numel()))
    roots = np.arange(n)
    live = np.arange(g0.numel())
    # Substituting aliases exposes new ones (s_rel = flange_b.s - flange_a.s has three
    # unknowns until flange_a.s is known to be constant): repeat until nothing changes.
    for _ in range(_MAX_ROUNDS):
        live = live[~consumed[live]].tolist()
        for row in live:
            pairs.forget(row)
        old, new = _current_map(uf, xs, atoms)
        current = ca.substitute(g0[live], old, new) if old.numel() else g0[live]
        for row, terms, off in _affine_rows(current, live, xs, not_constant, pairs):
            if not isinstance(off, float):
                atoms.append(off)
                off = _Offset(0.0, {len(atoms) - 1: 1.0})
            if len(terms) == 1:
                (c, a), = terms
                ok = uf.union(c, uf.zero, 1.0, -a * off)
            else:
                (c1, a1), (c2, a2) = terms
                ok = uf.union(c1, c2, -a2 * a1, -off * a1)
            if ok:
                consumed[live[row]] = True
        before, roots = roots, np.array([uf.find(i)[0] for i in range(n)])
        changed = np.nonzero(roots != before)[0]
        if len(changed) == 0:
            break
        live = np.unique(rows_of[changed].indices)

    # Group classes and re-root each at its best member.
    classes = {}
    for i in range(n):
        root, s, c = uf.find(i)
        if root != i:
            classes.setdefault(root, []).append((i, s, c))
    keep = [variables[i] for i in range(n) if uf.parent[i] == i and i not in classes]
    aliased, members, targets, signs, offsets = [], [], [], [], []
    der_members, der_targets, der_signs = [], [], []
    for root, group in classes.items():
        if root == uf.zero:
            best, sb, cb = None, 1.0, 0.0
        else:
            group = [(root, 1.0, 0.0)] + group
            best, sb, cb = max(group, key=lambda m: _priority(variables[m[0]]))
            keep.append(variables[best])
        for i, s, c in group:
            if i == best:
                continue
            # q = s*R + c and best = sb*R + cb  =>  q = s*sb*best + (c - s*sb*cb)
            k = s * sb
            aliased.append(variables[i])
            members.append(i)
            targets.append(-1 if best is None else best)
            signs.append(k)
            offsets.append(c - k * cb)
            if variables[i]._der is not None:
                der_members.append(variables[i]._der.sym)
                der_targets.append(None if best is None else variables[best].derivative().sym)
                der_signs.append(k)
    old, new = _alias_substitution(members, targets, signs, offsets, xs, atoms)
    if der_members:
        old = ca.vertcat(old, *der_members)
        new = ca.vertcat(new, *[0.0 if t is None else s * t
                                for t, s in zip(der_targets, der_signs)])
    live = np.nonzero(~consumed)[0].tolist()
    equations = ca.substitute(g0[live], old, new) if old.numel() else g0[live]
    initial = list(flat.initial_equations)
    if initial and old.numel():
        initial = ca.vertsplit(ca.substitute(ca.vertcat(*initial), old, new))
    return AliasResult(keep, ca.vertsplit(equations), [flat.origins[r] for r in live],
                       initial, (old, new), xs, np.array(members, dtype=np.int64),
                       new[:len(members)], aliased)
