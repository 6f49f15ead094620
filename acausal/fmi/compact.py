"""Compact model functions for code generation: one casadi function per expression shape.

A model of N alike components reduces to SX functions with one unrolled expression per
element, and casadi generates C that grows with N in a single function body, which C
compilers handle in superlinear time. :func:`compact_function` rewrites such an SX function
as an MX function of the same signature in which the elements of the same shape are
evaluated by one shared function in a loop (``Function.map``):

1. The expression graph is read from the SX function's instructions. Every node used once
   is inlined into its user, so the graph splits into small trees whose roots are the
   outputs, the nodes used more than once and nodes cut to keep trees at most
   :data:`MAX_TREE` operations large.
2. Each tree's *shape* is its operations and constants with the leaves (function inputs and
   other trees' roots) replaced by positional placeholders, interned to an integer, so two
   trees of equal shape are evaluated by the same function of their leaf values.
3. Trees are scheduled by *depth* (the number of mapped calls on the longest path to them)
   so that no call depends on itself. Trees of a shape with at least :data:`MIN_GROUP`
   members at one depth become one ``map`` call: its arguments are gathered by index from
   the inputs and earlier calls. All other trees (a recurrence such as absolute positions
   summed along a chain, a single component) stay unrolled, with their original sharing,
   in SX functions of at most :data:`CHUNK` operations (a compiler's time grows
   superlinearly with the size of one function body, not with the number of functions).

The C code is one small function per shape, the loops, the unrolled rest, and index arrays
that grow linearly with N. :func:`compact_function` evaluates both forms at random points
and returns the original function if they differ. Constants are part of a shape, so
elements that differ only in a numeric constant (rather than a parameter) are not grouped.
"""

import warnings

import casadi as ca
import numpy as np

__all__ = ["compact_function", "equal_at_random_points", "MIN_INSTRUCTIONS", "MIN_GROUP",
           "MAX_TREE", "CHUNK"]

#: Functions with fewer instructions are generated as they are (compiled at -O1 quickly).
MIN_INSTRUCTIONS = 4000
#: Smallest number of trees of one shape and depth evaluated by a map call.
MIN_GROUP = 16
#: Largest number of operations in one tree (bounds each shape function).
MAX_TREE = 48
#: Operations per function of unrolled trees.
CHUNK = 250

_LEAF = -1
_SPECIAL = {ca.OP_INPUT, ca.OP_OUTPUT, ca.OP_CONST, ca.OP_CALL, ca.OP_PARAMETER}


class _Graph:
    """The nodes of an SX function: operation, children and constant value per node."""

    def __init__(self, fun):
        offsets = np.cumsum([0] + [fun.nnz_in(i) for i in range(fun.n_in())])
        self.n_inputs = int(offsets[-1])
        # Nodes 0 .. n_inputs-1 are the input nonzeros (in input order); then one per
        # operation or constant instruction.
        self.op = [ca.OP_INPUT] * self.n_inputs
        self.children = [()] * self.n_inputs
        self.value = [None] * self.n_inputs
        self.outputs = [[None] * fun.nnz_out(i) for i in range(fun.n_out())]
        register = {}
        for k in range(fun.n_instructions()):
            op = fun.instruction_id(k)
            if op == ca.OP_INPUT:
                i, nz = fun.instruction_input(k)
                register[fun.instruction_output(k)[0]] = int(offsets[i]) + nz
            elif op == ca.OP_OUTPUT:
                i, nz = fun.instruction_output(k)
                self.outputs[i][nz] = register[fun.instruction_input(k)[0]]
            else:
                args = fun.instruction_input(k)
                if op in _SPECIAL and op != ca.OP_CONST or len(args) > 2:
                    raise _Unsupported(op)
                self.op.append(op)
                self.children.append(tuple(register[a] for a in args))
                self.value.append(fun.instruction_constant(k) if op == ca.OP_CONST else None)
                register[fun.instruction_output(k)[0]] = len(self.op) - 1


class _Unsupported(Exception):
    """An instruction (a call, a free parameter) that the compaction does not rewrite."""


