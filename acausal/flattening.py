"""Instance tree -> FlatModel: collect quantities and equations, resolve connection sets."""

import casadi as ca
import numpy as np

from .component import Component, as_equation
from .connector import Connector
from .errors import ConnectError, ModelError
from .flat import (
    FlatModel,
    LinearRows,
    Origin,
    SymbolTable,
    TemplateBlock,
    column_of,
    has_calls,
    join,
)
from .variable import initial, quantity_of, time

__all__ = ["flatten"]


def _walk(component):
    """Components of the tree, depth first, parents before children."""
    for comp, _ in _walk_paths(component):
        yield comp


def _walk_paths(component):
    """(component, path) depth first, parents before children.

    Paths are built on the way down; ``Component.path`` walks up the tree at every call.
    """
    stack = [(component, component.path)]
    while stack:
        c, path = stack.pop()
        yield c, path
        prefix = f"{path}." if path else ""
        stack.extend((child, prefix + child.name) for child in reversed(c.components()))


class _ConnectionSets:
    """Union-find over (connector, is_outside) elements (Modelica 9.2)."""

    def __init__(self):
        self.parent = {}
        self.members = {}

    def _find(self, key):
        root = key
        while self.parent[root] != root:
            root = self.parent[root]
        while self.parent[key] != root:
            self.parent[key], key = root, self.parent[key]
        return root

    def add(self, element):
        key = (id(element[0]), element[1])
        if key not in self.parent:
            self.parent[key] = key
            self.members[key] = element
        return key

    def union(self, x, y):
        rx, ry = self._find(self.add(x)), self._find(self.add(y))
        if rx != ry:
            self.parent[ry] = rx

    def groups(self):
        out = {}
        for key, element in self.members.items():
            out.setdefault(self._find(key), []).append(element)
        return list(out.values())

    def has_inside(self, connector):
        return (id(connector), False) in self.parent


class _Collected:
    """Quantities in flattening order, with their paths and variable indices."""

    def __init__(self):
        self.variables, self.variable_paths = [], []
        self.parameters, self.parameter_paths = [], []
        self.bound, self.bound_paths = [], []   # parameters bound to others' expressions
        self.inputs, self.outputs = [], []
        self.index = {}   # id(variable) -> its index in `variables`
        self.parameter_index = {}
        self.input_index = {}

    def component(self, comp, path, model):
        """Collect one component's quantities; returns them in template order."""
        own = comp.quantities()
        # Locals: this runs once per component of a model with tens of thousands.
        variables, paths, index = self.variables, self.variable_paths, self.index
        for q in own:
            if q.kind == "parameter" and q.binding is not None:
                self.bound.append(q)
                self.bound_paths.append(f"{path}.{q.name}")
            elif q.kind == "parameter":
                self.parameter_index[id(q)] = len(self.parameters)
                self.parameters.append(q)
                self.parameter_paths.append(f"{path}.{q.name}")
            else:
                index[id(q)] = len(variables)
                variables.append(q)
                paths.append(f"{path}.{q.name}")
        top = comp is model
        for conn in comp.connectors():
            cpath = f"{path}.{conn.name}" if path else conn.name
            quantities = conn.quantities()
            own.extend(quantities)
            if top and conn.causality == "input":
                for q in quantities:
                    self.input_index[id(q)] = len(self.inputs)
                    self.inputs.append(q)
                continue
            for q in quantities:
                index[id(q)] = len(variables)
                variables.append(q)
                paths.append(cpath if q.kind == "signal" else f"{cpath}.{q.name}")
            if top and conn.causality == "output":
                self.outputs.extend(quantities)
        return own


