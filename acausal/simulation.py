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

import casadi as ca
import numpy as np

from .errors import InitializationError, SimulationError
from .experiment import run_settings
from .hybrid_run import EventHandlers, HybridRun
from .inputs import InputSignals
from .integrators import WINDOW, Integrators
from .progress import DELAY, progress as progress_bar
from .reduced import reduced_model
from .result import Result
from .run_output import PointFunctions
from .services import keep

__all__ = ["simulate"]

#: Integrators kept per reduced model and inputs (by plugin, tolerances, horizon, grid).
MAX_CACHED_INTEGRATORS = 16
#: Sets of constant inputs whose set-up is kept per reduced model.
MAX_CACHED_SETUPS = 4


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

    def inputs(self, t):
        """The inputs' values at time t (an empty array without inputs)."""
        if self.u_fun is None:
            return np.zeros(0)
        return self.u_fun(t).full().ravel()


def _setup(rm, signals):
    """The cached :class:`_Setup` of ``rm`` for these :class:`~acausal.inputs.InputSignals`
    (constants: cached by value; tables and functions: built for the run)."""
    key = signals.key()
    if key is None:
        return _Setup(rm, signals.expression(rm.t))
    return rm.services.cached("simulation set-ups", key,
                              lambda: _Setup(rm, signals.expression(rm.t)), MAX_CACHED_SETUPS)


def simulate(model, stop_time=None, interval=None, rtol=None, atol=None, parameters=None,
             start_time=None, inputs=None, integrator=None, max_steps=100000, compile=False,
             progress=None):
    """Simulate a model and return a :class:`~acausal.Result`.

    Parameters
    ----------
    model : Model or ReducedModel
    stop_time, start_time : float, optional
        Time horizon [s] (default: the model's experiment, else 0 to 1 s).
    interval : float, optional
        Output interval [s] (default: the model's experiment, else 500 intervals over the
        horizon). Events add points: the values just before and just after each event, at
        the same time.
    rtol, atol : float, optional
        Relative and absolute tolerances of the integrator (default: the model's
        experiment, else 1e-6 and 1e-8).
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
    progress : bool, optional
        A progress bar over simulated time (tqdm, on stderr) for a run that lasts longer
        than :data:`acausal.progress.DELAY` (2 s). By default shown on a terminal or in a
        notebook only, and not inside another bar (a sweep's) or with
        ``ACAUSAL_PROGRESS=0``; ``False`` switches it off, ``True`` shows it anyway. It
        follows the solver within one integrator call (:mod:`acausal.watch`), so it moves
        while a long run of a continuous model is integrated; the results do not depend
        on it.

    Notes
    -----
    When an event handler (an imported FMU) asks to terminate, the result ends at that
    instant and ``result.statistics["terminated"]`` holds its time and the handler's name.
    """
    rm = reduced_model(model)
    start_time, stop_time, interval, rtol, atol = run_settings(
        rm.experiment, start_time, stop_time, interval, rtol, atol)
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
    with progress_bar(total=float(stop_time - start_time), desc=f"simulate {rm.name}",
                      unit="s", enabled=progress, delay=DELAY,
                      bar_format="{l_bar}{bar}| {n:.4g}/{total:.4g} s [{elapsed}<{remaining}]",
                      ) as run.bar:
        if rm.is_hybrid or handlers:
            t, X, Z, D, values = run.hybrid(grid, interval)
        else:
            t, X, Z, D = run.continuous(grid, interval)
            values = None
        run.report(grid, t[-1])
    if not np.all(np.isfinite(X)):
        raise SimulationError(f"{rm.name}: the solution became non-finite")
    run.check_assertions(t, X, Z, D)
    params = dict(zip(rm.parameter_names, p, strict=True))
    statistics = rm.statistics
    if run.terminated is not None:
        statistics = {**statistics, "terminated": run.terminated}
    column = None
    if values is None:
        # Every variable is computed from the trajectories on first access, not before;
        # a variable read alone is computed alone.
        values = lambda: run.variables(t, X, Z, D)  # noqa: E731
        column = lambda k: run.points.column(t, X, Z, D, run.left, k)  # noqa: E731
    return Result(t, rm.names, values, info=rm.info, parameters=params, events=run.events,
                  statistics=statistics, index=rm.services.name_index, column=column)


