"""Co-simulation master: several FMUs coupled through their inputs and outputs.

::

    from acausal.fmi.cosim import cosimulate
    res = cosimulate({"plant": "plant.fmu", "ctrl": "ctrl.fmu"},
                     [("plant.y", "ctrl.u"), ("ctrl.y", "plant.u")],
                     stop_time=1.0, step=1e-3, order="gauss-seidel")
    res["plant.y"]

The master advances all FMUs with a fixed communication step ``h``:

- **order** ``"jacobi"``: every FMU steps from ``t`` with inputs known at ``t``; outputs are
  exchanged afterwards. ``"gauss-seidel"``: FMUs step one after the other in the given order,
  each with the outputs at ``t + h`` of those that stepped before it.
- **extrapolation** ``"hold"``: an input keeps the value it had at the start of the step.
  ``"linear"``: FMUs hold their inputs constant over a step, so the master gives them the
  value that a linear extrapolation from the last two communication points reaches at the
  middle of the step (second order for the step average).
- **Algebraic loops** (outputs that depend directly on inputs, closing a cycle, e.g. an inverse
  inertia feeding torque back to the inertia whose acceleration it reads) are solved at every
  communication point by Newton's method on the coupling equations, with a finite-difference
  Jacobian over the inputs of the loop (refreshed when Newton stalls). Feedthrough without a
  cycle is resolved by evaluating the FMUs in dependency order. Dependencies come from the
  FMUs' ModelStructure (no dependency list: depends on every input).
- **Step rejection** (``rejection_tolerance``): when every FMU can get and set its state, a
  step whose inputs, recomputed at ``t + h``, differ from the values used by more than the
  tolerance (relative to the signal's size), or that an FMU discards, is undone and done again
  as two half steps (at most ``max_halvings`` times).

Model Exchange FMUs take part with ``interfaces={"name": "me"}``: the master integrates them
over each communication step with fmpy's CVode (restarted at every step, where the inputs
change), with their events as in ``fmpy.simulate_fmu``: roots of the event indicators,
``nextEventTime`` and step events run the FMU's event iteration. To undo a step, a Model
Exchange FMU with ``canGetAndSetFMUstate`` is restored completely (its FMU state, continuous
states and next time event); one without it has only its continuous states restored, which
is all of its state as long as no event happened in the step. A step over the tolerance in
which such an FMU had an event cannot be undone: it is kept and counted in
``statistics["not_rejected"]``.

Native models take part by being exported first (:func:`acausal.export_fmu`).
"""

import numpy as np

from ..errors import FMUError
from ..result import Result
from .binding import Instance, open_fmu

__all__ = ["cosimulate"]

_NEWTON_ITERATIONS = 20
_NEWTON_TOL = 1e-10


