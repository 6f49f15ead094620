"""ReducedModel: the compiled form of a model, and ``build()`` which produces it.

A ReducedModel is plain data around casadi expressions with fixed signatures:

====================  ==========================  =========================================
expression            over                        value
====================  ==========================  =========================================
``ode``               t, x, z, u, p, d            xdot (nx)
``alg``               t, x, z, u, p, d            residual of the implicit part (nz)
``vars``              t, x, z, u, p, d            every reported variable (len(names))
``out``               t, x, z, u, p, d            top-level outputs y (len(output_names))
``init``              t, x, z, u, p, d, s         initial-condition residual (nx)
``relations``         t, x, z, u, p, d            current truth (0/1) of each event relation
``crossings``         t, x, z, u, p, d            zero-crossing function of each relation
``when_conditions``   t, x, z, u, p, d            condition of each when-clause
====================  ==========================  =========================================

``x`` are the states, ``z`` the unknowns of nonlinear algebraic blocks (empty for an explicit
ODE), ``u`` the top-level inputs, ``p`` the parameters, ``d`` the values held between events
(event conditions, ``pre()`` of discrete variables, ``initial()``; empty for a continuous
model) and ``s`` the start values of the variables whose start is fixed (initial
conditions). The initial state solves ``init = 0`` together with ``alg = 0``.
"""

import gc
import time as time_module
from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import cached_property
from typing import NamedTuple

import casadi as ca
import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import maximum_bipartite_matching

from .component import Component, structure_revision
from .errors import InitializationError, ModelError, ParameterError, StructureError
from .experiment import experiment_of
from .flattening import flatten
from .listing import equation_listing, listing, quantity_listing
from .services import MAX_CACHED_INITIAL_STATES, ModelServices, newton
from .structure.aliases import eliminate_aliases
from .structure.blt import sort_and_solve
from .structure.index import priority_matching, reduce_index
from .structure.paths import MIN_TERMS, PathJacobian, shorten_differences
from .units import check_units
from .variable import check_bounds, initial, named_text, quantity_of, time

__all__ = ["ReducedModel", "VariableInfo", "VariableTable", "build", "reduced_model"]


class VariableInfo(NamedTuple):
    """Metadata of a reported variable or parameter (immutable; a named tuple, as a large
    model has one per variable)."""

    name: str
    unit: str
    description: str
    kind: str              # "state", "algebraic", "derivative", "input", "output", "parameter"
    start: float = None
    fixed: bool = False
    min: float = None
    max: float = None
    nominal: float = None


_KINDS = ("state", "algebraic", "output")


class VariableTable(Mapping):
    """Name -> :class:`VariableInfo` of every reported variable and parameter (a reduced
    model's ``info``): the flat variables' metadata kept as columns and made into a
    VariableInfo when read (a named tuple per variable costs 130 bytes: 330 MB for a
    100,000-mass chain), the others (derivatives, inputs, parameters) as VariableInfo.
    """

    def __init__(self, names, fields, field_of, kind, start, fixed, nominal):
        self._row = dict(zip(names, range(len(names)), strict=True))
        self._names = names
        # Per declaration (unit, description, min, max); per variable its index there.
        self._fields, self._field_of = fields, field_of
        self._kind, self._start, self._fixed, self._nominal = kind, start, fixed, nominal
        self._others = {}

    def __getitem__(self, name):
        k = self._row.get(name)
        if k is None:
            return self._others[name]
        unit, description, lo, hi = self._fields[self._field_of[k]]
        start, nominal = float(self._start[k]), float(self._nominal[k])
        return VariableInfo(name, unit, description, _KINDS[self._kind[k]],
                            None if np.isnan(start) else start, bool(self._fixed[k]), lo,
                            hi, None if np.isnan(nominal) else nominal)

    def __setitem__(self, name, info):
        # Used while it is built (derivatives, inputs, parameters); a flat variable's
        # entry given again is replaced, as in a dict.
        self._row.pop(name, None)
        self._others[name] = info

    def __iter__(self):
        row = self._row
        yield from (name for name in self._names if name in row)
        yield from self._others

    def __len__(self):
        return len(self._row) + len(self._others)

    def __contains__(self, name):
        return name in self._row or name in self._others