def flatten(model):
    """Flatten a model (or any top-level component) into a :class:`FlatModel`."""
    if not isinstance(model, Component):
        raise ModelError(f"flatten() takes a Model or Component, got {model!r}")
    if model.parent is not None:
        raise ModelError(f"{model!r} is part of {model.root()!r}: flatten the top-level model")

    found = _Collected()
    direct, origins = [], []
    # Where each component's equations come from, in flat order: (source, start, count);
    # source 0 is `direct`, source t + 1 the outputs of template t, copy after copy.
    layout = []
    init_eqs, init_origins = [], []
    events = set()   # time events at fixed instants
    timed = []       # ... and at instants that are expressions of parameters
    conditions, whens, asserts = [], [], []
    sets = _ConnectionSets()
    all_connectors = []
    templates = _Templates()

    for comp, path in _walk_paths(model):
        where = path or getattr(comp, "model_name", type(comp).__name__)
        own = found.component(comp, path, model)
        all_connectors.extend(comp.connectors())
        comp.clear_events()
        eqs = templates.equations(comp, where, own, found)
        if isinstance(eqs, tuple):   # a copy, evaluated with the others after the walk
            layout.append(eqs)
        else:
            layout.append((0, len(direct), len(eqs)))
            direct.extend(eqs)
        origins.extend([Origin(where)] * layout[-1][2])
        for k, eq in enumerate(comp.initial_equations()):
            init_eqs.append(as_equation(eq, f"{where}, initial equation {k + 1}"))
            init_origins.append(Origin(where))
        if comp.has_events():
            conditions.extend(comp.conditions())
            whens.extend((where, cond, assignments) for cond, assignments in comp.whens())
            asserts.extend((where, cond, message) for cond, message in comp.assertions())
        for t in comp.time_events():
            t = ca.SX(t)
            if t.is_constant():
                events.add(float(t))
            else:
                timed.append(_event_time(t, where))
        for a, b in comp.connections():
            sets.union((a, a.owner is comp), (b, b.owner is comp))

    groups = sets.groups()
    connection = _Connections(groups, found)
    layout.append((len(templates.blocks) + 1, 0, len(connection.origins)))
    origins.extend(connection.origins)
    _propagate_input_rates(groups, model)

    loose = _loose_flows(all_connectors, sets, model, found, origins)
    layout.append((0, len(direct), len(loose)))
    direct.extend(q.sym - 0 for q in loose)

    evaluated = [t.evaluate() for t in templates.blocks]
    inputs = [ca.vec(t.symbols) for t in templates.blocks]
    symbols = _symbol_column(found.variables, list(zip(inputs, (t.variables for t in
                                                                templates.blocks), strict=True)))
    parameter_symbols = _symbol_column(found.parameters, list(zip(inputs, (
        t.parameters for t in templates.blocks), strict=True)))
    has_der = [k for k, q in enumerate(found.variables) if q.used_derivative is not None]
    derivatives = [found.variables[k].used_derivative for k in has_der]
    # Position of each variable's derivative in `derivatives`; the extra last entry answers
    # the index -1 of template inputs that are no derivative.
    der_position = np.full(len(found.variables) + 1, -1, dtype=np.int64)
    der_position[has_der] = np.arange(len(has_der))
    derivative_symbols = _symbol_column(derivatives, [
        (column, der_position[np.asarray(t.derivative_of, dtype=np.int64)])
        for column, t in zip(inputs, templates.blocks, strict=True)])
    input_symbols = _column([q.sym for q in found.inputs])
    table = SymbolTable(found.variables + derivatives + found.parameters + found.inputs,
                        join([symbols, derivative_symbols, parameter_symbols, input_symbols]))
    sources = [_column(direct)] + evaluated + [connection.residuals(symbols, input_symbols)]
    residuals, position = _assemble(sources, layout)
    blocks = [t.block(position[k + 1]) for k, t in enumerate(templates.blocks)]
    _check_bindings(found, model)
    return FlatModel(
        name=getattr(model, "model_name", type(model).__name__),
        variables=found.variables, parameters=found.parameters, inputs=found.inputs,
        outputs=found.outputs, residuals=residuals, origins=origins,
        initial_equations=init_eqs, initial_origins=init_origins,
        time_events=sorted(events), timed_events=timed, conditions=conditions, whens=whens,
        asserts=asserts,
        variable_paths=found.variable_paths, parameter_paths=found.parameter_paths,
        bound_parameters=found.bound, bound_paths=found.bound_paths,
        symbols=symbols, parameter_symbols=parameter_symbols, templates=blocks,
        symbol_table=table, calls=_calls(direct, init_eqs, conditions, whens, found.inputs,
                                         templates.blocks),
        connections=connection.linear(position[-1], position[0][-len(loose):] if loose
                                      else position[0][:0],
                                      [found.index[id(q)] for q in loose]))


