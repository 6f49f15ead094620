"""Components, models and connections.

A component declares parameters and variables at class level, creates its connectors and
sub-components in ``__init__`` (by assigning them to attributes) and returns its equations
from :meth:`Component.equations`. Keyword arguments set parameter values and variable start
values::

    m.mass = tr.Mass(m=0.1, s=0.1, v=start(0.0))

A number given for a variable is a start value with ``fixed=True`` (an initial condition);
``start(x)`` is a guess only.
"""

import casadi as ca

from .connector import Connector
from .errors import ConnectError, ModelError
from .variable import Quantity, Start, declarations_of

__all__ = ["Component", "Model", "connect"]


class Component:
    """Base class of all components (elementary and composite).

    Subclasses declare :class:`~acausal.Parameter` and :class:`~acausal.Variable` at class
    level, add connectors and sub-components as attributes in ``__init__`` (after calling
    ``super().__init__(**kwargs)``), and implement :meth:`equations`.
    """

    def __init__(self, **kwargs):
        object.__setattr__(self, "_parent", None)
        object.__setattr__(self, "_name", None)
        object.__setattr__(self, "_children", {})
        object.__setattr__(self, "_connectors", {})
        object.__setattr__(self, "_quantities", {})
        object.__setattr__(self, "_connections", [])
        object.__setattr__(self, "_conditions", [])
        object.__setattr__(self, "_whens", [])
        object.__setattr__(self, "_asserts", [])
        for name, decl in declarations_of(type(self)).items():
            q = Quantity(self, name, decl)
            self._quantities[name] = q
            object.__setattr__(self, name, q.sym)
        self._apply_arguments(kwargs)

    @classmethod
    def declarations(cls):
        """Declared parameters and variables by name, base classes first."""
        return dict(declarations_of(cls))

    def _apply_arguments(self, kwargs):
        for name, value in kwargs.items():
            q = self._quantities.get(name)
            if q is None:
                known = ", ".join(sorted(self._quantities)) or "none"
                raise ModelError(
                    f"{type(self).__name__}() got an unexpected argument {name!r}; "
                    f"its parameters and variables are: {known}")
            if q.is_parameter and isinstance(value, ca.SX):
                q.bind(value)
                if q.binding is not None:
                    # The equations read the parameter through this attribute.
                    object.__setattr__(self, name, value)
            elif q.is_parameter:
                q.set_value(value)
            elif isinstance(value, Start):
                if value.value is None:
                    q.fixed = bool(value.fixed)
                else:
                    q.set_value(value.value, fixed=value.fixed)
                if value.nominal is not None:
                    q.set_nominal(value.nominal)
                if value.state_select is not None:
                    q.set_state_select(value.state_select)
            else:
                q.set_value(value, fixed=True)

    # -- tree -----------------------------------------------------------------------------
    def __setattr__(self, name, value):
        if isinstance(value, (Component, Connector)):
            self.add(name, value)
        elif name in getattr(self, "_quantities", {}):
            raise ModelError(
                f"{self.path or type(self).__name__}.{name} is a declared quantity; "
                "set its value with the constructor's keyword arguments")
        else:
            object.__setattr__(self, name, value)

    def add(self, name, child):
        """Add a sub-component or connector under ``name`` (for models built in loops)."""
        if not name.isidentifier():
            raise ModelError(f"{name!r} is not a valid component name")
        if name in self._children or name in self._connectors or name in self._quantities:
            raise ModelError(f"{self.path or type(self).__name__} already has a member {name!r}")
        if hasattr(type(self), name):
            # e.g. `model.add = signals.Add()` would hide Component.add
            raise ModelError(f"{name!r} is the name of a {type(self).__name__} method or "
                             "attribute; choose another name for the component")
        holder = child.owner if isinstance(child, Connector) else child.parent
        if holder is not None:
            raise ModelError(f"{child!r} is already part of {holder!r}")
        if isinstance(child, Connector):
            child.attach(self, name)
            self._connectors[name] = child
        else:
            object.__setattr__(child, "_parent", self)
            object.__setattr__(child, "_name", name)
            self._children[name] = child
        object.__setattr__(self, name, child)
        _REVISION[0] += 1
        return child

    def _add_connection(self, a, b):
        # Called by connect(), which checked the pair and found this component to be the
        # closest one that holds both.
        self._connections.append((a, b))
        _REVISION[0] += 1

    @property
    def parent(self):
        return self._parent

    @property
    def name(self):
        return self._name

    @property
    def path(self):
        """Hierarchical name relative to the top-level model ("" for the model itself)."""
        if self._parent is None:
            return "" if isinstance(self, Model) else (self._name or "")
        prefix = self._parent.path
        return f"{prefix}.{self._name}" if prefix else self._name

    def components(self):
        """Direct sub-components, in the order they were added."""
        return list(self._children.values())

    def connectors(self):
        """Connectors of this component, in the order they were added."""
        return list(self._connectors.values())

    def quantities(self):
        """Declared parameters and variables of this component (its own, not its
        sub-components')."""
        return list(self._quantities.values())

    def quantity(self, name):
        """The declared parameter or variable ``name`` of this component, or None."""
        return self._quantities.get(name)

    def connections(self):
        """The ``(a, b)`` connector pairs connected at this level, in order."""
        return list(self._connections)

    def conditions(self):
        """The event-generating relations (:class:`Condition`) that the last call of
        :meth:`equations` registered with :meth:`event`, in order."""
        return list(self._conditions)

    def whens(self):
        """The ``(condition, [(variable, value), ...])`` clauses that the last call of
        :meth:`equations` registered with :meth:`when`, in order."""
        return list(self._whens)

    def assertions(self):
        """The ``(condition, message)`` pairs that the last call of :meth:`equations`
        registered with :meth:`assert_`, in order."""
        return list(self._asserts)

    def has_events(self):
        """True when :meth:`equations` registered a condition, a when-clause or an
        assertion."""
        return bool(self._conditions or self._whens or self._asserts)

    def clear_events(self):
        """Forget the conditions, when-clauses and assertions registered so far, before
        :meth:`equations` is called again (it registers them anew)."""
        self._conditions.clear()
        self._whens.clear()
        self._asserts.clear()

    def walk(self):
        """This component and every component below it, parents before children."""
        stack = [self]
        while stack:
            c = stack.pop()
            yield c
            stack.extend(reversed(c.components()))

    def root(self):
        """The top of the tree this component belongs to (itself if it has no parent)."""
        node = self
        while node.parent is not None:
            node = node.parent
        return node

    # -- behaviour ------------------------------------------------------------------------
    def equations(self):
        """Equations of this component: a list of ``lhs == rhs`` casadi expressions.

        A list (not a tuple), so subclasses write ``super().equations() + [...]``.
        """
        return []

    def initial_equations(self):
        """Equations that hold at the start time only (``lhs == rhs``), as a list."""
        return []

    def event(self, relation):
        """Make a relation event-generating and return its held Boolean value (0/1).

        Call inside :meth:`equations`. ``c = self.event(self.s_rel > self.s_rel0)`` is a
        symbol that stays constant while the solver integrates and is re-evaluated at the
        zero crossings of ``s_rel - s_rel0``, located to the integrator's tolerance. A plain
        relation (without ``event``) is evaluated continuously, as Modelica's ``noEvent``.
        """
        relation = ca.SX(relation)
        ops = {ca.OP_LT: 1.0, ca.OP_LE: 1.0}
        op = next((o for o in ops if relation.is_op(o)), None)
        if relation.numel() != 1 or op is None:
            raise ModelError(f"{self.path}: event() takes a relation a < b, a <= b, a > b or "
                             f"a >= b, got {relation}")
        # casadi writes a > b as b < a: the relation holds when dep(1) - dep(0) > 0.
        crossing = relation.dep(1) - relation.dep(0)
        cond = Condition(self, len(self._conditions), relation, crossing)
        self._conditions.append(cond)
        return cond.sym

    def assert_(self, condition, message):
        """Require ``condition`` (a relation, evaluated continuously) to hold during the
        whole simulation, as Modelica's ``assert``: where it does not, the run stops with a
        :class:`~acausal.errors.SimulationError` giving the time, the component and
        ``message``. Call inside :meth:`equations`."""
        self._asserts.append((ca.SX(condition), str(message)))

    def when(self, condition, reinit):
        """At the instant ``condition`` becomes true, reset states (Modelica ``when`` +
        ``reinit``). ``reinit`` is a list of ``(variable, new value)`` pairs; the variables
        must be states of the reduced model (or aliases of states).
        """
        self._whens.append((ca.SX(condition), [(ca.SX(v), ca.SX(e)) for v, e in reinit]))

    def time_events(self):
        """Times at which this component's equations change discontinuously: numbers, or
        expressions of its parameters (``self.start_time``), which every run evaluates with
        its parameter values, so that overriding a parameter moves the event."""
        return ()

    def time_event_values(self):
        """:meth:`time_events` as sorted, distinct numbers at the current values of the
        parameters."""
        exprs = [ca.SX(t) for t in self.time_events()]
        if not exprs:
            return ()
        params = [q for q in self._quantities.values() if q.is_parameter]
        f = ca.Function("time_events", [ca.vertcat(*[q.sym for q in params])],
                        [ca.vertcat(*exprs)])
        return tuple(sorted({float(v) for v in f([q.value for q in params]).nonzeros()}))

    def __repr__(self):
        label = self.path or getattr(self, "_name", None) or ""
        return f"<{type(self).__name__} {label}>".replace(" >", ">")


