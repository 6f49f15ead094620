"""The flattened model: plain data consumed by the structural passes."""

from dataclasses import dataclass, field

import casadi as ca
import numpy as np

__all__ = ["FlatModel", "LazyEquations", "Origin", "TemplateBlock", "LinearRows",
           "SymbolTable", "column_of", "has_calls", "join"]


def column_of(scalars):
    """SX column of a sequence of scalar SX.

    casadi converts a long argument list of horzcat faster than one of vertcat (measured:
    about 25 % at 100,000 symbols), so the row is built and transposed.
    """
    return ca.horzcat(*scalars).T if len(scalars) else ca.SX(0, 1)


def join(columns):
    """The SX columns ``columns`` one after the other (``casadi.vertcat``).

    casadi's vertcat of long columns costs several times more than writing them into the
    nonzeros of one dense column; sparse columns keep their pattern through vertcat.
    """
    columns = [c for c in columns if c.numel()]
    if len(columns) < 2 or not all(c.is_dense() for c in columns):
        return ca.vertcat(*columns) if columns else ca.SX(0, 1)
    out = ca.SX.zeros(sum(c.numel() for c in columns), 1)
    start = 0
    for c in columns:
        out.nz[start:start + c.numel()] = c
        start += c.numel()
    return out


def has_calls(exprs):
    """True when SX expressions call external Functions (e.g. an imported FMU)."""
    expr = join([ca.vec(e) for e in exprs])
    return bool(ca.Function("calls", [], [expr], {"allow_free": True}).get_function())


class SymbolTable:
    """Columns of the symbols of quantities, gathered from one SX column by index.

    Each casadi symbol converted from Python costs about a microsecond; the passes of a
    large model ask for the symbols of the same hundreds of thousands of quantities several
    times. Quantities not in the table yet are converted once and appended.
    """

    def __init__(self, quantities=(), column=None):
        self._quantities = list(quantities)   # keeps them alive: their ids stay unique
        self._index = dict(zip(map(id, self._quantities), range(len(self._quantities)),
                               strict=True))
        self._column = column if column is not None else _symbols(self._quantities)

    def column(self, quantities):
        """SX column of the symbols of ``quantities`` (a sequence of Quantity)."""
        index = self._index
        position = list(map(index.get, map(id, quantities)))   # loops in C
        if not position:
            return ca.SX(0, 1)
        if None in position:
            new, seen = [], set()
            for q, k in zip(quantities, position, strict=True):
                if k is None and id(q) not in seen:
                    seen.add(id(q))
                    new.append(q)
            base = len(self._quantities)
            for k, q in enumerate(new):
                index[id(q)] = base + k
            self._quantities.extend(new)
            self._column = join([self._column, _symbols(new)])
            position = [index[id(q)] for q in quantities]
        return self._column[position]


def _symbols(quantities):
    return column_of([q.sym for q in quantities])


class Origin:
    """Where an equation comes from, for error messages.

    Attributes
    ----------
    where : str
        Component path, or ``"connect(...)"``.
    text : str
        The equation as written ("" when :meth:`describe` prints the residual).
    """

    __slots__ = ("_where", "_text")

    def __init__(self, where, text=""):
        self._where = where
        self._text = text

    @property
    def where(self):
        return self._where

    @property
    def text(self):
        return self._text

    def describe(self, residual=None):
        text = self.text or (f"0 = {residual}" if residual is not None else "")
        return f"{self.where}: {text}" if text else self.where

    def __repr__(self):
        return f"Origin({self.where!r}, {self.text!r})"


@dataclass
class TemplateBlock:
    """Equations of alike components evaluated through one template function.

    Attributes
    ----------
    function : casadi.Function
        ``(symbols, time, initial) -> residuals`` of the written template component.
    symbols : casadi.SX
        One column of function inputs per copy (its quantities, then its derivatives).
    rows : numpy.ndarray
        ``rows[j, k]``: index in the flat model of residual ``k`` of copy ``j``.
    variables : numpy.ndarray
        ``variables[j, i]``: index in ``FlatModel.variables`` of input ``i`` of copy ``j``,
        -1 for parameters and derivatives.
    derivatives : int
        How many of the inputs (the last ones) are derivatives.
    """

    function: ca.Function
    symbols: ca.SX
    rows: np.ndarray
    variables: np.ndarray
    derivatives: int


@dataclass
class LinearRows:
    """Flat equations known to be ``sum coefs * variables = 0`` (connection equations).

    Attributes
    ----------
    rows : numpy.ndarray
        Their indices in the flat model.
    indptr, cols, coefs : numpy.ndarray
        Compressed rows: the terms of row ``k`` are ``cols[indptr[k]:indptr[k + 1]]``
        (indices into ``FlatModel.variables``) with the coefficients ``coefs[...]``.
    """

    rows: np.ndarray
    indptr: np.ndarray
    cols: np.ndarray
    coefs: np.ndarray


