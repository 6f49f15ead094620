"""Parameter estimation (:func:`fit`) and design optimization (:func:`optimize`).

Both work on the :class:`~acausal.ReducedModel` that :func:`~acausal.simulate` uses and hand
the problem to IPOPT (shipped with casadi) with exact derivatives through casadi's
integrators.

Fitting
-------
``fit(model, data, parameters)`` minimizes ``0.5 * sum(r**2)`` with the weighted residuals
``r = w * (model - data)`` of every signal of every experiment. The Hessian is the
Gauss-Newton matrix ``J^T J`` built from exact forward (or adjoint) sensitivities, or IPOPT's
limited-memory approximation. Parameters are optimized in scaled form ``theta / scale`` so
that values of very different magnitudes condition the problem equally. Single shooting
(default) integrates each experiment from its initial state
multiple shooting adds the
states at shooting nodes as variables with continuity constraints, which is more robust for
poor initial guesses of oscillating or unstable systems.

After the solve the sensitivity Jacobian is checked for rank (relative sensitivities, SVD);
a rank-deficient Jacobian raises :class:`IdentifiabilityError` naming the parameters that
combine in its null space. Standard errors and confidence intervals come from
``cov = s2 * inv(J^T J)`` with the residual variance ``s2 = sum(r**2) / (N - n)``.

Design optimization
-------------------
``optimize(model, objective, parameters, constraints)`` minimizes an objective made of
:func:`integral` and :func:`terminal` terms subject to :func:`path`, :func:`terminal` and
:func:`integral` constraints. Each term takes an expression over model variables: a string
such as ``"mass.s**2"`` (dotted names, ``time``, parameters and the functions ``sin``,
``cos``, ``exp``, ``log``, ``sqrt``, ``abs``, ``tanh``, ``fmin``, ``fmax``) or a callable
receiving an accessor ``v`` whose ``v["mass.s"]`` (also ``v["der(mass.v)"]`` and ``v.time``)
are casadi expressions. Terms combine with ``+`` and multiplication by numbers::

    from acausal.estimation import integral, path, terminal
    est = optimize(m, integral("mass.s**2") + 0.1 * terminal("mass.v**2"), ["damper.d"],
                   constraints=[path("mass.s", lower=-0.05)], stop_time=30.0)

The horizon is integrated in one piece (single shooting) by default, or with path
constraints by multiple shooting: ``intervals`` integrator calls whose start states are
variables; integrals as exact quadratures, path constraints at ``path_points`` points per
interval.
"""

import difflib
import math
import time as _time
from collections.abc import Mapping
from functools import cached_property, partial

import casadi as ca
import numpy as np

from .errors import (
    DataError,
    IdentifiabilityError,
    ModelError,
    OptimizationError,
    ParameterError,
    SimulationError,
)
from .inputs import InputSignals
from .progress import DELAY, progress
from .reduced import reduced_model
from .result import Result
from .sensitivities import ForwardSensitivities

__all__ = [
    "fit", "optimize", "FitResult", "OptimizeResult", "integral", "terminal", "path",
    "Term", "IdentifiabilityError", "DataError", "OptimizationError",
]


_SUCCESS = ("Solve_Succeeded", "Solved_To_Acceptable_Level")
_HINT = ("try a better initial guess (parameters={name: guess}), tighter bounds, "
         "method='multiple_shooting', explicit scale=, or a larger max_iter")


# -- expressions ----------------------------------------------------------------------------

class Variables:
    """Symbolic accessor handed to objective and constraint callables.

    ``v["mass.s"]`` is the casadi expression of a model variable (derivatives as
    ``v["der(mass.v)"]``), parameter or top-level input; ``v.time`` is time.
    """

    def __init__(self, rm):
        self._rm = rm
        self._index = {n: k for k, n in enumerate(rm.names)}
        self._params = {n: k for k, n in enumerate(rm.parameter_names)}
        self._inputs = {n: k for k, n in enumerate(rm.input_names)}

    @property
    def time(self):
        return self._rm.t

    def __getitem__(self, name):
        if name == "time":
            return self._rm.t
        if name in self._index:
            return self._rm.vars[self._index[name]]
        if name in self._params:
            return self._rm.p[self._params[name]]
        if name in self._inputs:
            return self._rm.u[self._inputs[name]]
        raise ModelError(f"{name!r} is not a variable, parameter or input of "
                         f"{self._rm.name}{_similar(name, self.names())}")

    def names(self):
        """Every name the accessor knows."""
        return list(self._index) + list(self._params) + list(self._inputs)


class _Scope:
    """Attribute namespace for dotted names in string expressions (``mass.s``)."""

    def __init__(self, path):
        self._path = path

    def __getattr__(self, name):
        raise ModelError(f"{self._path}.{name} is not a variable of the model")


_FUNCTIONS = {
    "sin": ca.sin, "cos": ca.cos, "tan": ca.tan, "exp": ca.exp, "log": ca.log,
    "sqrt": ca.sqrt, "abs": ca.fabs, "fabs": ca.fabs, "tanh": ca.tanh, "atan": ca.atan,
    "atan2": ca.atan2, "fmin": ca.fmin, "fmax": ca.fmax, "pi": math.pi,
}


def _namespace(v):
    ns = dict(_FUNCTIONS)
    ns["time"] = v.time
    for name in v.names():
        if name.startswith("der("):
            continue
        *scopes, leaf = name.split(".")
        holder, path = ns, []
        for part in scopes:
            path.append(part)
            node = holder.get(part) if isinstance(holder, dict) else holder.__dict__.get(part)
            if not isinstance(node, _Scope):
                node = _Scope(".".join(path))
                if isinstance(holder, dict):
                    holder[part] = node
                else:
                    object.__setattr__(holder, part, node)
            holder = node
        if isinstance(holder, dict):
            holder[leaf] = v[name]
        else:
            object.__setattr__(holder, leaf, v[name])
    return ns


class Term:
    """One objective or constraint term: an expression, where it is evaluated, and bounds.

    Create terms with :func:`integral`, :func:`terminal` and :func:`path`. In an objective,
    terms add (``a + b``) and scale (``2 * a``, ``-a`` to maximize).
    """

    def __init__(self, kind, expression, lower=None, upper=None, weight=1.0):
        if not (isinstance(expression, str) or callable(expression)):
            raise TypeError(f"{kind}(): expression must be a string or a callable, "
                            f"got {expression!r}")
        self.kind = kind
        self.expression = expression
        self.lower = -np.inf if lower is None else float(lower)
        self.upper = np.inf if upper is None else float(upper)
        self.weight = float(weight)

    def terms(self):
        return [self]

    def __add__(self, other):
        return _Sum(self.terms() + _as_terms(other))

    def __radd__(self, other):
        if other == 0:      # sum([...]) starts from 0
            return _Sum(self.terms())
        return _Sum(_as_terms(other) + self.terms())

    def __mul__(self, k):
        if not isinstance(k, (int, float)):
            return NotImplemented
        return _Sum([Term(t.kind, t.expression, None, None, t.weight * k) for t in self.terms()])

    __rmul__ = __mul__

    def __neg__(self):
        return self * -1.0

    def __sub__(self, other):
        return self + (-1.0) * _Sum(_as_terms(other))

    def symbolic(self, v):
        """The casadi expression of this term over the model's symbols."""
        if callable(self.expression):
            expr = self.expression(v)
        else:
            try:
                expr = eval(self.expression, {"__builtins__": {}}, _namespace(v))  # noqa: S307
            except NameError as exc:
                unknown = str(exc).split(chr(39))[1] if chr(39) in str(exc) else ""
                raise ModelError(f"in {self.kind}({self.expression!r}): {exc}; known "
                                 f"names{_similar(unknown, v.names())}") from None
            except SyntaxError as exc:
                raise ModelError(f"{self.kind}({self.expression!r}) is not a valid "
                                 f"expression: {exc.msg}") from None
        expr = ca.SX(expr) if isinstance(expr, (int, float)) else expr
        if not isinstance(expr, ca.SX) or expr.numel() != 1:
            raise ModelError(f"{self.kind}({self.expression!r}) must give one scalar casadi "
                             f"expression, got {expr!r}")
        return expr

    def __repr__(self):
        w = "" if self.weight == 1 else f"{self.weight:g}*"
        return f"{w}{self.kind}({self.expression!r})"


class _Sum(Term):
    def __init__(self, terms):
        self._terms = list(terms)

    def terms(self):
        return list(self._terms)

    def __repr__(self):
        return " + ".join(repr(t) for t in self._terms)


def _as_terms(obj):
    if isinstance(obj, Term):
        return obj.terms()
    raise TypeError(f"cannot combine {obj!r} with an objective term")


def integral(expression, lower=None, upper=None):
    """Integral of ``expression`` over the horizon (objective, or a constraint with bounds)."""
    return Term("integral", expression, lower, upper)


def terminal(expression, lower=None, upper=None):
    """Value of ``expression`` at the stop time (objective, or a constraint with bounds)."""
    return Term("terminal", expression, lower, upper)