def _loose_flows(all_connectors, sets, model, found, origins):
    """The flows of connectors connected to nothing inside (each is zero: its origin is
    appended to ``origins``); an unconnected signal input below the top level is an
    error."""
    loose = []
    for conn in all_connectors:
        if sets.has_inside(conn):
            continue
        if conn.causality == "input" and conn.owner is not model:
            raise ConnectError(
                f"signal input {conn.path} is not connected: connect it to a signal source "
                "(e.g. signals.Constant) or make it an input of the top-level model")
        for q in conn.quantities():
            if q.kind == "flow":
                loose.append(q)
                path = found.variable_paths[found.index[id(q)]]
                origins.append(Origin(f"{path.rsplit('.', 1)[0]} (unconnected)",
                                      f"{path} = 0"))
    return loose


def _check_bindings(found, model):
    """A bound parameter may depend on the (free) parameters of this model only."""
    if not found.bound:
        return
    # The symbols of all bindings at once; binding by binding only to name a stray one.
    used = ca.symvar(ca.vertcat(*[q.binding for q in found.bound]))
    if all(id(quantity_of(s)) in found.parameter_index for s in used):
        return
    for q, path in zip(found.bound, found.bound_paths, strict=True):
        for sym in ca.symvar(q.binding):
            other = quantity_of(sym)
            if id(other) not in found.parameter_index:
                name = getattr(model, "model_name", type(model).__name__)
                raise ModelError(f"{path} is bound to {q.binding}, which uses "
                                 f"{other.label}: not a parameter of {name} that can be "
                                 "set")


def _calls(direct, init_eqs, conditions, whens, inputs, blocks):
    """True when an expression of the flat model calls an external Function: checked on
    the equations as written, events, input rates and the template functions (every later
    expression is built from these)."""
    if any(t.function.get_function() for t in blocks):
        return True
    exprs = ([_column(direct), _column(init_eqs)]
             + [e for c in conditions for e in (c.relation, c.crossing)]
             + [e for _, cond, assigns in whens for e in [cond] + [v for _, v in assigns]]
             + [q.rate for q in inputs if q.rate is not None])
    return has_calls(exprs)


def _column(items):
    return column_of(items)


def _symbol_column(quantities, sources):
    """Column of the symbols of ``quantities``.

    Symbols that are inputs of a template copy are taken from the template's input column
    (``sources``: pairs of that column and the index in ``quantities`` of each of its
    entries, -1 for none): one gather instead of converting every symbol from Python.
    """
    n = len(quantities)
    position = np.full(n, -1, dtype=np.int64)
    parts, base = [], 0
    for column, index in sources:
        index = np.asarray(index, dtype=np.int64)
        at = np.nonzero(index >= 0)[0]
        position[index[at]] = base + at
        parts.append(column)
        base += column.numel()
    rest = np.nonzero(position < 0)[0]
    position[rest] = base + np.arange(len(rest))
    parts.append(_column([quantities[i].sym for i in rest.tolist()]))
    if n == 0:
        return ca.SX(0, 1)
    return join(parts)[position.tolist()]


def _assemble(sources, layout):
    """The flat residual column, and for each source the flat index of each of its rows.

    ``sources`` are SX columns; ``layout`` lists ``(source, start, count)`` in flat order.
    One concatenation and one gather put the rows in order instead of a casadi call per
    component.
    """
    sizes = np.array([s.numel() for s in sources], dtype=np.int64)
    base = np.concatenate([[0], np.cumsum(sizes)])
    src, start, count = (np.array(a, dtype=np.int64) for a in zip(*layout, strict=True))
    ends = np.cumsum(count)
    total = int(ends[-1])
    gather = np.repeat(base[src] + start - (ends - count), count) + np.arange(total)
    position = np.empty(total, dtype=np.int64)
    position[gather] = np.arange(total)
    parts = [position[base[k]:base[k + 1]] for k in range(len(sources))]
    if total == 0:
        return ca.SX(0, 1), parts
    whole = join(sources)
    if np.array_equal(gather, np.arange(total)):
        return whole, parts
    return whole[gather.tolist()], parts


def _direct_equations(comp, where):
    return [as_equation(eq, f"{where}, equation {k + 1}")
            for k, eq in enumerate(comp.equations())]


