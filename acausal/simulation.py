"""Native simulation with casadi's SUNDIALS integrators, with time and state events.

Event handlers
--------------
A component whose events are not written as equations (an imported Model Exchange FMU,
:class:`acausal.fmi.import_.FMUEvents`) takes part in the hybrid simulation through event
handlers, returned by its method ``event_handlers()``. Its zero crossings are ordinary
``event()`` conditions of the component; the handler is told about every event. A handler
has

- ``name`` (for messages), ``variables`` (names of reported variables it is given),
  ``states`` (names of the states it may re-initialize), ``parameters`` (names);
- ``start(t0, tf, parameters)``: at the start of every run, before the model is
  initialized, with the values of ``parameters``;
- ``next_time_event()``: its next time event (float) or None, read after ``start`` and
  after every event;
- ``handle_event(t, values)``: at every iteration of the event iteration of every event
  (and of the initial one), with the current ``variables``; returns None when it did
  nothing, else the values of its ``states`` after the event (another iteration follows,
  so that the model sees what the handler changed);
- ``completed_step(t, values)``: at every accepted output point; True asks for an event
  there;
- ``stop_requested``: True ends the run at the current instant (the result stops there);
- ``stop()``: at the end of the run.

A model with handlers is simulated on the hybrid path, and its variables are evaluated
during the run (a handler's component may hold discrete state that the lazy evaluation
after the run would not see).
"""

import re

import casadi as ca
import numpy as np

from .compiled import compiled_dae
from .errors import InitializationError, ParameterError, SimulationError
from .events import (
    ChatterGuard,
    InconsistentModes,
    consistent_conditions,
    relation_ties,
    rounded_relations,
)
from .inputs import InputSignals
from .integrator_oracle import JacobianOracle
from .progress import DELAY, progress
from .reduced import reduced_model
from .result import Result
from .services import Numeric, keep
from .solver_messages import failure_time, recording

__all__ = ["simulate"]

#: Event instants are located to this fraction of the output interval.
EVENT_TIME_TOL = 1e-10
#: Event iterations at one instant before giving up (chattering or inconsistent modes).
MAX_EVENT_ITERATIONS = 50
#: Output intervals integrated by one solver run between events.
WINDOW = 50
#: Integrators kept per reduced model and inputs (by plugin, tolerances, horizon, grid).
MAX_CACHED_INTEGRATORS = 16
#: Sets of constant inputs whose set-up is kept per reduced model.
MAX_CACHED_SETUPS = 4
#: A mode-dependent linear block whose Jacobian has a reciprocal condition number below
#: this is singular in the current mode.
SINGULAR_RCOND = 1e-12


class _Setup:
    """What runs of one reduced model with the same inputs share: the scaled dynamics, the
    hybrid model's functions and the integrators by their settings. Kept on the reduced
    model, so that a repeated run, a sweep or a fit does not rebuild them: casadi takes
    about as long to set up an integrator as to integrate a mid-size model for a second.
    """

    def __init__(self, rm, u_expr):
        self.u_expr = u_expr
        # The solver integrates x / nominal, so that its absolute tolerance is relative to
        # each state's nominal size (a 1e-4 rad twist next to a 380 rad shaft angle).
        self.nominal = rm.services.state_nominals
        ode, alg = rm.ode, rm.alg
        if rm.u.numel():
            ode, alg = (ca.substitute(e, rm.u, u_expr) for e in (ode, alg))
        # ... in an order in which the sparse LU of the Newton matrix fills in little (a
        # structural property of the reduced model, as its BLT: computed once for it).
        jacobian = rm.services.jacobian
        self.order, self.position = jacobian.order, jacobian.position
        self.scaled = not np.all(self.nominal == 1.0)
        self.reordered = not np.array_equal(self.order, np.arange(rm.nx))
        if not self.scaled:
            # The states' own symbols in the solver's order: nothing to substitute.
            order = self.order.tolist()
            self.xi, self.ode, self.alg = ((rm.x[order], ode[order], alg) if self.reordered
                                           else (rm.x, ode, alg))
        else:
            self.xi = ca.SX.sym("xi", rm.nx)
            nominal = ca.DM(self.nominal)
            x = nominal * self.xi[self.position.tolist()]
            self.ode = (ca.substitute(ode, rm.x, x) / nominal)[self.order.tolist()]
            self.alg = ca.substitute(alg, rm.x, x)
        # Without inputs nothing to evaluate (a Function costs a small model's set-up).
        self.u_fun = ca.Function("u", [rm.t], [u_expr]) if rm.u.numel() else None
        self._jacobian = None      # the solver's Jacobian blocks, see jacobian()
        self.hybrid = None         # the hybrid functions, built by the first hybrid run
        self.vars_fun = None       # the reported variables at one point, built on demand
        self.integrators = {}
        self._seen = {}

    def jacobian(self, rm):
        """The Jacobian of the solver's dynamics through the reduced model's
        :class:`~acausal.structure.paths.PathJacobian`, as the blocks ``[d ode/dxi,
        d alg/dxi, d ode/dz, d alg/dz]`` (expressions of t, xi, z, p, d), or None without
        one (then casadi's own costs no more). Built once."""
        blocks = rm.services.jacobian.path_blocks
        if blocks is None:
            return None
        if self._jacobian is None:
            jo, ja = blocks
            if rm.u.numel():
                jo, ja = (ca.substitute(e, rm.u, self.u_expr) for e in (jo, ja))
            nx = rm.nx
            ode_x, ode_z, alg_x, alg_z = jo[:, :nx], jo[:, nx:], ja[:, :nx], ja[:, nx:]
            if self.scaled:
                # xi = x / nominal (in solver order): rows of rates / nominal, columns of
                # x * nominal.
                x = ca.DM(self.nominal) * self.xi[self.position.tolist()]
                inverse, nominal = ca.diag(ca.DM(1.0 / self.nominal)), ca.diag(
                    ca.DM(self.nominal))
                ode_x, ode_z, alg_x, alg_z = (ca.substitute(e, rm.x, x) for e in (
                    ca.mtimes([inverse, ode_x, nominal]), ca.mtimes(inverse, ode_z),
                    ca.mtimes(alg_x, nominal), alg_z))
            order = self.order.tolist()
            self._jacobian = [ode_x[order, order], alg_x[:, order], ode_z[order, :], alg_z]
        return self._jacobian

    def seen(self, key):
        """Whether ``key`` was asked about before (then True; remembered for the next)."""
        if key in self._seen:
            return True
        keep(self._seen, key, True, MAX_CACHED_INTEGRATORS)
        return False

    def integrator(self, key, make):
        """The integrator cached under ``key``, made by ``make()`` the first time."""
        fun = self.integrators.get(key)
        if fun is None:
            fun = keep(self.integrators, key, make(), MAX_CACHED_INTEGRATORS)
        return fun