def path(expression, lower=None, upper=None):
    """Constraint ``lower <= expression(t) <= upper`` on the whole horizon."""
    if lower is None and upper is None:
        raise ParameterError(f"path({expression!r}) needs a lower and/or upper bound")
    return Term("path", expression, lower, upper)


def _similar(name, names):
    close = difflib.get_close_matches(name, names, n=5, cutoff=0.5)
    return f"; did you mean {', '.join(close)}?" if close else ""


# -- shared machinery -----------------------------------------------------------------------

class _Unknowns:
    """The scaled decision vector of the estimated parameters and start values."""

    def __init__(self, rm, parameters, bounds, scale):
        if isinstance(parameters, str):
            parameters = [parameters]
        guesses = dict(parameters) if isinstance(parameters, Mapping) else {
            n: None for n in parameters}
        if not guesses:
            raise ParameterError("give at least one parameter to estimate")
        pidx = {n: k for k, n in enumerate(rm.parameter_names)}
        sidx = {n: k for k, n in enumerate(rm.start_names)}
        bounds = dict(bounds or {})
        scale = dict(scale or {})
        for what, given in (("bounds", bounds), ("scale", scale)):
            extra = set(given) - set(guesses)
            if extra:
                raise ParameterError(f"{what} given for {sorted(extra)}, which are not among "
                                     f"the parameters being estimated {list(guesses)}")
        self.names, self.slots = [], []
        guess, lower, upper, scl = [], [], [], []
        for name, g in guesses.items():
            if name in pidx:
                self.slots.append(("p", pidx[name]))
                default = rm.parameter_values[pidx[name]]
            elif name in sidx:
                self.slots.append(("s", sidx[name]))
                default = rm.start_values[sidx[name]]
            elif name in rm.bindings:
                raise rm.bound_error(name)
            else:
                raise ParameterError(
                    f"{name!r} is neither a parameter nor a fixed start value of {rm.name}"
                    f"{_similar(name, rm.parameter_names + rm.start_names)}; parameters: "
                    f"{', '.join(rm.parameter_names)}; fixed start values: "
                    f"{', '.join(rm.start_names) or 'none'}")
            info = rm.info.get(name)
            g = float(default if g is None else g)
            lo, hi = bounds.get(name, (getattr(info, "min", None), getattr(info, "max", None)))
            lo = -np.inf if lo is None else float(lo)
            hi = np.inf if hi is None else float(hi)
            if not np.isfinite(g):
                raise ParameterError(f"initial guess of {name} must be finite, got {g}")
            if not lo <= g <= hi:
                raise ParameterError(f"initial guess {name} = {g:g} is outside its bounds "
                                     f"[{lo:g}, {hi:g}]")
            s = scale.get(name)
            if s is None:
                nominal = getattr(info, "nominal", None)
                s = abs(g) if g != 0 else (abs(nominal) if nominal else 1.0)
            if not (np.isfinite(s) and s > 0):
                raise ParameterError(f"scale of {name} must be positive and finite, got {s}")
            self.names.append(name)
            guess.append(g)
            lower.append(lo)
            upper.append(hi)
            scl.append(float(s))
        self.guess = np.array(guess)
        self.lower = np.array(lower)
        self.upper = np.array(upper)
        self.scale = np.array(scl)

    def __len__(self):
        return len(self.names)

    def vectors(self, theta_scaled, p_num, s_num):
        """p and s as MX with the estimated entries taken from the scaled decision vector."""
        p = [ca.MX(float(v)) for v in p_num]
        s = [ca.MX(float(v)) for v in s_num]
        for k, (kind, i) in enumerate(self.slots):
            (p if kind == "p" else s)[i] = theta_scaled[k] * self.scale[k]
        return _mx_column(p), _mx_column(s)

    def parameter_jacobian(self, n_p):
        """``dp/dtheta`` (n_p x n) of the parameter vector by the scaled unknowns."""
        P = np.zeros((n_p, len(self)))
        for k, (kind, i) in enumerate(self.slots):
            if kind == "p":
                P[i, k] = self.scale[k]
        return P

    def overrides(self, theta):
        return dict(zip(self.names, map(float, theta), strict=True))


def _refuse_state_events(rm):
    """fit() and optimize() integrate smoothly between time events: a model whose state
    events (conditions, when/reinit, an imported FMU's event indicators) would change its
    equations or states is refused rather than integrated as if they did not happen."""
    what = []
    if rm.is_hybrid:
        what.append("event conditions or discrete variables")
    if rm.reinits:
        what.append("when/reinit")
    handlers = getattr(rm, "event_handlers", [])
    if handlers:
        what.append("events of imported FMUs (" + ", ".join(h.name for h in handlers) + ")")
    if what:
        raise ModelError(
            f"{rm.name} has state events ({'; '.join(what)}): fit() and optimize() handle "
            "time events only (sensitivities through state events are not supported)")


def _refuse_timed_unknowns(rm, names):
    """fit()/optimize() integrate between event instants fixed before the run: refuse to
    estimate or optimize a parameter that moves a time event (a Step's start_time)."""
    index = {n: k for k, n in enumerate(rm.parameter_names)}
    moving = [n for n in names if n in index
              and ca.depends_on(rm.timed_events, rm.p[index[n]])]
    if moving:
        raise ModelError(f"{', '.join(moving)} moves a time event of {rm.name}: fit() and "
                         "optimize() cannot estimate or optimize event instants")


def _mx_column(items):
    return ca.vertcat(*items) if items else ca.MX(0, 1)


def _binding_constraints(rm, unknowns, runs, theta):
    """Constraints ``(g, lbg, ubg)`` keeping the bound parameters that depend on the
    estimated ones within their ``min``/``max`` (a spring's ``c >= 0`` bound to a
    composite's ``k - k0``): IPOPT's bounds hold only the estimated parameters themselves.
    One set per run whose fixed parameters differ. Raises ParameterError when the guess
    already puts one outside.
    """
    if not rm.bindings:
        return ca.MX(0, 1), np.zeros(0), np.zeros(0)
    estimated = [i for kind, i in unknowns.slots if kind == "p"]
    depends = np.zeros(len(rm.bindings), dtype=bool)
    if estimated:
        rows, _ = ca.jacobian_sparsity(rm.bound_expressions, rm.p[estimated]).get_triplet()
        depends[rows] = True
    limits = [(rm.info[name].min, rm.info[name].max) for name in rm.bindings]
    keep = [k for k, (lo, hi) in enumerate(limits)
            if depends[k] and (lo is not None or hi is not None)]
    if not keep:
        return ca.MX(0, 1), np.zeros(0), np.zeros(0)
    fun = ca.Function("bindings", [rm.p], [rm.bound_expressions[keep]])
    # Tightened by 1e-7 relative: IPOPT relaxes bounds (bound_relax_factor 1e-8) and meets
    # constraints to its tolerance, and a value a hair outside the model's bounds would be
    # refused when the fitted parameters are simulated.
    lo = np.array([-np.inf if limits[k][0] is None else
                   limits[k][0] + 1e-7 * max(1.0, abs(limits[k][0])) for k in keep])
    hi = np.array([np.inf if limits[k][1] is None else
                   limits[k][1] - 1e-7 * max(1.0, abs(limits[k][1])) for k in keep])
    parts, seen = [], set()
    for run in runs:
        key = np.asarray(run.p_num, dtype=float).tobytes()
        if key in seen:
            continue
        seen.add(key)
        guess, _ = unknowns.vectors(ca.DM(unknowns.guess / unknowns.scale), run.p_num,
                                    run.s_num)
        rm.check_bindings(ca.evalf(guess))
        parts.append(fun(unknowns.vectors(theta, run.p_num, run.s_num)[0]))
    return (ca.vertcat(*parts), np.tile(lo, len(parts)), np.tile(hi, len(parts)))


