"""Instance tree -> FlatModel: collect quantities and equations, resolve connection sets."""

import casadi as ca

from .component import Component, as_equation
from .connector import Connector
from .errors import ConnectError, ModelError
from .flat import FlatModel, Origin
from .variable import initial, quantity_of, time

__all__ = ["flatten"]


def _walk(component):
    """Components of the tree, depth first, parents before children."""
    stack = [component]
    while stack:
        c = stack.pop()
        yield c
        stack.extend(reversed(c.components()))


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


def flatten(model):
    """Flatten a model (or any top-level component) into a :class:`FlatModel`."""
    if not isinstance(model, Component):
        raise ModelError(f"flatten() takes a Model or Component, got {model!r}")
    if model.parent is not None:
        raise ModelError(f"{model!r} is part of {model.root()!r}: flatten the top-level model")

    variables, parameters, inputs, outputs = [], [], [], []
    equations, origins = [], []
    init_eqs, init_origins = [], []
    events = set()
    conditions, whens = [], []
    sets = _ConnectionSets()
    all_connectors = []
    templates = _Templates()
    template_copies = set()

    for comp in _walk(model):
        where = comp.path or getattr(comp, "model_name", type(comp).__name__)
        for q in comp.quantities():
            (parameters if q.is_parameter else variables).append(q)
        for conn in comp.connectors():
            all_connectors.append(conn)
            for q in conn.quantities():
                if comp is model and conn.causality == "input":
                    inputs.append(q)
                    continue
                variables.append(q)
                if comp is model and conn.causality == "output":
                    outputs.append(q)
        comp._conditions.clear()
        comp._whens.clear()
        own, copied = templates.equations(comp, where)
        if copied:
            template_copies.update(range(len(equations), len(equations) + len(own)))
        equations.extend(own)
        origins.extend([Origin(where)] * len(own))
        for k, eq in enumerate(comp.initial_equations()):
            init_eqs.append(as_equation(eq, f"{where}, initial equation {k + 1}"))
            init_origins.append(Origin(where))
        conditions.extend(comp._conditions)
        whens.extend((where, cond, assignments) for cond, assignments in comp._whens)
        events.update(float(t) for t in comp.time_events())
        for a, b in comp._connections:
            sets.union((a, a.owner is comp), (b, b.owner is comp))

    groups = sets.groups()
    _connection_equations(groups, equations, origins)
    _propagate_input_rates(groups, model)

    for conn in all_connectors:
        if sets.has_inside(conn):
            continue
        if conn.causality == "input" and conn.owner is not model:
            raise ConnectError(
                f"signal input {conn.path} is not connected: connect it to a signal source "
                "(e.g. signals.Constant) or make it an input of the top-level model")
        for q in conn.quantities():
            if q.kind == "flow":
                equations.append(q.sym - 0)
                origins.append(Origin(f"{conn.path} (unconnected)", f"{q.path} = 0"))

    return FlatModel(
        name=getattr(model, "model_name", type(model).__name__),
        variables=variables, parameters=parameters, inputs=inputs, outputs=outputs,
        equations=equations, origins=origins,
        initial_equations=init_eqs, initial_origins=init_origins,
        time_events=sorted(events), conditions=conditions, whens=whens,
        template_copies=template_copies)


def _direct_equations(comp, where):
    return [as_equation(eq, f"{where}, equation {k + 1}")
            for k, eq in enumerate(comp.equations())]


class _Templates:
    """Equations of many alike components from one casadi function.

    Building equations in Python costs a few casadi calls per operator; a model generated
    in a loop has thousands of components of one class with the same options and values.
    The first of them is built as written and turned into a function of its own symbols;
    the others evaluate that function on theirs (one call each). A component is alike when
    its class, connectors, plain attributes (options such as ``use_support``) and the
    values and start values of its quantities are equal, so numbers an ``equations()``
    reads in Python cannot differ; the second one is also built as written and compared,
    and a class whose equations do anything else (events, symbols of other components)
    is built as written every time.
    """

    def __init__(self):
        self.cache = {}

    def equations(self, comp, where):
        """(equations, True when they are a copy of an already written template)."""
        key = _template_key(comp)
        entry = self.cache.get(key) if key is not None else False
        if entry is False:
            return _direct_equations(comp, where), False
        if entry is None:
            eqs = _direct_equations(comp, where)
            self.cache[key] = _make_template(comp, eqs)
            return eqs, False
        function, der_mask, verified = entry
        eqs = ca.vertsplit(function(_instance_symbols(comp, der_mask), time, initial))
        if not verified:
            direct = _direct_equations(comp, where)
            same = len(direct) == len(eqs) and all(
                ca.is_equal(a, b, 64) for a, b in zip(direct, eqs))
            self.cache[key] = (function, der_mask, True) if same else False
            return direct, False
        return eqs, True