def compact_function(fun, check=True, seed=0):
    """An MX function equal to the SX function ``fun``, with alike elements mapped.

    Parameters
    ----------
    fun : casadi.Function
        An SX function (dense inputs; outputs of any sparsity).
    check : bool
        Compare both at random points; on a mismatch warn and return ``fun``.
    seed : int
        Seed of the random points.

    Returns
    -------
    casadi.Function
        Same name, inputs and output sparsity as ``fun``: ``fun`` itself when it is small
        (fewer than :data:`MIN_INSTRUCTIONS`), contains instructions the rewrite does not
        handle, or has no shape with enough members.
    """
    if not fun.is_a("SXFunction") or fun.n_instructions() < MIN_INSTRUCTIONS:
        return fun
    try:
        graph = _Graph(fun)
    except _Unsupported:
        return fun
    plan = _plan(graph)
    if not any(plan.mapped.values()):
        return fun
    compact = _assemble(fun, graph, plan)
    if check and not equal_at_random_points(fun, compact, seed=seed):
        warnings.warn(f"the compact form of {fun.name()} differs from the unrolled one; "
                      "generating the unrolled code", RuntimeWarning, stacklevel=2)
        return fun
    return compact


class _Plan:
    """Trees of a graph: roots, shape keys, leaves, and their schedule."""

    def __init__(self):
        self.roots = []          # node ids in topological order
        self.key = {}            # root -> shape id
        self.leaves = {}         # root -> tuple of leaf node ids (inputs or roots)
        self.depth = {}          # root -> depth
        self.mapped = {}         # root -> True when evaluated by a map call
        self.inline = None       # node -> True when inlined into its single user
        self.size = {}           # root -> operations in its tree


def _plan(g):
    n = len(g.op)
    uses = np.zeros(n, dtype=np.int64)
    for ch in g.children:
        for c in ch:
            uses[c] += 1
    is_output = np.zeros(n, dtype=bool)
    for out in g.outputs:
        for node in out:
            is_output[node] = True
    # Constants are always part of their users' shape; inputs are always leaves.
    inline = (uses == 1) & ~is_output
    inline[:g.n_inputs] = False
    size = np.zeros(n, dtype=np.int64)
    for node in range(g.n_inputs, n):
        if g.op[node] == ca.OP_CONST:
            inline[node] = True
            continue
        ch = g.children[node]
        total = 1 + sum(int(size[c]) for c in ch if inline[c])
        if total > MAX_TREE:
            # Cut the largest inlined children until the tree is small enough.
            for c in sorted((c for c in ch if inline[c] and g.op[c] != ca.OP_CONST),
                            key=lambda c: -size[c]):
                inline[c] = False
                total -= int(size[c])
                if total <= MAX_TREE:
                    break
        size[node] = total
    plan = _Plan()
    plan.inline = inline
    interned = {}
    keys, leaves = {}, {}
    for node in range(g.n_inputs, n):
        if g.op[node] == ca.OP_CONST:
            shape = (ca.OP_CONST, g.value[node])
            keys[node] = interned.setdefault(shape, len(interned))
            leaves[node] = ()
            continue
        parts, lv = [g.op[node]], []
        for c in g.children[node]:
            if inline[c]:
                parts.append(keys[c])
                lv.extend(leaves[c])
            else:
                parts.append(_LEAF)
                lv.append(c)
        shape = tuple(parts)
        keys[node] = interned.setdefault(shape, len(interned))
        leaves[node] = tuple(lv)
        if not inline[node]:
            plan.roots.append(node)
            plan.key[node] = keys[node]
            plan.leaves[node] = leaves[node]
            plan.size[node] = int(size[node])
        # Inlined nodes' leaves are only needed until their user has copied them.
        for c in g.children[node]:
            if inline[c] and g.op[c] != ca.OP_CONST:
                del leaves[c]
    _schedule(plan)
    return plan