class _Dynamics:
    """One experiment's dynamics as casadi expressions of its own symbols (t, x, z, p): the
    inputs substituted as functions of time, optional quadratures, the states in the
    solver's order (the DAE dict ``dae`` of its integrators)."""

    def __init__(self, rm, signals, quad=None):
        self.rm = rm
        # With tabulated inputs the dynamics are MX calls of the model's SX functions, so
        # that a table is a casadi interpolant (a lookup) rather than a pw_lin expression
        # whose size and evaluation cost grow with the table; otherwise plain SX.
        self.u_of_t = signals.function()
        sym = ca.SX if self.u_of_t.is_a("SXFunction") else ca.MX
        self.t, self.x = sym.sym("t"), sym.sym("x", rm.nx)
        self.z, self.p = sym.sym("z", rm.nz), sym.sym("p", rm.p.numel())
        self.dae = {"x": self.x, "p": self.p, "t": self.t, "ode": self.expression(rm.ode)}
        if rm.nz:
            self.dae.update(z=self.z, alg=self.expression(rm.alg))
        if quad is not None and quad.numel():
            self.dae["quad"] = self.expression(quad)
        self.nq = quad.numel() if quad is not None else 0
        self._reorder(sym)

    def _reorder(self, sym):
        """Integrate the states in the solver order of ``rm.services.jacobian`` (in which
        the sparse LU of the Newton matrix fills in little)
        :meth:`_Run.shoot` maps them
        back."""
        jacobian = self.rm.services.jacobian
        order, position = jacobian.order, jacobian.position
        self.order = self.position = None
        if np.array_equal(order, np.arange(self.rm.nx)):
            return
        self.order, self.position = order.tolist(), position.tolist()
        keys = [k for k in ("ode", "alg", "quad") if k in self.dae]
        xs = sym.sym("x_solver", self.rm.nx)
        f = ca.Function("dae", [self.t, self.x, self.z, self.p], [self.dae[k] for k in keys])
        exprs = f(self.t, xs[self.position], self.z, self.p)
        exprs = exprs if isinstance(exprs, (list, tuple)) else [exprs]
        self.dae.update(zip(keys, exprs, strict=True))
        self.dae["x"], self.dae["ode"] = xs, self.dae["ode"][self.order]

    def expression(self, sx):
        """An SX expression over (t, x, z, u, p) as MX over (t, x, z, p) with u = u(t)."""
        rm = self.rm
        f = ca.Function("f", [rm.t, rm.x, rm.z, rm.u, rm.p], [sx])
        return f(self.t, self.x, self.z, self.u_of_t(self.t), self.p)

    def point_function(self, exprs):
        """Function (t, x, z, p) -> exprs, mapped over time points by :func:`_evaluate`."""
        return ca.Function("points", [self.t, self.x, self.z, self.p],
                           [self.expression(exprs)])


def _evaluate(fun, times, X, Z, p):
    """A :meth:`_Dynamics.point_function` at the points ``times`` with the states ``X``,
    ``Z`` (columns) and the parameters ``p``."""
    n = len(times)
    if n == 0:
        return ca.MX(fun.size1_out(0), 0)
    return fun.map(n)(ca.DM(times).T, X, Z, ca.repmat(p, 1, n))


class _InitialState:
    """The initial state (x0, z0) of an experiment as a differentiable function of (p, s):
    the initial system solved by casadi's rootfinder, which gives exact sensitivities of
    x0 by the implicit function theorem."""

    def __init__(self, rm, t0, u0):
        self.rm, self.t0, self.u0 = rm, t0, u0
        w = ca.vertcat(rm.x, rm.z)
        pars = ca.vertcat(rm.t, rm.u, rm.p, rm.s)
        f = ca.Function("init_sys", [w, pars], [ca.vertcat(rm.init, rm.alg)])
        self._solve = ca.rootfinder("init_solve", "newton", f,
                                    {"abstol": 1e-12, "max_iter": 50, "error_on_fail": True})
        self._guess = np.concatenate([rm.x_guess, rm.z_guess])

    def __call__(self, p, s):
        w = self._solve(self._guess, ca.vertcat(self.t0, self.u0, p, s))
        return w[:self.rm.nx], w[self.rm.nx:]


class _Run:
    """One experiment: its dynamics (:class:`_Dynamics`), time events and initial state
    (:class:`_InitialState`), integrated over segments (:meth:`shoot`)."""

    def __init__(self, rm, t0, t_end, inputs, overrides, plugin, opts, quad=None):
        _refuse_state_events(rm)
        self.rm = rm
        self.t0, self.t_end = float(t0), float(t_end)
        self.p_num, self.s_num = rm.parameter_vector(overrides)
        self.plugin, self.opts = plugin, opts
        signals = InputSignals(rm, inputs)
        signals.check_horizon(self.t0, self.t_end)
        self.dynamics = _Dynamics(rm, signals, quad)
        self.u0 = np.array(self.dynamics.u_of_t(self.t0)).ravel()
        # Segments end at the time events of the model and of the inputs (table jumps).
        self.events = sorted({e for e in rm.event_times(self.p_num) if self.t0 < e < self.t_end}
                             | set(signals.events(self.t0, self.t_end)))
        self.initial = _InitialState(rm, self.t0, self.u0)

    def check_initial(self):
        """Solve the initial system numerically once, for a clear error if it fails."""
        self.rm.initial_state(self.p_num, self.s_num, self.u0, self.t0)

    def boundaries(self, intervals=1):
        """Segment boundaries: equal intervals plus the time events inside the horizon."""
        b = np.linspace(self.t0, self.t_end, intervals + 1)
        return np.unique(np.concatenate([b, self.events]))

    def shoot(self, p, s, bounds, times, starts=None):
        """Integrate over the segments ``bounds``; states at the sorted unique ``times``.

        Parameters
        ----------
        p, s : casadi.MX
        bounds : numpy.ndarray
            Segment boundaries, first = t0, last = t_end.
        times : numpy.ndarray
            Sorted unique output times in [t0, t_end].
        starts : list of casadi.MX, optional
            Multiple shooting: the start state of every segment after the first.

        Returns
        -------
        X, Z : casadi.MX, shape (nx, len(times)) and (nz, len(times))
        ends : list of casadi.MX
            The state at the end of every segment.
        Q : casadi.MX
            Quadratures integrated over the whole horizon.
        """
        rm, dyn = self.rm, self.dynamics
        x0, z0 = self.initial(p, s)
        xcols, zcols, ends = [], [], []
        if len(times) and times[0] <= self.t0:
            xcols.append(x0)
            zcols.append(z0)
        x, z = x0, z0
        Q = ca.MX.zeros(dyn.nq, 1)
        for k, (ta, tb) in enumerate(zip(bounds[:-1], bounds[1:], strict=False)):
            if k > 0 and starts is not None:
                x, z = starts[k - 1], ca.MX(ca.DM(rm.z_guess))
            out = times[(times > ta) & (times <= tb)]
            grid = out if len(out) and out[-1] == tb else np.append(out, tb)
            F = ca.integrator(f"F_{k}", self.plugin, dyn.dae, float(ta), grid.tolist(),
                              self.opts)
            if dyn.order is None:
                sol = F(x0=x, z0=z, p=p)
                X = sol["xf"]
            else:
                sol = F(x0=x[dyn.order], z0=z, p=p)
                X = sol["xf"][dyn.position, :]
            Z = sol["zf"] if rm.nz else ca.MX(0, len(grid))
            if len(out):
                xcols.append(X[:, :len(out)])
                zcols.append(Z[:, :len(out)])
            if dyn.nq:
                Q = Q + sol["qf"][:, -1]
            x, z = X[:, -1], Z[:, -1] if rm.nz else z0
            ends.append(x)
        return ca.horzcat(*xcols), ca.horzcat(*zcols), ends, Q

    def result(self, p, s, n_out=1000):
        """The Result of this run for numeric p and s, every variable on a fine grid."""
        rm = self.rm
        times = np.unique(np.concatenate([np.linspace(self.t0, self.t_end, n_out + 1),
                                          self.events]))
        p, s = ca.DM(p), ca.DM(s)
        X, Z, _, _ = self.shoot(p, s, self.boundaries(1), times)
        V = _evaluate(self.dynamics.point_function(rm.vars), times, X, Z, p)
        values = np.array(ca.evalf(V)).T
        if not np.all(np.isfinite(values)):
            raise SimulationError(f"{rm.name}: the solution became non-finite")
        return Result(times, rm.names, values, info=rm.info,
                      parameters=dict(zip(rm.parameter_names, np.array(p).ravel(), strict=True)),
                      events=self.events, statistics=rm.statistics)


def _integrator_options(rm, integrator, rtol, atol, max_steps):
    plugin = integrator or ("cvodes" if rm.is_ode else "idas")
    opts = {"abstol": atol, "reltol": rtol, **rm.services.jacobian.solver_options(plugin)}
    if plugin in ("cvodes", "idas"):
        opts["max_num_steps"] = max_steps
        # The sensitivities' Newton matrix without the second-order coupling: the same
        # sensitivities (to the tolerances) at a third less per direction.
        opts["second_order_correction"] = False
    return plugin, opts


def _per_experiment(value, n, what):
    if value is None or isinstance(value, Mapping):
        return [value] * n
    value = list(value)
    if len(value) != n:
        raise DataError(f"{what}: got {len(value)} entries for {n} experiments")
    return value


def _ipopt_options(tol, max_iter, verbose, hessian, extra):
    # Objective and gradient are only as accurate as the integration, so near the optimum
    # the line search ends up probing integrator noise. Stop ("acceptable") once the
    # objective has stalled to 1e-10 relative in an iteration (optimality error below
    # 1e-2), instead of backtracking until max_iter.
    opts = {"ipopt.tol": tol, "ipopt.acceptable_tol": 1e-2, "ipopt.acceptable_iter": 2,
            "ipopt.acceptable_obj_change_tol": 1e-13,
            "ipopt.max_iter": int(max_iter), "ipopt.sb": "yes",
            "ipopt.print_level": 5 if verbose else 0, "print_time": bool(verbose)}
    if hessian == "limited-memory":
        opts["ipopt.hessian_approximation"] = "limited-memory"
    opts.update({k if k.startswith("ipopt.") else f"ipopt.{k}": v
                 for k, v in (extra or {}).items()})
    return opts


