"""The hybrid simulation run: integration between events, state events located, events
handled.

:class:`HybridRun` integrates a hybrid model (or one with event handlers) over the output
grid: in windows of :data:`WINDOW` output intervals by one solver run where no event
interrupts them, else step by step to the next stop (a grid point or a time event); a
relation that flips inside a step is located by regula falsi (:meth:`HybridRun._locate`)
and the event iteration (:class:`~acausal.event_iteration.EventIteration`) runs there.
:class:`HybridFunctions` are the hybrid model's casadi functions, built once per set-up;
:class:`EventHandlers` are the run's event handlers (the protocol is described in
:mod:`acausal.simulation`).
"""

import casadi as ca
import numpy as np

from .errors import InitializationError, SimulationError
from .event_iteration import EventFunctions, EventIteration
from .events import ChatterGuard
from .run_output import OutputPoints

__all__ = ["HybridRun", "HybridFunctions", "EventHandlers", "EVENT_TIME_TOL", "WINDOW"]

#: Event instants are located to this fraction of the output interval.
EVENT_TIME_TOL = 1e-10
#: Output intervals integrated by one solver run between events.
WINDOW = 50


class HybridFunctions(EventFunctions):
    """A hybrid model's event functions and its dynamics over scaled time, for all runs."""

    def __init__(self, rm, setup):
        super().__init__(rm, setup.u_expr)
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


class EventHandlers:
    """The event handlers of a run (see :mod:`acausal.simulation`), told about its start,
    its events, its accepted points and its end."""

    def __init__(self, handlers=()):
        self.handlers = list(handlers)
        # Per handler (filled by bind): its slice of the values handler_fun computes, the
        # indices of its parameters and of the states it may change.
        self.slices, self.parameters, self.states = [], [], []
        # (time, handler name) when a handler ended the run early.
        self.terminated = None

    def __len__(self):
        return len(self.handlers)

    def bind(self, rm, point_function):
        """What each event handler reads (one function for all, made by
        ``point_function``) and may re-initialize."""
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
            self.slices.append(slice(len(rows), len(rows) + len(h.variables)))
            rows.extend(index[n] for n in h.variables)
            self.parameters.append([pindex[n] for n in h.parameters])
            self.states.append([sindex[n] for n in h.states])
        at = point_function(rm.vars[rows] if rows else ca.SX(0, 1))
        self.handler_fun = lambda t, x, z, d: at(t, x, z, d).copy()  # noqa: E731

    def start(self, t0, tf, p):
        for h, idx in zip(self.handlers, self.parameters, strict=False):
            h.start(t0, tf, p[idx])

    def stop(self):
        for h in self.handlers:
            h.stop()

    def stop_after_failure(self):
        """Stop every handler of a run that failed, ignoring their own failures."""
        for h in self.handlers:
            try:
                h.stop()
            except Exception:   # the run already failed: report that failure
                pass

    def handle_event(self, t, x, z, d):
        """Let every event handler take part in this iteration; (x, whether any acted)."""
        if not self.handlers:
            return x, False
        values = self.handler_fun(t, x, z, d)
        acted = False
        for h, sl, idx in zip(self.handlers, self.slices, self.states, strict=False):
            new = h.handle_event(t, values[sl])
            if new is not None:
                x = x.copy()
                x[idx] = new
                acted = True
        return x, acted

    def completed_step(self, t, x, z, d):
        """Tell the handlers that the point is accepted; True when one asks for an event."""
        if not self.handlers:
            return False
        values = self.handler_fun(t, x, z, d)
        requested = False
        for h, sl in zip(self.handlers, self.slices, strict=False):
            requested = h.completed_step(t, values[sl]) or requested
        return requested

    def pending(self, t, tf):
        """The handlers' time events after t and before tf."""
        times = (h.next_time_event() for h in self.handlers)
        return tuple(sorted({float(e) for e in times if e is not None and t < e < tf}))

    def stop_requested(self, t):
        """True when a handler asks to end the run (recorded with the time t)."""
        stop = next((h for h in self.handlers if h.stop_requested), None)
        if stop is not None:
            self.terminated = {"time": float(t), "by": stop.name}
        return stop is not None


