"""Structural errors in words: what is over- or under-determined, where, and how to fix it.

The passes call :func:`structure_error` only when the structure is wrong, to build the
message of the :class:`~acausal.errors.StructureError` they raise; nothing here runs on a
model that builds.

The diagnosis is the Dulmage–Mendelsohn decomposition of the equations against the unknowns,
with a variable and its derivatives taken as one unknown: Pantelides' index reduction
terminates exactly when that graph has a perfect matching (Pryce 2001). Its over-determined
part is the equations that a maximum matching leaves without an unknown, with every equation
and unknown reachable from them by alternating paths; its under-determined part is the
unknowns left without an equation, with everything reachable from them. Alias elimination
has usually removed the variables that tie such a part to other components (a position
source's ``s`` is an alias of the ``Fixed`` flange's constant position two connections
away), so the aliases of the part's variables are traced back to the equations that made
them aliases, and the components of those are named too.
"""

from dataclasses import dataclass, field

import casadi as ca
import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import maximum_bipartite_matching

from ..connector import Connector
from ..errors import StructureError
from ..listing import MAX_LISTED, listing, named_equation
from ..variable import quantity_of

__all__ = ["Part", "block_error", "collapsed_matching", "components_of",
           "dulmage_mendelsohn", "structure_error", "variable_classes"]

#: How flattening marks the origin of an unconnected connector's zero flow.
_LOOSE = " (unconnected)"

#: Cap on the equations visited when tracing aliases (a message, not an analysis).
_MAX_TRACED = 2000

#: Words of a domain: what the potential and the flow are called, the connector, a
#: compliant element and a storage element; found by the unit of a variable.
_TRANSLATIONAL = ("position", "force", "flange", "Spring", "Mass")
_ROTATIONAL = ("angle", "torque", "flange", "rotational Spring", "Inertia")
_THERMAL = ("temperature", "heat flow", "port", "ThermalConductor", "HeatCapacitor")
_GENERIC = ("potential", "flow", "connector", "compliant element", "storage element")
_DOMAINS = {"m": _TRANSLATIONAL, "m/s": _TRANSLATIONAL, "m/s2": _TRANSLATIONAL,
            "N": _TRANSLATIONAL, "rad": _ROTATIONAL, "rad/s": _ROTATIONAL,
            "rad/s2": _ROTATIONAL, "N.m": _ROTATIONAL, "K": _THERMAL, "W": _THERMAL}


@dataclass
class Part:
    """One part of the Dulmage–Mendelsohn decomposition.

    Attributes
    ----------
    rows : list of int
        Its equations.
    columns : list of int
        Its unknowns, as the index of the variable (not derivative) of each class.
    seeds : list of int
        The equations without an unknown (over-determined part) or the unknowns without an
        equation (under-determined part) the part was grown from.
    """

    rows: list = field(default_factory=list)
    columns: list = field(default_factory=list)
    seeds: list = field(default_factory=list)


def variable_classes(quantities, base=None):
    """Index of the class of each quantity: the position of the variable that it (a
    derivative, or a derivative of a derivative) is the derivative of, when that variable
    is among ``quantities``, else its own position. ``base`` is the position of the quantity
    each is the derivative of (-1 for none) when already known."""
    n = len(quantities)
    if base is None:
        pos = {id(q): i for i, q in enumerate(quantities)}
        base = [pos.get(id(q.base), -1) if q.kind == "der" and q.base is not None else -1
                for q in quantities]
    base = np.asarray(base, dtype=np.int64)
    cls = np.arange(n, dtype=np.int64)
    if n == 0:
        return cls
    up = base[cls]
    while (up >= 0).any():   # chains are as long as the highest derivative: a few steps
        cls = np.where(up >= 0, up, cls)
        up = base[cls]
    return cls


def _collapsed(rowind, cols, classes):
    """The equations (CSR ``rowind, cols`` over the quantities) against the classes."""
    graph = csr_matrix((np.ones(len(cols), dtype=np.int8), classes[cols], rowind),
                       shape=(len(rowind) - 1, len(classes)))
    graph.sum_duplicates()
    return graph


