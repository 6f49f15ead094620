"""Alias elimination: collapse ``x = ±y + c`` and ``x = c`` (c a parameter expression).

Connections produce long chains of such equations; eliminating them first shrinks the
system several-fold before matching. A union-find carrying sign and offset finds the classes;
each class keeps one representative, chosen by: derivative used, state priority, fixed start,
short name. Every eliminated variable stays observable through its alias expression.
"""

from dataclasses import dataclass

import casadi as ca
import numpy as np

from ..variable import time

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
    aliases : list of (Quantity, casadi.SX)
        Each eliminated variable and its value in terms of the variables left and parameters.
    initial_equations : list of casadi.SX
        The flat model's initial equations, aliases substituted.
    """

    variables: list
    equations: list
    origins: list
    aliases: list
    initial_equations: list


def _priority(q):
    return (q._der is not None, int(q.decl.state_select), q.fixed, -len(q.path))


def _affine_rows(equations, unknowns, not_constant):
    """Rows of the form a*x + b*y + c with a, b in {-1, +1}, c a parameter expression.

    Returns a list of (row, [(col, coeff), ...], offset).
    """
    if not equations:
        return []
    g = ca.vertcat(*equations)
    u = ca.vertcat(*unknowns)
    sp = ca.jacobian_sparsity(g, u)
    rowind, cols = (np.asarray(a) for a in sp.get_crs())
    counts = np.diff(rowind)
    rows = np.nonzero((counts >= 1) & (counts <= 2))[0]
    if len(rows) == 0:
        return []
    gc = g[rows.tolist()]
    jac = ca.jacobian(gc, u)
    offsets = ca.substitute(gc, u, ca.DM.zeros(u.shape))
    if not_constant.numel():
        varying = np.diff(np.asarray(
            ca.jacobian_sparsity(offsets, not_constant).get_crs()[0])) > 0
    else:
        varying = np.zeros(len(rows), dtype=bool)
    jrow, jcol = jac.sparsity().get_triplet()
    entries = {}
    for k, (r, c) in enumerate(zip(jrow, jcol)):
        entries.setdefault(r, []).append((c, jac.nz[k]))
    out = []
    for k, row in enumerate(rows):
        if varying[k]:
            continue
        terms = []
        for c, coeff in entries.get(k, ()):
            if not coeff.is_constant():
                break
            value = float(coeff)
            if value not in (1.0, -1.0):
                break
            terms.append((c, value))
        else:
            if 1 <= len(terms) == counts[row]:
                off = offsets[k]
                out.append((int(row), terms, float(off) if off.is_constant() else off))
    return out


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


def _current_map(uf, variables):
    """Substitution of every non-root variable by sign*root + offset."""
    old, new = [], []
    for i, q in enumerate(variables):
        root, s, c = uf.find(i)
        if root == i:
            continue
        old.append(q.sym)
        new.append(c if root == uf.zero else s * variables[root].sym + c)
    return old, new


def _substitute(exprs, old, new):
    if not old or not exprs:
        return list(exprs)
    g = ca.substitute(ca.vertcat(*exprs), ca.vertcat(*old), ca.vertcat(*[ca.SX(v) for v in new]))
    return [g[k] for k in range(g.numel())]


def eliminate_aliases(flat):
    """Eliminate alias equations of a :class:`~acausal.flat.FlatModel`."""
    variables = flat.variables
    n = len(variables)
    syms = [q.sym for q in variables]
    not_constant = ca.vertcat(time, *[q.sym for q in flat.inputs],
                              *[d.sym for d in flat.derivatives()])
    uf = _SignedUnionFind(n)
    consumed = set()
    # Substituting aliases exposes new ones (s_rel = flange_b.s - flange_a.s has three
    # unknowns until flange_a.s is known to be constant): repeat until nothing changes.
    for _ in range(_MAX_ROUNDS):
        live = [r for r in range(len(flat.equations)) if r not in consumed]
        current = _substitute([flat.equations[r] for r in live], *_current_map(uf, variables))
        found = False
        for row, terms, off in _affine_rows(current, syms, not_constant):
            if len(terms) == 1:
                (c, a), = terms
                ok = uf.union(c, uf.zero, 1.0, -a * off)
            else:
                (c1, a1), (c2, a2) = terms
                ok = uf.union(c1, c2, -a2 * a1, -off * a1)
            if ok:
                consumed.add(live[row])
                found = True
        if not found:
            break

    # Group classes and re-root each at its best member.
    classes = {}
    for i in range(n):
        root, s, c = uf.find(i)
        if root != i:
            classes.setdefault(root, []).append((i, s, c))
    keep, aliases = [], []
    old, new = [], []
    for i in range(n):
        if uf.parent[i] == i and i not in classes:
            keep.append(variables[i])
    for root, members in classes.items():
        if root == uf.zero:
            best, sb, cb = None, 1.0, 0.0
        else:
            members = [(root, 1.0, 0.0)] + members
            best, sb, cb = max(members, key=lambda m: _priority(variables[m[0]]))
        best_q = None if best is None else variables[best]
        if best_q is not None:
            keep.append(best_q)
        for i, s, c in members:
            if i == best:
                continue
            q = variables[i]
            # q = s*R + c and best = sb*R + cb  =>  q = s*sb*best + (c - s*sb*cb)
            k, off = s * sb, c - s * sb * cb
            value = off if best_q is None else k * best_q.sym + off
            aliases.append((q, ca.SX(value)))
            old.append(q.sym)
            new.append(value)
            if q._der is not None:
                old.append(q._der.sym)
                new.append(0.0 if best_q is None else k * best_q.derivative().sym)

    equations = [e for r, e in enumerate(flat.equations) if r not in consumed]
    origins = [o for r, o in enumerate(flat.origins) if r not in consumed]
    equations = _substitute(equations, old, new)
    initial = _substitute(flat.initial_equations, old, new)
    return AliasResult(keep, equations, origins, aliases, initial)