class _Slave:
    """One FMU under the master: its instance and value references by variable name."""

    def __init__(self, name, fmu, kind, rtol):
        self.name, self.fmu = name, fmu
        md = fmu.description
        self.kind = kind or ("cs" if md.co_simulation is not None else "me")
        self.instance = Instance(fmu, self.kind, name)
        self.rtol = rtol
        reals = [v for v in md.variables if v.type == "Real"]
        self.vr = {v.name: v.value_reference for v in reals}
        self.inputs = [v.name for v in reals if v.causality == "input"]
        self.outputs = [v.name for v in reals if v.causality == "output"]
        self.recorded = [v.name for v in reals]
        self.record_vrs = [self.vr[n] for n in self.recorded]
        deps = md.dependencies
        self.feedthrough = {o: set(self.inputs) if deps.get(o, None) is None
                            else set(deps[o]) & set(self.inputs) for o in self.outputs}
        interface = md.co_simulation if self.kind == "cs" else md.model_exchange
        self.full_state = bool((interface or {}).get("get_set_state"))
        self.can_state = self.kind == "me" or self.full_state
        self.solver, self.next_time = None, None
        self.n_indicators, self.needs_completed_step = 0, False
        self.events = 0   # event iterations of a Model Exchange FMU so far

    def step(self, t, h):
        if self.kind == "cs":
            return self.instance.do_step(t, h)
        return self._integrate(t, h)

    def start(self, t0, tf, rtol):
        """After initialization: the CVode solver of a Model Exchange slave."""
        info = self.instance.exit_initialization()
        if self.kind != "me":
            return
        self.n_indicators, self.needs_completed_step = self.fmu.description.model_exchange_events
        self.next_time = info.next_event_time
        self._check_terminate(info.terminate, t0)
        self.solver = self.instance.cvode(self.n_indicators, t0, rtol, (tf - t0) / 50)

    def _integrate(self, t, h):
        """Integrate a Model Exchange FMU over one communication step with its events: state
        events (roots of its event indicators, located by CVode), time events
        (``nextEventTime``) and step events (``completedIntegratorStep``) each run the FMU's
        event iteration before the integration goes on."""
        inst, t_end = self.instance, t + h
        # The master has just set new inputs: the solver starts afresh from here.
        self.solver.reset(t)
        while not _reached(t, t_end):
            target = t_end
            if self.next_time is not None and t < self.next_time < t_end:
                target = self.next_time
            try:
                state_event, _, t = self.solver.step(t, target)
            except RuntimeError as exc:
                raise FMUError(f"{self.fmu.path} (instance {self.name}): integrating the "
                               f"Model Exchange FMU from t={t:g} failed: {exc}") from None
            inst.set_time(t)
            step_event = terminate = False
            if self.needs_completed_step:
                step_event, terminate = inst.completed_integrator_step()
            self._check_terminate(terminate, t)
            time_event = self.next_time is not None and _reached(t, self.next_time)
            if state_event or time_event or step_event:
                self.events += 1
                inst.enter_event_mode()
                info = inst.update_discrete_states()
                inst.enter_continuous_time_mode()
                self._check_terminate(info.terminate, t)
                self.next_time = info.next_event_time
                self.solver.reset(t)
        return True

    def _check_terminate(self, terminate, t):
        if terminate:
            raise FMUError(f"{self.fmu.path} (instance {self.name}) asked to terminate the "
                           f"simulation at t={t:g}")

    def get_state(self):
        """What undoing a step restores: the FMU state, and for Model Exchange also the
        continuous states, the next time event and the event count."""
        if self.kind == "cs":
            return self.instance.get_state()
        return (self.instance.get_state() if self.full_state else None,
                self.instance.get_states(), self.next_time, self.events)

    def can_restore(self, state):
        """Whether ``state`` is all of the FMU's state now: a Model Exchange FMU without an
        FMU state to restore must have had no event (no discrete change) since."""
        return self.kind == "cs" or state[0] is not None or state[3] == self.events

    def set_state(self, state):
        if self.kind == "cs":
            self.instance.set_state(state)
            return
        fmu_state, x, self.next_time, self.events = state
        if fmu_state is not None:
            self.instance.set_state(fmu_state)
        self.instance.set_states(x)

    def free_state(self, state):
        fmu_state = state if self.kind == "cs" else state[0]
        if fmu_state is not None:
            self.instance.free_state(fmu_state)


def _reached(t, target):
    return t >= target - 1e-12 * max(1.0, abs(target))


def _split(ref, slaves, what):
    inst, _, var = ref.partition(".")
    if inst not in slaves or not var:
        raise FMUError(f"connection {what} {ref!r}: expected '<instance>.<variable>' with an "
                       f"instance among {', '.join(slaves)}")
    slave = slaves[inst]
    if var not in slave.vr:
        raise FMUError(f"connection {what} {ref!r}: {slave.fmu.path} has no Real variable "
                       f"{var!r}")
    return slave, var