@dataclass
class ReducedModel:
    """A model reduced to an index-1 ODE/DAE with casadi expressions.

    Attributes
    ----------
    name : str
    t : casadi.SX
        Time symbol.
    x, z, u, p, s : casadi.SX
        Column vectors of symbols: states, implicit algebraics, inputs, parameters, start
        values of fixed variables.
    state_names, algebraic_names, input_names, parameter_names, start_names : list of str
    parameter_values, start_values : numpy.ndarray
        Defaults for p and s.
    x_guess, z_guess : numpy.ndarray
        Start guesses for the states and implicit algebraics.
    ode, alg, vars, out, init : casadi.SX
        Expressions as documented in the module docstring.
    names : list of str
        Every reported variable, in the order of ``vars``.
    output_names : list of str
    info : VariableTable
        Metadata of every reported variable and parameter (a read-only mapping of
        name -> VariableInfo).
    redundant_starts : list of int
        Indices into ``start_names`` of initial conditions implied by the others (checked
        after initialization rather than solved for).
    redundant_initial : list of str
        Initial equations implied by the others (or in conflict with them), where and as
        written; checked after initialization, ``redundant_initial_residuals`` their
        residuals.
    time_events : list of float
        Instants at which some equation changes discontinuously, at the model's parameter
        values (:meth:`event_times` gives them for other values).
    fixed_time_events : list of float
        Those that do not depend on parameters.
    timed_events : casadi.SX
        Those that do, as expressions of ``p`` (a Step's ``start_time``).
    statistics : dict
        Counts from the structural passes (for ``acausal info`` and benchmarks).
    event_handlers : list
        Of components whose events are driven from outside the equations (an imported
        FMU's event indicators and time events); see :mod:`acausal.simulation`.
    external_calls : bool
        Whether the expressions call external functions (an imported FMU's binary, loaded
        in this process).
    algebraic_loops : list of str
        Each nonlinear algebraic loop left to the solver: its equations and unknowns (for
        messages when it fails).
    bindings : dict of str -> str
        Parameters bound to expressions of others (``tr.Spring(c=self.c)``), with the
        expression in hierarchical names. They are reported variables (kind "calculated
        parameter"), not parameters: runs set the parameters they depend on.
    bound_expressions : casadi.SX
        Their bindings as a column of expressions of ``p``, in the order of ``bindings``.
    """

    name: str
    t: ca.SX
    x: ca.SX
    z: ca.SX
    u: ca.SX
    p: ca.SX
    s: ca.SX
    state_names: list
    algebraic_names: list
    input_names: list
    parameter_names: list
    start_names: list
    parameter_values: np.ndarray
    start_values: np.ndarray
    x_guess: np.ndarray
    z_guess: np.ndarray
    ode: ca.SX
    alg: ca.SX
    vars: ca.SX
    out: ca.SX
    init: ca.SX
    names: list
    output_names: list
    info: dict
    redundant_starts: list = field(default_factory=list)
    start_residuals: ca.SX = None
    redundant_initial: list = field(default_factory=list)
    redundant_initial_residuals: ca.SX = field(default_factory=lambda: ca.SX(0, 1))
    time_events: list = field(default_factory=list)
    fixed_time_events: list = field(default_factory=list)
    timed_events: ca.SX = field(default_factory=lambda: ca.SX(0, 1))
    statistics: dict = field(default_factory=dict)
    # Components whose events are driven from outside the equations (imported FMUs), see
    # acausal.simulation.
    event_handlers: list = field(default_factory=list)
    external_calls: bool = False
    algebraic_loops: list = field(default_factory=list)
    bindings: dict = field(default_factory=dict)
    bound_expressions: ca.SX = field(default_factory=lambda: ca.SX(0, 1))
    # Hybrid part (empty for continuous models): d = [event conditions; pre values;
    # initial()] is held constant by the integrator and updated at events.
    d: ca.SX = field(default_factory=lambda: ca.SX(0, 1))
    d_start: np.ndarray = field(default_factory=lambda: np.zeros(0))
    condition_names: list = field(default_factory=list)
    discrete_names: list = field(default_factory=list)
    pre_sources: list = field(default_factory=list)
    relations: ca.SX = field(default_factory=lambda: ca.SX(0, 1))
    crossings: ca.SX = field(default_factory=lambda: ca.SX(0, 1))
    when_conditions: ca.SX = field(default_factory=lambda: ca.SX(0, 1))
    reinits: list = field(default_factory=list)
    # Conditions that must hold throughout (Component.assert_), over (t, x, z, u, p, d),
    # and "component: message" for each.
    assertions: ca.SX = field(default_factory=lambda: ca.SX(0, 1))
    assertion_messages: list = field(default_factory=list)
    # Solved blocks whose Jacobian depends on d (e.g. friction modes): (Jacobian over
    # (t, x, z, u, p, d), equation origins, unknown names), checked for regularity at events.
    switched_blocks: list = field(default_factory=list)
    # Sparse initial system: residual init_system(t, x, w, u, p, d, s) = 0 in (x, w), w all
    # non-state unknowns (z is part of w at the indices z_in_w).
    w: ca.SX = field(default_factory=lambda: ca.SX(0, 1))
    init_system: ca.SX = field(default_factory=lambda: ca.SX(0, 1))
    w_guess: np.ndarray = field(default_factory=lambda: np.zeros(0))
    z_in_w: list = field(default_factory=list)
    # The dynamics' Jacobian through the differences the paths pass rewrote (their
    # substituted sums make casadi's own Jacobian costly), or None.
    path_jacobian: PathJacobian = None
    # The model's Experiment (acausal.experiment), if it has one: the settings of runs and
    # of the FMU's DefaultExperiment where a call gives none.
    experiment: object = None

    @property
    def nx(self):
        return self.x.numel()

    @property
    def nz(self):
        return self.z.numel()

    @property
    def is_ode(self):
        """True when there are no implicit algebraic unknowns (explicit ODE)."""
        return self.nz == 0

    @property
    def is_hybrid(self):
        """True when the model has events (conditions or discrete variables)."""
        return self.d.numel() > 0

    @cached_property
    def services(self):
        """The model's numerical services (:class:`~acausal.services.ModelServices`):
        Jacobian, state order, initial system and the caches of its consumers, built on
        first use."""
        return ModelServices(self)

    def arguments(self):
        """The symbols every expression is over: ``[t, x, z, u, p, d]``."""
        return [self.t, self.x, self.z, self.u, self.p, self.d]

    def function(self, which):
        """casadi.Function of one expression over (t, x, z, u, p, d) (``init``: and s).

        ``which`` is ``ode``, ``alg``, ``vars``, ``out``, ``init``, ``relations``,
        ``crossings`` or ``when_conditions``.
        """
        args, names = self.arguments(), ["t", "x", "z", "u", "p", "d"]
        if which == "init":
            args, names = args + [self.s], names + ["s"]
        return ca.Function(which, args, [getattr(self, which)], names, [which])

    def parameter_vector(self, overrides=None):
        """Parameter and start-value vectors with ``overrides`` (name -> value) applied."""
        p = np.array(self.parameter_values, dtype=float)
        s = np.array(self.start_values, dtype=float)
        if not overrides:
            return p, s
        pidx = {n: k for k, n in enumerate(self.parameter_names)}
        sidx = {n: k for k, n in enumerate(self.start_names)}
        for name, value in overrides.items():
            try:
                value = float(value)
            except (TypeError, ValueError):
                raise ParameterError(f"value for {name!r} must be a real number, "
                                     f"got {value!r}") from None
            if name in pidx:
                info = self.info[name]
                check_bounds(name, value, info.min, info.max)
                p[pidx[name]] = value
            elif name in sidx:
                s[sidx[name]] = value
            elif name in self.bindings:
                raise self.bound_error(name)
            else:
                raise ParameterError(
                    f"{name!r} is neither a parameter nor a fixed start value of model "
                    f"{self.name}; parameters: {', '.join(self.parameter_names[:20]) or 'none'}")
        if self.bindings:
            self.check_bindings(p)
        return p, s

    def bound_error(self, name):
        """The ParameterError for setting (or estimating) the bound parameter ``name``."""
        return ParameterError(
            f"{name} is bound to {self.bindings[name]} in its component: it is calculated "
            "from that; set the parameters it depends on instead")

    def check_bindings(self, p):
        """Raise ParameterError when a bound parameter's value at the parameters ``p`` is
        outside its bounds (``min``, ``max``)."""
        fun = self.services.binding_function
        for name, value in zip(self.bindings, fun(p).full().ravel(), strict=True):
            info = self.info[name]
            check_bounds(f"{name} (= {self.bindings[name]})", float(value), info.min,
                         info.max)

    def initial_state(self, p, s, u=None, t0=0.0, d=None, tol=1e-10):
        """Solve the initial system for (x0, z0) with the discrete values d held."""
        u = np.zeros(self.u.numel()) if u is None else np.asarray(u, dtype=float)
        d = self.d_start if d is None else np.asarray(d, dtype=float)
        nx = self.nx
        if nx + self.w.numel() == 0:
            # Nothing to solve, but fixed starts must still hold (e.g. on a mass that a rod
            # ties to a fixed point): they are all redundant conditions here.
            self._check_redundant(np.zeros(0), np.zeros(0), u, p, s, t0, d)
            return np.zeros(0), np.zeros(0)
        pv = np.concatenate([[t0], u, p, s, d])
        # The solution is a function of (t0, u, p, s, d): a repeated run (the same
        # parameters again, the event iteration's first pass) reuses it.
        key = (pv.tobytes(), tol)
        known = self.services.lookup("initial states", key)
        if known is not None:
            return known[0].copy(), known[1].copy()
        guess = np.concatenate([self.x_guess, self.w_guess])
        sol, r = newton(*self.services.initial_system, guess, pv, tol)
        if not np.all(np.isfinite(r)):
            # A guess of 0 can sit on a singularity (u1/u2, 1/eta): unknowns without a
            # start value start at 1 instead.
            sol, r = newton(*self.services.initial_system, np.where(guess == 0, 1.0, guess),
                            pv, tol)
        x0 = sol[:nx]
        z0 = sol[nx:][self.z_in_w] if self.z_in_w else np.zeros(0)
        if not np.all(np.isfinite(sol)) or not np.all(np.isfinite(r)) or np.max(
                np.abs(r), initial=0.0) > 1e-6 * (
                1 + np.max(np.abs(sol[np.isfinite(sol)]), initial=0.0)):
            if np.all(np.isfinite(x0)):
                self._check_finite_rates(x0, z0, u, p, t0, d)
            bad = int(np.nanargmax(np.abs(r))) if np.any(np.isfinite(r)) else 0
            what = "an initial condition" if bad >= self.w.numel() else "a model equation"
            raise InitializationError(
                f"the initial system of {self.name} could not be solved (largest residual "
                f"{np.nanmax(np.abs(r)):.3g} in {what}); check that the fixed start values "
                "are consistent and the parameters physical")
        rows, starts = self.exact_starts()
        x0[rows] = s[starts]
        self._check_redundant(x0, z0, u, p, s, t0, d)
        self._check_finite_rates(x0, z0, u, p, t0, d)
        self.services.store("initial states", key, (x0.copy(), z0.copy()),
                            MAX_CACHED_INITIAL_STATES)
        return x0, z0

    def exact_starts(self):
        """The states whose fixed start value is a selected initial condition on the state
        itself: ``(state rows, start indices)``. Newton's solution meets those
        conditions only to rounding (0.0 came out as 3e-16, enough to start a gear
        sliding); the initial state takes them exactly. Found by name (a casadi look at
        the reported expressions costs seconds on a 10,000-mass chain)."""
        return self.services.exact_starts

    def _check_finite_rates(self, x0, z0, u, p, t0, d):
        """Name the state derivatives that are not finite at the start (e.g. a zero mass),
        before the integrator fails on them with a message of its own."""
        if not self.nx:
            return
        # Built once: building it costs as much as a small model's run.
        rates = self.services.rates_function
        bad = np.nonzero(~np.isfinite(rates(t0, x0, z0, u, p, d)))[0].tolist()
        if not bad:
            return
        rates = ca.vertcat(*[self.ode[k] for k in bad])
        # Culprits: parameters at 0 whose change to 1 alone makes those rates finite.
        g = ca.Function("rates0_bad", self.arguments(), [rates])
        zero = []
        for k, name in enumerate(self.parameter_names):
            if p[k] == 0 and ca.depends_on(rates, self.p[k]):
                trial = np.array(p, dtype=float)
                trial[k] = 1.0
                if np.all(np.isfinite(np.array(g(t0, x0, z0, u, trial, d)))):
                    zero.append(name)
        hint = f" because {listing(zero, 8)} = 0" if zero else ""
        raise InitializationError(
            f"{self.name}: {listing([f'der({self.state_names[k]})' for k in bad], 8)} "
            f"not finite at t={t0:g}{hint}")

    def _selected(self):
        red = set(self.redundant_starts)
        return [k for k in range(len(self.start_names)) if k not in red]

    def _check_redundant(self, x0, z0, u, p, s, t0, d):
        """Raise InitializationError when a left-over condition (an initial equation, a
        fixed start value) does not hold at the solved initial state."""
        if not (self.redundant_initial or self.redundant_starts):
            return
        f = self.services.redundant_function
        r_initial, r_starts = (np.array(a).ravel() for a in f(t0, x0, z0, u, p, d, s))
        size = 1 + np.max(np.abs(x0), initial=0.0)   # as the FMU's check
        for text, res in zip(self.redundant_initial, r_initial, strict=True):
            if not abs(res) <= 1e-8 * size:
                raise InitializationError(
                    f"conflicting initial conditions: {text} does not hold (residual "
                    f"{res:.3g}) once the other conditions determine the initial state "
                    f"of {self.name}; drop it or the condition it contradicts")
        for k, res in zip(self.redundant_starts, r_starts, strict=True):
            if abs(res) > 1e-8 * (1 + abs(s[k])):
                others = [self.start_names[j] for j in self._selected()]
                raise InitializationError(
                    f"conflicting initial conditions: {self.start_names[k]} = {s[k]:g} "
                    f"contradicts the other conditions (it would be {s[k] + res:g} given "
                    f"{listing(others, 8) or 'the model equations alone'})")

    def event_times(self, p):
        """The time events (sorted, distinct floats) for the parameter vector ``p``."""
        if not self.timed_events.numel():
            return self.fixed_time_events
        f = self.services.event_time_function
        return sorted(set(self.fixed_time_events)
                      | {float(t) for t in np.array(f(p)).ravel()})

    def __getstate__(self):
        # The services (functions, integrators, initial states) are rebuilt on demand: a
        # sweep's workers get the model without them (a compiled function does not pickle).
        return {k: v for k, v in self.__dict__.items() if k != "services"}

    def __repr__(self):
        return (f"<ReducedModel {self.name}: {self.nx} states, {self.nz} implicit "
                f"algebraics, {len(self.names)} variables, {len(self.parameter_names)} "
                "parameters>")


