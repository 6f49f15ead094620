"""Shortening of differences along chains of solved positions (an optional pass after BLT).

With relative states (MSL's ``stateSelect = prefer`` on compliant elements), the BLT
solves each absolute position from the one before it: ``s_b := s_a + s_rel`` along a
spanning tree of the network. An element across a loop of the network then measures
``s_rel := s_b - s_a``, the difference of two such chains. casadi keeps both chains, so
that expression depends, structurally, on every relative state from the fixed point to
``a`` and to ``b``, although their common part cancels: the state Jacobian (and the LU
fill of the integrator's Newton matrix) counts the whole paths. Rewritten as the sum along
the tree path between ``a`` and ``b`` only, it depends on the loop: on a 30x30 lattice the
Jacobian of the reduced model has 18.9k nonzeros instead of 30.2k, as many as a
hand-written ODE in the same states.

The differences read (rewritten or not: those of two chains from different roots, or
with their common part beyond MAX_STEPS) also give the integrators a cheaper Jacobian, see
:class:`PathJacobian`.

The chains are found on the dependency pattern of the definitions (one casadi sparsity
computation, no Python walk over the expressions): a definition that uses one earlier
solved variable hangs below it; one that uses two, ``p`` and ``q``, is a difference
candidate, rewritten when they have a common ancestor within MAX_STEPS steps. Only the
definitions on such paths are read term by term: each must be ``±parent + delta`` with
``delta`` a linear combination (constant coefficients) of terms, which are casadi nodes
compared by identity (states, parameters, subexpressions such as ``L/2``). The sum of the
deltas is exact, not a numerical simplification.
"""

from dataclasses import dataclass

import casadi as ca
import numpy as np

__all__ = ["Differences", "PathJacobian", "shorten_differences"]

#: Longest path (in definitions) between the two ends of a difference that is rewritten:
#: a longer sum costs more operations than the two chains' difference saves.
MAX_STEPS = 64
#: Longest that is read (for a PathJacobian only): the walk up the chains is the cost.
MAX_READ = 1024
#: Differences of fewer terms leave casadi's colouring of the substituted dynamics as few
#: colours as the two Jacobians of a PathJacobian need together (a chain of masses with
#: relative states: each difference shortened to one state, 4 colours): the build makes
#: none, and differences of chains from different roots are not read.
MIN_TERMS = 8
#: How deep into a definition linear terms are read (a deeper subexpression is a term).
MAX_DEPTH = 8

_CONST = ca.OP_CONST
_SUMS = frozenset([ca.OP_ADD, ca.OP_SUB, ca.OP_NEG])


@dataclass
class Differences:
    """The differences of chains :func:`shorten_differences` read, as linear
    combinations: ``vdef[rows] == coefficients @ terms + constant``.

    Those with a common part within MAX_STEPS (the first ``shortened`` rows) it rewrote as
    the sum along the rest; the others are kept as written, read for a
    :class:`PathJacobian` only: those whose common part is further (up to MAX_READ), and
    those of two chains from different roots (the two ends of a link across the lattice's
    wall), where nothing cancels and the difference of the two solved positions is one
    operation.

    Attributes
    ----------
    rows : list of int
        Their indices in the definitions.
    terms : casadi.SX
        Column of the distinct terms they sum (states, parameters, subexpressions).
    coefficients : casadi.DM
        Sparse, ``len(rows)`` x ``terms.numel()``.
    shortened : int
    """

    rows: list
    terms: ca.SX
    coefficients: ca.DM
    shortened: int

    def __len__(self):
        return len(self.rows)

    @property
    def longest(self):
        """The most terms any of them sums."""
        counts = np.diff(np.asarray(self.coefficients.sparsity().T.colind()))
        return int(counts.max(initial=0))


NO_DIFFERENCES = Differences([], ca.SX(0, 1), ca.DM(0, 0), 0)