class _Coupling:
    """Connections as index arrays, and the algebraic-loop structure."""

    def __init__(self, slaves, connections):
        self.slaves = slaves
        self.links = []   # (source slave, output, target slave, input)
        seen = {}
        for src, dst in connections:
            s, out = _split(src, slaves, "source")
            d, inp = _split(dst, slaves, "target")
            if out not in s.outputs:
                raise FMUError(f"connection source {src!r} is not an output of "
                               f"{s.fmu.path} (outputs: {', '.join(s.outputs) or 'none'})")
            if inp not in d.inputs:
                raise FMUError(f"connection target {dst!r} is not an input of "
                               f"{d.fmu.path} (inputs: {', '.join(d.inputs) or 'none'})")
            if dst in seen:
                raise FMUError(f"input {dst!r} is connected twice ({seen[dst]!r} and {src!r})")
            seen[dst] = src
            self.links.append((s, out, d, inp))
        self.loops = self._loops()

    def _loops(self):
        """Indices of links in algebraic loops (strongly connected through feedthrough)."""
        from scipy.sparse import csr_matrix
        from scipy.sparse.csgraph import connected_components

        n = len(self.links)
        rows, cols = [], []
        # Edge k -> j: link j's source output depends directly on link k's target input.
        for j, (s, out, _, _) in enumerate(self.links):
            for k, (_, _, d, inp) in enumerate(self.links):
                if d is s and inp in s.feedthrough[out]:
                    rows.append(k)
                    cols.append(j)
        if not n:
            return []
        graph = csr_matrix((np.ones(len(rows)), (rows, cols)), shape=(n, n))
        _, labels = connected_components(graph, directed=True, connection="strong")
        loops = []
        for label in np.unique(labels):
            members = np.nonzero(labels == label)[0].tolist()
            if len(members) > 1 or (members and graph[members[0], members[0]]):
                loops.append(members)
        return loops

    def propagate(self, only=None):
        """Copy outputs to inputs (all links, or those in ``only``), in link order."""
        values = []
        for k, (s, out, d, inp) in enumerate(self.links):
            if only is not None and k not in only:
                continue
            y = s.instance.get_real([s.vr[out]])[0]
            d.instance.set_real([d.vr[inp]], [y])
            values.append(y)
        return values

    def consistent(self, jacobians):
        """Make every input equal its source output at the current time.

        Links outside loops are propagated in rounds until nothing changes (feedthrough
        chains); each loop is solved by Newton's method on u - y(u) = 0.
        """
        in_loop = {k for loop in self.loops for k in loop}
        free = [k for k in range(len(self.links)) if k not in in_loop]
        for _ in range(len(self.links) + 1):
            before = self.values(free)
            self.propagate(set(free))
            for li, loop in enumerate(self.loops):
                jacobians[li] = self._solve_loop(loop, jacobians.get(li))
            if np.allclose(self.values(free), before, rtol=1e-14, atol=0):
                break

    def values(self, ks):
        return np.array([self.links[k][0].instance.get_real(
            [self.links[k][0].vr[self.links[k][1]]])[0] for k in ks])

    def _set(self, loop, u):
        for k, value in zip(loop, u, strict=False):
            _, _, d, inp = self.links[k]
            d.instance.set_real([d.vr[inp]], [value])

    def _inputs(self, loop):
        return np.array([self.links[k][2].instance.get_real(
            [self.links[k][2].vr[self.links[k][3]]])[0] for k in loop])

    def _residual(self, loop, u):
        self._set(loop, u)
        return u - self.values(loop)

    def _solve_loop(self, loop, jac):
        u = self._inputs(loop)
        r = self._residual(loop, u)
        for it in range(_NEWTON_ITERATIONS):
            scale = 1.0 + np.max(np.abs(u), initial=0.0)
            if np.max(np.abs(r), initial=0.0) <= _NEWTON_TOL * scale:
                return jac
            if jac is None or it > 1:
                jac = self._jacobian(loop, u, r)
            try:
                du = np.linalg.solve(jac, -r)
            except np.linalg.LinAlgError:
                raise FMUError(f"the algebraic loop through {self._describe(loop)} is "
                               "singular") from None
            u = u + du
            r = self._residual(loop, u)
        raise FMUError(f"the algebraic loop through {self._describe(loop)} did not converge "
                       f"(residual {np.max(np.abs(r)):.3g})")

    def _jacobian(self, loop, u, r):
        n = len(loop)
        jac = np.empty((n, n))
        for c in range(n):
            e = 1e-7 * (1.0 + abs(u[c]))
            up = u.copy()
            up[c] += e
            jac[:, c] = (self._residual(loop, up) - r) / e
        self._set(loop, u)
        return jac

    def _describe(self, loop):
        return ", ".join(f"{s.name}.{out} -> {d.name}.{inp}"
                         for s, out, d, inp in (self.links[k] for k in loop))