def _event_handlers(model):
    """The event handlers of a model's components (their ``event_handlers()``), parents
    before children, children in the order they were added."""
    handlers = []
    for c in model.walk():
        method = getattr(c, "event_handlers", None)
        if method is not None:
            handlers.extend(method())
    return handlers


def _event_times(flat):
    """Every time event of a flat model at its parameter values: sorted, distinct."""
    times = set(flat.time_events)
    if flat.timed_events:
        f = ca.Function("time_events", [flat.parameter_symbols], [_column(flat.timed_events)])
        values = [q.value for q in flat.parameters]
        times |= {float(t) for t in np.array(f(values)).ravel()}
    return sorted(times)


def _column(items):
    return ca.vertcat(*items) if items else ca.SX(0, 1)


def _rows(column, indices):
    """Entries of an SX column (a 1x1 column indexed by an empty list would be 1x0)."""
    return column[indices] if len(indices) else ca.SX(0, 1)


def build(model):
    """Flatten and reduce a model into a :class:`ReducedModel`."""
    # A large model allocates hundreds of thousands of casadi proxies, none of them in
    # reference cycles; the cyclic collector would rescan all of them at each of its full
    # collections (measured: ~10 % of a 10,000-mass build).
    enabled = gc.isenabled()
    gc.disable()
    try:
        return _build(model)
    finally:
        if enabled:
            gc.enable()


