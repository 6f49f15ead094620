"""The flattened model: plain data consumed by the structural passes."""

from dataclasses import dataclass, field

import casadi as ca
import numpy as np

__all__ = ["FlatModel", "Origin", "TemplateBlock", "LinearRows"]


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


@dataclass
class FlatModel:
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
    conditions : list of Condition
        Event-generating relations (held between events, monitored for zero crossings).
    whens : list of (str, casadi.SX, list of (casadi.SX, casadi.SX))
        ``(component, condition, [(variable, value), ...])``: reinit actions.
    variable_paths, parameter_paths : list of str
        Hierarchical names of the variables and parameters (computed once while
        flattening; ``Quantity.path`` walks the tree at every call).
    symbols, parameter_symbols : casadi.SX
        Columns of the symbols of the variables and of the parameters.
    templates : list of TemplateBlock
        Equations evaluated from another component's template (the same equations in
        other symbols of the same units). Passes that check each equation once per kind,
        like the unit check, skip them; alias elimination reads their structure from the
        template.
    connections : LinearRows or None
        The connection equations between variables, with their coefficients.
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
    conditions: list = field(default_factory=list)
    whens: list = field(default_factory=list)
    variable_paths: list = field(default_factory=list)
    parameter_paths: list = field(default_factory=list)
    symbols: ca.SX = field(default_factory=lambda: ca.SX(0, 1))
    parameter_symbols: ca.SX = field(default_factory=lambda: ca.SX(0, 1))
    templates: list = field(default_factory=list)
    connections: LinearRows = None
    _equations: list = field(default=None, repr=False)

    @property
    def equations(self):
        """The residuals as a list of scalar SX (built on first use)."""
        if self._equations is None:
            self._equations = ca.vertsplit(self.residuals) if self.residuals.numel() else []
        return self._equations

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
        return [v._pre for v in self.variables if v._pre is not None]

    def derivatives(self):
        """Quantities ``der(v)`` that appear, for every variable ``v`` (first order)."""
        return [v._der for v in self.variables if v._der is not None]

    def __repr__(self):
        return (f"<FlatModel {self.name}: {len(self.variables)} variables, "
                f"{self.residuals.numel()} equations, {len(self.parameters)} parameters>")