def _check_options(order, extrapolation):
    if order not in ("jacobi", "gauss-seidel"):
        raise FMUError(f"order must be 'jacobi' or 'gauss-seidel', got {order!r}")
    if extrapolation not in ("hold", "linear"):
        raise FMUError(f"extrapolation must be 'hold' or 'linear', got {extrapolation!r}")


def cosimulate(fmus, connections, stop_time, step, start_time=0.0, order="gauss-seidel",
               extrapolation="hold", parameters=None, interfaces=None, tolerance=1e-6,
               rejection_tolerance=None, max_halvings=4, output_interval=None):
    """Co-simulate FMUs coupled output to input; returns a :class:`~acausal.Result`.

    Parameters
    ----------
    fmus : dict of str -> path, or list of paths
        FMUs by instance name (a list: named by their model names). The order is the
        Gauss-Seidel order.
    connections : list of (str, str)
        ``("<instance>.<output>", "<instance>.<input>")`` pairs.
    stop_time, step : float
        End time and communication step [s].
    start_time : float
    order : {"gauss-seidel", "jacobi"}
    extrapolation : {"hold", "linear"}
    parameters : dict, optional
        Start values of parameters (or other variables) by ``"<instance>.<variable>"``,
        set before initialization.
    interfaces : dict of str -> {"cs", "me"}, optional
        Interface per instance (default: Co-Simulation when the FMU has it).
    tolerance : float
        Relative tolerance given to the FMUs (and to the integrator of ME FMUs).
    rejection_tolerance : float, optional
        Enable step rejection (see the module documentation).
    max_halvings : int
        Deepest subdivision of a rejected step.
    output_interval : float, optional
        Record every this many seconds (a multiple of ``step``; default every step).

    Returns
    -------
    Result
        Every Real variable of every FMU as ``"<instance>.<variable>"``.
    """
    _check_options(order, extrapolation)
    if not step > 0 or not stop_time > start_time:
        raise FMUError(f"need step > 0 and stop_time > start_time (got step={step}, "
                       f"start_time={start_time}, stop_time={stop_time})")
    interfaces = dict(interfaces or {})
    slaves, opened = {}, []
    try:
        if not isinstance(fmus, dict):
            paths, fmus = list(fmus), {}
            for p in paths:
                f = open_fmu(p)
                opened.append(f)
                fmus[f.name] = f
        for name, path in fmus.items():
            fmu = open_fmu(path)
            if fmu is not path:
                opened.append(fmu)
            slaves[name] = _Slave(name, fmu, interfaces.get(name), tolerance)
        return _Master(slaves, connections, order, extrapolation, rejection_tolerance,
                       max_halvings).run(start_time, stop_time, step, parameters or {},
                                         tolerance, output_interval)
    finally:
        for s in slaves.values():
            s.instance.close()
        for f in opened:   # FMUs opened here are extracted here: remove them
            f.close()