#: casadi's integrator plugins that take a Jacobian from their DAE's factory.
SUNDIALS = ("cvodes", "idas")


def _setup(rm, signals):
    """The cached :class:`_Setup` of ``rm`` for these :class:`~acausal.inputs.InputSignals`
    (constants: cached by value; tables and functions: built for the run)."""
    key = signals.key()
    if key is None:
        return _Setup(rm, signals.expression(rm.t))
    return rm.services.cached("simulation set-ups", key,
                              lambda: _Setup(rm, signals.expression(rm.t)), MAX_CACHED_SETUPS)


def simulate(model, stop_time=1.0, interval=None, rtol=1e-6, atol=1e-8, parameters=None,
             start_time=0.0, inputs=None, integrator=None, max_steps=100000, compile=False):
    """Simulate a model and return a :class:`~acausal.Result`.

    Parameters
    ----------
    model : Model or ReducedModel
    stop_time, start_time : float
        Time horizon [s].
    interval : float, optional
        Output interval [s] (default: 500 intervals over the horizon). Events add points:
        the values just before and just after each event, at the same time.
    rtol, atol : float
        Relative and absolute tolerances of the integrator.
    parameters : dict, optional
        Parameter values and fixed start values by hierarchical name, e.g.
        ``{"mass.m": 0.2, "mass.s": 0.1}``. The model is not rebuilt.
    inputs : dict, optional
        Top-level inputs by name: a constant, ``(times, values)`` (linear, the last value
        held), a :class:`~acausal.InputTable` or a function of time; see
        :mod:`acausal.inputs`.
    integrator : str, optional
        casadi integrator plugin (default ``"cvodes"`` for an ODE, ``"idas"`` for a DAE).
    max_steps : int
        Maximum number of integrator steps per output interval.
    compile : bool
        Evaluate the dynamics (and their Jacobian) as compiled C instead of casadi's
        virtual machine (:mod:`acausal.compiled`; needs a C compiler). The library is
        cached on disk by the model's structure and the casadi version, so only the first
        run of a structure pays the compiler; worth it for long runs of large models.

    Notes
    -----
    When an event handler (an imported FMU) asks to terminate, the result ends at that
    instant and ``result.statistics["terminated"]`` holds its time and the handler's name.
    """
    rm = reduced_model(model)
    if not stop_time > start_time:
        raise ParameterError(f"stop_time ({stop_time}) must be greater than start_time "
                             f"({start_time})")
    if interval is None:
        interval = (stop_time - start_time) / 500
    if not interval > 0:
        raise ParameterError(f"interval must be positive, got {interval}")
    if not (rtol > 0 and atol > 0):
        raise ParameterError(f"rtol and atol must be positive, got rtol={rtol}, atol={atol}")
    p, s = rm.parameter_vector(parameters)
    handlers = rm.event_handlers
    signals = InputSignals(rm, inputs)
    signals.check_horizon(start_time, stop_time)
    setup = _setup(rm, signals)
    run = _Run(rm, p, s, setup, integrator, rtol, atol, max_steps, handlers, compile,
               signals.events(start_time, stop_time))
    n = int(round((stop_time - start_time) / interval))
    grid = start_time + interval * np.arange(n + 1)
    if grid[-1] < stop_time - 1e-12 * max(1.0, abs(stop_time)):
        grid = np.append(grid, stop_time)
    grid[-1] = stop_time
    with progress(total=len(grid) - 1, desc=f"simulate {rm.name}", unit="interval",
                  delay=DELAY) as run.bar:
        if rm.is_hybrid or handlers:
            t, X, Z, D, values = run.hybrid(grid, interval)
        else:
            t, X, Z, D = run.continuous(grid)
            values = None
    if not np.all(np.isfinite(X)):
        raise SimulationError(f"{rm.name}: the solution became non-finite")
    run.check_assertions(t, X, Z, D)
    params = dict(zip(rm.parameter_names, p, strict=True))
    statistics = rm.statistics
    if run.terminated is not None:
        statistics = {**statistics, "terminated": run.terminated}
    if values is None:
        # Every variable is computed from the trajectories on first access, not before.
        values = lambda: run.variables(t, X, Z, D)  # noqa: E731
    return Result(t, rm.names, values, info=rm.info, parameters=params, events=run.events,
                  statistics=statistics, index=rm.services.name_index)