class LazyEquations:
    """Mixin of the passes' results: ``equations``, the column ``residuals`` as a list of
    scalar SX, built on first use (the passes themselves work on the column)."""

    @property
    def equations(self):
        if self._equations is None:
            self._equations = ca.vertsplit(self.residuals) if self.residuals.numel() else []
        return self._equations


@dataclass
class FlatModel(LazyEquations):
    """A model with its hierarchy dissolved.

    Attributes
    ----------
    name : str
        Model name (FMU model identifier).
    variables : list of Quantity
        Unknowns (component variables, connector potentials and flows, signals).
    parameters : list of Quantity
        Parameters with their current values.
    inputs, outputs : list of Quantity
        Top-level ``RealInput`` / ``RealOutput`` signals.
    residuals : casadi.SX
        Column of the scalar residuals ``0 = g`` (:attr:`equations` as a list).
    origins : list of Origin
        One per equation.
    initial_equations, initial_origins : list
        Residuals that hold at the start time only, and their origins.
    time_events : list of float
        Times at which some equation changes discontinuously.
    timed_events : list of casadi.SX
        Such times given as expressions of parameters (a Step's ``start_time``).
    conditions : list of Condition
        Event-generating relations (held between events, monitored for zero crossings).
    whens : list of (str, casadi.SX, list of (casadi.SX, casadi.SX))
        ``(component, condition, [(variable, value), ...])``: reinit actions.
    asserts : list of (str, casadi.SX, str)
        ``(component, condition, message)``: conditions that must hold throughout.
    variable_paths, parameter_paths : list of str
        Hierarchical names of the variables and parameters (computed once while
        flattening; ``Quantity.path`` walks the tree at every call).
    bound_parameters, bound_paths : list
        Parameters bound to expressions of the others (``Quantity.binding``) and their
        names; they are not among ``parameters``: the equations use their bindings.
    symbols, parameter_symbols : casadi.SX
        Columns of the symbols of the variables and of the parameters.
    symbol_table : SymbolTable
        The symbols of the variables, their derivatives, the parameters and the inputs.
    templates : list of TemplateBlock
        Equations evaluated from another component's template (the same equations in
        other symbols of the same units). Passes that check each equation once per kind,
        like the unit check, skip them; alias elimination reads their structure from the
        template.
    connections : LinearRows or None
        The connection equations between variables, with their coefficients.
    calls : bool
        True when some expression calls an external Function (an imported FMU).
    """

    name: str
    variables: list
    parameters: list
    inputs: list
    outputs: list
    residuals: ca.SX
    origins: list
    initial_equations: list = field(default_factory=list)
    initial_origins: list = field(default_factory=list)
    time_events: list = field(default_factory=list)
    timed_events: list = field(default_factory=list)
    conditions: list = field(default_factory=list)
    whens: list = field(default_factory=list)
    asserts: list = field(default_factory=list)
    variable_paths: list = field(default_factory=list)
    parameter_paths: list = field(default_factory=list)
    bound_parameters: list = field(default_factory=list)
    bound_paths: list = field(default_factory=list)
    symbols: ca.SX = field(default_factory=lambda: ca.SX(0, 1))
    parameter_symbols: ca.SX = field(default_factory=lambda: ca.SX(0, 1))
    templates: list = field(default_factory=list)
    connections: LinearRows = None
    symbol_table: SymbolTable = field(default_factory=SymbolTable)
    calls: bool = False
    _equations: list = field(default=None, repr=False)

    def template_copies(self):
        """Boolean mask over the equations: True for those evaluated from a template."""
        mask = np.zeros(self.residuals.numel(), dtype=bool)
        for block in self.templates:
            mask[block.rows.ravel()] = True
        return mask

    def discretes(self):
        """Discrete (piecewise-constant) variables."""
        return [v for v in self.variables if v.kind == "discrete"]

    def pres(self):
        """Quantities ``pre(v)`` that appear."""
        return [v.used_previous for v in self.variables if v.used_previous is not None]

    def derivatives(self):
        """Quantities ``der(v)`` that appear, for every variable ``v`` (first order)."""
        return [v.used_derivative for v in self.variables if v.used_derivative is not None]

    def __repr__(self):
        return (f"<FlatModel {self.name}: {len(self.variables)} variables, "
                f"{self.residuals.numel()} equations, {len(self.parameters)} parameters>")
