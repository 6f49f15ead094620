"""Declarations of variables and parameters, and their per-instance symbols.

A component class declares its quantities at class level::

    class Mass(PartialRigid):
        m = Parameter(1.0, unit="kg", min=0.0, description="Mass of the sliding mass")
        v = Variable(unit="m/s", description="Absolute velocity")

When the component is instantiated every declaration becomes a :class:`Quantity` that owns a
casadi ``SX`` symbol; the instance attribute (``self.v``) is that symbol, so equations are
ordinary casadi expressions. :func:`der` maps a symbol (or an expression of symbols) to the
symbol of its time derivative.
"""

import enum
import math
import numbers
import weakref

import casadi as ca

from .errors import ModelError, ParameterError, ParameterTypeError

__all__ = [
    "StateSelect",
    "Variable",
    "Discrete",
    "Parameter",
    "Potential",
    "Flow",
    "Quantity",
    "start",
    "der",
    "pre",
    "time",
    "initial",
    "input_derivative",
    "declarations_of",
]


class StateSelect(enum.IntEnum):
    """Priority of a variable when states are chosen (Modelica's ``StateSelect``)."""

    never = 0
    avoid = 1
    default = 2
    prefer = 3
    always = 4


#: The independent variable. Components that depend on time use it in their equations.
time = ca.SX.sym("time")

#: 1 while the initial values are computed (Modelica's ``initial()``), 0 afterwards.
initial = ca.SX.sym("initial()")

# Symbol (its element hash) -> weak reference to its Quantity, so der() and the compiler
# find the metadata of any symbol; the entries go away with the components that own them.
# A plain dict of weak references that carry their key (a WeakValueDictionary's
# Python-level KeyedRef costs ~1 us per quantity: a 10,000-mass chain has 260,000).
_QUANTITY_OF = {}


class _Ref(weakref.ref):
    __slots__ = ("key",)


def _forget(ref):
    if _QUANTITY_OF.get(ref.key) is ref:
        del _QUANTITY_OF[ref.key]


def _register(q):
    ref = _Ref(q, _forget)
    ref.key = key = q.sym.element_hash()
    _QUANTITY_OF[key] = ref


def _check_real(value, what):
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ParameterTypeError(f"{what} must be a real number, got {value!r}")
    value = float(value)
    if not math.isfinite(value):
        raise ParameterError(f"{what} must be finite, got {value!r}")
    return value


class Start:
    """A start value given at instantiation; see :func:`start`."""

    __slots__ = ("value", "fixed", "nominal", "state_select")

    def __init__(self, value, fixed, nominal=None, state_select=None):
        self.value = value
        self.fixed = fixed
        self.nominal = nominal
        self.state_select = state_select


def start(value=None, *, fixed=False, nominal=None, state_select=None):
    """Modify a variable of one instance: start value, fixed, nominal, state priority.

    ``tr.Mass(s=start(0.5))`` starts the iteration for ``s`` at 0.5 without making it an
    initial condition; ``tr.Mass(s=0.5)`` makes ``s(0) = 0.5`` an initial condition.
    ``rot.SpringDamper(w_rel=start(0.0, fixed=True, nominal=1e-4))`` is Modelica's
    ``w_rel(start=0, fixed=true, nominal=1e-4)``: the nominal scales the variable when it
    is a state (the integrator's absolute tolerance for it is ``atol * nominal``).

    Parameters
    ----------
    value : float, optional
        Start value; None keeps the declared one.
    fixed : bool
        The start value is an initial condition.
    nominal : float, optional
        Typical magnitude (> 0) of the variable; None keeps the declared one.
    state_select : StateSelect, optional
        Priority of the variable when states are chosen; None keeps the declared one.
    """
    return Start(value, fixed=fixed, nominal=nominal, state_select=state_select)


class Declaration:
    """What a component class declares about one quantity (shared by all its instances)."""

    kind = "variable"

    def __init__(self, start=None, *, unit="1", description="", fixed=False, min=None,
                 max=None, nominal=None, state_select=StateSelect.default):
        self.start = start
        self.unit = unit
        self.description = description
        self.fixed = fixed
        self.min = min
        self.max = max
        self.nominal = nominal
        self.state_select = StateSelect(state_select)
        self.name = None
        self._checked = None   # the start value as checked by checked_start

    def checked_start(self, owner, name):
        """The start value (default) as a float, checked once per declaration (every
        instance of a class starts from it); None when there is none."""
        if self.start is None:
            return None
        if self._checked is None or self._checked[0] is not self.start:
            self._checked = (self.start, _check_real(
                self.start, f"default of {type(owner).__name__}.{name}"))
        return self._checked[1]

    def __set_name__(self, owner, name):
        self.name = name

    def __repr__(self):
        return f"{type(self).__name__}({self.name!r}, unit={self.unit!r})"