class _Template:
    """One template function and the copies that use it."""

    def __init__(self, function, der_mask, size):
        self.function = function
        self.der_mask = der_mask
        self.der_at = [k for k, has in enumerate(der_mask) if has]
        self.size = size          # equations per copy
        self.verified = False
        self.symbols = []         # inputs of all copies, copy after copy
        self.variables = []       # variable index of each input (-1: none)
        self.parameters = []      # parameter index of each input (-1: none)
        self.derivative_of = []   # for derivative inputs the variable index, else -1
        self.copies = 0
        self.number = None        # its source number in the flat layout

    def add(self, own, found):
        """Record a copy; returns its layout entry's start and count."""
        with_der = [own[k] for k in self.der_at]
        # Inputs as _input() gives them, inline: this runs for every copy of a large model.
        self.symbols.extend([q.sym if q.binding is None else q.binding for q in own])
        self.symbols.extend([q.derivative().sym for q in with_der])
        derivatives = [-1] * len(with_der)
        variable, parameter = found.index.get, found.parameter_index.get
        self.variables.extend([variable(id(q), -1) for q in own])
        self.variables.extend(derivatives)
        self.parameters.extend([parameter(id(q), -1) for q in own])
        self.parameters.extend(derivatives)
        self.derivative_of.extend([-1] * len(own))
        self.derivative_of.extend([variable(id(q), -1) for q in with_der])
        self.copies += 1
        return (self.copies - 1) * self.size, self.size

    def evaluate(self):
        """The residuals of all copies (one column), from one mapped call."""
        inputs = ca.reshape(column_of(self.symbols), len(self.symbols) // self.copies,
                            self.copies)
        self.symbols = inputs
        return ca.vec(self.function.map(self.copies)(inputs, time, initial))

    def block(self, rows):
        return TemplateBlock(self.function, self.symbols, rows.reshape(self.copies, self.size),
                             np.array(self.variables, dtype=np.int64).reshape(self.copies, -1),
                             sum(self.der_mask))


class _Templates:
    """Equations of many alike components from one casadi function.

    Building equations in Python costs a few casadi calls per operator; a model generated
    in a loop has thousands of components of one class with the same options and values.
    The first of them is built as written and turned into a function of its own symbols;
    the others evaluate that function on theirs, all in one mapped call after the walk. A
    component is alike when its class, connectors, plain attributes (options such as
    ``use_support``) and the values and start values of its quantities are equal, so
    numbers an ``equations()`` reads in Python cannot differ; the second one is also built
    as written and compared, and a class whose equations do anything else (events, symbols
    of other components) is built as written every time.
    """

    def __init__(self):
        self.cache = {}
        self.blocks = []   # templates with copies, by first copy

    def equations(self, comp, where, own, found):
        """The equations as written (a list), or for a copy of a verified template its
        layout entry ``(source, start, count)``."""
        key = _template_key(comp)
        entry = self.cache.get(key) if key is not None else False
        if entry is False:
            return _direct_equations(comp, where)
        if entry is None:
            eqs = _direct_equations(comp, where)
            bound = [q for q in own if q.binding is not None]
            # A template is a function of the component's own symbols, bound ones too; its
            # copies get the bindings as those inputs.
            written = (_unbound_equations(comp, where, bound)
                       if bound and not comp.has_events()
                       else eqs)
            self.cache[key] = _make_template(comp, written, own)
            return eqs
        if entry.verified:
            if entry.copies == 0:
                self.blocks.append(entry)
                entry.number = len(self.blocks)
            return (entry.number,) + entry.add(own, found)
        eqs = ca.vertsplit(entry.function(_instance_symbols(own, entry.der_mask), time,
                                          initial))
        direct = _direct_equations(comp, where)
        if len(direct) == len(eqs) and all(ca.is_equal(a, b, 64)
                                           for a, b in zip(direct, eqs, strict=True)):
            entry.verified = True
        else:
            self.cache[key] = False
        return direct


def _plain(value):
    if value is None or isinstance(value, (bool, int, float, str)):
        return True
    return isinstance(value, tuple) and all(_plain(v) for v in value)


_NUMBERS = (float, int, bool, str)


def _template_key(comp):
    attrs = []
    for name, value in vars(comp).items():
        if name[0] == "_":
            continue
        if type(value) in _NUMBERS or value is None:   # most options: no isinstance chain
            attrs.append((name, value))
            continue
        if isinstance(value, (ca.SX, Component, Connector)):
            continue
        if not _plain(value):
            return None
        attrs.append((name, value))
    values = tuple((q.name, q.value, q.fixed) for q in comp.quantities())
    return (type(comp), tuple(c.name for c in comp.connectors()), tuple(sorted(attrs)), values)