class Model(Component):
    """A top-level model: a named container of connected components.

    ``Model("oscillator")`` followed by attribute assignments builds a model; subclasses
    may also assemble their parts in ``__init__`` like any composite component.
    """

    def __init__(self, name=None, **kwargs):
        super().__init__(**kwargs)
        object.__setattr__(self, "model_name", name or type(self).__name__)

    def __repr__(self):
        return f"<Model {self.model_name}: {len(self._children)} components>"

    def diagram(self, path):
        """Draw the component network to ``path`` (.svg/.png/.pdf with Graphviz, or .dot)."""
        from .diagram import diagram
        return diagram(self, path)

    def _repr_svg_(self):
        # Jupyter's SVG view; None (no Graphviz) lets it show another representation.
        from .diagram import notebook_svg
        return notebook_svg(self)

    def _repr_html_(self):
        from .diagram import model_html
        return model_html(self)


class Condition:
    """An event-generating relation of a component (see :meth:`Component.event`)."""

    def __init__(self, owner, index, relation, crossing):
        self.owner = owner
        self.relation = relation
        self.crossing = crossing
        self.sym = ca.SX.sym(f"event{index}")
        self.index = index

    @property
    def path(self):
        prefix = self.owner.path
        return f"{prefix}.event{self.index}" if prefix else f"event{self.index}"