def reduced_model(model):
    """The ReducedModel of a model, built once and cached while the model is unchanged."""
    if isinstance(model, ReducedModel):
        return model
    if not isinstance(model, Component):
        raise ModelError(f"expected a Model or ReducedModel, got {model!r}")
    revision = structure_revision()
    cached = getattr(model, "_reduced_cache", None)
    if cached is not None and cached[0] == revision:
        cached[2].experiment = experiment_of(model)
        return cached[2]
    # Some model of the process changed: walk this one's tree to see whether it did.
    key = _fingerprint(model)
    if cached is not None and cached[1] == key:
        reduced = cached[2]
    else:
        reduced = build(model)
    object.__setattr__(model, "_reduced_cache", (revision, key, reduced))
    # The experiment is not structure: it may be attached after the model was built.
    reduced.experiment = experiment_of(model)
    return reduced


def _fingerprint(model):
    comps = conns = 0
    for c in model.walk():
        comps += 1
        conns += len(c.connections())
    return comps, conns


def _build(model):
    builder = _Builder(model)
    builder.structure()
    builder.expressions()
    builder.initialization()
    builder.metadata()
    rm = builder.reduced_model()
    rm.experiment = experiment_of(model)
    return rm


class _Builder:
    """``build()`` stage by stage: the structural passes, the model's expressions in the
    states (substituted), its initial system and its metadata, the ReducedModel. Every
    stage keeps what the later ones need as attributes; each phase is timed."""

    def __init__(self, model):
        self.model = model
        self.clock = _PhaseClock()

    def structure(self):
        """Flatten, check units, eliminate aliases, reduce the index, sort and solve (BLT)."""
        clock = self.clock
        self.flat = flat = flatten(self.model)
        clock("flatten")
        check_units(flat)
        clock("units")
        self.al = al = eliminate_aliases(flat)
        clock("aliases")
        self.discretes = discretes = flat.discretes()
        pres = [q.previous() for q in discretes]
        cond_syms = [c.sym for c in flat.conditions]
        self.d_syms = d_syms = (cond_syms + [q.sym for q in pres]
                                + ([initial] if discretes or cond_syms else []))
        self.d_start = d_start = ([0.0] * len(cond_syms) + [_guess(q) for q in discretes]
                                  + ([1.0] if discretes or cond_syms else []))
        known_syms = ([q.sym for q in flat.parameters] + [q.sym for q in flat.inputs] + [time]
                      + d_syms)
        known_vals = ([q.value for q in flat.parameters] + [0.0] * len(flat.inputs) + [0.0]
                      + d_start)
        table = flat.symbol_table
        self.idx = idx = reduce_index(al.residuals, al.origins, al.variables,
                                      (known_syms, known_vals),
                                      rated=[q for q in flat.inputs if q.rate is not None],
                                      symbols=table, aliases=al)
        clock("index reduction")
        self.w = w = table.column(idx.unknowns)
        self.blt = sort_and_solve(idx.residuals, idx.origins, idx.unknowns, _column(d_syms),
                                  symbols=w, incidence=idx.incidence)
        clock("blt")

    def expressions(self):
        """Every expression of the model in the states (the assignments of the BLT
        substituted): rates, reported variables, start and initial residuals, algebraic
        residuals, events, reinits, mode-dependent blocks, assertions."""
        flat, al, idx, blt = self.flat, self.al, self.idx, self.blt
        table = flat.symbol_table
        self.x = table.column(idx.states)
        self.z = table.column(blt.implicit)
        self.u = _column([q.sym for q in flat.inputs])
        self.p = flat.parameter_symbols

        # Reported variables: every flat variable (aliases by their values), and the
        # derivative of every state.
        reported = al.reported()
        self.path_of = path_of = dict(zip(map(id, flat.variables), flat.variable_paths,
                                          strict=True))
        self.state_paths = [path_of.get(id(q)) or q.path for q in idx.states]
        # Fixed starts become initial conditions s_k; initial equations are added as written.
        fixed_rows = [k for k, q in enumerate(flat.variables) if q.fixed and q.kind != "discrete"]
        self.fixed = [flat.variables[k] for k in fixed_rows]
        self.fixed_paths = fixed_paths = [flat.variable_paths[k] for k in fixed_rows]
        s_syms = [ca.SX.sym(f"start({path})") for path in fixed_paths]
        self.s_vec = s_vec = _column(s_syms)
        self.start_res = start_res = _rows(reported, fixed_rows) - s_vec
        self.init_eqs = init_eqs = _column(al.initial_equations)

        # Event relations and when-clauses, written in flat variables: substitute aliases too.
        relations = al.substitute([c.relation for c in flat.conditions])
        crossings = al.substitute([c.crossing for c in flat.conditions])
        when_conds = al.substitute([cond for _, cond, _ in flat.whens])
        assertions = al.substitute([cond for _, cond, _ in flat.asserts])
        reinit_vars = [v for _, _, assigns in flat.whens for v, _ in assigns]
        reinit_vals = al.substitute([e for _, _, assigns in flat.whens for _, e in assigns])
        reinit_exprs = al.substitute(reinit_vars)

        pieces = [table.column(idx.state_derivatives), reported, start_res, init_eqs,
                  _column(blt.residuals), _column(relations), _column(crossings),
                  _column(when_conds), _column(reinit_vals), _column(reinit_exprs),
                  _column([ca.vec(jac) for jac, _, _ in blt.switched]), _column(assertions)]
        pieces = self._substituted(pieces)
        (self.ode, self.var_exprs, self.start_exprs, self.init_exprs, self.alg,
         self.relations, self.crossings, self.when_conds, self.reinit_vals, self.reinit_exprs,
         switched_jacs, self.assertions) = pieces
        self.clock("substitution")
        switched, k = [], 0
        for jac, rows, cols in blt.switched:
            n = jac.size1()
            switched.append((ca.reshape(switched_jacs[k:k + n * n], n, n),
                             [idx.origins[r] for r in rows], [idx.unknowns[c].path for c in cols]))
            k += n * n
        self.switched = switched

    def _substituted(self, pieces):
        """``pieces`` with the BLT's assignments substituted (the chains' differences
        shortened first); the :class:`PathJacobian` of the dynamics where they are long."""
        blt, flat = self.blt, self.flat
        self.shortened, self.path_jacobian = 0, None
        if blt.assignments:
            (v, vdef), = blt.assignments
            vdef, differences = shorten_differences(v, vdef)
            self.shortened = differences.shortened
            self.clock("paths")
            dynamics = [pieces[0], pieces[4]]
            long_differences = differences.longest >= MIN_TERMS
            if long_differences:
                pieces += [differences.terms, _rows(v, differences.rows)]
            pieces = _substitute_assignments(v, vdef, pieces, flat.calls)
            if long_differences:
                values = pieces.pop()
                self.path_jacobian = _path_jacobian(v, vdef, differences, dynamics,
                                                    pieces.pop(), values,
                                                    ca.vertcat(self.x, self.z), flat.calls)
        return pieces

    def initialization(self):
        """The reported names and expressions, the initial system (sparse: model equations
        and the selected conditions over (x, w)) and the conditions left over."""
        flat, idx, al, x, w = self.flat, self.idx, self.al, self.x, self.w
        # Bound parameters are reported as their bindings, expressions of p.
        self.names = (flat.variable_paths + [f"der({path})" for path in self.state_paths]
                      + flat.bound_paths)
        self.names_index = {n: i for i, n in enumerate(self.names)}
        self.bound_expressions = _column([q.binding for q in flat.bound_parameters])
        self.var_exprs = ca.vertcat(self.var_exprs, self.ode, self.bound_expressions)
        conditions = ca.vertcat(self.start_exprs, self.init_exprs)
        # The initial system stays sparse: model equations + conditions over (x, w), where w
        # are all non-state unknowns. (Conditions written in x alone can be dense: with
        # relative states, each absolute position depends on every s_rel before it.)
        sparse_conditions = ca.vertcat(self.start_res, self.init_eqs)
        selected, redundant = _select_conditions(idx.residuals, sparse_conditions, x, w,
                                                 idx, al, flat)
        self.init_system = ca.vertcat(idx.residuals, _rows(sparse_conditions, selected))
        self.info = _variable_info(flat, idx, self.state_paths)
        self.bindings = _bindings(flat, self.info)
        self.init = _rows(conditions, selected)
        # Conditions left over are checked after the initial solve: start values by name,
        # initial equations by where they are written.
        self.red_starts = [k for k in redundant if k < len(self.fixed)]
        self.red_initial = [k - len(self.fixed) for k in redundant if k >= len(self.fixed)]

    def metadata(self):
        """The statistics of the build, the reinits' targets and the other indices."""
        flat, idx, al, blt = self.flat, self.idx, self.al, self.blt
        self.stats = {
            "variables": len(flat.variables), "equations": flat.residuals.numel(),
            "aliases": al.members.size, "after_aliases": al.residuals.numel(),
            "differentiated": idx.differentiated, "dummies": [q.path for q in idx.dummies],
            "states": len(idx.states), "implicit": len(blt.implicit),
            "blocks": blt.blocks, "shortened": self.shortened,
        }
        x_syms = [q.sym for q in idx.states]
        reinit_exprs = ca.vertsplit(self.reinit_exprs)
        reinit_vals = ca.vertsplit(self.reinit_vals)
        reinits, k = [], 0
        for where, _, assigns in flat.whens:
            group = []
            for var, _ in assigns:
                group.append(_reinit_target(where, var, reinit_exprs[k], reinit_vals[k],
                                            self.x, x_syms))
                k += 1
            reinits.append(group)
        self.reinits = reinits
        self.unknown_index = {id(q): i for i, q in enumerate(idx.unknowns)}
        self.discretes_paths = [self.path_of[id(q)] for q in self.discretes]
        self.clock("initialization and metadata")
        self.stats["seconds"] = self.clock.phases

    def reduced_model(self):
        flat, idx, blt, names_index = self.flat, self.idx, self.blt, self.names_index
        var_exprs, discretes_paths = self.var_exprs, self.discretes_paths
        return ReducedModel(
            name=flat.name, t=time, x=self.x, z=self.z, u=self.u, p=self.p, s=self.s_vec,
            state_names=self.state_paths,
            algebraic_names=[self.path_of.get(id(q)) or q.path for q in blt.implicit],
            input_names=[q.path for q in flat.inputs],
            parameter_names=list(flat.parameter_paths),
            start_names=self.fixed_paths,
            parameter_values=np.array([q.value for q in flat.parameters], dtype=float),
            start_values=np.array([q.value for q in self.fixed], dtype=float),
            x_guess=np.array([_guess(q) for q in idx.states], dtype=float),
            z_guess=np.array([_guess(q) for q in blt.implicit], dtype=float),
            ode=self.ode, alg=self.alg, vars=var_exprs,
            out=_column([var_exprs[names_index[q.path]] for q in flat.outputs]),
            init=self.init, w=self.w, init_system=self.init_system,
            w_guess=np.array([_guess(q) for q in idx.unknowns], dtype=float),
            z_in_w=[self.unknown_index[id(q)] for q in blt.implicit], names=self.names,
            output_names=[q.path for q in flat.outputs], info=self.info,
            redundant_starts=self.red_starts, start_residuals=self.start_exprs,
            redundant_initial=[_initial_text(flat, k) for k in self.red_initial],
            redundant_initial_residuals=_rows(self.init_exprs, self.red_initial),
            time_events=_event_times(flat), fixed_time_events=list(
                flat.time_events), timed_events=_column(flat.timed_events),
            statistics=self.stats,
            d=_column(self.d_syms), d_start=np.array(self.d_start, dtype=float),
            condition_names=[c.path for c in flat.conditions],
            discrete_names=discretes_paths,
            pre_sources=[names_index[path] for path in discretes_paths],
            relations=self.relations, crossings=self.crossings,
            when_conditions=self.when_conds, reinits=self.reinits,
            switched_blocks=self.switched, assertions=self.assertions,
            assertion_messages=[f"{where}: {message}" for where, _, message in flat.asserts],
            event_handlers=_event_handlers(self.model), bindings=self.bindings,
            external_calls=flat.calls,
            algebraic_loops=[
                f"{equation_listing(idx.equations, idx.origins, rows)} for "
                f"{', '.join(idx.unknowns[c].path for c in cols)}" for rows, cols in blt.loops],
            bound_expressions=self.bound_expressions, path_jacobian=self.path_jacobian)