def _check_choice(name, value, choices):
    if value not in choices:
        raise ParameterError(f"{name}={value!r} is not one of {', '.join(map(repr, choices))}")


class _IterationBar(ca.Callback):
    """IPOPT iteration callback that advances a progress bar and shows the objective."""

    def __init__(self, bar, nx, ng):
        ca.Callback.__init__(self)
        self._bar = bar
        self._sizes = {"x": nx, "f": 1, "g": ng, "lam_x": nx, "lam_g": ng, "lam_p": 0}
        self.construct("progress", {})

    def get_n_in(self):
        return ca.nlpsol_n_out()

    def get_n_out(self):
        return 1

    def get_name_in(self, i):
        return ca.nlpsol_out(i)

    def get_name_out(self, i):
        return "ret"

    def get_sparsity_in(self, i):
        return ca.Sparsity.dense(self._sizes[ca.nlpsol_out(i)], 1)

    def eval(self, arg):
        self._bar.update()
        self._bar.set_postfix_str(f"objective {float(arg[1]):.6g}")
        return [0]   # non-zero would stop IPOPT


def _run_ipopt(name, nlp, opts, args, what, max_iter):
    """Create and run the IPOPT solver, with a progress bar of its iterations on terminals."""
    with progress(total=int(max_iter), desc=name, unit="iteration", delay=DELAY) as bar:
        if bar.shown:   # the callback costs a Python call per iteration: only for a bar
            callback = _IterationBar(bar, nlp["x"].numel(), nlp["g"].numel())
            opts = dict(opts, iteration_callback=callback)
        return _solve(ca.nlpsol(name, "ipopt", nlp, opts), args, what)


def _solve(solver, args, what):
    try:
        sol = solver(**args)
    except RuntimeError as exc:
        raise OptimizationError(f"{what}: IPOPT stopped with an error "
                                f"({str(exc).splitlines()[-1]}); {_HINT}", "Error", {}) from None
    stats = solver.stats()
    status = stats.get("return_status", "unknown")
    if status not in _SUCCESS:
        raise OptimizationError(
            f"{what} did not converge: IPOPT status {status} after "
            f"{stats.get('iter_count', '?')} iterations; {_HINT}", status, stats)
    return sol, stats


class _LastPoint(ca.Callback):
    """A casadi Function of x that remembers its last input and outputs.

    For a ``fun`` with outputs ``(r, dr/dx)`` the reverse derivative is ``(dr/dx)^T r_bar``
    from the cached Jacobian: exact for any function of ``r`` (an objective
    ``0.5 * |r|**2``), while seeds on the Jacobian output are ignored (its own derivative,
    second order, is not available).
    """

    def __init__(self, fun):
        ca.Callback.__init__(self)
        self._fun = fun
        self._x = None
        self._out = None
        self.evaluations = 0
        self.construct(f"{fun.name()}_cached", {})

    def get_n_in(self):
        return 1

    def get_n_out(self):
        return self._fun.n_out()

    def get_sparsity_in(self, i):
        return self._fun.sparsity_in(0)

    def get_sparsity_out(self, i):
        return self._fun.sparsity_out(i)

    def has_reverse(self, nadj):
        return nadj == 1 and self._fun.n_out() == 2

    def get_reverse(self, nadj, name, inames, onames, opts):
        x = ca.MX.sym("x", self._fun.sparsity_in(0))
        r = ca.MX.sym("r", self._fun.sparsity_out(0))
        J = ca.MX.sym("J", self._fun.sparsity_out(1))
        r_bar = ca.MX.sym("r_bar", self._fun.sparsity_out(0))
        J_bar = ca.MX.sym("J_bar", self._fun.sparsity_out(1))
        return ca.Function(name, [x, r, J, r_bar, J_bar], [J.T @ r_bar], inames, onames,
                           opts)

    def eval(self, arg):
        x = np.array(arg[0]).ravel()
        if self._x is None or not np.array_equal(x, self._x):
            self._out = self._fun.call([arg[0]])
            self._x = x
            self.evaluations += 1
        return self._out


def _simulation_count(stats):
    return sum(int(stats.get(k, 0)) for k in (
        "n_call_nlp_f", "n_call_nlp_g", "n_call_nlp_grad_f", "n_call_nlp_grad",
        "n_call_nlp_jac_g", "n_call_nlp_hess_l"))


# -- fit -------------------------------------------------------------------------------------

class _Experiment:
    """Measured signals of one experiment, checked against the model."""

    def __init__(self, rm, k, data, weights):
        where = f"experiment {k}" if k is not None else "data"
        if not isinstance(data, Mapping):
            raise DataError(f"{where}: expected a dict of 'time' and signals, got {data!r}")
        if "time" not in data:
            raise DataError(f"{where}: no 'time' entry")
        t = np.asarray(data["time"], dtype=float)
        if t.ndim != 1 or len(t) == 0:
            raise DataError(f"{where}: 'time' must be a non-empty 1-D array")
        if not np.all(np.isfinite(t)):
            raise DataError(f"{where}: 'time' has {np.sum(~np.isfinite(t))} non-finite "
                            "values")
        if np.any(np.diff(t) < 0):
            raise DataError(f"{where}: 'time' must be non-decreasing")
        self.where, self.time, self.signals, cols, wcols = where, t, [], [], []
        known = set(rm.names)
        for name, values in data.items():
            if name == "time":
                continue
            if name not in known:
                kind = "a parameter, not a variable" if name in rm.parameter_names else \
                    "not a variable"
                raise DataError(f"{where}: {name!r} is {kind} of {rm.name}"
                                f"{_similar(name, rm.names)}")
            y = np.asarray(values, dtype=float)
            if y.shape != t.shape:
                raise DataError(f"{where}: {name!r} has {y.size} values but 'time' has "
                                f"{t.size}")
            bad = ~np.isfinite(y)
            if np.any(bad):
                raise DataError(f"{where}: {name!r} has {np.sum(bad)} non-finite values "
                                f"(first at time {t[bad][0]:g}); remove those samples")
            w = np.broadcast_to(np.asarray(weights.get(name, 1.0), dtype=float), t.shape)
            if not np.all(np.isfinite(w) & (w >= 0)):
                raise DataError(f"weights of {name!r} must be finite and >= 0")
            self.signals.append(name)
            cols.append(y)
            wcols.append(w)
        if not self.signals:
            raise DataError(f"{where}: no measured signal besides 'time'")
        self.values = np.array(cols)       # (n_signals, n_samples)
        self.weights = np.array(wcols)
        self.index = [rm.names.index(n) for n in self.signals]