def _make_template(comp, eqs, own):
    """A :class:`_Template` of the component's equations, or False."""
    if comp.has_events() or not eqs:
        return False
    ders = [q.used_derivative for q in own]
    der_mask = [d is not None for d in ders]
    syms = [q.sym for q in own] + [d.sym for d in ders if d is not None]
    if any(d is not None and d.used_derivative is not None for d in ders):
        return False   # higher derivatives: built as written
    known = {s.element_hash() for s in syms} | {time.element_hash(), initial.element_hash()}
    residuals = ca.vertcat(*eqs)
    if any(s.element_hash() not in known for s in ca.symvar(residuals)):
        return False   # equations that use symbols of other components
    function = ca.Function("component_equations", [ca.vertcat(*syms), time, initial],
                           [residuals])
    return _Template(function, der_mask, len(eqs))


def _input(q):
    """A quantity's input to its component's template: its symbol, or its binding."""
    return q.sym if q.binding is None else q.binding


def _instance_symbols(own, der_mask):
    return ca.vertcat(*[_input(q) for q in own],
                      *[q.derivative().sym for q, has in zip(own, der_mask, strict=False) if has])


def _unbound_equations(comp, where, bound):
    """The component's equations written in the own symbols of its bound parameters."""
    for q in bound:
        object.__setattr__(comp, q.name, q.sym)
    try:
        return _direct_equations(comp, where)
    finally:
        for q in bound:
            object.__setattr__(comp, q.name, q.binding)


class _SetLabel:
    """The ``connect(...)`` label of a connection set, built when first needed."""

    __slots__ = ("group", "_where")

    def __init__(self, group):
        self.group = group
        self._where = None

    def where(self):
        if self._where is None:
            self._where = "connect(" + ", ".join(c.path for c, _ in self.group) + ")"
        return self._where


class _ConnectionOrigin(Origin):
    """Origin of a connection equation; its text is built when first needed (large models
    have tens of thousands of them, and they are read only to report an error)."""

    __slots__ = ("_set", "_name", "_member")

    def __init__(self, label, name, member=None):
        super().__init__(None)
        self._set, self._name, self._member = label, name, member

    @property
    def where(self):
        return self._set.where()

    @property
    def text(self):
        if self._member is None:
            return f"0 = sum of {self._name}"
        group = self._set.group
        return (f"{group[self._member][0].variable(self._name).path} = "
                f"{group[0][0].variable(self._name).path}")


class _Connections:
    """Potentials equal, flows (inside +, outside -) sum to zero.

    Every connection equation is a row of one sparse matrix of +-1 times the vector of the
    connected quantities: a single casadi product instead of scalar arithmetic per equation
    (large models have tens of thousands of connection sets).
    """

    def __init__(self, groups, found):
        index, inputs = found.index, found.input_index
        n = len(found.variables)
        columns, rows, cols, signs, origins = [], [], [], [], []
        shapes = {}
        for group in groups:
            first = group[0][0]
            names = tuple(q.name for q in first.quantities())
            label = _SetLabel(group)
            base = len(columns)
            for conn, _ in group:
                # Connected connectors have the same declarations (connect() checks their
                # signatures), so their quantities come in the order of `names`.
                for q in conn.quantities():
                    k = index.get(id(q))
                    # Column in [variables; inputs].
                    columns.append(k if k is not None else n + inputs[id(q)])
            # Sets of one connector class with the same sides have the same equations,
            # up to where their rows and terms start.
            key = (type(first), names, tuple(outside for _, outside in group))
            shape = shapes.get(key)
            if shape is None:
                shape = shapes[key] = _set_shape(first, names, group)
            at = len(origins)
            rows.extend([at + r for r in shape[0]])
            cols.extend([base + c for c in shape[1]])
            signs.extend(shape[2])
            origins.extend([_ConnectionOrigin(label, name, m) for name, m in shape[3]])
            _check_signal_set(group, label)
        self.origins = origins
        self.n = n
        self.rows = np.array(rows, dtype=np.int64)
        self.signs = np.array(signs, dtype=float)
        # Terms as columns of [variables; inputs].
        self.cols = np.array(columns, dtype=np.int64)[np.array(cols, dtype=np.int64)] \
            if cols else np.zeros(0, dtype=np.int64)

    def residuals(self, symbols, inputs):
        """The connection equations in the symbols of the variables and inputs."""
        if not self.origins:
            return ca.SX(0, 1)
        known = join([symbols, inputs])
        incidence = ca.DM.triplet(self.rows.tolist(), self.cols.tolist(),
                                  ca.DM(self.signs), len(self.origins), known.numel())
        return ca.mtimes(incidence, known)

    def linear(self, positions, loose_positions, loose_variables):
        """:class:`LinearRows` of the equations between variables only (a top-level input
        in a set makes its rows depend on that input), and of the zero flows of
        unconnected connectors."""
        n = len(self.origins)
        variable = self.cols
        ok = np.ones(n, dtype=bool)
        ok[self.rows[variable >= self.n]] = False
        keep = ok[self.rows]
        counts = np.bincount(self.rows[keep], minlength=n)[ok]
        loose = np.asarray(loose_variables, dtype=np.int64)
        counts = np.concatenate([counts, np.ones(len(loose), dtype=np.int64)])
        return LinearRows(
            rows=np.concatenate([positions[ok], loose_positions]).astype(np.int64),
            indptr=np.concatenate([[0], np.cumsum(counts)]).astype(np.int64),
            cols=np.concatenate([variable[keep], loose]).astype(np.int64),
            coefs=np.concatenate([self.signs[keep], np.ones(len(loose))]))


