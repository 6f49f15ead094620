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

The chains are found on the dependency pattern of the definitions (one casadi sparsity
computation, no Python walk over the expressions): a definition that uses one earlier solved variable hangs below it; one that
uses two, ``p`` and ``q``, is a difference candidate when they have a common ancestor
within MAX_STEPS steps. Only the definitions on such paths are read term by term: each
must be ``±parent + delta`` with ``delta`` a linear combination (constant coefficients) of
terms, which are casadi nodes compared by identity (states, parameters, subexpressions
such as ``L/2``). The sum of the deltas is exact, not a numerical simplification.
"""

import casadi as ca
import numpy as np

__all__ = ["shorten_differences"]

#: Longest path (in definitions) between the two ends of a difference that is rewritten.
MAX_STEPS = 64
#: How deep into a definition linear terms are read (a deeper subexpression is a term).
MAX_DEPTH = 8

_CONST = ca.OP_CONST
_SUMS = frozenset([ca.OP_ADD, ca.OP_SUB, ca.OP_NEG])


def shorten_differences(v, vdef):
    """Rewrite the definitions ``v := vdef`` (in solving order: each uses earlier ones
    only) that are differences of two chains with a common part as the sum along the rest.

    Returns ``(vdef, rewritten)``: the definitions (an SX column) and how many changed.
    """
    n = v.numel()
    if n < 3:
        return vdef, 0
    # Row k of the pattern: the earlier solved variables definition k uses.
    uses = ca.jacobian_sparsity(vdef, v).T
    start, used = np.asarray(uses.colind()), np.asarray(uses.row())
    if not len(used):
        return vdef, 0
    count = np.diff(start)
    parent = np.where(count == 1, used[np.minimum(start[:-1], len(used) - 1)], -1).tolist()
    # Depth below the nearest definition that does not hang below exactly one other.
    depth = [0] * n
    for k in range(n):
        if parent[k] >= 0:
            depth[k] = depth[parent[k]] + 1
    candidates = np.nonzero(count == 2)[0]
    if not len(candidates) or not any(depth):
        return vdef, 0
    reader = _Reader(vdef, v)
    new = {}
    for k in candidates.tolist():
        p, q = used[start[k]:start[k] + 2].tolist()
        paths = _paths_to_ancestor(p, q, parent, depth)
        if paths is not None:
            expr = reader.difference(k, p, q, *paths)
            if expr is not None:
                new[k] = expr
    if not new:
        return vdef, 0
    defs = ca.vertsplit(vdef)
    for k, expr in new.items():
        defs[k] = expr
    return ca.vertcat(*defs), len(new)


def _paths_to_ancestor(p, q, parent, depth):
    """``(up_p, up_q, ancestor)``: the definitions from ``p`` and from ``q`` up to (not
    including) their lowest common ancestor, or None if they have none within MAX_STEPS."""
    up_p, up_q = [], []
    while p != q:
        if len(up_p) + len(up_q) > MAX_STEPS:
            return None
        if depth[p] >= depth[q]:
            if depth[p] == 0:
                return None   # two different chains
            up_p.append(p)
            p = parent[p]
        else:
            up_q.append(q)
            q = parent[q]
    return up_p, up_q, p


class _Reader:
    """Definitions read as linear combinations (term hash -> coefficient), cached."""

    def __init__(self, vdef, v):
        self.vdef, self.v = vdef, v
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
        for k, up in zip(path, parents):
            link = self.link(k, up)
            if link is None:
                return None
            _add(acc, link[1], sign)
            sign *= link[0]
        return sign, acc

    def difference(self, k, p, q, up_p, up_q, ancestor):
        """The definition k (= v[p] - v[q] + rest) as the sum along the paths, or None."""
        combination = self._combination(k)
        if combination is None:
            return None
        cp, cq = combination.pop(self._hash(p), None), combination.pop(self._hash(q), None)
        if cp is None or cq is None or cp != -cq or abs(cp) != 1.0:
            return None
        along_p = self._along(up_p, up_p[1:] + [ancestor]) if up_p else (1.0, {})
        along_q = self._along(up_q, up_q[1:] + [ancestor]) if up_q else (1.0, {})
        if along_p is None or along_q is None or along_p[0] != along_q[0]:
            return None   # not a chain of ±1 links, or the common part would not cancel
        if cp < 0:
            along_p, along_q = along_q, along_p
        _add(combination, along_p[1], 1.0)
        _add(combination, along_q[1], -1.0)
        return _expression({h: c for h, c in combination.items() if c != 0.0}, self.terms)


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


def _expression(combination, terms):
    """The SX sum of a linear combination (term hash -> coefficient, None: constant)."""
    constant = combination.pop(None, 0.0)
    if not combination:
        return ca.SX(constant)
    # One dot product: casadi's C++ builds the sum (one Python + per term costs ~20 us,
    # with its simplification checks) and drops the unit coefficients.
    expr = ca.dot(ca.DM(list(combination.values())),
                  ca.vertcat(*[terms[h] for h in combination]))
    return expr + constant if constant else expr