def _path_jacobian(v, vdef, differences, dynamics, terms, values, y, calls):
    """The :class:`PathJacobian` of the dynamics (in the solved variables ``v``) through
    the :class:`Differences` of chains; ``terms`` and ``values``: their terms and
    themselves in the model's variables."""
    h = ca.SX.sym("h", len(differences))
    defs = ca.vertsplit(vdef)
    for k, row in enumerate(differences.rows):
        defs[row] = h[k]
    exprs = _substitute_assignments(v, ca.vertcat(*defs), dynamics, calls)
    rates = ca.mtimes(differences.coefficients, ca.jacobian(terms, y))
    return PathJacobian(h, values, rates, exprs)


class _PhaseClock:
    """Wall-clock seconds per build phase (reported in ReducedModel.statistics)."""

    def __init__(self):
        self.phases = {}
        self._last = time_module.perf_counter()

    def __call__(self, phase):
        now = time_module.perf_counter()
        self.phases[phase] = now - self._last
        self._last = now


def _substitute_assignments(v, vdef, pieces, calls):
    """Substitute the solved variables ``v = vdef`` (each defined in terms of earlier ones).

    ``substitute_inplace`` handles this in one pass, but (casadi 3.8) it replaces the outputs
    of call nodes by their inputs, so models with external Functions (``calls``, known from
    the flat model) substitute one variable after the other instead.
    """
    if not calls:
        return ca.substitute_inplace([v], [vdef], pieces, False)[1]
    defs = []
    for k in range(v.numel()):
        defs.append(ca.substitute(vdef[k], v[:k], ca.vertcat(*defs)) if k else vdef[k])
    return [ca.substitute(piece, v, ca.vertcat(*defs)) for piece in pieces]


