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
   trees of equal shape are evaluated by the same function of their leaf values. Trees of
   equal shape and leaves (SX does not merge them) are one.
3. Trees are scheduled by *depth* (the number of mapped calls on the longest path to them)
   so that no call depends on itself. Trees of a shape with at least :data:`MIN_GROUP`
   members at one depth become one ``map`` call.
4. Among the rest, *recurrences* (absolute positions summed along a chain, forces passed
   from element to element) are cycles in the graph of shapes: along them, runs of at least
   :data:`MIN_GROUP` steps of equal structure, each reading only the step before, become one
   ``mapaccum`` call of a step function (one call in the schedule), and the trees that use
   them are scheduled again. The remaining trees (a single component, a chain's ends) stay
   unrolled, with their original sharing, in SX functions of at most :data:`CHUNK`
   operations (a compiler's time grows superlinearly with the size of one function body,
   not with the number of functions).
5. Arguments are gathered per leaf across a call's members, outputs per output: runs of one
   source at a constant stride as slices, also runs interleaved with a period, and the
   rest by index.

The C code is one small function per shape and step, the loops, the unrolled rest, and
little that grows with N (sparsity patterns, leftover indices). :func:`compact_function`
evaluates both forms at random points and returns the original function if they differ.
Constants are part of a shape, so elements that differ only in a numeric constant (rather
than a parameter) are not grouped.
"""

import functools
import warnings
from collections import deque

import casadi as ca
import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components

__all__ = ["compact_function", "equal_at_random_points", "MIN_INSTRUCTIONS", "MIN_GROUP",
           "MAX_TREE", "CHUNK", "MIN_RUN", "MAX_PERIOD"]

#: Functions with fewer instructions are generated as they are (compiled at -O1 quickly).
MIN_INSTRUCTIONS = 4000
#: Smallest number of trees of one shape and depth evaluated by a map call.
MIN_GROUP = 16
#: Largest number of operations in one tree (bounds each shape function).
MAX_TREE = 48
#: Operations per function of unrolled trees.
CHUNK = 250
#: Shortest run of values at a constant stride gathered as a slice (a loop, no indices).
MIN_RUN = 32
#: Largest period of interleaved runs looked for in a gather.
MAX_PERIOD = 64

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
    if not any(plan.mapped.values()) and not plan.units:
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
        self.units = []          # recurrences (_Unit), each evaluated by a mapaccum call
        self.unit_of = {}        # root -> index of its unit in units
        self.order = None        # roots and units (node id n_nodes + index), topologically
        self.n_nodes = 0         # number of graph nodes
        self.alias = {}          # root of a tree -> the root of an equal, earlier tree


class _Unit:
    """A recurrence: a run of steps of equal structure, each reading the step before.

    ``steps[k]`` are the roots of step k in topological order. ``layout`` gives for each
    root of a step its leaves, as ``("s", i)`` (root i of the same step), ``("c", i)``
    (root i of the previous step: the carried state) or ``("e",)`` (a value computed
    outside the recurrence, gathered per step).
    """

    def __init__(self, plan, steps, layout, previous):
        self.steps = steps
        self.layout = layout
        self.carried = sorted({ref[1] for refs in layout for ref in refs if ref[0] == "c"})
        # The first step carries values of the step before the run.
        self.initial = [previous[i] for i in self.carried]
        self.outside = [(i, j) for i, refs in enumerate(layout)
                        for j, ref in enumerate(refs) if ref[0] == "e"]
        self.external = {plan.leaves[step[i]][j] for step in steps
                         for i, j in self.outside} | set(self.initial)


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
    interned, seen = {}, {}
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
                lv.append(plan.alias.get(c, c))
        shape = tuple(parts)
        keys[node] = interned.setdefault(shape, len(interned))
        leaves[node] = tuple(lv)
        # Inlined nodes' leaves are only needed until their user has copied them.
        for c in g.children[node]:
            if inline[c] and g.op[c] != ca.OP_CONST:
                del leaves[c]
        if not inline[node]:
            # A tree equal to an earlier one (SX does not merge them) is that one.
            same = seen.setdefault((keys[node], leaves[node]), node)
            if same != node:
                plan.alias[node] = same
                del leaves[node]
                continue
            plan.roots.append(node)
            plan.key[node] = keys[node]
            plan.leaves[node] = leaves[node]
            plan.size[node] = int(size[node])
    plan.n_nodes = n
    _schedule(plan)
    # What the schedule leaves unrolled may contain recurrences; with those evaluated by
    # mapaccum calls, their users are alike trees at one depth again.
    if _recurrences(plan):
        _schedule(plan)
    return plan


def _schedule(plan):
    """Depths and map/unrolled choice; no call may depend on itself."""
    _order(plan)
    free = [r for r in plan.roots if r not in plan.unit_of]
    count = {}
    for r in free:
        count[plan.key[r]] = count.get(plan.key[r], 0) + 1
    mapped = dict.fromkeys(plan.roots, False)
    mapped.update((r, count[plan.key[r]] >= MIN_GROUP) for r in free)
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
    """Mapped calls on the longest path to each root; a unit counts as one call."""
    depth = {}
    for node in plan.order:
        if node >= plan.n_nodes:
            unit = plan.units[node - plan.n_nodes]
            d = 1 + max((depth[c] for c in unit.external if c in depth), default=0)
            depth.update((r, d) for step in unit.steps for r in step)
        else:
            d = max((depth[c] for c in plan.leaves[node] if c in depth), default=0)
            depth[node] = d + 1 if mapped[node] else d
    return depth


def _order(plan):
    """A topological order of the roots outside units and the units (as one node each).

    A unit whose gathered values depend on its own results (through other roots) cannot
    be one call: such units are dissolved until the order exists.
    """
    if not plan.units:
        plan.order = plan.roots
        return
    while True:
        node = {r: plan.n_nodes + u for r, u in plan.unit_of.items()}
        nodes = [r for r in plan.roots if r not in node]
        nodes += [plan.n_nodes + u for u in range(len(plan.units))]
        preds = {}
        for v in nodes:
            leaves = (plan.units[v - plan.n_nodes].external if v >= plan.n_nodes
                      else plan.leaves[v])
            preds[v] = {node.get(c, c) for c in leaves if c in plan.key}
        users = {v: [] for v in nodes}
        for v, ps in preds.items():
            for c in ps:
                users[c].append(v)
        missing = {v: len(ps) for v, ps in preds.items()}
        ready = deque(v for v in nodes if not missing[v])
        order = []
        while ready:
            v = ready.popleft()
            order.append(v)
            for w in users[v]:
                missing[w] -= 1
                if not missing[w]:
                    ready.append(w)
        if len(order) == len(nodes):
            plan.order = order
            return
        keep = [u for u, unit in enumerate(plan.units) if missing[plan.n_nodes + u] == 0]
        plan.units = [plan.units[u] for u in keep]
        plan.unit_of = {r: k for k, unit in enumerate(plan.units)
                        for step in unit.steps for r in step}


def _recurrences(plan):
    """Find runs of equal steps among the unrolled roots, each step consuming the last.

    In the graph of shapes (an edge from a tree's shape to the shape of a tree using it),
    a recurrence is a cycle. Along the trees whose shapes lie on one cycle, a step starts
    at each tree of the cycle's rarest shape (the head); a step's trees are those on the
    way to the next head. Consecutive steps of the same layout, at least MIN_GROUP long,
    become units. Returns whether any was found.
    """
    free = [r for r in plan.roots if not plan.mapped[r]]
    in_free = set(free)
    keys = sorted({plan.key[r] for r in free})
    index = {k: i for i, k in enumerate(keys)}
    edges = [(index[plan.key[c]], index[plan.key[r]]) for r in free
             for c in plan.leaves[r] if c in in_free]
    if not edges:
        return False
    src, dst = np.array(edges).T
    graph = csr_matrix((np.ones(len(edges)), (src, dst)), shape=(len(keys), len(keys)))
    _, cycle = connected_components(graph, directed=True, connection="strong")
    on_cycle = np.bincount(cycle) > 1
    on_cycle[cycle[src[src == dst]]] = True

    def scc(r):
        c = cycle[index[plan.key[r]]]
        return c if on_cycle[c] else -1

    # Edges within one cycle of shapes: the recurrence edges.
    preds = {r: [c for c in plan.leaves[r] if c in in_free and scc(c) == scc(r) != -1]
             for r in free}
    count = {}
    for r in free:
        if preds[r]:
            count[plan.key[r]] = count.get(plan.key[r], 0) + 1
    head = dict.fromkeys(range(len(on_cycle)), -1)
    for k, n in count.items():
        c = cycle[index[k]]
        if head[c] == -1 or (n, k) < (count[head[c]], head[c]):
            head[c] = k
    is_head = {r: scc(r) != -1 and plan.key[r] == head[scc(r)] for r in free}
    level = {}
    for r in free:
        level[r] = max((level[c] for c in preds[r]), default=0) + is_head[r]
    ahead = dict.fromkeys(free, False)      # reaches a later head
    for r in reversed(free):
        if is_head[r] or ahead[r]:
            for c in preds[r]:
                ahead[c] = True
    member = [r for r in free if level[r] >= 1 and (is_head[r] or ahead[r])]
    # Chains are the connected pieces of the recurrence edges between members.
    parent = {r: r for r in member}

    def find(r):
        while parent[r] != r:
            parent[r] = parent[parent[r]]
            r = parent[r]
        return r

    for r in member:
        for c in preds[r]:
            if c in parent:
                parent[find(c)] = find(r)
    steps, place = {}, {}
    for r in member:
        place[r] = find(r), level[r]
        steps.setdefault(place[r], []).append(r)
    chains = {}
    for chain, lv in sorted(steps, key=lambda s: s[1]):
        chains.setdefault(chain, []).append(lv)
    for chain, levels in chains.items():
        layouts = [_layout(plan, steps, place, chain, lv) for lv in levels]
        start = 0
        for k in range(1, len(levels) + 1):
            if (k < len(levels) and layouts[k] is not None and layouts[k] == layouts[start]
                    and levels[k] == levels[k - 1] + 1):
                continue
            run = levels[start:k]
            layout = layouts[start]
            if (len(run) >= MIN_GROUP and layout is not None
                    and any(ref[0] == "c" for _, refs in layout for ref in refs)):
                unit = _Unit(plan, [steps[chain, lv] for lv in run],
                             [refs for _, refs in layout], steps[chain, run[0] - 1])
                plan.unit_of.update((r, len(plan.units)) for s in unit.steps for r in s)
                plan.units.append(unit)
            start = k
    return bool(plan.units)


def _layout(plan, steps, place, chain, lv):
    """The shapes and leaf references of a step, or None when it reads further back."""
    own = {r: i for i, r in enumerate(steps[chain, lv])}
    previous = {r: i for i, r in enumerate(steps.get((chain, lv - 1), ()))}
    layout = []
    for r in steps[chain, lv]:
        refs = []
        for c in plan.leaves[r]:
            if c in own:
                refs.append(("s", own[c]))
            elif c in previous:
                refs.append(("c", previous[c]))
            elif place.get(c, (None,))[0] == chain:
                return None
            else:
                refs.append(("e",))
        layout.append((plan.key[r], tuple(refs)))
    return tuple(layout)


def _tree(plan, g, node, leaf, build):
    """SX of the tree rooted at ``node``; ``leaf(c)`` gives a leaf's value."""
    if g.op[node] == ca.OP_CONST:
        return ca.SX(g.value[node])
    args = [_tree(plan, g, c, leaf, build) if plan.inline[c] else leaf(plan.alias.get(c, c))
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
    by_depth, units = {}, {}
    for r in plan.roots:
        if r not in plan.unit_of:
            by_depth.setdefault(plan.depth[r], []).append(r)
    for unit in plan.units:
        units.setdefault(plan.depth[unit.steps[0][0]], []).append(unit)
    steppers = {}
    for d in range(max_depth + 1):
        roots = by_depth.get(d, [])
        groups = {}
        for r in roots:
            if plan.mapped[r]:
                groups.setdefault(plan.key[r], []).append(r)
        for key, members in groups.items():
            if key not in templates:
                templates[key] = _template(fun.name(), len(templates), plan, g, members[0])
            # One row per leaf across the members: mostly runs of a constant stride.
            args = [ca.reshape(_gather(sources, [where[plan.leaves[r][j]] for r in members]),
                               1, len(members)) for j in range(templates[key].n_in())]
            out = templates[key].map(len(members), "serial")(*args)
            sources.append(ca.vec(out))
            for k, r in enumerate(members):
                where[r] = (len(sources) - 1, k)
        for unit in units.get(d, []):
            _accumulate(fun.name(), g, plan, unit, steppers, sources, where)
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
    where.update((r, where[same]) for r, same in plan.alias.items())
    # Constant outputs (explicit zeros of a densified output, +-1 in a Jacobian, ...): one
    # vector of equal values per value, an entry per occurrence, so that they form runs.
    count = {}
    for out in g.outputs:
        for node in out:
            if g.op[node] == ca.OP_CONST:
                count[g.value[node]] = count.get(g.value[node], 0) + 1
    fill = {}
    for value, c in count.items():
        fill[value] = [len(sources), 0]
        sources.append(ca.MX(ca.Sparsity.dense(c, 1), value))

    def ref(node):
        if g.op[node] != ca.OP_CONST:
            return where[node]
        entry = fill[g.value[node]]
        entry[1] += 1
        return entry[0], entry[1] - 1

    outputs = [ca.MX(fun.sparsity_out(i), _gather(sources, [ref(node) for node in out]))
               if out else ca.MX(fun.sparsity_out(i)) for i, out in enumerate(g.outputs)]
    return ca.Function(fun.name(), inputs, outputs, fun.name_in(), fun.name_out())


def _template(name, number, plan, g, root):
    """The shape function of ``root``'s tree: one scalar input per leaf -> root value."""
    z = [ca.SX.sym(f"z{k}") for k in range(len(plan.leaves[root]))]
    position = iter(z)
    value = _tree(plan, g, root, lambda c: next(position), _build)
    return ca.Function(f"{name}_shape{number}", z, [value])


def _accumulate(name, g, plan, unit, steppers, sources, where):
    """Evaluate a unit by a mapaccum call of its step function; one source per step root."""
    layout = tuple(unit.layout)
    if layout not in steppers:
        steppers[layout] = _stepper(f"{name}_step{len(steppers)}", g, plan, unit)
    n = len(unit.steps)
    initial = _gather(sources, [where[c] for c in unit.initial])
    outside = [ca.reshape(_gather(sources, [where[plan.leaves[step[i]][j]]
                                            for step in unit.steps]), 1, n)
               for i, j in unit.outside]
    accumulated = steppers[layout].mapaccum(f"{name}_accum", n, 1, {"base": 4})
    values = accumulated(initial, *outside)[1:]
    for i, value in enumerate(values):
        sources.append(ca.vec(value))
        for k, step in enumerate(unit.steps):
            where[step[i]] = (len(sources) - 1, k)


def _stepper(name, g, plan, unit):
    """The step function of a unit: (carried state, outside values) -> (next carried state,
    the step's roots)."""
    x = ca.SX.sym("x", len(unit.carried))
    carried = {i: x[k] for k, i in enumerate(unit.carried)}
    outside, values = [], []

    def leaf(refs, c):
        # The leaves come in the order of the layout: the reference says what c is.
        kind, *i = next(refs)
        if kind == "s":
            return values[i[0]]
        if kind == "c":
            return carried[i[0]]
        outside.append(ca.SX.sym(f"u{len(outside)}"))
        return outside[-1]

    for r, refs in zip(unit.steps[0], unit.layout, strict=False):
        values.append(_tree(plan, g, r, functools.partial(leaf, iter(refs)), _build))
    return ca.Function(name, [x] + outside,
                       [ca.vertcat(*[values[i] for i in unit.carried])] + values)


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
    """The values at ``refs`` ((source, index) pairs) as one MX column.

    Runs of at least :data:`MIN_RUN` values of one source at a constant stride are taken
    as slices (casadi generates a loop for a positive stride), the rest by index arrays.
    Values interleaved with a period (the variables of one element after another) are
    written run by run into every period-th position.
    """
    n = len(refs)
    if not n:
        return ca.MX(0, 1)
    src = np.fromiter((s for s, _ in refs), dtype=np.int64, count=n)
    idx = np.fromiter((k for _, k in refs), dtype=np.int64, count=n)
    period = _period(src, idx)
    if period == 1:
        pending = []
        runs = _runs(src, idx, pending)
        # In order: the values between two runs by index, then the run.
        pieces, cut = [], np.searchsorted(pending, [a for a, _ in runs] + [n])
        for k in range(len(runs) + 1):
            between = pending[cut[k - 1] if k else 0:cut[k]]
            if between:
                pieces.append(_indexed(sources, src[between], idx[between]))
            if k < len(runs):
                a, b = runs[k]
                pieces.append(_take(sources[int(src[a])], idx[a:b + 1]))
        return pieces[0] if len(pieces) == 1 else ca.vertcat(*pieces)
    column, rest = ca.MX.zeros(n, 1), []
    for j in range(period):
        pos = np.arange(j, n, period)
        pending = []
        for a, b in _runs(src[pos], idx[pos], pending):
            column.nz[int(pos[a]):int(pos[b]) + 1:period] = _take(
                sources[int(src[pos[a]])], idx[pos[a:b + 1]])
        rest.extend(pos[pending])
    if rest:
        rest = np.array(rest)
        column.nz[rest.tolist()] = _indexed(sources, src[rest], idx[rest])
    return column


def _period(src, idx):
    """The step between positions (at most :data:`MAX_PERIOD`) at which the values at
    ``src``, ``idx`` form the fewest runs of one source and stride."""
    n = len(src)

    def breaks(p):
        a, b, c = slice(0, n - 2 * p), slice(p, n - p), slice(2 * p, n)
        return n - int(np.count_nonzero((src[a] == src[b]) & (src[b] == src[c])
                                        & (idx[b] - idx[a] == idx[c] - idx[b])))

    best, fewest = 1, breaks(1)
    for p in range(2, min(MAX_PERIOD, n // (3 * MIN_RUN)) + 1):
        if fewest * MIN_RUN <= n:
            break
        if (b := breaks(p)) < fewest // 2:
            best, fewest = p, b
    return best


def _runs(src, idx, pending):
    """Runs ``(first, last)`` of at least :data:`MIN_RUN` values of one source at one
    stride, taken greedily from the start; the positions in no run go to ``pending``."""
    n = len(src)
    same = src[1:] == src[:-1]
    stride = np.diff(idx)
    # Stretches of pairs (k, k + 1) of one source and one stride; a run may start within
    # one, where the previous run ended.
    new = np.ones(max(n - 1, 0), dtype=bool)
    new[1:] = ~(same[1:] & same[:-1] & (stride[1:] == stride[:-1]))
    starts = np.flatnonzero(new)
    ends = np.append(starts[1:], n - 1)    # the last value of each stretch
    runs, i = [], 0
    while i < n:
        last = i
        if i < n - 1 and same[i]:
            last = int(ends[np.searchsorted(starts, i, side="right") - 1])
        if last + 1 - i >= MIN_RUN:
            runs.append((i, last))
        else:
            pending.extend(range(i, last + 1))
        i = last + 1
    return runs


def _indexed(sources, src, idx):
    """Values at source ``src[k]``, nonzero ``idx[k]`` as one MX column."""
    used = np.unique(src)
    if len(used) == 1:
        return _take(sources[int(used[0])], idx)
    pieces, order = [], []
    for s in used:
        sel = np.nonzero(src == s)[0]
        pieces.append(_take(sources[int(s)], idx[sel]))
        order.append(sel)
    # Concatenated by source; put every value back at its position.
    perm = np.empty(len(src), dtype=np.int64)
    perm[np.concatenate(order)] = np.arange(len(src))
    return _take(ca.vertcat(*pieces), perm)


def _take(source, idx):
    # Nonzeros as a column (indexing a 1x1 matrix with a list would give a row).
    return ca.vec(source.nz[idx.tolist()])


def equal_at_random_points(a, b, points=2, seed=0, rtol=1e-9):
    """Whether functions ``a`` and ``b`` agree (nonzeros of every output) at random inputs.

    Input magnitudes are drawn uniformly from [0.5, 1.5] so that divisions of typical model
    expressions stay finite; the first point is positive (roots finite too), the others have
    random signs (the branches of |u|, max, if_else on a sign). Non-finite values must
    coincide.
    """
    rng = np.random.default_rng(seed)
    for k in range(points):
        args = [rng.uniform(0.5, 1.5, a.nnz_in(i)) for i in range(a.n_in())]
        if k:
            args = [v * rng.choice([-1.0, 1.0], v.size) for v in args]
        ra, rb = a.call(args), b.call(args)
        for x, y in zip(ra, rb, strict=False):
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