def _schedule(plan):
    """Depths and map/unrolled choice; no call may depend on itself."""
    count = {}
    for r in plan.roots:
        count[plan.key[r]] = count.get(plan.key[r], 0) + 1
    mapped = {r: count[plan.key[r]] >= MIN_GROUP for r in plan.roots}
    for _ in range(4):
        depth = _depths(plan, mapped)
        groups = {}
        for r in plan.roots:
            if mapped[r]:
                groups.setdefault((plan.key[r], depth[r]), []).append(r)
        small = [g for g in groups.values() if len(g) < MIN_GROUP]
        if not small:
            break
        for members in small:
            for r in members:
                mapped[r] = False
    depth = _depths(plan, mapped)
    groups = {}
    for r in plan.roots:
        if mapped[r]:
            groups.setdefault((plan.key[r], depth[r]), []).append(r)
    # Groups still too small are evaluated unrolled at the depth they had: everything they
    # depend on comes before it, everything that depends on them after it.
    for members in groups.values():
        if len(members) < MIN_GROUP:
            for r in members:
                mapped[r] = False
    plan.depth, plan.mapped = depth, mapped


def _depths(plan, mapped):
    depth = {}
    for r in plan.roots:
        d = max((depth[c] for c in plan.leaves[r] if c in depth), default=0)
        depth[r] = d + 1 if mapped[r] else d
    return depth


def _tree(plan, g, node, leaf, build):
    """SX of the tree rooted at ``node``; ``leaf(c)`` gives a leaf's value."""
    if g.op[node] == ca.OP_CONST:
        return ca.SX(g.value[node])
    args = [_tree(plan, g, c, leaf, build) if plan.inline[c] else leaf(c)
            for c in g.children[node]]
    return build(g.op[node], args)


def _build(op, args):
    return ca.SX.binary(op, args[0], args[1]) if len(args) == 2 else ca.SX.unary(op, args[0])


def _assemble(fun, g, plan):
    inputs = [ca.MX.sym(fun.name_in(i), fun.sparsity_in(i)) for i in range(fun.n_in())]
    # Values are located as (source, index): source 0 is the concatenated inputs.
    sources = [ca.vertcat(*[ca.vec(x) for x in inputs]) if inputs else ca.MX(0, 1)]
    where = {i: (0, i) for i in range(g.n_inputs)}
    templates = {}
    max_depth = max(plan.depth.values(), default=0)
    by_depth = {}
    for r in plan.roots:
        by_depth.setdefault(plan.depth[r], []).append(r)
    for d in range(max_depth + 1):
        roots = by_depth.get(d, [])
        groups = {}
        for r in roots:
            if plan.mapped[r]:
                groups.setdefault(plan.key[r], []).append(r)
        for key, members in groups.items():
            if key not in templates:
                templates[key] = _template(fun.name(), len(templates), plan, g, members[0])
            template = templates[key]
            n_leaf = template.nnz_in(0)
            arg = _gather(sources, [where[c] for r in members for c in plan.leaves[r]])
            out = template.map(len(members), "serial")(ca.reshape(arg, n_leaf, len(members)))
            sources.append(ca.vec(out))
            for k, r in enumerate(members):
                where[r] = (len(sources) - 1, k)
        # Unrolled trees go into functions of at most CHUNK operations each: compilers
        # take superlinear time in the size of one function body, not in their number.
        chunk, ops = [], 0
        for r in roots:
            if not plan.mapped[r]:
                chunk.append(r)
                ops += plan.size[r]
                if ops >= CHUNK:
                    _unrolled(f"{fun.name()}_unrolled{len(sources)}", g, plan, chunk,
                              sources, where)
                    chunk, ops = [], 0
        if chunk:
            _unrolled(f"{fun.name()}_unrolled{len(sources)}", g, plan, chunk, sources, where)
    # Constant outputs (explicit zeros of a densified output, ...) come from one vector.
    consts = sorted({node for out in g.outputs for node in out if g.op[node] == ca.OP_CONST})
    if consts:
        sources.append(ca.MX(ca.DM([g.value[node] for node in consts])))
        where.update((node, (len(sources) - 1, k)) for k, node in enumerate(consts))
    outputs = [ca.MX(fun.sparsity_out(i), _gather(sources, [where[node] for node in out]))
               if out else ca.MX(fun.sparsity_out(i)) for i, out in enumerate(g.outputs)]
    return ca.Function(fun.name(), inputs, outputs, fun.name_in(), fun.name_out())