class _Run:
    """One simulation: integrator set-up, output collection, event handling."""

    def __init__(self, rm, p, s, setup, plugin, rtol, atol, max_steps, handlers=(),
                 compile=False, input_events=()):
        self.rm, self.p, self.s = rm, p, s
        # The model's own time events and the inputs' (jumps of tables).
        self.time_events = sorted(set(rm.event_times(p)) | set(input_events))
        self.setup = setup
        self.u_expr, self.nominal = setup.u_expr, setup.nominal
        self.plugin = plugin or ("cvodes" if rm.is_ode else "idas")
        self.opts = {"abstol": atol, "reltol": rtol}
        if self.plugin in ("cvodes", "idas"):
            self.opts["max_num_steps"] = max_steps
        self.opts.update(rm.services.jacobian.solver_options(self.plugin))
        self.events = []
        # Indices of output points that are left limits at an event (the point after it
        # has the same time): their variables are evaluated just before the event.
        self.left = []
        self.handlers = list(handlers)
        # Per handler (filled by _setup_handlers): its slice of the values handler_fun
        # computes, the indices of its parameters and of the states it may change.
        self.handler_slices, self.handler_parameters, self.handler_states = [], [], []
        # (time, handler name) when a handler ended the run early.
        self.terminated = None
        # Progress: the bar of simulate() and how many output intervals it shows as done.
        self.bar, self.shown = progress(enabled=False), 0
        # Integrators are cached by everything they are built from besides the set-up.
        self.compile = bool(compile)
        self.settings = (self.plugin, tuple(sorted(self.opts.items())), self.compile)

    def variables(self, t, X, Z, D):
        """Every reported variable at every output point: array (len(t), len(names))."""
        # Built on first access to a Result: a run that reads nothing pays nothing.
        if self.setup.vars_fun is None:
            self.setup.vars_fun = self._points(self.rm.vars)
        evaluate = self._point_function(self.rm.vars, self.setup.vars_fun)
        values = np.empty((len(t), self.rm.vars.numel()))
        at = np.array(t, dtype=float)
        at[self.left] = [_before(t[k]) for k in self.left]
        for k in range(len(t)):
            values[k] = evaluate(at[k], X[:, k], Z[:, k], D[:, k])
        return values

    def _points(self, exprs):
        rm = self.rm
        return ca.Function("points", [rm.t, rm.x, rm.z, rm.p, rm.d],
                           [ca.substitute(exprs, rm.u, self.u_expr)])

    def _point_function(self, exprs, fun=None):
        """``f(t, x, z, d)``: the expressions (over t, x, z, u, p, d, inputs substituted) at
        one point, as a numpy array; ``fun`` is their :meth:`_points` function if built.

        Through a casadi function buffer writing straight into numpy memory (a mapped
        function over all points costs more to create, and converting its DM output to
        numpy more again).
        """
        rm = self.rm
        fun = fun or self._points(exprs)
        buf, evaluate = fun.buffer()
        inputs = [np.zeros(1), np.zeros(rm.nx), np.zeros(rm.nz), np.array(self.p, dtype=float),
                  np.zeros(rm.d.numel())]
        for k, a in enumerate(inputs):
            buf.set_arg(k, memoryview(a))
        out = np.zeros(exprs.numel())
        buf.set_res(0, memoryview(out))

        def at(t, x, z, d, alive=(fun, buf)):   # evaluate() owns neither
            # The result is the buffer itself, overwritten by the next call.
            inputs[0][0] = t
            inputs[1][:] = x
            inputs[2][:] = z
            inputs[4][:] = d
            evaluate()
            return out
        return at

    def check_assertions(self, t, X, Z, D, error=SimulationError):
        """Raise ``error`` at the first output point where an assertion of the model
        (``Component.assert_``) does not hold."""
        rm = self.rm
        if not rm.assertions.numel():
            return
        if D.shape[1] != len(t):   # continuous runs: no held values
            D = np.tile(rm.d_start[:, None], len(t))
        held = np.array(self._points(rm.assertions).map(len(t))(
            np.atleast_2d(np.asarray(t, dtype=float)), X, Z, self.p, D)) > 0.5
        bad = np.argwhere(~held)
        if bad.size:
            k, i = bad[np.argmin(bad[:, 1])]
            raise error(f"{rm.name}: assertion failed at t={t[i]:.10g}: "
                        f"{rm.assertion_messages[k]}")

    def _integrator(self, name, t0, grid):
        """The integrator of a continuous run from t0 over grid, and its parameter argument.

        The first parameter vector run with these settings, and any vector run before, gets
        an integrator with the parameters folded into the dynamics as constants (measured on
        the chain: 12 % less time per step; on a 30x30 lattice with 7111 parameters it is
        also built in half the time); a further new vector gets the general integrator, so
        that sweeps and fits, which change the parameters every run, build nothing more.
        """
        rm, setup = self.rm, self.setup
        key = (name, self.settings, float(t0), np.asarray(grid, dtype=float).tobytes())
        folded_key = key + (self.p.tobytes(),)
        if (folded_key in setup.integrators or setup.seen(folded_key)
                or not setup.seen(key)):
            def make():
                # Calling the dynamics on the values folds them (with casadi's constant
                # simplifications) in half the time of a substitution.
                args = [rm.t, setup.xi, rm.z, rm.p]
                jac = self._jacobian()
                fold = ca.Function("fold", args, [setup.ode, setup.alg] + (jac or []))
                ode, alg, *jac = fold(rm.t, setup.xi, rm.z, ca.DM(self.p))
                dae = {"x": setup.xi, "t": rm.t, "ode": ode}
                if rm.nz:
                    dae.update(z=rm.z, alg=alg)
                if jac:
                    dae["jac"] = jac
                return self._new_integrator(name, dae, t0, grid)
            return setup.integrator(folded_key, make), np.zeros(0)
        dae = {"x": setup.xi, "p": rm.p, "t": rm.t, "ode": setup.ode}
        if rm.nz:
            dae.update(z=rm.z, alg=setup.alg)
        jac = self._jacobian()
        if jac:
            dae["jac"] = jac
        return setup.integrator(key, lambda: self._new_integrator(name, dae, t0, grid)), self.p

    def _jacobian(self):
        """The set-up's Jacobian blocks if this run's integrators take them (casadi's
        SUNDIALS plugins), else None."""
        if self.plugin not in SUNDIALS:
            return None
        return self.setup.jacobian(self.rm)

    def _new_integrator(self, name, dae, t0, grid):
        """A casadi integrator of the DAE dict ``dae``; its entry "jac" (Jacobian blocks,
        see :meth:`_Setup.jacobian`) goes to the integrator through a
        :class:`JacobianOracle`, kept on the integrator as ``oracle``."""
        jac = dae.get("jac")
        oracle = None
        if self.compile:
            dae = compiled_dae(_dae_function(dae), jac or None)
        elif jac and self.plugin in SUNDIALS:
            dae = oracle = JacobianOracle(_dae_function(dae), jac)
        try:
            integrator = ca.integrator(name, self.plugin, dae, float(t0), list(grid),
                                       self.opts)
        except RuntimeError as exc:
            lines = [line for line in str(exc).splitlines() if line.strip()]
            raise SimulationError(
                f"cannot set up the integrator {self.plugin!r} for {self.rm.name}: "
                f"{lines[-1] if lines else exc}") from None
        # casadi holds the callback's internals only: the Python object lives with the
        # integrator.
        integrator.oracle = oracle
        return integrator

    def _report(self, grid, t):
        """Advance the progress bar to the output intervals completed at time ``t``."""
        done = int(np.searchsorted(grid, t, side="right")) - 1
        self.bar.update(done - self.shown)
        self.shown = done

    def _fail(self, ta, tb, exc, messages):
        loops = self.rm.algebraic_loops
        # Where an implicit algebraic loop exists, losing its solution is the usual cause.
        hint = (" -- a nonlinear algebraic loop solved along with the states may have no "
                f"solution there: {' | '.join(loops)}" if loops else "")
        t = failure_time(messages)
        lines = [line.strip() for text in messages for line in text.splitlines()
                 if line.strip()]
        said = f" ({lines[-1]})" if lines else ""
        where = (f"at t={t:g}, integrating from t={ta:g} to t={tb:g}" if t is not None
                 else f"between t={ta:g} and t={tb:g}")
        flag = re.sub(r"^.*?\.cpp:\d+:\s*", "", str(exc).splitlines()[-1])
        raise SimulationError(
            f"integration of {self.rm.name} failed {where} ({self.plugin}): "
            f"{flag}{said}{hint}") from None

    # -- continuous models ----------------------------------------------------------------
    def continuous(self, grid):
        rm = self.rm
        t0, tf = grid[0], grid[-1]
        x, z = rm.initial_state(self.p, self.s, self._u(t0), t0)
        self.check_assertions([t0], x[:, None], z[:, None], np.zeros((0, 1)),
                              InitializationError)
        events = [e for e in self.time_events if t0 < e < tf]
        times, xs, zs = [], [], []
        bounds = [t0] + events + [tf]
        for ta, tb in zip(bounds[:-1], bounds[1:], strict=True):
            out = grid[(grid > ta + 1e-14) & (grid < tb - 1e-14)]
            out = np.append(out, tb)
            first = not times   # the first window's arrays start with the initial point
            if rm.nx == 0:
                X, Z = np.zeros((0, len(out) + first)), np.tile(z[:, None], len(out) + first)
            else:
                X, Z = self._solve(*self._integrator("F", ta, out), x, z, len(out), ta, tb,
                                   start=first)
            times.append(np.append(grid[:1], out) if first else out)
            xs.append(X)
            zs.append(Z)
            x, z = X[:, -1], Z[:, -1]
            if tb < tf:
                # Left and right limits at the time event: the states are continuous, the
                # time-switched equations (a Step) are not.
                self.left.append(sum(len(a) for a in times) - 1)
                times.append(out[-1:])
                xs.append(X[:, -1:])
                zs.append(Z[:, -1:])
            self._report(grid, tb)
        self.events = events
        if len(times) == 1:   # no time event: the solver's arrays are the result
            return times[0], xs[0], zs[0], np.zeros((0, len(times[0])))
        t = np.concatenate(times)
        return (t, np.concatenate(xs, axis=1), np.concatenate(zs, axis=1),
                np.zeros((0, len(t))))

    def _u(self, t):
        if self.setup.u_fun is None:
            return np.zeros(0)
        return self.setup.u_fun(t).full().ravel()

    # -- hybrid models --------------------------------------------------------------------
    def hybrid(self, grid, interval):
        """Integrate between events; locate each state event by bisection.

        Output points are integrated in windows of WINDOW intervals by one solver run (so
        the solver keeps its order and step size); a window that crosses an event is cut
        there and the crossing bracketed by single steps.

        Returns ``(t, X, Z, D, values)``: ``values`` are the reported variables, evaluated
        during the run when there are event handlers, else None.
        """
        self._setup_hybrid(interval)
        self.chatter = ChatterGuard(self.rm.name, interval)
        t0, tf = grid[0], grid[-1]
        try:
            for h, idx in zip(self.handlers, self.handler_parameters, strict=True):
                h.start(t0, tf, self.p[idx])
            arrays = self._hybrid(grid, interval, t0, tf)
        except BaseException:
            for h in self.handlers:
                try:
                    h.stop()
                except Exception:   # the run already failed: report that failure
                    pass
            raise
        for h in self.handlers:
            h.stop()
        return arrays

    def _hybrid(self, grid, interval, t0, tf):
        rm = self.rm
        x, z, d = self._initialize(t0)
        # An impossible start (a freewheel turning backward) fails before the run.
        self.check_assertions([t0], x[:, None], z[:, None], d[:, None], InitializationError)
        out = _Output(self._point_function(rm.vars) if self.handlers else None)
        out.add(t0, x, z, d)
        native = [e for e in self.time_events if t0 < e < tf]
        pending = self._pending(t0, tf)
        stops, time_events = self._stops(grid, native, pending)
        grid_index = {float(g): k for k, g in enumerate(grid)}
        tol = EVENT_TIME_TOL * max(interval, 1e-12)
        k = 0   # index into stops of the current time t (or of the last stop before it)
        t = t0
        while k < len(stops) - 1:
            if self.handlers:
                if self._stop_requested(t):
                    break
                now = self._pending(t, tf)
                if now != pending:
                    pending = now
                    stops, time_events = self._stops(grid, native, pending)
                    k = int(np.searchsorted(stops, t, side="right")) - 1
            self._report(grid, t)
            # A window ends before each time event: the equations may change there, and
            # the event iteration (conditions, handlers) must run at it.
            n = self._window_length(stops, k, t, grid_index, time_events)
            if n > 1:
                window = stops[k + 1:k + 1 + n]
                try:
                    X, Z = self._run_window(t, interval * n, x, z, d, n)
                except SimulationError:
                    # Modes held too long can make the equations unsolvable (a contact
                    # released inside the window): go on interval by interval, where a
                    # failed step is cut back until the switch is located.
                    n = 0
            if n > 1:
                done, cut = n, None   # cut: "event" or "stop" at window[done - 1]
                for j in range(n):
                    if self._flipped(window[j], X[:, j], Z[:, j], d):
                        done = j
                        break
                    if self._step_event(window[j], X[:, j], Z[:, j], d):
                        done, cut = j + 1, "event"
                        break
                    if self.handlers and self._stop_requested(window[j]):
                        done, cut = j + 1, "stop"
                        break
                for j in range(done):
                    out.add(window[j], X[:, j], Z[:, j], d)
                if done:
                    t, x, z = window[done - 1], X[:, done - 1], Z[:, done - 1]
                    k += done
                if cut == "event":
                    x, z, d = self._event(t, x, z, d, out)
                if done == n or cut is not None:
                    continue
            t, x, z, d, k = self._advance(t, x, z, d, stops, k, tol, out, time_events)
        self.left = out.left
        return out.arrays(rm)

    @staticmethod
    def _window_length(stops, k, t, grid_index, breaks=()):
        """How many of the following stops are consecutive grid points (at most WINDOW),
        none of them in ``breaks``."""
        gi = grid_index.get(float(stops[k]))
        if gi is None or t != stops[k]:
            return 0
        n = 0
        while (n < WINDOW and k + 1 + n < len(stops)
               and grid_index.get(float(stops[k + 1 + n])) == gi + n + 1
               and float(stops[k + 1 + n]) not in breaks):
            n += 1
        return n

    @staticmethod
    def _stops(grid, native, pending):
        """Integration stops (output grid and time events) and the set of time events."""
        events = set(native) | set(pending)
        return np.unique(np.concatenate([grid, sorted(events)])), events

    def _pending(self, t, tf):
        """The handlers' time events after t and before tf."""
        times = (h.next_time_event() for h in self.handlers)
        return tuple(sorted({float(e) for e in times if e is not None and t < e < tf}))

    def _stop_requested(self, t):
        """True when a handler asks to end the run (recorded with the time t)."""
        stop = next((h for h in self.handlers if h.stop_requested), None)
        if stop is not None:
            self.terminated = {"time": float(t), "by": stop.name}
        return stop is not None

    def _step_event(self, t, x, z, d):
        """Tell the handlers that the point is accepted; True when one asks for an event."""
        if not self.handlers:
            return False
        values = self.handler_fun(t, x, z, d)
        requested = False
        for h, sl in zip(self.handlers, self.handler_slices, strict=True):
            requested = h.completed_step(t, values[sl]) or requested
        return requested

    def _advance(self, t, x, z, d, stops, k, tol, out, time_events):
        """From t (= stops[k] or an event instant before stops[k + 1]) to the next stop or
        the first event before it."""
        t_next, reached = stops[k + 1], stops[k + 1]
        while True:
            try:
                x1, z1 = self._step(t, reached, x, z, d)
                break
            except SimulationError:
                # A mode switch inside the step, with the modes held, can leave the
                # equations without solution: halve the step until it succeeds, the
                # switch is then located from there.
                if reached - t <= tol:
                    raise
                reached = t + 0.5 * (reached - t)
        if reached < t_next and not self._flipped(reached, x1, z1, d):
            return reached, x1, z1, d, k
        t_next = reached
        if not self._flipped(t_next, x1, z1, d):
            t, x, z = t_next, x1, z1
            k += 1
            out.add(t, x, z, d)
            if t in time_events or self._step_event(t, x, z, d):
                x, z, d = self._event(t, x, z, d, out)
            return t, x, z, d, k
        hi, xh, zh = self._locate(t, x, z, d, t_next, x1, z1, tol)
        out.add(hi, xh, zh, d)
        x, z, d = self._event(hi, xh, zh, d, out)
        return hi, x, z, d, k

    def _locate(self, t, x, z, d, t1, x1, z1, tol):
        """The first instant in (t, t1] where a relation flips, to ``tol``, and the state
        there: the Illinois variant of regula falsi on the zero-crossing functions of the
        relations that flipped (a dozen steps where bisection takes 35), bisection where
        it would not shrink the bracket."""
        flipped = np.nonzero(self._relations(t1, x1, z1, d) != d[:self.nc])[0]
        lo, hi, xh, zh = t, t1, x1, z1
        g_lo = self.cross_fun(lo, x, z, self.p, d)[flipped]
        g_hi = self.cross_fun(hi, x1, z1, self.p, d)[flipped]
        side, widths = 0, [hi - lo]
        while hi - lo > tol:
            mid = 0.5 * (lo + hi)
            change = (g_lo != g_hi) & (np.sign(g_lo) != np.sign(g_hi))
            # Bisection when the last two tries did not halve the bracket.
            slow = len(widths) > 2 and widths[-1] > 0.5 * widths[-3]
            if np.any(change) and not slow:
                roots = lo - g_lo[change] * (hi - lo) / (g_hi[change] - g_lo[change])
                guess = float(np.min(roots))
                if np.isfinite(guess):
                    # Half a tolerance past an end at least: a root estimated within
                    # tol/2 of it is then bracketed to tol/2 by this one step.
                    mid = min(max(guess, lo + 0.5 * tol), hi - 0.5 * tol)
            xm, zm = self._step(t, mid, x, z, d)
            g_mid = self.cross_fun(mid, xm, zm, self.p, d)[flipped]
            if self._flipped(mid, xm, zm, d):
                hi, xh, zh, g_hi = mid, xm, zm, g_mid
                if side == -1:
                    g_lo = 0.5 * g_lo   # Illinois: the end kept twice weighs half
                side = -1
            else:
                lo, g_lo = mid, g_mid
                if side == 1:
                    g_hi = 0.5 * g_hi
                side = 1
            widths.append(hi - lo)
        return hi, xh, zh

    def _event(self, t, x, z, d, out):
        """The event iteration at t (the point before it is already in ``out``)."""
        out.make_left()
        x, z, d1 = self._event_iteration(t, x, z, d)
        self.events.append(float(t))
        out.add(t, x, z, d1)
        rm, nc = self.rm, self.nc
        changed = np.nonzero(d1[:nc + self.npre] != d[:nc + self.npre])[0]
        self.chatter.event(t, [rm.condition_names[i] if i < nc else rm.discrete_names[i - nc]
                               for i in changed])
        return x, z, d1

    def _setup_hybrid(self, interval):
        rm, setup = self.rm, self.setup
        if setup.hybrid is None:
            setup.hybrid = _HybridFunctions(rm, setup)
        hf = setup.hybrid
        self.rel_fun, self.when_fun, self.reinit_fun = hf.rel_fun, hf.when_fun, hf.reinit_fun
        self.cross_fun, self.tie_fun = hf.cross_fun, hf.tie_fun
        self.disc_fun, self.block_funs, self.dae = hf.disc_fun, hf.block_funs, hf.dae
        self.nc = len(rm.condition_names)
        self.npre = len(rm.pre_sources)
        self.stepper = setup.integrator(
            ("segment", self.settings),
            lambda: self._new_integrator("segment", self.dae, 0.0, [1.0])) if rm.nx else None
        if self.handlers:
            self._setup_handlers()

    def _setup_handlers(self):
        """What each event handler reads (one function for all) and may re-initialize."""
        rm = self.rm
        index = {n: i for i, n in enumerate(rm.names)}
        pindex = {n: i for i, n in enumerate(rm.parameter_names)}
        sindex = {n: i for i, n in enumerate(rm.state_names)}
        rows = []
        for h in self.handlers:
            for names, table, what in ((h.variables, index, "variable"),
                                       (h.parameters, pindex, "parameter"),
                                       (h.states, sindex, "state")):
                missing = [n for n in names if n not in table]
                if missing:
                    raise SimulationError(
                        f"{rm.name}: the events of {h.name} need the {what}s "
                        f"{', '.join(missing)}, which the reduced model does not have as "
                        f"{what}s")
            self.handler_slices.append(slice(len(rows), len(rows) + len(h.variables)))
            rows.extend(index[n] for n in h.variables)
            self.handler_parameters.append([pindex[n] for n in h.parameters])
            self.handler_states.append([sindex[n] for n in h.states])
        at = self._point_function(rm.vars[rows] if rows else ca.SX(0, 1))
        self.handler_fun = lambda t, x, z, d: at(t, x, z, d).copy()  # noqa: E731

    def _run_window(self, ta, h, x, z, d, n):
        """Integrate n equal output intervals of total length h from ta in one solver run."""
        rm = self.rm
        if rm.nx == 0:
            return np.zeros((0, n)), np.tile(z[:, None], n)
        taus = [(j + 1) / n for j in range(n)]
        window = self.setup.integrator(
            (f"window{n}", self.settings),
            lambda: self._new_integrator(f"window{n}", self.dae, 0.0, taus))
        return self._solve(window, np.concatenate([self.p, d, [ta, h]]), x, z, n, ta, ta + h)

    def _step(self, ta, tb, x, z, d):
        if self.stepper is None or tb <= ta:
            return x, z
        X, Z = self._solve(self.stepper, np.concatenate([self.p, d, [ta, tb - ta]]), x, z, 1,
                           ta, tb)
        return X[:, 0], (Z[:, 0] if self.rm.nz else z)

    def _solve(self, integrator, p, x, z, n, ta, tb, start=False):
        """Run an integrator with n output points: (X, Z) arrays of shape (nx, n), (nz, n);
        with ``start``, n + 1 points, the first the start (x, z) itself.

        Through a function buffer writing into numpy memory: converting the DM outputs
        costs far more than integrating a mid-size model. The arrays are views of the
        solver's output where the states need no reordering or scaling (copies of a
        trajectory cost ~10 % of integrating a 1000-mass chain).
        """
        rm, setup = self.rm, self.setup
        buf, evaluate = integrator.buffer()
        x_solver = (x / self.nominal)[setup.order]
        args = [x_solver, np.array(z, dtype=float), np.array(p, dtype=float)]
        for k, a in enumerate(args):
            buf.set_arg(k, memoryview(a))
        k = int(start)
        xf, zf = np.empty((n + k, rm.nx)), np.empty((n + k, rm.nz))
        buf.set_res(0, memoryview(xf[k:]))
        if rm.nz:
            buf.set_res(1, memoryview(zf[k:]))
        if start:
            xf[0], zf[0] = x_solver, z
        with recording() as messages:
            try:
                evaluate()
            except RuntimeError as exc:
                self._fail(ta, tb, exc, messages)
        if setup.reordered:
            xf = xf[:, setup.position]
        if setup.scaled:
            xf *= self.nominal
        return xf.T, zf.T

    def _relations(self, t, x, z, d):
        return self.rel_fun(t, x, z, self.p, d)

    def _flipped(self, t, x, z, d):
        """Whether a relation has left its held value; one whose sides are equal up to
        rounding has not (the event iteration may have held it either way there)."""
        if not self.nc:
            return False
        changed = self._relations(t, x, z, d) != d[:self.nc]
        return np.any(changed) and np.any(changed & (self.tie_fun(t, x, z, self.p, d) < 0.5))

    def _with(self, d, conditions=None, pres=None, init=None):
        d = d.copy()
        if conditions is not None:
            d[:self.nc] = conditions
        if pres is not None:
            d[self.nc:self.nc + self.npre] = pres
        if init is not None and d.size:
            d[-1] = init
        return d

    def _initialize(self, t0):
        """Initial values: pre() = start values, the initial mixed system solved for the
        relations (the initial state depends on the modes they select), then the event
        iteration."""
        rm = self.rm
        d = self._with(rm.d_start, init=1.0)
        states = {}

        def initial(c):
            key = c.tobytes()
            if key not in states:
                states[key] = rm.initial_state(self.p, self.s, self._u(t0), t0,
                                               self._with(d, conditions=c))
            return states[key]

        c = self._consistent(t0, initial, d)
        d = self._with(d, conditions=c)
        x, z = initial(c)
        pres = np.array(self.disc_fun(t0, x, z, self.p, d)).ravel()
        d = self._with(d, pres=pres, init=0.0)
        return self._event_iteration(t0, x, z, d)

    def _consistent(self, t, point, d):
        """The relations consistent with the equations at t for the pre() values of ``d``
        (:func:`acausal.events.consistent_conditions`); ``point(c)`` is the (x, z) the
        relations ``c`` give. Where a search is needed, the combination that changes the
        fewest discrete values wins."""
        pre = d[self.nc:self.nc + self.npre]

        def evaluate(c):
            return self._relations(t, *point(c), self._with(d, conditions=c))

        def changes(c):
            dc = self._with(d, conditions=c)
            return int(np.sum(np.array(self.disc_fun(t, *point(c), self.p, dc)).ravel()
                              != pre))

        def ties(c):
            return self.tie_fun(t, *point(c), self.p, self._with(d, conditions=c)) > 0.5
        try:
            return consistent_conditions(evaluate, d[:self.nc], changes,
                                         self.rm.condition_names, ties)
        except InconsistentModes as exc:
            raise InconsistentModes(f"{self.rm.name}: at t={t:g} {exc}") from None

    def _event_iteration(self, t, x, z, d):
        """Modelica's event iteration: the mixed system (relations consistent with the
        equations, pre() values fixed) is solved, then every discrete value that changed
        becomes its pre() value, fired reinits and event handlers act, until nothing
        changes."""
        rm = self.rm
        whens_before = np.array(self.when_fun(t, x, z, self.p, d)).ravel()
        for _ in range(MAX_EVENT_ITERATIONS):
            c = self._consistent(t, lambda c, point=(x, z): point, d)
            d1 = self._with(d, conditions=c)
            pres = np.array(self.disc_fun(t, x, z, self.p, d1)).ravel()
            d1 = self._with(d1, pres=pres)
            whens = np.array(self.when_fun(t, x, z, self.p, d1)).ravel()
            fired = (whens > 0.5) & (whens_before <= 0.5)
            if np.any(fired):
                x = self._reinit(t, x, z, d1, fired)
            whens_before = whens
            x, acted = self._handle_events(t, x, z, d1)
            if np.array_equal(d1, d) and not np.any(fired) and not acted:
                self._check_regular(t, x, z, d)
                return x, z, d
            d = d1
        self._check_regular(t, x, z, d)
        raise SimulationError(
            f"{rm.name}: event iteration at t={t:g} did not converge within "
            f"{MAX_EVENT_ITERATIONS} iterations (the discrete variables "
            f"{', '.join(rm.discrete_names[:6])} keep changing)")

    def _handle_events(self, t, x, z, d):
        """Let every event handler take part in this iteration; (x, whether any acted)."""
        if not self.handlers:
            return x, False
        values = self.handler_fun(t, x, z, d)
        acted = False
        for h, sl, idx in zip(self.handlers, self.handler_slices, self.handler_states, strict=True):
            new = h.handle_event(t, values[sl])
            if new is not None:
                x = x.copy()
                x[idx] = new
                acted = True
        return x, acted

    def _check_regular(self, t, x, z, d):
        """Raise when a block of mode-dependent equations is singular in the current mode
        (e.g. two friction elements locked on the same motion: their forces are then not
        determined), instead of integrating with undefined values."""
        blocks = zip(self.block_funs, self.rm.switched_blocks, strict=True)
        for fun, (_, origins, unknowns) in blocks:
            jac = np.atleast_2d(np.array(fun(t, x, z, self.p, d)))
            if np.all(np.isfinite(jac)):
                sv = np.linalg.svd(jac, compute_uv=False)
                if sv[-1] > SINGULAR_RCOND * max(sv[0], 1e-300):
                    continue
            where = sorted({o.where for o in origins})
            raise SimulationError(
                f"{self.rm.name}: at t={t:g} the equations of {', '.join(where)} are singular "
                f"in the current mode: they do not determine {', '.join(unknowns)} (e.g. "
                "friction elements or locks that fix the same motion; let at most one of "
                "them hold it)")

    def _reinit(self, t, x, z, d, fired):
        values = np.array(self.reinit_fun(t, x, z, self.p, d)).ravel()
        x = x.copy()
        k = 0
        for w, group in enumerate(self.rm.reinits):
            for i, _ in group:
                if fired[w]:
                    x[i] = values[k]
                k += 1
        return x


