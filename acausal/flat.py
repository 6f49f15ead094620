"""The flattened model: plain data consumed by the structural passes."""

from dataclasses import dataclass, field

__all__ = ["FlatModel", "Origin"]


@dataclass(frozen=True)
class Origin:
    """Where an equation comes from, for error messages."""

    where: str      # component path, or "connect(...)"
    text: str = ""  # the equation as written, filled lazily by describe()

    def describe(self, residual=None):
        text = self.text or (f"0 = {residual}" if residual is not None else "")
        return f"{self.where}: {text}" if text else self.where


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
    equations : list of casadi.SX
        Scalar residuals ``0 = g``.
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
    template_copies : set of int
        Equations evaluated from another component's template (the same equations in
        other symbols of the same units): passes that check each equation once per kind,
        like the unit check, skip them.
    """

    name: str
    variables: list
    parameters: list
    inputs: list
    outputs: list
    equations: list
    origins: list
    initial_equations: list = field(default_factory=list)
    initial_origins: list = field(default_factory=list)
    time_events: list = field(default_factory=list)
    conditions: list = field(default_factory=list)
    whens: list = field(default_factory=list)
    template_copies: set = field(default_factory=set)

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
                f"{len(self.equations)} equations, {len(self.parameters)} parameters>")