def _template(name, number, plan, g, root):
    """The shape function of ``root``'s tree: leaf values -> root value."""
    n_leaf = len(plan.leaves[root])
    z = ca.SX.sym("z", n_leaf)
    position = iter(range(n_leaf))
    value = _tree(plan, g, root, lambda c: z[next(position)], _build)
    return ca.Function(f"{name}_shape{number}", [z], [value])


def _unrolled(name, g, plan, roots, sources, where):
    """The trees of ``roots`` (of one depth) as one SX function, with their sharing."""
    own = set(roots)
    symbols, refs = {}, []

    def leaf(c):
        if c not in symbols:
            symbols[c] = ca.SX.sym(f"l{len(refs)}")
            refs.append(where[c])
        return symbols[c]

    values = {}
    for r in roots:   # topological order: a root's leaves of this depth are built first
        values[r] = _tree(plan, g, r, lambda c: values[c] if c in own else leaf(c), _build)
    leaves = ca.vertcat(*[symbols[c] for c in symbols]) if symbols else ca.SX(0, 1)
    f = ca.Function(name, [leaves], [ca.vertcat(*[values[r] for r in roots])])
    sources.append(f(_gather(sources, refs)))
    for k, r in enumerate(roots):
        where[r] = (len(sources) - 1, k)


def _gather(sources, refs):
    """The values at ``refs`` ((source, index) pairs) as one MX column."""
    if not refs:
        return ca.MX(0, 1)
    src = np.fromiter((s for s, _ in refs), dtype=np.int64, count=len(refs))
    idx = np.fromiter((k for _, k in refs), dtype=np.int64, count=len(refs))
    used = np.unique(src)
    if len(used) == 1:
        return _take(sources[int(used[0])], idx)
    pieces, order = [], []
    for s in used:
        sel = np.nonzero(src == s)[0]
        pieces.append(_take(sources[int(s)], idx[sel]))
        order.append(sel)
    # Concatenated by source; put every value back at its position.
    perm = np.empty(len(refs), dtype=np.int64)
    perm[np.concatenate(order)] = np.arange(len(refs))
    return _take(ca.vertcat(*pieces), perm)


def _take(source, idx):
    # Nonzeros as a column (indexing a 1x1 matrix with a list would give a row).
    return ca.vec(source.nz[idx.tolist()])


def equal_at_random_points(a, b, points=2, seed=0, rtol=1e-9):
    """Whether functions ``a`` and ``b`` agree (nonzeros of every output) at random inputs.

    Inputs are drawn uniformly from [0.5, 1.5] so that divisions and roots of typical
    model expressions stay finite; non-finite values must coincide.
    """
    rng = np.random.default_rng(seed)
    for _ in range(points):
        args = [rng.uniform(0.5, 1.5, a.nnz_in(i)) for i in range(a.n_in())]
        ra, rb = a.call(args), b.call(args)
        for x, y in zip(ra, rb):
            if x.sparsity() == y.sparsity():
                x, y = np.asarray(x.nonzeros()), np.asarray(y.nonzeros())
            elif x.shape == y.shape and x.numel() <= 10**6:
                # Structural and explicit zeros differ (e.g. in derivatives): compare dense.
                x, y = np.asarray(x.full()).ravel(), np.asarray(y.full()).ravel()
            else:
                return False
            finite = np.isfinite(x)
            # Non-finite values must coincide (nan with nan, inf with inf of its sign).
            if not np.array_equal(x[~finite], y[~finite], equal_nan=True) or not np.all(
                    np.isfinite(y[finite])):
                return False
            if np.any(np.abs(x[finite] - y[finite]) > rtol * (1 + np.abs(x[finite]))):
                return False
    return True