def _set_shape(first, names, group):
    """Equations of a connection set relative to its first row and first term: (rows, terms,
    signs, origins as (quantity name, member or None))."""
    rows, cols, signs, origins = [], [], [], []
    width = len(names)
    for j, name in enumerate(names):
        if first.variable(name).kind == "flow":
            for m, (_, outside) in enumerate(group):
                rows.append(len(origins))
                cols.append(m * width + j)
                signs.append(-1.0 if outside else 1.0)
            origins.append((name, None))
        else:
            for m in range(1, len(group)):
                rows.extend((len(origins), len(origins)))
                cols.extend((m * width + j, j))
                signs.extend((1.0, -1.0))
                origins.append((name, m))
    return rows, cols, signs, origins


def _propagate_input_rates(groups, model):
    """Give a top-level input the derivative declared on a signal it drives.

    A component that takes a signal and its derivative as separate inputs declares the
    relation on its own input connector (:func:`acausal.input_derivative`); when those inputs
    are connected to inputs of the top-level model, index reduction needs the relation on the
    top-level inputs, written in top-level inputs.
    """
    driven = {}   # id of a signal quantity -> the top-level input quantity driving its set
    members = []
    for group in groups:
        if group[0][0].causality is None:
            continue
        driver = next((c.quantity for c, outside in group
                       if outside and c.owner is model and c.causality == "input"), None)
        if driver is not None:
            for conn, _ in group:
                driven[id(conn.quantity)] = driver
                members.append(conn.quantity)
    inner = [q.sym for q in members]
    outer = [driven[id(q)].sym for q in members]
    tops = {id(q) for q in driven.values()}
    for q in members:
        driver = driven[id(q)]
        if q.rate is None or q is driver:
            continue
        rate = ca.substitute(q.rate, ca.vertcat(*inner), ca.vertcat(*outer))
        # Usable only when written in top-level inputs, parameters and time.
        if all(quantity_of(s) is None or quantity_of(s).is_parameter
               or id(quantity_of(s)) in tops for s in ca.symvar(rate)):
            driver.rate = rate


def _check_signal_set(group, label):
    if group[0][0].causality is None:
        return
    # An output seen from inside its block, or an input seen from outside its composite,
    # drives the set.
    drivers = [c for c, outside in group
               if (c.causality == "output") != outside]
    if len(drivers) > 1:
        raise ConnectError(f"{label.where()}: more than one signal drives this connection set "
                           f"({', '.join(c.path for c in drivers)})")
    if not drivers:
        raise ConnectError(f"{label.where()}: no signal drives this connection set; connect "
                           "an output, or an input of the enclosing component, to it")


def _event_time(t, where):
    """A time event given as an expression: it may depend on parameters only (the instant
    is known before the run), else ModelError naming the component."""
    bad = [s.name() if quantity_of(s) is None else quantity_of(s).path
           for s in ca.symvar(t) if quantity_of(s) is None or not quantity_of(s).is_parameter]
    if bad:
        raise ModelError(f"{where}: a time event depends on {', '.join(bad)}; time events "
                         "are numbers or expressions of parameters")
    return t