class _Master:
    def __init__(self, slaves, connections, order, extrapolation, rejection_tolerance,
                 max_halvings):
        self.slaves = slaves
        self.coupling = _Coupling(slaves, connections)
        self.order, self.extrapolation = order, extrapolation
        self.rejection = rejection_tolerance
        self.max_halvings = max_halvings
        self.jacobians = {}
        self.previous = None   # link values at the previous communication point
        self.statistics = {"steps": 0, "rejected": 0, "not_rejected": 0}

    def _link_values(self):
        return self.coupling.values(range(len(self.coupling.links)))

    def _set_inputs(self, values):
        for (_, _, d, inp), y in zip(self.coupling.links, values, strict=True):
            d.instance.set_real([d.vr[inp]], [y])

    def _record(self, t, rows, times):
        row = []
        for s in self.slaves.values():
            row.extend(s.instance.get_real(s.record_vrs))
        rows.append(row)
        times.append(t)

    def run(self, t0, tf, h, parameters, tolerance, output_interval):
        for ref, value in parameters.items():
            s, var = _split(ref, self.slaves, "parameter")
            s.instance.set_real([s.vr[var]], [value])
        for s in self.slaves.values():
            s.instance.setup(t0, tf, tolerance)
        self.coupling.consistent(self.jacobians)
        for s in self.slaves.values():
            s.start(t0, tf, tolerance)
        self.coupling.consistent(self.jacobians)
        every = 1 if output_interval is None else max(1, int(round(output_interval / h)))
        n = int(round((tf - t0) / h))
        times, rows = [], []
        self._record(t0, rows, times)
        for k in range(n):
            t = t0 + k * h
            h_k = (t0 + (k + 1) * h) - t if k < n - 1 else tf - t
            self._advance(t, h_k, 0)
            if (k + 1) % every == 0 or k == n - 1:
                self._record(t + h_k, rows, times)
        names = [f"{s.name}.{v}" for s in self.slaves.values() for v in s.recorded]
        return Result(np.array(times), names, np.array(rows), statistics=self.statistics)

    def _advance(self, t, h, depth):
        """One communication step [t, t + h], with rejection and halving if enabled."""
        current = self._link_values()
        used = self._extrapolated(current, h)
        can_reject = (self.rejection is not None and depth < self.max_halvings
                      and all(s.can_state for s in self.slaves.values()))
        saved = ([s.get_state() for s in self.slaves.values()], self.previous) \
            if can_reject else None
        try:
            ok = self._step_all(t, h, used)
            discarded = not ok
            if ok:
                self.coupling.consistent(self.jacobians)
            if can_reject:
                after = self._link_values()
                scale = np.maximum(np.abs(after), np.abs(current)) + 1e-6
                ok = ok and bool(np.all(np.abs(after - used) <= self.rejection * scale))
            if not ok and can_reject and not all(
                    s.can_restore(state)
                    for s, state in zip(self.slaves.values(), saved[0], strict=True)):
                if not discarded:
                    self.statistics["not_rejected"] += 1
                    ok = True
                can_reject = False
            if not ok and not can_reject:
                raise FMUError(f"an FMU discarded the step from t={t:g} (h={h:g}) and step "
                               "rejection is not possible")
            if not ok:
                self.statistics["rejected"] += 1
                states, self.previous = saved
                for s, state in zip(self.slaves.values(), states, strict=True):
                    s.set_state(state)
                self._set_inputs(current)
                self._advance(t, h / 2, depth + 1)
                self._advance(t + h / 2, h / 2, depth + 1)
                return
        finally:
            if saved is not None:
                for s, state in zip(self.slaves.values(), saved[0], strict=True):
                    s.free_state(state)
        self.previous = (current, h)
        self.statistics["steps"] += 1

    def _extrapolated(self, current, h):
        if self.extrapolation == "hold" or self.previous is None:
            return current
        before, h_before = self.previous
        return current + (current - before) * (0.5 * h / h_before)

    def _step_all(self, t, h, used):
        links = self.coupling.links
        self._set_inputs(used)
        ok = True
        done = set()
        for s in self.slaves.values():
            if self.order == "gauss-seidel":
                # Inputs from FMUs that already stepped take their values at t + h.
                for (src, out, d, inp) in links:
                    if d is s and src.name in done:
                        d.instance.set_real([d.vr[inp]], src.instance.get_real([src.vr[out]]))
            ok = s.step(t, h) and ok
            done.add(s.name)
        return ok