def collapsed_matching(rowind, cols, classes):
    """Maximum matching of the equations (CSR ``rowind, cols`` over the quantities) to the
    classes of ``classes``: ``match[r]`` is the class matched to equation ``r``, or -1."""
    return np.asarray(maximum_bipartite_matching(_collapsed(rowind, cols, classes),
                                                 perm_type="column"))


def dulmage_mendelsohn(rowind, cols, classes, match=None):
    """The over- and under-determined parts of the equations against the classes.

    Parameters
    ----------
    rowind, cols : numpy.ndarray
        CSR incidence of the equations over the quantities.
    classes : numpy.ndarray
        :func:`variable_classes` of the quantities.
    match : numpy.ndarray, optional
        :func:`collapsed_matching`, when already computed.

    Returns
    -------
    (Part, Part)
        The over-determined part and the under-determined part (empty when there is none).
    """
    if match is None:
        match = collapsed_matching(rowind, cols, classes)
    graph = _collapsed(rowind, cols, classes)
    n_rows, n = graph.shape
    row_of = np.full(n, -1, dtype=np.int64)
    matched = match >= 0
    row_of[match[matched]] = np.nonzero(matched)[0]
    over = _grow(np.nonzero(~matched)[0].tolist(), graph, row_of)
    # Unknowns without an equation: the classes (variables, not derivatives) unmatched.
    free = np.nonzero((row_of < 0) & (classes == np.arange(n)))[0].tolist()
    under = _grow(free, graph.tocsc(), match)
    under.rows, under.columns = under.columns, under.rows   # grown from the other side
    return over, under


def _grow(seeds, adjacency, partner):
    """Alternating search from ``seeds`` (rows of ``adjacency``): a seed's neighbours, the
    partners the matching gives them, their neighbours, ..."""
    indptr, indices = adjacency.indptr, adjacency.indices
    part = Part(seeds=list(seeds))
    seen_rows, seen_cols = set(seeds), set()
    stack = list(seeds)
    while stack:
        r = stack.pop()
        for c in indices[indptr[r]:indptr[r + 1]].tolist():
            if c in seen_cols:
                continue
            seen_cols.add(c)
            p = int(partner[c])
            if p >= 0 and p not in seen_rows:
                seen_rows.add(p)
                stack.append(p)
    part.rows, part.columns = sorted(seen_rows), sorted(seen_cols)
    return part


def component_of(quantity):
    """Path of the component a quantity belongs to (through its connector), or None for
    the top level."""
    owner = quantity.owner
    if isinstance(owner, Connector):
        owner = owner.owner
    path = owner.path if owner is not None else ""
    return path or None


def components_of(origins, quantities=()):
    """Sorted paths of the components that wrote ``origins`` (a connection: the components
    of its connectors; an unconnected connector's zero flow: its component) and that own
    ``quantities``."""
    found = set()
    for origin in origins:
        where = origin.where
        if where.startswith("connect(") and where.endswith(")"):
            found.update(c.rsplit(".", 1)[0] for c in where[8:-1].split(", ") if "." in c)
        elif where.endswith(_LOOSE):
            found.add(where.removesuffix(_LOOSE).rsplit(".", 1)[0])
        else:
            found.add(where)
    found.update(filter(None, map(component_of, quantities)))
    found.discard("")
    return sorted(found)


@dataclass
class _Traced:
    """What alias elimination removed around a part: the consumed equations (flat rows)
    linking its variables to others, and every flat variable they reach."""

    rows: list = field(default_factory=list)
    variables: list = field(default_factory=list)


def _flat_quantities(expr):
    """The variables (derivatives taken as their variable) and parameters in ``expr``."""
    out = []
    for s in ca.symvar(expr):
        q = quantity_of(s)
        while q is not None and q.kind == "der":
            q = q.base
        if q is not None:
            out.append(q)
    return out