class FitResult:
    """Outcome of :func:`fit`.

    Attributes
    ----------
    parameters : dict of str -> float
        Estimates.
    standard_errors, confidence_intervals : dict
        From the sensitivity Jacobian: ``cov = s2 * inv(J^T J)`` with residual variance
        ``s2 = sum(residuals**2) / (N - n)``; intervals from Student's t at ``confidence``.
    covariance, correlation : numpy.ndarray
        In the order of ``parameter_names``.
    residuals : numpy.ndarray
        Weighted residuals ``w * (model - data)`` at the solution, experiment by experiment,
        signal by signal.
    cost : float
        ``0.5 * sum(residuals**2)``.
    jacobian : numpy.ndarray
        ``d residuals / d parameters`` at the solution.
    singular_values : numpy.ndarray
        Of the relative sensitivity matrix ``J * |theta|``.
    predictions : list of dict
        Per experiment, each signal's model value at the sample times.
    results : list of Result
        The fitted model simulated over each experiment
        ``result`` is the first.

    The statistics (standard errors, intervals, covariance, correlation) and the results
    are computed on first access.
    status, success, iterations, simulations, stats
        IPOPT's return status, whether it converged, its iteration count, the number of
        model evaluations (with or without sensitivities) and its full statistics.
    """

    def __init__(self, **kw):
        self.__dict__.update(kw)

    # The statistics and the simulated results are computed on first access: a fit that
    # only wants the estimates pays neither the simulations nor scipy's import.
    @cached_property
    def covariance(self):
        dof = len(self.residuals) - len(self.parameter_names)
        if dof <= 0:
            return np.full((len(self.parameter_names),) * 2, np.nan)
        J = self.jacobian
        return 2 * self.cost / dof * np.linalg.pinv(J.T @ J)

    @cached_property
    def standard_errors(self):
        se = np.sqrt(np.abs(np.diag(self.covariance)))
        return dict(zip(self.parameter_names, map(float, se), strict=True))

    @cached_property
    def correlation(self):
        se = np.array([self.standard_errors[n] for n in self.parameter_names])
        with np.errstate(invalid="ignore", divide="ignore"):
            return self.covariance / np.outer(se, se)

    @cached_property
    def confidence_intervals(self):
        dof = len(self.residuals) - len(self.parameter_names)
        if dof > 0:
            from scipy.special import stdtrit  # Student's t quantile; scipy.stats is slow
            tq = float(stdtrit(dof, 0.5 + self.confidence / 2))
        else:
            tq = np.nan
        return {n: (self.parameters[n] - tq * self.standard_errors[n],
                    self.parameters[n] + tq * self.standard_errors[n])
                for n in self.parameter_names}

    @cached_property
    def results(self):
        return [simulate_fitted() for simulate_fitted in self._fitted_runs]

    def __getstate__(self):
        # A pickle carries the simulated results, not the casadi machinery computing them.
        state = dict(self.__dict__, results=self.results)
        state.pop("_fitted_runs", None)
        return state

    @property
    def result(self):
        return self.results[0]

    def summary(self):
        """A table of estimates, standard errors and confidence intervals."""
        rows = [f"{'parameter':<24}{'estimate':>14}{'std. error':>13}   "
                f"{100 * self.confidence:g} % interval"]
        for n in self.parameter_names:
            lo, hi = self.confidence_intervals[n]
            rows.append(f"{n:<24}{self.parameters[n]:>14.6g}{self.standard_errors[n]:>13.3g}"
                        f"   [{lo:.6g}, {hi:.6g}]")
        rows.append(f"IPOPT: {self.status}, {self.iterations} iterations, "
                    f"{self.simulations} model evaluations, cost {self.cost:.6g}")
        return "\n".join(rows)

    def plot(self, filename=None):
        """Data (markers) against the fitted model (lines), one subplot per signal.

        Returns the matplotlib figure
        saves it when ``filename`` is given.
        """
        import matplotlib
        if filename is not None:
            matplotlib.use("Agg", force=False)
        import matplotlib.pyplot as plt
        signals = []
        for exp in self._experiments:
            signals += [s for s in exp.signals if s not in signals]
        fig, axes = plt.subplots(len(signals), 1, sharex=True, squeeze=False,
                                 figsize=(7, 2.6 * len(signals) + 0.6))
        for k, (exp, res) in enumerate(zip(self._experiments, self.results, strict=True)):
            tag = f" (experiment {k})" if len(self.results) > 1 else ""
            for j, name in enumerate(exp.signals):
                ax = axes[signals.index(name), 0]
                line, = ax.plot(res.time, res[name], label=f"model{tag}")
                ax.plot(exp.time, exp.values[j], ".", color=line.get_color(), ms=3,
                        label=f"data{tag}")
        for ax, name in zip(axes[:, 0], signals, strict=True):
            unit = self.result.unit(name)
            ax.set_ylabel(f"{name} [{unit}]" if unit else name)
            ax.grid(True, alpha=0.3)
            ax.legend(loc="best", fontsize="small")
        axes[-1, 0].set_xlabel("time [s]")
        fig.tight_layout()
        if filename is not None:
            fig.savefig(filename)
        return fig

    def __repr__(self):
        est = ", ".join(f"{n}={v:.6g}" for n, v in self.parameters.items())
        return f"<FitResult {est} ({self.status}, {self.iterations} iterations)>"


def fit(model, data, parameters, *, inputs=None, overrides=None, weights=None, bounds=None,
        scale=None, start_time=0.0, method="single_shooting", intervals=10,
        hessian="gauss-newton", sensitivity="forward", integrator=None, rtol=1e-8,
        atol=1e-10, max_steps=100000, tol=1e-8, max_iter=100, confidence=0.95,
        rank_tol=1e-6, check_identifiability=True, ipopt_options=None, verbose=False):
    """Estimate parameters (and fixed start values) by weighted least squares.

    Parameters
    ----------
    model : Model or ReducedModel
    data : dict or list of dict
        One experiment ``{"time": t, "mass.s": y, ...}`` or a list of them; each has its own
        (possibly irregular, sparse) time grid and any model variables as signals.
    parameters : list of str or dict of str -> float
        Names to estimate (parameters or fixed start values, e.g. ``"mass.s"``), or names
        with initial guesses (default: the model's values). Estimated start values are
        shared by all experiments.
    inputs : dict or list of dict, optional
        Top-level inputs as in :func:`~acausal.simulate`, for all experiments or one each.
    overrides : dict or list of dict, optional
        Known parameter and start values differing from the model's, for all experiments or
        one dict per experiment (e.g. each experiment's initial position).
    weights : dict of str -> float or array, optional
        Residual weight per signal (``1/sigma`` of its noise)
        default 1.
    bounds : dict of str -> (lower, upper), optional
        Default: the declared ``min``/``max``
        ``None`` means unbounded. Bound parameters
        that depend on the estimated ones are kept within their own ``min``/``max`` by
        constraints (IPOPT's), whatever these bounds.
    scale : dict of str -> float, optional
        Typical magnitude of each unknown (default ``|guess|``, else its nominal, else 1);
        IPOPT works on ``theta / scale``.
    start_time : float or list of float
        Start of each experiment [s]
        samples must not precede it.
    method : {"single_shooting", "multiple_shooting"}
    intervals : int
        Shooting intervals per experiment for multiple shooting.
    hessian : {"gauss-newton", "limited-memory"}
        ``J^T J`` from exact sensitivities, or IPOPT's L-BFGS on the exact gradient.
    sensitivity : {"forward", "adjoint"}
        How casadi differentiates through the integrator. Forward suits few parameters;
        adjoint with ``hessian="limited-memory"`` needs one backward sweep per gradient.
    integrator : str, optional
        casadi integrator plugin (default cvodes for ODEs, idas for DAEs).
    rtol, atol, max_steps
        Integrator settings.
    tol, max_iter
        IPOPT settings
        ``ipopt_options`` passes any other (without the ``ipopt.`` prefix).
    confidence : float
        Level of the confidence intervals.
    rank_tol : float
        Singular values of the relative sensitivity matrix below ``rank_tol`` times the
        largest count as zero.
    check_identifiability : bool
        Check the rank before solving (at the guess) and after (at the solution).

    Returns
    -------
    FitResult

    Raises
    ------
    ParameterError
        Unknown parameter names, guesses outside bounds, bad options.
    DataError
        Data names that are not model variables, non-finite data, mismatched lengths.
    IdentifiabilityError
        The sensitivities are rank-deficient
        names the parameters involved.
    OptimizationError
        IPOPT failed
        gives its status and what to try.
    """
    _check_choice("method", method, ("single_shooting", "multiple_shooting"))
    _check_choice("hessian", hessian, ("gauss-newton", "limited-memory"))
    _check_choice("sensitivity", sensitivity, ("forward", "adjoint"))
    t_start = _time.perf_counter()
    rm = reduced_model(model)
    if rm.nx == 0:
        raise ModelError(f"{rm.name} has no states: nothing to integrate")
    unknowns = _Unknowns(rm, parameters, bounds, scale)
    _refuse_timed_unknowns(rm, unknowns.names)
    exps = _experiments(rm, data, weights)
    runs = _fit_runs(rm, unknowns, exps, inputs, overrides, start_time,
                     _integrator_options(rm, integrator, rtol, atol, max_steps))
    problem = _FitProblem(rm, unknowns, exps, runs, sensitivity)
    if check_identifiability:
        problem.check_guess(rank_tol)
    sol, stats, simulations = problem.solve(
        method, intervals, hessian, sensitivity,
        # A least-squares fit starts from a guess whose bounds (c >= 0) are rarely active:
        # a small initial barrier parameter keeps IPOPT's first steps close to
        # Gauss-Newton's (10-mass chain, 10 stiffnesses: 10 instead of 14 evaluations).
        _ipopt_options(tol, max_iter, verbose, hessian,
                       {"mu_init": 1e-4, **(ipopt_options or {})}), max_iter)
    return problem.result(sol, stats, simulations, confidence,
                          rank_tol if check_identifiability else 0.0, method, t_start)


def _experiments(rm, data, weights):
    """The experiments of fit()'s ``data``, checked against the model and the weights."""
    datas = [data] if isinstance(data, Mapping) else list(data)
    if not datas:
        raise DataError("no experiments in data")
    n_exp = len(datas)
    weights = dict(weights or {})
    exps = [_Experiment(rm, k if n_exp > 1 else None, d, weights) for k, d in enumerate(datas)]
    measured = {s for e in exps for s in e.signals}
    extra = set(weights) - measured
    if extra:
        raise DataError(f"weights given for {sorted(extra)}, which are not in the data")
    return exps