def declarations_of(cls):
    """The :class:`Declaration` s of a class by name, base classes first.

    Read from the class and its bases once, when the first instance is made, and kept on
    the class (a 10,000-mass chain makes 90,000 components and connectors of six classes).
    """
    found = cls.__dict__.get("_declared_quantities")
    if found is None:
        found = {}
        for klass in reversed(cls.__mro__):
            for name, value in vars(klass).items():
                if isinstance(value, Declaration):
                    found[name] = value
        type.__setattr__(cls, "_declared_quantities", found)
    return found


class Variable(Declaration):
    """A continuous unknown of a component (a function of time)."""


class Discrete(Variable):
    """A piecewise-constant variable (Modelica Boolean/Integer/discrete Real).

    Its equations are evaluated continuously, but it can only change at events, because
    everything it depends on (event conditions, ``pre()`` values) is held between events.
    Its start value is ``pre(v)`` at the initial time.
    """

    kind = "discrete"


class Potential(Variable):
    """A potential (across) variable of a connector: equal for all connected connectors."""

    kind = "potential"


class Flow(Variable):
    """A flow (through) variable of a connector: sums to zero over a connection set."""

    kind = "flow"


class Parameter(Declaration):
    """A quantity constant in time, changeable between runs without rebuilding the model.

    Parameters
    ----------
    default : float
        Value used when the component is created without one.
    unit, description : str
        SI unit (Modelica notation, e.g. ``"N/m"``) and a one-line description.
    min, max : float, optional
        Bounds, checked when the value is set and when a run overrides it.
    """

    kind = "parameter"

    def __init__(self, default=None, *, unit="1", description="", min=None, max=None):
        super().__init__(default, unit=unit, description=description, min=min, max=max)


class Quantity:
    """One variable or parameter of one component instance.

    Attributes
    ----------
    owner : Component or Connector
        The object that declared it; its hierarchical name is ``owner path + "." + name``.
    sym : casadi.SX
        The scalar symbol used in equations.
    kind : str
        ``"variable"``, ``"potential"``, ``"flow"``, ``"parameter"``, ``"signal"`` or ``"der"``.
    value : float or None
        Parameter value, or the start value of a variable.
    fixed : bool
        For variables: the start value is an initial condition.
    nominal : float or None
        Typical magnitude; the integrator scales a state by it.
    state_select : StateSelect
        Priority when states are chosen.
    base : Quantity or None
        For derivatives: the quantity differentiated.
    rate : casadi.SX or None
        For signal inputs: the expression of their time derivative, used by index reduction
        when the signal is an input of the top-level model (see :func:`input_derivative`).
    binding : casadi.SX or None
        For parameters: the expression of other parameters it is bound to (Modelica's
        binding equation, ``Spring spring(c=c)``); its value is computed from theirs.
    """

    __slots__ = ("owner", "name", "decl", "sym", "kind", "value", "fixed", "nominal",
                 "state_select", "base", "_der", "_pre", "rate", "binding", "__weakref__")

    def __init__(self, owner, name, decl, kind=None, base=None):
        self.owner = owner
        self.name = name
        self.decl = decl
        self.kind = kind or decl.kind
        self.base = base
        self._der = None
        self._pre = None
        self.rate = None
        self.binding = None
        self.value = decl.checked_start(owner, name)
        self.fixed = bool(decl.fixed)
        self.nominal = decl.nominal
        self.state_select = decl.state_select
        self.sym = ca.SX.sym(name)
        _register(self)

    @property
    def path(self):
        """Hierarchical name, e.g. ``"mass.flange_a.s"``."""
        if self.kind in ("der", "pre"):
            return f"{self.kind}({self.base.path})"
        if self.kind == "signal":
            return self.owner.path
        return f"{self.owner.path}.{self.name}"

    @property
    def is_parameter(self):
        return self.kind == "parameter"

    def derivative(self):
        """The Quantity of ``der(self)``, created on first use."""
        if self.is_parameter:
            raise ModelError(f"der() of parameter {self.path}: parameters are constant")
        if self._der is None:
            self._der = Quantity(self.owner, f"der({self.name})", _DER_DECL, kind="der",
                                 base=self)
        return self._der

    @property
    def used_derivative(self):
        """The Quantity of ``der(self)`` if an expression has used it (:meth:`derivative`
        created it), else None."""
        return self._der

    def previous(self):
        """The Quantity of ``pre(self)``, created on first use."""
        if self.kind != "discrete":
            raise ModelError(f"pre({self.path}): only Discrete variables have pre() values")
        if self._pre is None:
            self._pre = Quantity(self.owner, f"pre({self.name})", _DER_DECL, kind="pre",
                                 base=self)
        return self._pre

    @property
    def used_previous(self):
        """The Quantity of ``pre(self)`` if an expression has used it (:meth:`previous`
        created it), else None."""
        return self._pre

    @property
    def label(self):
        """Its name in messages: the :attr:`path`, or while its component is being
        constructed (it has no name yet) ``Class.name``, e.g. ``"Mass.m"``."""
        return self.path if self.owner.path else f"{type(self.owner).__name__}.{self.name}"

    def set_value(self, value, fixed=None):
        """Set the parameter value or start value, checking type and bounds."""
        what = self.label
        value = _check_real(value, what)
        if self.is_parameter:
            check_bounds(what, value, self.decl.min, self.decl.max)
        self.value = value
        if fixed is not None:
            self.fixed = bool(fixed)

    def bind(self, expr):
        """Bind this parameter to ``expr``, a scalar casadi expression of other parameters
        (a composite's own, ``tr.Spring(c=self.c)``): the parameter is then calculated
        from them, in every run, instead of being set itself."""
        what = self.label
        if not isinstance(expr, ca.SX) or not expr.is_scalar():
            raise ParameterTypeError(f"{what} must be bound to a scalar expression of "
                                     f"parameters, got {expr!r}")
        if expr.is_constant():
            self.set_value(float(ca.evalf(expr)))
            return
        others = [s for s in ca.symvar(expr)
                  if quantity_of(s) is None or not quantity_of(s).is_parameter]
        if others:
            names = ", ".join(quantity_of(s).path if quantity_of(s) is not None else str(s)
                              for s in others)
            raise ParameterTypeError(f"{what} is bound to {expr}, which depends on {names}: "
                                     "a parameter can depend on parameters only")
        self.binding = expr
        self.value = None

    def set_nominal(self, nominal):
        """Set the nominal (typical magnitude, > 0) of this instance's variable."""
        what = self.label
        nominal = _check_real(nominal, f"nominal of {what}")
        if nominal <= 0:
            raise ParameterError(f"nominal of {what} must be positive, got {nominal:g}")
        self.nominal = nominal

    def set_state_select(self, state_select):
        """Set the state priority (:class:`StateSelect`) of this instance's variable."""
        try:
            self.state_select = StateSelect(state_select)
        except ValueError:
            raise ParameterError(
                f"state_select of {self.label} must be a StateSelect "
                f"(never, avoid, default, prefer, always), got {state_select!r}") from None

    def __repr__(self):
        return f"<{self.kind} {self.path}>"