def _reinit_target(where, var, var_expr, value, x, x_syms):
    """(state index, new state value) for reinit(var, value); var must be (an alias of) a state."""
    jac = ca.jacobian(var_expr, x) if x.numel() else ca.SX(1, 0)
    ri, ci = jac.sparsity().get_triplet()
    if len(ci) != 1 or not jac.nz[0].is_constant() or ca.depends_on(
            ca.substitute(var_expr, x, ca.DM.zeros(x.shape)), x):
        raise StructureError(f"{where}: reinit({var}) needs a state variable, but {var} is "
                             "not a state of the reduced model (states: "
                             f"{listing([str(s) for s in x_syms], 8)})")
    i = int(ci[0])
    a = float(jac.nz[0])
    rest = ca.substitute(var_expr, x[i], 0)
    return i, (value - rest) / a


def _guess(q):
    return q.value if q.value is not None else 0.0


def _select_conditions(equations, conditions, x, w, idx, al, flat):
    """Choose initial conditions that, with the model equations, determine (x, w).

    Greedy on the transversal matroid of the sparse initial system: the model equations
    first (they determine w given x), then the conditions in order. Conditions left over
    are implied by the others (or conflict): they are checked after the solve.
    ``equations`` and ``conditions`` are SX columns.
    """
    nx, m, ne = x.numel(), conditions.numel(), equations.numel()
    if m == 0 and nx == 0:
        return [], []
    n_rows = ne + m
    if n_rows and x.numel() + w.numel():
        # Unknowns ordered w first. The model equations are matched to the w they
        # determine first (a perfect matching exists: BLT solved them), then conditions are
        # added in order; a shortfall then shows up at the states.
        nw = w.numel()
        ri, ci = _initial_incidence(idx.incidence, conditions, ca.vertcat(w, x), ne)
        eq_w = csr_matrix((np.ones(len(ri)), (ri, ci)), shape=(n_rows, nw + nx))[:ne, :nw]
        first = np.asarray(maximum_bipartite_matching(eq_w.tocsr(), perm_type="column"))
        initial = {int(r): int(c) for r, c in enumerate(first) if c >= 0}
        # Transposed: rows are unknowns, columns equations and conditions.
        graph = csr_matrix((np.ones(len(ri)), (ci, ri)), shape=(nw + nx, n_rows))
        match = priority_matching(graph, list(range(ne, n_rows)), initial)
    else:
        match = {}
    selected = [k - ne for k in sorted(match) if k >= ne]
    redundant = [k for k in range(m) if k + ne not in match]
    if len(selected) < nx:
        covered = set(match.values())
        nw = w.numel()
        missing = [q for i, q in enumerate(idx.states) if nw + i not in covered]
        related = _related_names(missing, al)
        raise InitializationError(
            f"{flat.name}: {nx} states but only {len(selected)} independent initial "
            f"conditions; no condition fixes {quantity_listing(missing)}. Give a fixed start "
            f"value to one variable per state, e.g. one of: {listing(related, 12)}")
    return selected, redundant