def _fit_runs(rm, unknowns, exps, inputs, overrides, start_time, integrator):
    """One :class:`_Run` per experiment, from its start time to its last sample, its
    initial system solved once; ``integrator`` is the (plugin, options) of them all."""
    plugin, opts = integrator
    n_exp = len(exps)
    starts = start_time if np.ndim(start_time) else [start_time] * n_exp
    if len(starts) != n_exp:
        raise DataError(f"start_time: got {len(starts)} values for {n_exp} experiments")
    runs = []
    for exp, inp, ov, t0 in zip(exps, _per_experiment(inputs, n_exp, "inputs"),
                                _per_experiment(overrides, n_exp, "overrides"), starts,
                                strict=True):
        clash = set(ov or {}) & set(unknowns.names)
        if clash:
            raise ParameterError(f"{sorted(clash)} are estimated and cannot also be given in "
                                 "overrides")
        if exp.time[0] < t0:
            raise DataError(f"{exp.where}: first sample at t={exp.time[0]:g} precedes the "
                            f"start time {t0:g}")
        t_end = max(exp.time[-1], t0 + 1e-9 * max(1.0, abs(t0)))
        run = _Run(rm, t0, t_end, inp, ov, plugin, opts)
        run.check_initial()
        runs.append(run)
    return runs


class _FitProblem:
    """fit()'s least-squares problem over the scaled unknowns ``theta``: the weighted
    residuals of every experiment by single shooting (the statistics are computed from
    them) or multiple shooting, the NLP IPOPT solves, and the :class:`FitResult`."""

    def __init__(self, rm, unknowns, exps, runs, sensitivity):
        self.rm, self.unknowns, self.exps, self.runs = rm, unknowns, exps, runs
        self.theta = ca.MX.sym("theta", len(unknowns))
        # Single shooting residuals: the NLP's objective, and the Jacobian of the statistics.
        self.r_ss = ca.vertcat(*[self.residuals(run, exp, None, run.boundaries(1))[0]
                                 for run, exp in zip(runs, exps, strict=False)])
        self.ad = {"ad_weight": 0.0 if sensitivity == "forward" else 1.0,
                   "ad_weight_sp": 0.0 if sensitivity == "forward" else 1.0}
        # One cached simulation with sensitivities serves the rank check at the guess,
        # IPOPT's objective, gradient and Hessian at each iterate (single shooting) and the
        # statistics at the solution. Forward: the sensitivity equations integrated as
        # states (ForwardSensitivities), adjoint: casadi's reverse mode.
        if sensitivity == "forward":
            parts = [self.sensitivity_residuals(run, exp)
                     for run, exp in zip(runs, exps, strict=True)]
            RJ = ca.Function("residuals_jac", [self.theta],
                             [ca.vertcat(*[r for r, _ in parts]),
                              ca.vertcat(*[J for _, J in parts])])
        else:
            R_ss = ca.Function("residuals", [self.theta], [self.r_ss], self.ad)
            RJ = R_ss.factory("residuals_jac", ["i0"], ["o0", "jac:o0:i0"])
        self.RJ_ss = _LastPoint(RJ)
        self.x0s = unknowns.guess / unknowns.scale

    def residuals(self, run, exp, starts_k=None, bounds_k=None):
        """The weighted residuals of one experiment (a column) and the states at the ends
        of its segments ``bounds_k``; ``starts_k``: multiple shooting's node states."""
        p, s = self.unknowns.vectors(self.theta, run.p_num, run.s_num)
        times, inverse = np.unique(exp.time, return_inverse=True)
        X, Z, ends, _ = run.shoot(p, s, bounds_k, times, starts_k)
        rows = ca.vertcat(*[self.rm.vars[i] for i in exp.index])
        Y = _evaluate(run.dynamics.point_function(rows), times, X, Z, p)[:, inverse.tolist()]
        r = (Y - ca.DM(exp.values)) * ca.DM(exp.weights)
        return ca.vec(r.T), ends

    def sensitivity_residuals(self, run, exp):
        """The weighted residuals of one experiment (a column) and their Jacobian with
        respect to the scaled unknowns, from its forward sensitivity system."""
        unknowns, theta = self.unknowns, self.theta
        p, s = unknowns.vectors(theta, run.p_num, run.s_num)
        x0, z0 = run.initial(p, s)
        S0, Sz0 = ca.jacobian(x0, theta), ca.jacobian(z0, theta)
        sens = ForwardSensitivities(run.dynamics, unknowns.parameter_jacobian(len(run.p_num)),
                                    run.plugin, run.opts)
        times, inverse = np.unique(exp.time, return_inverse=True)
        X, Z, SX, SZ = sens.shoot(x0, z0, S0, Sz0, p, run.boundaries(1), times)
        if times[0] <= run.t0:
            X, Z = ca.horzcat(x0, X), ca.horzcat(z0, Z)
            SX, SZ = ca.horzcat(ca.vec(S0), SX), ca.horzcat(ca.vec(Sz0), SZ)
        rows = ca.vertcat(*[self.rm.vars[i] for i in exp.index])
        Y, D = sens.outputs(rows).map(len(times))(ca.DM(times).T, X, Z,
                                                  ca.repmat(p, 1, len(times)), SX, SZ)
        Y, D = Y[:, inverse.tolist()], D[:, inverse.tolist()]
        r = (Y - ca.DM(exp.values)) * ca.DM(exp.weights)
        n = len(unknowns)
        # D's column k stacks (dy_i/dtheta)^T signal by signal; r runs signal by signal.
        J = ca.vertcat(*[D[i * n:(i + 1) * n, :].T * ca.repmat(ca.DM(w), 1, n)
                         for i, w in enumerate(exp.weights)])
        return ca.vec(r.T), J

    def check_guess(self, rank_tol):
        """Raise IdentifiabilityError when the sensitivities at the guess are
        rank-deficient."""
        unknowns = self.unknowns
        r0, J0 = (np.array(a) for a in self.RJ_ss(self.x0s))
        _check_rank(J0 / unknowns.scale, unknowns.guess, unknowns, rank_tol, "initial guess")

    def _multiple_shooting(self, intervals, lbw, ubw):
        """The NLP's variables (theta and every experiment's node states, scaled), its
        residuals and continuity constraints, its start point and bounds."""
        rm, theta, x0s = self.rm, self.theta, self.x0s
        w_parts, g_parts, r_parts = [theta], [], []
        w0, lo, hi = [x0s], [lbw], [ubw]
        for run, exp in zip(self.runs, self.exps, strict=False):
            bk = run.boundaries(intervals)
            n_nodes = len(bk) - 2
            S = ca.MX.sym(f"nodes_{len(w_parts)}", rm.nx, n_nodes)
            # Node states start on the trajectory of the initial guess.
            nodes, xs = _node_guess(run, self.unknowns, x0s, bk)
            starts_k = [S[:, j] * ca.DM(xs) for j in range(n_nodes)]
            r, ends = self.residuals(run, exp, starts_k, bk)
            r_parts.append(r)
            g_parts += [(ends[j] - starts_k[j]) / ca.DM(xs) for j in range(n_nodes)]
            w_parts.append(ca.vec(S))
            w0.append((nodes / xs[:, None]).T.ravel())
            lo.append(np.full(S.numel(), -np.inf))
            hi.append(np.full(S.numel(), np.inf))
        wvec = ca.vertcat(*w_parts)
        r_nlp = ca.vertcat(*r_parts)
        g = ca.vertcat(*g_parts) if g_parts else ca.MX(0, 1)
        return wvec, r_nlp, g, np.concatenate(w0), np.concatenate(lo), np.concatenate(hi)

    def _nlp(self, method, intervals):
        """The NLP (objective 0.5 * |r|**2), its residual function, start point and
        bounds: ``(nlp, R, args)``."""
        unknowns, theta = self.unknowns, self.theta
        lbw, ubw = unknowns.lower / unknowns.scale, unknowns.upper / unknowns.scale
        if method == "multiple_shooting":
            wvec, r_nlp, g, w0, lbw, ubw = self._multiple_shooting(intervals, lbw, ubw)
        else:
            wvec, r_nlp, g, w0 = theta, self.r_ss, ca.MX(0, 1), self.x0s
        g_bind, lb_bind, ub_bind = _binding_constraints(self.rm, unknowns, self.runs, theta)
        lbg = np.concatenate([np.zeros(g.numel()), lb_bind])
        ubg = np.concatenate([np.zeros(g.numel()), ub_bind])
        g = ca.vertcat(g, g_bind)
        R = ca.Function("nlp_residuals", [wvec], [r_nlp], self.ad)
        nlp = {"x": wvec, "f": 0.5 * ca.sumsqr(R(wvec)), "g": g}
        return nlp, R, {"x0": w0, "lbx": lbw, "ubx": ubw, "lbg": lbg, "ubg": ubg}

    def solve(self, method, intervals, hessian, sensitivity, nlp_opts, max_iter):
        """Run IPOPT: ``(sol, stats, model evaluations)``."""
        nlp, R, args = self._nlp(method, intervals)
        wvec, g = nlp["x"], nlp["g"]
        pp = ca.MX.sym("p", 0)
        single = method == "single_shooting"
        cached = hessian == "gauss-newton" or sensitivity == "forward"
        if cached:
            # IPOPT asks for the objective, gradient and Hessian at the same point; one
            # cached simulation with sensitivities serves them all.
            RJ = self.RJ_ss if single else _LastPoint(
                R.factory("nlp_residuals_jac", ["i0"], ["o0", "jac:o0:i0"]))
            rr, J = RJ(wvec)
            if single:
                nlp["f"] = 0.5 * ca.sumsqr(rr)
            nlp_opts["grad_f"] = ca.Function("nlp_grad_f", [wvec, pp], [0.5 * ca.sumsqr(rr),
                                                                       J.T @ rr],
                                             ["x", "p"], ["f", "grad_f_x"])
            if hessian == "gauss-newton":
                lam_f = ca.MX.sym("lam_f")
                lam_g = ca.MX.sym("lam_g", g.numel())
                # Generalized Gauss-Newton: curvature of the residuals and constraints
                # dropped.
                nlp_opts["hess_lag"] = ca.Function(
                    "nlp_hess_l", [wvec, pp, lam_f, lam_g], [ca.triu(lam_f * (J.T @ J))],
                    ["x", "p", "lam_f", "lam_g"], ["triu_hess_gamma_x_x"])
        sol, stats = _run_ipopt("fit", nlp, nlp_opts, args,
                                f"fit of {', '.join(self.unknowns.names)}", max_iter)
        # Model evaluations besides the cached single-shooting ones (counted by result()):
        # objective, gradient and (multiple shooting) constraint calls.
        simulations = 0 if single and cached else int(stats.get("n_call_nlp_f", 0))
        if not single:
            simulations += (int(stats.get("n_call_nlp_g", 0))
                            + int(stats.get("n_call_nlp_jac_g", 0)))
        simulations += (RJ.evaluations if cached and not single else 0 if cached else
                        int(stats.get("n_call_nlp_grad_f", 0)))
        return sol, stats, simulations

    def result(self, sol, stats, simulations, confidence, rank_tol, method, t_start):
        """The :class:`FitResult` of IPOPT's solution ``sol``: the estimates, their
        statistics from the single-shooting sensitivities, predictions and results."""
        unknowns = self.unknowns
        ws = np.array(sol["x"]).ravel()
        est = ws[:len(unknowns)] * unknowns.scale
        r, Js = (np.array(a) for a in self.RJ_ss(ws[:len(unknowns)]))
        r = r.ravel()
        J = Js / unknowns.scale
        sv = _check_rank(J, est, unknowns, rank_tol, "solution")
        fitted = [partial(_simulate_fitted, run, unknowns, ws[:len(unknowns)])
                  for run in self.runs]
        return FitResult(
            parameters=unknowns.overrides(est), parameter_names=unknowns.names,
            confidence=confidence, residuals=r, cost=0.5 * float(r @ r), jacobian=J,
            singular_values=sv, predictions=_predictions(self.exps, r),
            status=stats["return_status"], success=bool(stats.get("success", True)),
            iterations=int(stats["iter_count"]),
            simulations=simulations + self.RJ_ss.evaluations, stats=stats, method=method,
            time=_time.perf_counter() - t_start, _experiments=self.exps,
            _fitted_runs=fitted)