def _ancestors(component):
    chain = []
    while component is not None:
        chain.append(component)
        component = component.parent
    return chain


# Counts every add() and connect() in the process: while it is unchanged no model's
# structure has changed, which the simulator checks in O(1) instead of walking the tree.
_REVISION = [0]


def structure_revision():
    """A number that changes whenever a component or connection is added to any model."""
    return _REVISION[0]


def connect(a, b):
    """Connect two connectors of the same type.

    Potentials of connected connectors are equal; their flows sum to zero (Modelica
    semantics, with inside/outside signs for connectors of composite components).
    """
    for c in (a, b):
        if not isinstance(c, Connector):
            raise ConnectError(f"connect() takes connectors, got {c!r}")
    if a is b:
        raise ConnectError(f"cannot connect {a.path} to itself")
    if type(a) is not type(b) and type(a).signature() != type(b).signature():
        # Say what each connector carries: both domains call their connector "Flange".
        def kind(c):
            carried = ", ".join(n for n in type(c).declarations())
            return f"{type(c).__module__}.{type(c).__name__} with {carried}"
        raise ConnectError(
            f"cannot connect {a.path} ({kind(a)}) to {b.path} ({kind(b)}): "
            "the connectors are of different types")
    if a.owner is None or b.owner is None:
        loose = a if a.owner is None else b
        raise ConnectError(f"connector {loose.path} belongs to no component")
    if a.causality == b.causality == "output":
        common = _common_ancestor(a.owner, b.owner)
        # Two outputs may only meet when one of them is the composite's own port. Inputs of
        # siblings may share a set (Modelica 9.3): flattening checks that one signal drives it.
        if common not in (a.owner, b.owner):
            raise ConnectError(
                f"cannot connect {a.path} to {b.path}: both are signal outputs")
    common = _common_ancestor(a.owner, b.owner)
    if common is None:
        raise ConnectError(
            f"cannot connect {a.path} to {b.path}: add both components to the same model "
            "before connecting them")
    common._add_connection(a, b)


def _common_ancestor(x, y):
    seen = {id(c) for c in _ancestors(x)}
    for c in _ancestors(y):
        if id(c) in seen:
            return c
    return None


def as_equation(expr, where):
    """Turn ``lhs == rhs`` (a casadi SX comparison) into the residual ``lhs - rhs``."""
    if isinstance(expr, bool) or isinstance(expr, (int, float)):
        raise ModelError(f"{where}: equation evaluates to the constant {expr!r}; "
                         "it contains no variable")
    if not isinstance(expr, ca.SX):
        try:
            expr = ca.SX(expr)
        except Exception:
            raise ModelError(f"{where}: {expr!r} is not an equation (write lhs == rhs)") from None
    if expr.numel() != 1:
        raise ModelError(f"{where}: equations must be scalar, got shape {expr.shape}")
    if not expr.is_op(ca.OP_EQ):
        raise ModelError(f"{where}: {expr} is not an equation (write lhs == rhs)")
    return expr.dep(0) - expr.dep(1)