def _initial_text(flat, k):
    """Initial equation ``k`` of the flat model: its component, number there, residual."""
    where = flat.initial_origins[k].where
    n = sum(1 for o in flat.initial_origins[:k + 1] if o.where == where)
    return f"{where}, initial equation {n}: 0 = {named_text(flat.initial_equations[k], where)}"


def _initial_incidence(incidence, conditions, unknowns, ne):
    """Triplets ``(rows, cols)`` of the structure of the model equations (their CSR
    ``incidence`` from index reduction) and then the conditions in ``unknowns``, in
    casadi's order (column by column), as a Jacobian sparsity of both would give them."""
    rowind, cols = incidence
    rows = np.repeat(np.arange(len(rowind) - 1), np.diff(rowind))
    if conditions.numel():
        cr, cc = (np.asarray(a, dtype=np.int64) for a in
                  ca.jacobian_sparsity(conditions, unknowns).get_triplet())
        rows, cols = np.concatenate([rows, cr + ne]), np.concatenate([cols, cc])
    order = np.lexsort((rows, cols))
    return rows[order], cols[order]


def _related_names(states, al):
    names = []
    for q in states:
        names.append(q.path)
        for member, expr in al.aliases:
            if ca.depends_on(expr, q.sym) and len(names) < 24:
                names.append(member.path)
    return names