def _simulate_fitted(run, unknowns, theta_scaled):
    """The Result of ``run`` with the fitted scaled unknowns ``theta_scaled``."""
    p_fit, s_fit = unknowns.vectors(ca.DM(theta_scaled), run.p_num, run.s_num)
    return run.result(ca.evalf(p_fit), ca.evalf(s_fit))


def _predictions(exps, r):
    """Per experiment, each signal's model value at its samples, from the residuals."""
    predictions, k = [], 0
    for exp in exps:
        n = exp.values.size
        rk = r[k:k + n].reshape(exp.values.shape)
        k += n
        with np.errstate(invalid="ignore", divide="ignore"):
            model_vals = np.where(exp.weights > 0, rk / exp.weights + exp.values, np.nan)
        predictions.append(dict(zip(exp.signals, model_vals, strict=False)))
    return predictions


def _node_guess(run, unknowns, x0s, bounds):
    """Multiple shooting's node states on the trajectory of the initial guess ``x0s`` (the
    states at the inner boundaries of the segments ``bounds``) and their scale (each
    state's largest magnitude, else 1): ``(nodes (nx, n), scale (nx,))``."""
    rm = run.rm
    n_nodes = len(bounds) - 2
    if not n_nodes:
        return np.zeros((rm.nx, 0)), np.ones(rm.nx)
    pg, sg = unknowns.vectors(ca.DM(x0s), run.p_num, run.s_num)
    _, _, ends_num, _ = run.shoot(pg, sg, bounds, np.zeros(0))
    nodes = np.array(ca.evalf(ca.horzcat(*ends_num[:-1]))).reshape(rm.nx, n_nodes)
    mag = np.max(np.abs(nodes), axis=1)
    return nodes, np.where(mag > 0, mag, 1.0)


def _check_rank(J, theta, unknowns, rank_tol, where):
    """SVD of the relative sensitivities; raise IdentifiabilityError when rank-deficient."""
    mag = np.where(theta != 0, np.abs(theta), unknowns.scale)
    Jr = J * mag
    if not np.all(np.isfinite(Jr)):
        raise OptimizationError(f"the sensitivities at the {where} are not finite; the model "
                                "could not be integrated there", "Invalid_Number", {})
    # The full V (the null space) is needed only with fewer residuals than unknowns.
    _, sv, vt = np.linalg.svd(Jr, full_matrices=Jr.shape[0] < Jr.shape[1])
    sv_full = np.zeros(len(unknowns))
    sv_full[:len(sv)] = sv
    if rank_tol <= 0:
        return sv_full
    smax = sv_full[0]
    rank = int(np.sum(sv_full > rank_tol * smax)) if smax > 0 else 0
    if rank == len(unknowns):
        return sv_full
    null = vt[rank:]
    involved, directions = [], []
    for v in null:
        v = v / np.max(np.abs(v)) * (1 if v[np.argmax(np.abs(v))] > 0 else -1)
        d = {n: float(c) for n, c in zip(unknowns.names, v, strict=True) if abs(c) > 0.05}
        directions.append(d)
        involved += [n for n in d if n not in involved]
    combos = "; ".join(" + ".join(f"{c:.3g}*d({n})/{n}" for n, c in d.items())
                       for d in directions)
    raise IdentifiabilityError(
        f"the data do not determine {', '.join(involved)}: the sensitivities at the {where} "
        f"have rank {rank} of {len(unknowns)} (relative tolerance {rank_tol:g}); the "
        f"response does not change along {combos}. Fix {len(unknowns) - rank} of them at "
        "known values, or add an experiment that excites them (e.g. a known input)",
        involved, directions, sv_full)


# -- optimize --------------------------------------------------------------------------------

class OptimizeResult:
    """Outcome of :func:`optimize`.

    Attributes
    ----------
    parameters : dict of str -> float
        The optimal values.
    objective : float
    constraints : list of numpy.ndarray
        Each constraint's values at the solution (one value, or one per path point).
    result : Result
        The model simulated with the optimal parameters.
    status, success, iterations, simulations, stats
        As in :class:`FitResult`.
    """

    def __init__(self, **kw):
        self.__dict__.update(kw)

    def __repr__(self):
        est = ", ".join(f"{n}={v:.6g}" for n, v in self.parameters.items())
        return (f"<OptimizeResult {est}, objective {self.objective:.6g} ({self.status}, "
                f"{self.iterations} iterations)>")