def shorten_differences(v, vdef):
    """Rewrite the definitions ``v := vdef`` (in solving order: each uses earlier ones
    only) that are differences of two chains with a common part as the sum along the rest.

    Returns ``(vdef, differences)``: the definitions (an SX column) and the
    :class:`Differences` read (``differences.shortened`` of them rewritten).
    """
    n = v.numel()
    if n < 3:
        return vdef, NO_DIFFERENCES
    # Row k of the pattern: the earlier solved variables definition k uses.
    uses = ca.jacobian_sparsity(vdef, v).T
    start, used = np.asarray(uses.colind()), np.asarray(uses.row())
    if not len(used):
        return vdef, NO_DIFFERENCES
    count = np.diff(start)
    parent = np.where(count == 1, used[np.minimum(start[:-1], len(used) - 1)], -1).tolist()
    # Depth below the nearest definition that does not hang below exactly one other.
    depth = [0] * n
    for k in range(n):
        if parent[k] >= 0:
            depth[k] = depth[parent[k]] + 1
    candidates = np.nonzero(count == 2)[0]
    if not len(candidates) or not any(depth):
        return vdef, NO_DIFFERENCES
    reader = _Reader(vdef, v, free=count == 0)
    shortened, kept, across, longest = {}, {}, [], 0
    for k in candidates.tolist():
        p, q = used[start[k]:start[k] + 2].tolist()
        paths = _paths_to_ancestor(p, q, parent, depth, MAX_READ)
        if paths is None:
            continue
        length = len(paths[0]) + len(paths[1])
        longest = max(longest, length)
        if paths[2] is None or length > MAX_STEPS:
            across.append((k, p, q, paths))
            continue
        combination = reader.difference(k, p, q, *paths)
        if combination is not None:
            shortened[k] = combination
    # Differences across roots, or rewritten at a cost, matter only to a PathJacobian,
    # which needs long ones.
    for k, p, q, paths in across if longest >= MIN_TERMS else ():
        combination = reader.difference(k, p, q, *paths)
        if combination is not None:
            kept[k] = combination
    if not shortened and not kept:
        return vdef, NO_DIFFERENCES
    differences, constants = _differences({**shortened, **kept}, reader.terms,
                                          len(shortened))
    if shortened:
        # All rewritten sums in one sparse product (casadi drops the unit coefficients).
        n = len(shortened)
        sums = ca.mtimes(differences.coefficients[:n, :], differences.terms) + constants[:n]
        defs = ca.vertsplit(vdef)
        for k, expr in zip(shortened, ca.vertsplit(sums), strict=True):
            defs[k] = expr
        vdef = ca.vertcat(*defs)
    return vdef, differences


def _differences(combinations, terms, shortened):
    """The :class:`Differences` of combinations (definition -> term hash -> coefficient)
    and their constant parts (a DM column)."""
    column, rows, cols, values = {}, [], [], []
    for r, combination in enumerate(combinations.values()):
        for h, c in combination.items():
            if h is not None:
                rows.append(r)
                cols.append(column.setdefault(h, len(column)))
                values.append(c)
    constants = ca.DM([c.get(None, 0.0) for c in combinations.values()])
    return Differences(list(combinations), ca.vertcat(*[terms[h] for h in column]),
                       ca.DM.triplet(rows, cols, ca.DM(values), len(combinations),
                                     len(column)), shortened), constants


def _paths_to_ancestor(p, q, parent, depth, max_steps):
    """``(up_p, up_q, ancestor)``: the definitions from ``p`` and from ``q`` up to (not
    including) their lowest common ancestor; if they hang below different roots, up to and
    including those, and ancestor None. None if both together are longer than
    ``max_steps``."""
    up_p, up_q = [], []
    while p != q:
        if len(up_p) + len(up_q) > max_steps:
            return None
        if depth[p] >= depth[q]:
            if depth[p] == 0:
                return up_p + [p], up_q + [q], None
            up_p.append(p)
            p = parent[p]
        else:
            up_q.append(q)
            q = parent[q]
    return up_p, up_q, p