def _variable_info(flat, idx, state_paths):
    """The :class:`VariableTable` of a build."""
    codes = {id(q): 0 for q in idx.states}
    for q in flat.outputs:
        codes.setdefault(id(q), 2)
    # A large model has a few declarations for all its variables: their unit, description
    # and bounds are looked up once per declaration (per owner for signals, whose unit and
    # description are the connector's).
    declared, fields = {}, []
    field_of = np.empty(len(flat.variables), dtype=np.int32)
    for k, q in enumerate(flat.variables):
        d = q.decl
        key = (id(d), id(q.owner)) if q.kind == "signal" or not d.description else id(d)
        at = declared.get(key)
        if at is None:
            unit = getattr(q.owner, "unit", d.unit) if q.kind == "signal" else d.unit
            at = declared[key] = len(fields)
            fields.append((unit, d.description or getattr(q.owner, "description", ""),
                           d.min, d.max))
        field_of[k] = at
    n = len(flat.variables)
    ids = list(map(id, flat.variables))
    nan = float("nan")
    info = VariableTable(
        flat.variable_paths, fields, field_of,
        np.fromiter(map(codes.get, ids, [1] * n), dtype=np.int8, count=n),
        np.array([nan if q.value is None else q.value for q in flat.variables], dtype=float),
        np.fromiter((bool(q.fixed) for q in flat.variables), dtype=bool, count=n),
        np.array([nan if q.nominal is None else q.nominal for q in flat.variables],
                 dtype=float))
    for path in state_paths:
        base = info.get(path)
        unit = base.unit if base else "1"
        info[f"der({path})"] = VariableInfo(f"der({path})", _per_second(unit),
                                            f"derivative of {path}", "derivative")
    for q in flat.inputs:
        info[q.path] = VariableInfo(q.path, getattr(q.owner, "unit", "1"),
                                    q.owner.description, "input", 0.0)
    for q, path in zip(flat.parameters, flat.parameter_paths, strict=True):
        d = q.decl
        info[path] = VariableInfo(path, d.unit, d.description, "parameter", q.value,
                                  True, d.min, d.max)
    return info


def _bindings(flat, info):
    """``{path: binding in hierarchical names}`` of the bound parameters, with their info
    (the value at the default parameters, checked against the bounds)."""
    if not flat.bound_parameters:
        return {}
    index = {id(q): k for k, q in enumerate(flat.parameters)}
    exprs = ca.vertcat(*[q.binding for q in flat.bound_parameters])
    values = ca.Function("bindings", [flat.parameter_symbols], [exprs])(
        [q.value for q in flat.parameters]).full().ravel()
    # The bindings in hierarchical names: one substitution of the parameters they use.
    used = ca.symvar(exprs)
    named = ca.substitute(exprs, ca.vertcat(*used), ca.vertcat(
        *[ca.SX.sym(flat.parameter_paths[index[id(quantity_of(s))]]) for s in used]))
    bindings = {}
    for k, (q, path, value) in enumerate(zip(flat.bound_parameters, flat.bound_paths,
                                             values, strict=True)):
        text = str(named[k])
        d = q.decl
        check_bounds(f"{path} (= {text})", float(value), d.min, d.max)
        info[path] = VariableInfo(path, d.unit, d.description, "calculated parameter",
                                  float(value), True, d.min, d.max)
        bindings[path] = text
    return bindings


def _per_second(unit):
    if unit in ("1", ""):
        return "1/s"
    return f"{unit}/s"