class _AliasGraph:
    """The equations alias elimination consumed, as a graph over the flat variables (built
    once per error: both parts are traced through it)."""

    def __init__(self, aliases):
        flat = self.flat = aliases.flat
        self.aliases = aliases
        self.index = {id(q): k for k, q in enumerate(flat.variables)}
        live = np.zeros(flat.residuals.numel(), dtype=bool)
        live[aliases.rows] = True
        self.consumed = consumed = np.nonzero(~live)[0]
        sp = ca.jacobian_sparsity(flat.residuals[consumed.tolist()], flat.symbols)
        self.rowind, self.cols = (np.asarray(a, dtype=np.int64) for a in sp.get_crs())
        self.by_var = csr_matrix((np.ones(len(self.cols), dtype=np.int8), self.cols,
                                  self.rowind),
                                 shape=(len(consumed), len(flat.variables))).tocsc()
        # Signals are not followed: the source of a reference signal does not prescribe
        # what the component it feeds does.
        self.followed = [q.kind != "signal" for q in flat.variables]

    def trace(self, rows, quantities=()):
        """:class:`_Traced` of the equations ``rows`` (of the alias-eliminated system) and
        the unknowns ``quantities``."""
        flat, index, followed = self.flat, self.index, self.followed
        rowind, cols, by_var = self.rowind, self.cols, self.by_var
        found = list(quantities)
        for r in rows:
            if r < len(self.aliases.rows):
                found.extend(_flat_quantities(flat.residuals[int(self.aliases.rows[r])]))
        start = {index[id(q)] for q in found if id(q) in index and followed[index[id(q)]]}
        seen_vars, seen_rows, stack = set(start), set(), list(start)
        while stack and len(seen_rows) < _MAX_TRACED:
            v = stack.pop()
            for k in by_var.indices[by_var.indptr[v]:by_var.indptr[v + 1]].tolist():
                if k in seen_rows:
                    continue
                seen_rows.add(k)
                for w in cols[rowind[k]:rowind[k + 1]].tolist():
                    if w not in seen_vars and followed[w]:
                        seen_vars.add(w)
                        stack.append(w)
        return _Traced([int(self.consumed[k]) for k in sorted(seen_rows)],
                       [flat.variables[v] for v in sorted(seen_vars)])


def _tracer(aliases):
    """A function ``(rows, quantities) -> _Traced``: through the consumed equations of
    ``aliases``, or finding nothing when they are not known."""
    if getattr(aliases, "flat", None) is None or len(aliases.rows) == \
            aliases.flat.residuals.numel():
        return lambda rows, quantities=(): _Traced()
    return _AliasGraph(aliases).trace


def _domain(quantities):
    """Words of the domain of ``quantities`` (see ``_DOMAINS``): by the unit of a
    potential among them, else of the first with a unit of a domain (a derivative counts
    as the variable it is the derivative of)."""
    found = []
    for q in quantities:
        while q.kind == "der" and q.base is not None:
            q = q.base
        words = _DOMAINS.get(q.decl.unit)
        if words is not None and q.kind == "potential":
            return words
        if words is not None:
            found.append(words)
    return found[0] if found else _GENERIC


def block_error(head, origins, quantities, kind):
    """The StructureError of a block of equations that no choice of its unknowns solves.

    ``head`` says what fails (with the equations and unknowns listed); the message adds
    the components involved and a fix. ``kind`` is ``"redundant"`` (the equations repeat
    each other: a singular Jacobian) or ``"zero"`` (their coefficients vanish at the
    parameter and start values).
    """
    comps = components_of([o for o in origins if o is not None], quantities)
    potential, _, _, compliant, _ = _domain(quantities)
    if kind == "zero":
        writers = components_of([o for o in origins if o is not None])
        fix = (f"check the parameters of {listing(writers)}: at these values (a ratio, "
               "gain or stiffness of zero) the constraint does not involve the variables "
               "it has to determine")
    else:
        fix = (f"the equations are dependent (they repeat each other, as a closed loop of "
               f"rigid connections, gears or rods that fixes the same {potential} twice "
               f"does): remove one of them, or make the loop compliant (a {compliant} in "
               "it)")
    return StructureError(f"{head}. Components involved: {listing(comps)}. Fix: {fix}")


def _connectors(quantities, kind):
    """Sorted paths of the connectors of the ``kind`` ("potential" or "flow") quantities."""
    return sorted({q.owner.path for q in quantities
                   if q.kind == kind and isinstance(q.owner, Connector)})