def _dae_function(dae):
    """A DAE dict as a casadi Function in the integrator's scheme (t, x, z, p, u) ->
    (ode, alg, quad, zero), the form a compiled function is given to the integrator in."""
    empty = ca.SX(0, 1)
    inputs = [dae["t"], dae["x"], dae.get("z", ca.SX.sym("z", 0)),
              dae.get("p", ca.SX.sym("p", 0)), ca.SX.sym("u", 0)]
    return ca.Function("dae", inputs, [dae["ode"], dae.get("alg", empty), empty, empty],
                       ca.dyn_in(), ca.dyn_out())


class _HybridFunctions:
    """A hybrid model's event functions and its dynamics over scaled time, for all runs."""

    def __init__(self, rm, setup):
        args = [rm.t, rm.x, rm.z, rm.p, rm.d]
        sub = lambda e: ca.substitute(e, rm.u, setup.u_expr)  # noqa: E731
        # Evaluated at every output point and every step of an event's location: through
        # numpy buffers (the DM conversions cost as much as the relations themselves).
        self.rel_fun = Numeric(ca.Function("relations", args, [
            ca.densify(sub(rounded_relations(rm.relations)))]))
        self.tie_fun = Numeric(ca.Function("ties", args, [
            ca.densify(sub(relation_ties(rm.relations)))]))
        self.cross_fun = Numeric(ca.Function("crossings", args,
                                              [ca.densify(sub(rm.crossings))]))
        self.when_fun = ca.Function("whens", args, [sub(rm.when_conditions)])
        reinit = [sub(v) for group in rm.reinits for _, v in group]
        self.reinit_fun = ca.Function("reinit", args, [ca.vertcat(*reinit) if reinit
                                                      else ca.SX(0, 1)])
        self.disc_fun = ca.Function("discretes", args, [sub(rm.vars[rm.pre_sources])])
        self.block_funs = [ca.Function("block", args, [sub(jac)])
                           for jac, _, _ in rm.switched_blocks]
        # One integrator over scaled time tau in [0, 1]: t = ta + tau*h, so any interval
        # can be integrated without building a new solver.
        tau, ta, h = ca.SX.sym("tau"), ca.SX.sym("t_a"), ca.SX.sym("h")
        ode = h * ca.substitute(setup.ode, rm.t, ta + tau * h)
        alg = ca.substitute(setup.alg, rm.t, ta + tau * h)
        dae = {"x": setup.xi, "p": ca.vertcat(rm.p, rm.d, ta, h), "t": tau, "ode": ode}
        if rm.nz:
            dae.update(z=rm.z, alg=alg)
        jac = setup.jacobian(rm)
        if jac:
            # d/dxi and d/dz of the rates over scaled time: h times those over time.
            jac = ca.substitute(jac, [rm.t], [ta + tau * h])
            dae["jac"] = [h * jac[0], jac[1], h * jac[2], jac[3]]
        self.dae = dae