def optimize(model, objective, parameters, constraints=(), *, stop_time, start_time=0.0,
             bounds=None, scale=None, inputs=None, overrides=None, intervals=None,
             path_points=4, hessian="limited-memory", integrator=None, rtol=1e-8,
             atol=1e-10, max_steps=100000, tol=1e-8, max_iter=200, ipopt_options=None,
             verbose=False):
    """Optimize parameters for an objective written in model variables.

    Parameters
    ----------
    model : Model or ReducedModel
    objective : Term
        :func:`integral` and :func:`terminal` terms, combined with ``+`` and numbers.
    parameters : list of str or dict of str -> float
        Names to optimize (parameters or fixed start values), optionally with guesses.
    constraints : sequence of Term
        :func:`path` (at every path point), :func:`terminal` and :func:`integral` terms with
        ``lower``/``upper`` bounds.
    stop_time, start_time : float
        Horizon [s].
    bounds, scale : dict, optional
        As in :func:`fit`.
    inputs, overrides : dict, optional
        Top-level inputs and known parameter/start values, as in :func:`~acausal.simulate`.
    intervals : int, optional
        Multiple-shooting intervals (1 = single shooting). Default: single shooting, or
        20 intervals with :func:`path` constraints (imposed at ``path_points`` per
        interval). Single shooting converges from poor guesses on stable systems (the
        oscillator's optimal damping from d = 0.1: 13 iterations, where 20 intervals with
        the limited-memory Hessian did not converge in 200); give intervals for unstable
        ones.
    path_points : int
        Points per interval at which path constraints are imposed (interval ends included).
    hessian : {"limited-memory", "exact"}
        IPOPT's L-BFGS, or exact second-order sensitivities through the integrator.
    integrator, rtol, atol, max_steps, tol, max_iter, ipopt_options, verbose
        As in :func:`fit`.

    Returns
    -------
    OptimizeResult
    """
    if intervals is None:
        intervals = 20 if any(getattr(c, "kind", None) == "path" for c in constraints) else 1
    objective_terms, constraints = _optimization_terms(
        objective, constraints, hessian, start_time, stop_time, intervals, path_points)
    t_start = _time.perf_counter()
    rm = reduced_model(model)
    if rm.nx == 0:
        raise ModelError(f"{rm.name} has no states: nothing to integrate")
    unknowns = _Unknowns(rm, parameters, bounds, scale)
    _refuse_timed_unknowns(rm, unknowns.names)
    v = Variables(rm)
    all_terms = objective_terms + constraints
    integrands = [t.symbolic(v) for t in all_terms if t.kind == "integral"]
    quad = ca.vertcat(*integrands) if integrands else ca.SX(0, 1)
    plugin, opts = _integrator_options(rm, integrator, rtol, atol, max_steps)
    run = _Run(rm, start_time, stop_time, inputs, overrides, plugin, opts, quad)
    run.check_initial()
    clash = set(overrides or {}) & set(unknowns.names)
    if clash:
        raise ParameterError(f"{sorted(clash)} are optimized and cannot also be given in "
                             "overrides")
    problem = _OptimizeProblem(run, unknowns, v, objective_terms, constraints,
                               int(intervals), int(path_points))
    sol, stats = problem.solve(_ipopt_options(tol, max_iter, verbose, hessian, ipopt_options),
                               max_iter)
    return problem.result(sol, stats, t_start)


def _optimization_terms(objective, constraints, hessian, start_time, stop_time, intervals,
                        path_points):
    """optimize()'s arguments checked: the objective's terms and the list of constraints."""
    _check_choice("hessian", hessian, ("limited-memory", "exact"))
    if not stop_time > start_time:
        raise ParameterError(f"stop_time ({stop_time}) must be greater than start_time "
                             f"({start_time})")
    if int(intervals) < 1 or int(path_points) < 1:
        raise ParameterError("intervals and path_points must be at least 1")
    objective_terms = _as_terms(objective)
    for t in objective_terms:
        if t.kind == "path":
            raise ParameterError(f"{t!r} is a constraint; objectives take integral() and "
                                 "terminal() terms")
    constraints = list(constraints)
    for c in constraints:
        if not isinstance(c, Term) or isinstance(c, _Sum):
            raise ParameterError(f"constraint {c!r} must be one path(), terminal() or "
                                 "integral() term")
        if c.lower == -np.inf and c.upper == np.inf:
            raise ParameterError(f"constraint {c!r} has no lower or upper bound")
    return objective_terms, constraints


class _OptimizeProblem:
    """optimize()'s NLP: the horizon of ``run`` in ``intervals`` multiple-shooting
    intervals (the unknowns and the node states as variables), the objective's and the
    constraints' terms evaluated at ``path_points`` points per interval (integrals as
    quadratures), continuity and binding constraints; and the :class:`OptimizeResult`."""

    def __init__(self, run, unknowns, v, objective_terms, constraints, intervals,
                 path_points):
        self.run, self.unknowns = run, unknowns
        self.objective_terms, self.constraints = objective_terms, constraints
        self._shooting(intervals, path_points)
        self._terms(v, objective_terms + constraints)
        self._constraints()

    def _shooting(self, intervals, path_points):
        """The NLP's variables ``wvec`` and start ``w0``, and the shot trajectory: states
        at the path points, the segments' ends, the quadratures."""
        run, unknowns = self.run, self.unknowns
        rm = run.rm
        bk = run.boundaries(intervals)
        self.times = times = np.unique(np.concatenate(
            [[run.t0]] + [np.linspace(a, b, path_points + 1)[1:]
                          for a, b in zip(bk[:-1], bk[1:], strict=False)]))
        self.theta = theta = ca.MX.sym("theta", len(unknowns))
        self.x0s = x0s = unknowns.guess / unknowns.scale
        self.n_nodes = n_nodes = len(bk) - 2
        p, s = unknowns.vectors(theta, run.p_num, run.s_num)
        self.p = p
        if n_nodes:
            nodes, self.xs = _node_guess(run, unknowns, x0s, bk)
            S = ca.MX.sym("nodes", rm.nx, n_nodes)
            self.starts = [S[:, j] * ca.DM(self.xs) for j in range(n_nodes)]
            self.wvec = ca.vertcat(theta, ca.vec(S))
            self.w0 = np.concatenate([x0s, (nodes / self.xs[:, None]).T.ravel()])
        else:
            self.starts, self.wvec, self.w0 = None, theta, x0s
        self.X, self.Z, self.ends, self.Q = run.shoot(p, s, bk, times, self.starts)

    def _terms(self, v, all_terms):
        """Every term's expression of the NLP variables (``lookup``, objective terms first)
        and the objective ``f``."""
        run = self.run
        exprs = [t.symbolic(v) for t in all_terms if t.kind != "integral"]
        pf = run.dynamics.point_function(ca.vertcat(*exprs)) if exprs else None
        P = _evaluate(pf, self.times, self.X, self.Z, self.p) if pf is not None else None
        lookup, qk, ek = [], 0, 0
        for t in all_terms:
            if t.kind == "integral":
                lookup.append(self.Q[qk])
                qk += 1
            elif t.kind == "terminal":
                lookup.append(P[ek, -1])
                ek += 1
            else:
                lookup.append(ca.vec(P[ek, :]))
                ek += 1
        self.lookup = lookup
        n = len(self.objective_terms)
        self.f = sum(t.weight * e for t, e in zip(self.objective_terms, lookup[:n], strict=False))

    def _constraints(self):
        """The constraints ``g`` and their bounds: continuity at the nodes, the
        constraint terms, the bound parameters' limits."""
        rm, n_nodes = self.run.rm, self.n_nodes
        g_parts, lbg, ubg = [], [], []
        if n_nodes:
            for j in range(n_nodes):
                g_parts.append((self.ends[j] - self.starts[j]) / ca.DM(self.xs))
            lbg.append(np.zeros(rm.nx * n_nodes))
            ubg.append(np.zeros(rm.nx * n_nodes))
        for c, e in zip(self.constraints, self.lookup[len(self.objective_terms):], strict=False):
            g_parts.append(e)
            lbg.append(np.full(e.numel(), c.lower))
            ubg.append(np.full(e.numel(), c.upper))
        g_bind, lb_bind, ub_bind = _binding_constraints(rm, self.unknowns, [self.run],
                                                        self.theta)
        g_parts.append(g_bind)
        lbg.append(lb_bind)
        ubg.append(ub_bind)
        self.g = ca.vertcat(*g_parts) if g_parts else ca.MX(0, 1)
        self.lbg, self.ubg = lbg, ubg

    def solve(self, nlp_opts, max_iter):
        """Run IPOPT: ``(sol, stats)``."""
        unknowns, w0, x0s = self.unknowns, self.w0, self.x0s
        nlp = {"x": self.wvec, "f": self.f, "g": self.g}
        lbw = np.concatenate([unknowns.lower / unknowns.scale,
                              np.full(len(w0) - len(x0s), -np.inf)])
        ubw = np.concatenate([unknowns.upper / unknowns.scale,
                              np.full(len(w0) - len(x0s), np.inf)])
        lbg, ubg = self.lbg, self.ubg
        return _run_ipopt("optimize", nlp, nlp_opts,
                          {"x0": w0, "lbx": lbw, "ubx": ubw,
                           "lbg": np.concatenate(lbg) if lbg else 0,
                           "ubg": np.concatenate(ubg) if ubg else 0},
                          f"optimization of {', '.join(unknowns.names)}", max_iter)

    def result(self, sol, stats, t_start):
        """The :class:`OptimizeResult` of IPOPT's solution ``sol``."""
        run, unknowns = self.run, self.unknowns
        ws = np.array(sol["x"]).ravel()
        est = ws[:len(unknowns)] * unknowns.scale
        values = unknowns.overrides(est)
        cons_fun = ca.Function("constraints", [self.wvec],
                               self.lookup[len(self.objective_terms):])
        cons = [np.array(c).ravel() for c in cons_fun.call([ws])] if self.constraints else []
        return OptimizeResult(
            parameters=values, objective=float(sol["f"]), constraints=cons,
            result=run.result(*(ca.evalf(a) for a in unknowns.vectors(
                ca.DM(ws[:len(unknowns)]), run.p_num, run.s_num))),
            status=stats["return_status"], success=bool(stats.get("success", True)),
            iterations=int(stats["iter_count"]), simulations=_simulation_count(stats),
            stats=stats, time=_time.perf_counter() - t_start)