def _joined(shown, total):
    more = total - len(shown)
    return "; ".join(shown) + (f"; and {more} more" if more > 0 else "")


class _Report:
    """The pieces of one structural error: the equations and unknowns of both parts, the
    aliases traced around them, and the text built from them."""

    def __init__(self, equations, origins, quantities, aliases):
        self.equations, self.origins, self.q = equations, origins, quantities
        self.aliases = aliases
        self.flat = getattr(aliases, "flat", None)

    def residual(self, r):
        """Equation ``r`` as written: before alias elimination, when that is known."""
        if self.flat is not None and r < len(self.aliases.rows) and self.origins[r] is not None:
            return self.flat.residuals[int(self.aliases.rows[r])]
        return self.equations[r]

    def written(self, r):
        """Equation ``r`` as written, with component-qualified names."""
        return named_equation(self.origins[r], self.residual(r))

    def equation_listing(self, rows):
        """The equations ``rows`` as written, separated by ``;``."""
        return _joined([self.written(r) for r in rows[:MAX_LISTED]], len(rows))

    def alias_listing(self, traced):
        """The consumed alias equations of ``traced`` as written."""
        flat = self.flat
        return _joined([named_equation(flat.origins[k], flat.residuals[k])
                        for k in traced.rows[:MAX_LISTED]], len(traced.rows))

    def part_quantities(self, part, traced):
        """Every quantity a part touches: its unknowns, the variables its equations contain
        (written, before alias elimination) and those their aliases reach."""
        found = [self.q[c] for c in part.columns] + list(traced.variables)
        for r in part.rows:
            residual = self.residual(r)
            if residual is not None:
                found.extend(q for q in _flat_quantities(residual) if q.kind != "parameter")
        unique = {id(q): q for q in found}
        return list(unique.values())

    def components(self, parts):
        origins, quantities = [], []
        for part, traced in parts:
            origins.extend(self.origins[r] for r in part.rows if self.origins[r] is not None)
            if self.flat is not None:
                origins.extend(self.flat.origins[k] for k in traced.rows)
            quantities.extend(self.part_quantities(part, traced))
        return components_of(origins, quantities)


def structure_error(equations, origins, quantities, incidence, aliases=None, match=None,
                    classes=None):
    """The :class:`~acausal.errors.StructureError` of a structurally wrong system.

    Parameters
    ----------
    equations : sequence of casadi.SX
        The residuals (indexable; None for one known only structurally).
    origins : list of Origin
        Their origins.
    quantities : list of Quantity
        The unknowns, derivatives included.
    incidence : (numpy.ndarray, numpy.ndarray)
        CSR ``(rowind, cols)`` of the equations over ``quantities``.
    aliases : AliasResult, optional
        The alias elimination the equations come from, to trace eliminated variables.
    match, classes : numpy.ndarray, optional
        :func:`collapsed_matching` and :func:`variable_classes`, when already computed.

    Returns
    -------
    StructureError
        With a message naming both parts, the components involved and a fix; None when
        the system has a perfect matching (the structure is not what is wrong).
    """
    rowind, cols = incidence
    if classes is None:
        classes = variable_classes(quantities)
    over, under = dulmage_mendelsohn(rowind, cols, classes, match)
    if not over.seeds and not under.seeds:
        return None
    report = _Report(equations, origins, quantities, aliases)
    loose = _unconnected(report, over, under)
    if loose is not None:
        return StructureError(loose)
    trace = _tracer(aliases)
    t_over = trace(over.rows, [quantities[c] for c in over.columns])
    t_under = trace(under.rows, [quantities[c] for c in under.columns])
    return StructureError(_message(report, (over, t_over), (under, t_under)))


def _unconnected(report, over, under):
    """The message when the superfluous equations are the zero cut flows of unconnected
    connectors: those connectors are what is missing."""
    loose = [report.origins[r].where for r in over.seeds
             if report.origins[r] is not None and report.origins[r].where.endswith(_LOOSE)]
    if not loose or len(loose) != len(over.seeds) or not under.seeds:
        return None
    connectors = [w.removesuffix(_LOOSE) for w in loose]
    free = [report.q[c] for c in under.seeds]
    comps = components_of([report.origins[r] for r in over.rows + under.rows
                           if report.origins[r] is not None], free)
    return (f"under-determined: {listing(connectors)} not connected, so no equation "
            f"determines {listing([q.path for q in free])}; the zero cut "
            f"{_domain(free + _flows(report, over))[1]} of an unconnected connector "
            f"({report.equation_listing(over.seeds)}) then has nothing left to determine. "
            f"Components involved: {listing(comps)}. Fix: connect {listing(connectors)} "
            "or remove the component")