class _Reader:
    """Definitions read as linear combinations (term hash -> coefficient), cached."""

    def __init__(self, vdef, v, free):
        # Split once: indexing an SX column costs microseconds per element.
        self.vdef, self.v = ca.vertsplit(vdef), ca.vertsplit(v)
        self.free = free      # per definition: whether it uses no solved variable
        self.terms = {}       # hash -> SX of every term seen
        self.links = {}       # definition -> (sign, delta) or None: v = sign*parent + delta

    def _hash(self, k):
        return self.v[k].element_hash()

    def _combination(self, k):
        """Definition k as a linear combination, or None if it is not a sum at the top."""
        d = self.vdef[k]
        if d.op() not in _SUMS:
            return None
        out = {}
        _read(d, 1.0, 0, out, self.terms)
        return out

    def link(self, k, parent):
        """``(sign, delta)`` with ``v[k] = sign * v[parent] + delta``, or None."""
        if k not in self.links:
            combination = self._combination(k) or {}
            sign = combination.pop(self._hash(parent), None)
            self.links[k] = (sign, combination) if sign in (1.0, -1.0) else None
        return self.links[k]

    def _along(self, path, parents):
        """``v[path[0]] = sign * v[ancestor] + delta`` accumulated up a path."""
        acc, sign = {}, 1.0
        for k, up in zip(path, parents, strict=True):
            link = self.link(k, up)
            if link is None:
                return None
            _add(acc, link[1], sign)
            sign *= link[0]
        return sign, acc

    def _expanded(self, path):
        """``v[path[0]]`` as a linear combination through its chain to the root
        ``path[-1]``, which must use no solved variable; or None."""
        root = path[-1]
        if not self.free[root]:
            return None
        along = self._along(path[:-1], path[1:]) if len(path) > 1 else (1.0, {})
        if along is None:
            return None
        sign, acc = along
        out = {}
        _read(self.vdef[root], sign, 0, out, self.terms)
        _add(acc, out, 1.0)
        return acc

    def difference(self, k, p, q, up_p, up_q, ancestor):
        """The definition k (= v[p] - v[q] + rest) as the linear combination along the
        paths (to their roots if ``ancestor`` is None), or None."""
        combination = self._combination(k)
        if combination is None:
            return None
        cp, cq = combination.pop(self._hash(p), None), combination.pop(self._hash(q), None)
        if cp is None or cq is None or cp != -cq or abs(cp) != 1.0:
            return None
        if ancestor is None:
            along_p, along_q = self._expanded(up_p), self._expanded(up_q)
            if along_p is None or along_q is None:
                return None
            if cp < 0:
                along_p, along_q = along_q, along_p
            _add(combination, along_p, 1.0)
            _add(combination, along_q, -1.0)
            return {h: c for h, c in combination.items() if c != 0.0}
        along_p = self._along(up_p, up_p[1:] + [ancestor]) if up_p else (1.0, {})
        along_q = self._along(up_q, up_q[1:] + [ancestor]) if up_q else (1.0, {})
        if along_p is None or along_q is None or along_p[0] != along_q[0]:
            return None   # not a chain of ±1 links, or the common part would not cancel
        if cp < 0:
            along_p, along_q = along_q, along_p
        _add(combination, along_p[1], 1.0)
        _add(combination, along_q[1], -1.0)
        return {h: c for h, c in combination.items() if c != 0.0}


def _read(e, scale, depth, out, terms):
    """Add ``scale * e`` to the linear combination ``out`` (term hash -> coefficient)."""
    op = e.op()
    if op == _CONST:
        value = float(e)
        if value:
            out[None] = out.get(None, 0.0) + scale * value
        return
    if depth >= MAX_DEPTH:
        op = None
    if op == ca.OP_ADD or op == ca.OP_SUB:
        _read(e.dep(0), scale, depth + 1, out, terms)
        _read(e.dep(1), scale if op == ca.OP_ADD else -scale, depth + 1, out, terms)
    elif op == ca.OP_NEG:
        _read(e.dep(0), -scale, depth + 1, out, terms)
    elif op == ca.OP_MUL and e.dep(0).is_constant():
        _read(e.dep(1), scale * float(e.dep(0)), depth + 1, out, terms)
    elif op == ca.OP_MUL and e.dep(1).is_constant():
        _read(e.dep(0), scale * float(e.dep(1)), depth + 1, out, terms)
    else:
        h = e.element_hash()
        terms.setdefault(h, e)
        out[h] = out.get(h, 0.0) + scale


def _add(acc, delta, sign):
    for h, c in delta.items():
        acc[h] = acc.get(h, 0.0) + sign * c


@dataclass
class PathJacobian:
    """The dynamics with the :class:`Differences` left as symbols ``h``, for their
    Jacobian by the chain rule ``J = de/dy + de/dh dh/dy`` (``y = (x, z)``).

    casadi builds a Jacobian with one forward sweep over the expressions per colour of its
    columns, at least as many as its longest row has nonzeros; a link across a loop sums
    the states along it, so the substituted dynamics of a 30x30 lattice need 73 sweeps.
    With the sums as symbols they need 5 (and 8 for ``de/dh``), and one sparse product with
    ``dh/dy`` (constant for linear terms): 0.06 s instead of 0.32 s there, the same
    Jacobian.

    Attributes
    ----------
    h : casadi.SX
        Symbols standing for the differences.
    values : casadi.SX
        Their expressions in the model's variables.
    rates : casadi.SX
        ``dh/dy``, sparse.
    exprs : list of casadi.SX
        The dynamics (rates of the states, residuals of the implicit algebraics) over
        ``y``, ``h`` and the rest of the model's symbols.
    """

    h: ca.SX
    values: ca.SX
    rates: ca.SX
    exprs: list

    def jacobians(self, y):
        """Each of ``exprs`` differentiated with respect to ``y``, in the model's
        variables."""
        out = [ca.jacobian(e, y) + ca.mtimes(ca.jacobian(e, self.h), self.rates)
               for e in self.exprs]
        return ca.substitute(out, [self.h], [self.values])