class _Run:
    """One simulation: its settings and the parts that run it, by composition: its
    integrators (:class:`~acausal.integrators.Integrators`), the point functions of its
    output (:class:`~acausal.run_output.PointFunctions`), its event handlers
    (:class:`~acausal.hybrid_run.EventHandlers`), and the run over the output grid, of a
    continuous model (:class:`_ContinuousRun`) or a hybrid one
    (:class:`~acausal.hybrid_run.HybridRun`)."""

    def __init__(self, rm, p, s, setup, plugin, rtol, atol, max_steps, handlers=(),
                 compile=False, input_events=()):
        self.rm, self.p, self.s = rm, p, s
        # The model's own time events and the inputs' (jumps of tables).
        self.time_events = sorted(set(rm.event_times(p)) | set(input_events))
        self.setup = setup
        self.solver = Integrators(rm, p, setup, plugin, rtol, atol, max_steps, compile)
        self.points = PointFunctions(rm, p, setup)
        self.handlers = EventHandlers(handlers)
        self.events = []
        # Indices of output points that are left limits at an event (the point after it
        # has the same time): their variables are evaluated just before the event.
        self.left = []
        # Progress: the bar of simulate() and the simulated time [s] it shows as done.
        self.bar, self.shown = progress_bar(enabled=False), 0.0

    @property
    def terminated(self):
        """(time, handler name) when a handler ended the run early, else None."""
        return self.handlers.terminated

    def variables(self, t, X, Z, D):
        """Every reported variable at every output point: array (len(t), len(names))."""
        return self.points.variables(t, X, Z, D, self.left)

    def check_assertions(self, t, X, Z, D, error=SimulationError):
        """Raise ``error`` at the first output point where an assertion of the model
        (``Component.assert_``) does not hold."""
        self.points.check_assertions(t, X, Z, D, error)

    def continuous(self, grid, interval):
        """Integrate a continuous model over ``grid`` (``interval`` apart but for its
        last point): ``(t, X, Z, D)``."""
        run = _ContinuousRun(self, interval)
        arrays = run.run(grid)
        self.events, self.left = run.events, run.left
        return arrays

    def hybrid(self, grid, interval):
        """Integrate a hybrid model (or one with event handlers) over ``grid``:
        ``(t, X, Z, D, values)``, see :meth:`acausal.hybrid_run.HybridRun.run`."""
        run = HybridRun(self, interval)
        arrays = run.run(grid)
        self.events, self.left = run.events, run.left
        return arrays

    def report(self, grid, t):
        """Advance the progress bar to the simulated time ``t`` (of the output ``grid``)."""
        done = min(float(t), float(grid[-1])) - float(grid[0])
        if done > self.shown:
            self.bar.update(done - self.shown)
            self.shown = done


class _ContinuousRun:
    """The run of a continuous model (of a :class:`_Run` ``run``): one solver run from
    each time event to the next over the output grid; the states are continuous at a time
    event, the time-switched equations (a Step) are not."""

    def __init__(self, run, interval):
        self.rm, self.p, self.s, self.setup = run.rm, run.p, run.s, run.setup
        self.interval = interval
        self.solver, self.points, self.report = run.solver, run.points, run.report
        # A shown bar follows each solver call from a thread (acausal.watch).
        self.watching = run.bar.shown
        self.time_events = run.time_events
        self.events, self.left = [], []

    def run(self, grid):
        rm = self.rm
        t0, tf = grid[0], grid[-1]
        x, z = rm.initial_state(self.p, self.s, self.setup.inputs(t0), t0)
        self.points.check_assertions([t0], x[:, None], z[:, None], np.zeros((0, 1)),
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
                X, Z = self._integrate(grid, ta, out, x, z, first)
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
            self.report(grid, tb)
        self.events = events
        if len(times) == 1:   # no time event: the solver's arrays are the result
            return times[0], xs[0], zs[0], np.zeros((0, len(times[0])))
        t = np.concatenate(times)
        return (t, np.concatenate(xs, axis=1), np.concatenate(zs, axis=1),
                np.zeros((0, len(t))))

    def _watch(self, grid, out):
        """What a solver call over the output times ``out`` reports to the bar: the time
        of the last output point it has written (None without a shown bar)."""
        if not self.watching:
            return None
        return lambda k: self.report(grid, out[k - 1]) if k else None

    def _integrate(self, grid, ta, out, x, z, first):
        """(X, Z) from (x, z) at ``ta`` over the output points ``out``; with ``first``, the
        start point too. Over more than WINDOW points, window after window: windows of
        WINDOW points one output interval apart share one integrator over the time since
        their start, so that no integrator's set-up grows with the length of the run."""
        solver = self.solver
        if len(out) <= WINDOW:
            return solver.solve(*solver.continuous("F", ta, out), x, z, len(out), ta,
                                out[-1], start=first, watch=self._watch(grid, out))
        uniform = self.interval * np.arange(1, WINDOW + 1)
        xs, zs, a = [], [], ta
        for k in range(0, len(out), WINDOW):
            chunk = out[k:k + WINDOW]
            if len(chunk) == WINDOW and np.max(np.abs(chunk - a - uniform)) <= 1e-12 * max(
                    1.0, abs(chunk[-1])):
                fun, p = solver.continuous("F", 0.0, uniform, shifted=True)
                p, offset = np.append(p, a), a
            else:   # after a time event, and the run's last points
                (fun, p), offset = solver.continuous("F", a, chunk), 0.0
            X, Z = solver.solve(fun, p, x, z, len(chunk), a, chunk[-1], start=first and not k,
                                offset=offset, watch=self._watch(grid, chunk))
            xs.append(X)
            zs.append(Z)
            x, z, a = X[:, -1], Z[:, -1], chunk[-1]
        return np.concatenate(xs, axis=1), np.concatenate(zs, axis=1)