_DER_DECL = Variable()


def check_bounds(what, value, lo, hi):
    """Raise ParameterError naming ``what`` when value is outside [lo, hi]."""
    if lo is not None and value < lo:
        raise ParameterError(f"{what} = {value:g} is below its minimum {lo:g}")
    if hi is not None and value > hi:
        raise ParameterError(f"{what} = {value:g} is above its maximum {hi:g}")


def quantity_of(sym):
    """The Quantity that owns a scalar symbol, or None (e.g. for ``time``)."""
    ref = _QUANTITY_OF.get(sym.element_hash())
    return None if ref is None else ref()


def named_text(expr, root=""):
    """``expr`` as text, its symbols named by their hierarchical paths (relative to the
    component path ``root``, if given): for messages."""
    syms = ca.symvar(expr)
    names = []
    for s in syms:
        q = quantity_of(s)
        path = "time" if q is None else q.path
        if root and path.startswith(root + "."):
            path = path[len(root) + 1:]
        elif root and path.startswith(f"der({root}."):
            path = "der(" + path[len(root) + 5:]
        names.append(ca.SX.sym(path))
    if not syms:
        return str(expr)
    return str(ca.substitute(ca.vertcat(expr), ca.vertcat(*syms), ca.vertcat(*names)))


def der(expr):
    """Time derivative of a variable or of an expression of variables.

    ``der(self.s)`` is the symbol of ``ds/dt``; ``der(a - b)`` is ``der(a) - der(b)``.
    Parameters have derivative zero; ``time`` has derivative one.
    """
    expr = ca.SX(expr)
    if expr.is_symbolic():
        q = quantity_of(expr)
        if q is None:
            if ca.is_equal(expr, time):
                return ca.SX(1)
            raise ModelError(f"der({expr}): not a variable of any component")
        return ca.SX(0) if q.is_parameter else q.derivative().sym
    syms = ca.symvar(expr)
    if not syms:
        return ca.SX.zeros(expr.shape)
    rates = [der(s) for s in syms]
    return ca.jtimes(expr, ca.vertcat(*syms), ca.vertcat(*rates))


def input_derivative(signal, rate):
    """Declare ``rate`` as the time derivative of the signal ``signal``.

    Index reduction differentiates equations; a top-level input has no derivative of its
    own, so a component that receives a quantity together with its derivatives as separate
    inputs (the MSL adaptors' ``p``, ``pder``, ``pder2``, Modelica's ``derivative``
    annotation) declares how they relate. While ``signal`` is an unknown of the model (it is
    connected inside it) the declaration is not used: its derivative follows from the
    equations that determine it.
    """
    sym = ca.SX(signal)
    q = quantity_of(sym) if sym.is_symbolic() else None
    if q is None or q.kind != "signal":
        raise ModelError(f"input_derivative({signal!r}): takes a signal connector")
    q.rate = ca.SX(rate)


def pre(var):
    """Value of a Discrete variable just before the current event (Modelica ``pre``)."""
    var = ca.SX(var)
    q = quantity_of(var) if var.is_symbolic() else None
    if q is None:
        raise ModelError(f"pre({var}): takes a Discrete variable")
    return q.previous().sym