class _Stops:
    """Where a hybrid run stops integrating: the output grid and the time events (the
    model's and the inputs' ``native`` ones, and the handlers' ``pending`` ones, which
    change as the run goes)."""

    def __init__(self, grid, native, pending):
        self.grid, self.native = grid, native
        self.grid_index = {float(g): k for k, g in enumerate(grid)}
        self.set_pending(pending)

    def set_pending(self, pending):
        """The stops (``times``) and the set of time events (``events``) for these pending
        time events of the handlers."""
        self.pending = pending
        self.events = set(self.native) | set(pending)
        self.times = np.unique(np.concatenate([self.grid, sorted(self.events)]))

    def window_length(self, k, t):
        """How many of the stops after ``times[k]`` are consecutive grid points (at most
        WINDOW), none of them a time event."""
        stops, grid_index, breaks = self.times, self.grid_index, self.events
        gi = grid_index.get(float(stops[k]))
        if gi is None or t != stops[k]:
            return 0
        n = 0
        while (n < WINDOW and k + 1 + n < len(stops)
               and grid_index.get(float(stops[k + 1 + n])) == gi + n + 1
               and float(stops[k + 1 + n]) not in breaks):
            n += 1
        return n


class HybridRun:
    """One hybrid run of a :class:`~acausal.simulation._Run` ``run`` with output interval
    ``interval``: the run's integrators, point functions, handlers and progress report."""

    def __init__(self, run, interval):
        self.rm, self.setup, self.p, self.interval = run.rm, run.setup, run.p, interval
        rm, setup = self.rm, self.setup
        self.solver, self.points, self.handlers = run.solver, run.points, run.handlers
        self.time_events, self.report = run.time_events, run.report
        if setup.hybrid is None:
            setup.hybrid = HybridFunctions(rm, setup)
        functions = setup.hybrid
        self.cross_fun, self.dae = functions.cross_fun, functions.dae
        self.modes = EventIteration(rm, run.p, run.s, setup.inputs, functions,
                                    self.handlers)
        self.nc, self.npre = self.modes.nc, self.modes.npre
        self.stepper = self.solver.scaled_time("segment", self.dae, [1.0]) if rm.nx else None
        # Tested at every step: a plain attribute, not a call of EventHandlers.__len__.
        self.with_handlers = bool(self.handlers)
        if self.with_handlers:
            self.handlers.bind(rm, self.points.point_function)
        self.chatter = ChatterGuard(rm.name, interval)
        self.events, self.left = [], []

    def run(self, grid):
        """Integrate between events; locate each state event by bisection.

        Output points are integrated in windows of WINDOW intervals by one solver run (so
        the solver keeps its order and step size); a window that crosses an event is cut
        there and the crossing bracketed by single steps.

        Returns ``(t, X, Z, D, values)``: ``values`` are the reported variables, evaluated
        during the run when there are event handlers, else None.
        """
        t0, tf = grid[0], grid[-1]
        try:
            self.handlers.start(t0, tf, self.p)
            arrays = self._run(grid, t0, tf)
        except BaseException:
            self.handlers.stop_after_failure()
            raise
        self.handlers.stop()
        return arrays

    def _run(self, grid, t0, tf):
        rm, handlers = self.rm, self.handlers
        x, z, d = self.modes.initialize(t0)
        # An impossible start (a freewheel turning backward) fails before the run.
        self.points.check_assertions([t0], x[:, None], z[:, None], d[:, None],
                                     InitializationError)
        out = OutputPoints(self.points.point_function(rm.vars) if handlers else None)
        out.add(t0, x, z, d)
        stops = _Stops(grid, [e for e in self.time_events if t0 < e < tf],
                       handlers.pending(t0, tf))
        tol = EVENT_TIME_TOL * max(self.interval, 1e-12)
        k = 0   # index into stops of the current time t (or of the last stop before it)
        t = t0
        while k < len(stops.times) - 1:
            if self.with_handlers:
                if handlers.stop_requested(t):
                    break
                now = handlers.pending(t, tf)
                if now != stops.pending:
                    stops.set_pending(now)
                    k = int(np.searchsorted(stops.times, t, side="right")) - 1
            self.report(grid, t)
            # A window ends before each time event: the equations may change there, and
            # the event iteration (conditions, handlers) must run at it.
            n = stops.window_length(k, t)
            if n > 1:
                t, x, z, d, done, finished = self._window(t, x, z, d,
                                                          stops.times[k + 1:k + 1 + n], out)
                k += done
                if finished:
                    continue
            t, x, z, d, k = self._advance(t, x, z, d, stops.times, k, tol, out, stops.events)
        self.left = out.left
        return out.arrays(rm)

    def _window(self, t, x, z, d, window, out):
        """Integrate to the consecutive grid points ``window`` after t in one solver run and
        add the points before the first event (or stop); an event that a handler asks for
        at a point is handled there. ``(t, x, z, d, points added, whether the window is
        done)``: not done when a relation flips inside it or the solver fails on it."""
        n = len(window)
        try:
            X, Z = self._run_window(t, self.interval * n, x, z, d, n)
        except SimulationError:
            # Modes held too long can make the equations unsolvable (a contact
            # released inside the window): go on interval by interval, where a
            # failed step is cut back until the switch is located.
            return t, x, z, d, 0, False
        done, cut = n, None   # cut: "event" or "stop" at window[done - 1]
        for j in range(n):
            if self.modes.flipped(window[j], X[:, j], Z[:, j], d):
                done = j
                break
            if self.handlers.completed_step(window[j], X[:, j], Z[:, j], d):
                done, cut = j + 1, "event"
                break
            if self.with_handlers and self.handlers.stop_requested(window[j]):
                done, cut = j + 1, "stop"
                break
        for j in range(done):
            out.add(window[j], X[:, j], Z[:, j], d)
        if done:
            t, x, z = window[done - 1], X[:, done - 1], Z[:, done - 1]
        if cut == "event":
            x, z, d = self._event(t, x, z, d, out)
        return t, x, z, d, done, done == n or cut is not None

    def _run_window(self, ta, h, x, z, d, n):
        """Integrate n equal output intervals of total length h from ta in one solver run."""
        rm = self.rm
        if rm.nx == 0:
            return np.zeros((0, n)), np.tile(z[:, None], n)
        taus = [(j + 1) / n for j in range(n)]
        window = self.solver.scaled_time(f"window{n}", self.dae, taus)
        return self.solver.solve(window, np.concatenate([self.p, d, [ta, h]]), x, z, n, ta,
                                 ta + h)

    def _step(self, ta, tb, x, z, d):
        if self.stepper is None or tb <= ta:
            return x, z
        X, Z = self.solver.solve(self.stepper, np.concatenate([self.p, d, [ta, tb - ta]]), x,
                                 z, 1, ta, tb)
        return X[:, 0], (Z[:, 0] if self.rm.nz else z)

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
        if reached < t_next and not self.modes.flipped(reached, x1, z1, d):
            return reached, x1, z1, d, k
        t_next = reached
        if not self.modes.flipped(t_next, x1, z1, d):
            t, x, z = t_next, x1, z1
            k += 1
            out.add(t, x, z, d)
            if t in time_events or self.handlers.completed_step(t, x, z, d):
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
        flipped = np.nonzero(self.modes.relations(t1, x1, z1, d) != d[:self.nc])[0]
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
            if self.modes.flipped(mid, xm, zm, d):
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
        x, z, d1 = self.modes.iterate(t, x, z, d)
        self.events.append(float(t))
        out.add(t, x, z, d1)
        rm, nc = self.rm, self.nc
        changed = np.nonzero(d1[:nc + self.npre] != d[:nc + self.npre])[0]
        self.chatter.event(t, [rm.condition_names[i] if i < nc else rm.discrete_names[i - nc]
                               for i in changed])
        return x, z, d1