def _plain(value):
    if value is None or isinstance(value, (bool, int, float, str)):
        return True
    return isinstance(value, tuple) and all(_plain(v) for v in value)


def _template_key(comp):
    attrs = []
    for name, value in vars(comp).items():
        if name.startswith("_") or isinstance(value, (ca.SX, Component, Connector)):
            continue
        if not _plain(value):
            return None
        attrs.append((name, value))
    values = tuple((q.name, q.value, q.fixed) for q in comp.quantities())
    return (type(comp), tuple(comp._connectors), tuple(sorted(attrs)), values)


def _own_quantities(comp):
    own = list(comp.quantities())
    for conn in comp.connectors():
        own.extend(conn.quantities())
    return own


def _make_template(comp, eqs):
    """(function of the component's symbols, which have derivatives, False) or False."""
    if comp._conditions or comp._whens or not eqs:
        return False
    own = _own_quantities(comp)
    der_mask = [q._der is not None for q in own]
    syms = [q.sym for q in own] + [q._der.sym for q in own if q._der is not None]
    if any(q._der is not None and q._der._der is not None for q in own):
        return False   # higher derivatives: built as written
    known = {s.element_hash() for s in syms} | {time.element_hash(), initial.element_hash()}
    residuals = ca.vertcat(*eqs)
    if any(s.element_hash() not in known for s in ca.symvar(residuals)):
        return False   # equations that use symbols of other components
    function = ca.Function("component_equations", [ca.vertcat(*syms), time, initial],
                           [residuals])
    return function, der_mask, False


def _instance_symbols(comp, der_mask):
    own = _own_quantities(comp)
    return ca.vertcat(*[q.sym for q in own],
                      *[q.derivative().sym for q, has in zip(own, der_mask) if has])


def _connection_equations(groups, equations, origins):
    """Potentials equal, flows (inside +, outside -) sum to zero.

    Every connection equation is a row of one sparse matrix of +-1 times the vector of the
    connected quantities: a single casadi product instead of scalar arithmetic per equation
    (large models have tens of thousands of connection sets).
    """
    syms, rows, cols, signs, found = [], [], [], [], []
    for group in groups:
        first = group[0][0]
        names = list(first._quantities)
        where = "connect(" + ", ".join(c.path for c, _ in group) + ")"
        base = len(syms)
        for conn, _ in group:
            syms.extend(conn._quantities[name].sym for name in names)
        width = len(names)
        for j, name in enumerate(names):
            if first._quantities[name].kind == "flow":
                for m, (_, outside) in enumerate(group):
                    rows.append(len(found))
                    cols.append(base + m * width + j)
                    signs.append(-1.0 if outside else 1.0)
                found.append(Origin(where, f"0 = sum of {name}"))
            else:
                q0 = first._quantities[name]
                for m, (conn, _) in enumerate(group[1:], 1):
                    rows.extend((len(found), len(found)))
                    cols.extend((base + m * width + j, base + j))
                    signs.extend((1.0, -1.0))
                    found.append(Origin(where, f"{conn._quantities[name].path} = {q0.path}"))
        _check_signal_set(group, where)
    if found:
        incidence = ca.DM.triplet(rows, cols, ca.DM(signs), len(found), len(syms))
        equations.extend(ca.vertsplit(ca.mtimes(incidence, ca.vertcat(*syms))))
        origins.extend(found)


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


def _check_signal_set(group, where):
    if group[0][0].causality is None:
        return
    # An output seen from inside its block, or an input seen from outside its composite,
    # drives the set.
    drivers = [c for c, outside in group
               if (c.causality == "output") != outside]
    if len(drivers) > 1:
        raise ConnectError(f"{where}: more than one signal drives this connection set "
                           f"({', '.join(c.path for c in drivers)})")