def _flows(report, part):
    return [q for r in part.rows for q in _flat_quantities(report.residual(r))
            if q.kind == "flow"] if part.rows else []


def _count(n, noun):
    return f"{n} {noun}" + ("" if n == 1 else "s")


def _message(report, over_part, under_part):
    (over, t_over), (under, _) = over_part, under_part
    pieces = []
    if over.seeds:
        names = listing([report.q[c].path for c in over.columns]) or "none"
        text = (f"Over-determined part: {_count(len(over.rows), 'equation')} for "
                f"{_count(len(over.columns), 'unknown')} ({names}): "
                f"{report.equation_listing(over.rows)}")
        if t_over.rows:
            text += f"; through the aliases {report.alias_listing(t_over)}"
        pieces.append(text)
    if under.seeds:
        names = listing([report.q[c].path for c in under.columns])
        text = (f"Under-determined part: {_count(len(under.seeds), 'unknown')} too many, "
                f"{_count(len(under.columns), 'unknown')} ({names}) for "
                f"{_count(len(under.rows), 'equation')}")
        if under.rows:
            text += f": {report.equation_listing(under.rows)}"
        pieces.append(text)
    if over.seeds and under.seeds:
        label = "structurally singular (over-determined in one part, under-determined in another)"
    else:
        label = "over-determined" if over.seeds else "under-determined"
    comps = report.components([over_part, under_part])
    summary, fix = _explanation(report, over_part, under_part)
    return (f"{label}: {summary}. " + ". ".join(pieces)
            + f". Components involved: {listing(comps)}. Fix: {fix}")


def _explanation(report, over_part, under_part):
    """(what is wrong, in words; how to fix it)."""
    (over, t_over), (under, t_under) = over_part, under_part
    over_q = report.part_quantities(over, t_over) if over.seeds else []
    under_q = report.part_quantities(under, t_under) if under.seeds else []
    words = _domain(over_q + under_q)
    potential, flow, connector, compliant, storage = words
    where = _connectors(over_q, "potential")
    comps = report.components([over_part]) if over.seeds else []
    if where:
        lost = _connectors(under_q, "flow")
        summary = (f"the {potential} of {listing(where)} is prescribed more than once "
                   f"(by {listing(comps)}, directly or through rigid connections)")
        if lost:
            summary += f", and the {flow} in {listing(lost)} is then not determined"
        fix = (f"two elements prescribe the {potential} of the same {connector}: remove one "
               f"of them, or put a compliant element ({compliant}) between them")
        return summary, fix
    loose = _connectors(under_q, "potential")
    if over.seeds and loose:
        summary = (f"{flow} sources act on {listing(loose)} and nothing with a {storage} is "
                   f"connected there: the {flow} balance is then a condition on the inputs, "
                   f"and nothing determines the {potential}")
        fix = (f"put a {storage} at the {connector}, or connect it to the rest of the "
               f"model through a {compliant}, or remove one of the {flow} sources")
        return summary, fix
    if over.seeds:
        summary = (f"{len(over.seeds)} equation(s) have no unknown left to determine "
                   f"(they repeat or contradict what other equations already fix)")
        fix = (f"remove one of the equations listed (or the component that writes it, one "
               f"of {listing(comps)})")
        return summary, fix
    if loose:
        summary = f"nothing determines the {potential} of {listing(loose)}"
        fix = (f"connect {listing(loose)} to the rest of the model (a Fixed, a source or "
               f"a {storage}), or remove the component")
        return summary, fix
    comps = report.components([under_part])
    return (f"{_count(len(under.seeds), 'unknown')} more than the equations determine",
            f"add the missing equation to one of {listing(comps)}, or connect what is "
            "left unconnected")