class _Output:
    """Collects output points (time may repeat: before and after an event).

    With ``evaluate`` (a point function of the reported variables), the variables are
    evaluated as each point is added.
    """

    def __init__(self, evaluate=None):
        self.t, self.x, self.z, self.d = [], [], [], []
        self.left = []   # indices of points that are an event's left limit
        self.evaluate, self.values = evaluate, []

    def add(self, t, x, z, d):
        self.t.append(float(t))
        self.x.append(x)
        self.z.append(z)
        self.d.append(d)
        if self.evaluate is not None:
            self.values.append(self.evaluate(t, x, z, d).copy())

    def make_left(self):
        """Mark the last point as the left limit of an event at its time."""
        k = len(self.t) - 1
        self.left.append(k)
        if self.evaluate is not None:
            self.values[k] = self.evaluate(_before(self.t[k]), self.x[k], self.z[k],
                                           self.d[k]).copy()

    def arrays(self, rm):
        n = len(self.t)
        Z = np.column_stack(self.z) if rm.nz else np.zeros((0, n))
        X = np.column_stack(self.x) if rm.nx else np.zeros((0, n))
        values = np.array(self.values) if self.evaluate is not None else None
        return np.array(self.t), X, Z, np.column_stack(self.d), values


def _before(t):
    """The time at which a left limit at ``t`` is evaluated: the largest float below it, so
    that switches on time (``time < t_event``) are still on their side before the event."""
    return np.nextafter(float(t), -np.inf)
