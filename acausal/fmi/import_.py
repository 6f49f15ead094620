"""``import_fmu``: an FMU as a component of an acausal model.

The component has one :class:`~acausal.RealInput` per FMU input and one
:class:`~acausal.RealOutput` per FMU output (named as in the FMU; characters that cannot
appear in a Python identifier, e.g. the dots of hierarchical names, become ``_``), and the
FMU's parameters as its parameters (unit, start, min, max from the model description; the
names stay the FMU's, so ``fmu.inertia.J`` is the parameter path and ``import_fmu(path,
**{"inertia.J": 2.0})`` sets it).

For a Model Exchange FMU the FMU's equations become part of the model's DAE: the FMU's
continuous states are variables of the component (start values from the FMU, fixed), and
its derivatives and outputs are a casadi Function of ``(t, x, u, p)`` evaluated by the FMU
and embedded in the model's SX expressions as a call node. So the FMU is integrated,
differentiated (sensitivities, :func:`acausal.fit`) and optimized with the rest of the model.

Derivatives of that Function come from the FMU's directional derivatives when it provides
them, per column group (states, inputs, parameters) only where they agree with finite
differences at the start point: FMUs whose dependency lists omit parameters report a zero
parameter Jacobian, which this check catches. Elsewhere central finite differences are used.
What was chosen is in ``component.jacobian_source``.

Events of the FMU (FMI 2.0 and 3.0 Model Exchange) take part in :func:`acausal.simulate`:
each event indicator ``z_i`` becomes an event condition ``z_i > 0`` of the component, so its
crossings are located like those of native ``event()`` conditions; at every event of the
model (the FMU's, a native component's, a time event) the FMU runs its event iteration and
may re-initialize its states, and its ``nextEventTime`` becomes a time event of the run
(:class:`FMUEvents`, the simulator's event-handler protocol). Outside ``simulate()`` the
FMU rests at its initialization.

Limits: :func:`acausal.fit` and :func:`acausal.optimize` do not handle events, the FMU's no
more than native ones: they integrate through them, so fit only FMUs without events (or
over a horizon free of them). A model containing an imported FMU can be simulated and
fitted but not exported as an FMU.
"""

import re
import weakref

import casadi as ca
import numpy as np

from ..component import Component
from ..connector import RealInput, RealOutput
from ..errors import FMUError
from ..variable import Parameter, Variable, der, time
from .binding import Instance, open_fmu

__all__ = ["import_fmu", "FMUComponent", "FMUEvents"]

#: Relative agreement required between FMU directional derivatives and finite differences.
DERIVATIVE_CHECK_RTOL = 1e-4


def _identifier(name):
    ident = re.sub(r"\W", "_", name)
    return ident if ident.isidentifier() else f"_{ident}"


class FMUComponent(Component):
    """A component whose behaviour is an FMU (see :func:`import_fmu`).

    Attributes
    ----------
    fmu : OpenFMU
        The extracted, checked FMU.
    input_names, output_names : dict of str -> str
        Connector attribute name -> FMU variable name.
    state_names : list of str
        FMU states (variables of this component, in the FMU's state order).
    local_names : list of str
        The FMU's other continuous Real variables (locals, and outputs under their FMU
        name when it is not a Python identifier), variables of this component computed by
        the FMU wherever results report them (``res["plant.spring.f"]``).
    jacobian_source : dict of str -> str
        ``"fmu"`` or ``"finite differences"`` for ``"states"``, ``"inputs"``,
        ``"parameters"``.
    fmu_events : FMUEvents or None
        The FMU's events (None when it has no event indicators, discrete variables or time
        events).
    """

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        md = self.fmu.description
        object.__setattr__(self, "input_names", {})
        object.__setattr__(self, "output_names", {})
        for causality, cls, names in (("input", RealInput, self.input_names),
                                      ("output", RealOutput, self.output_names)):
            for v in md.by_causality(causality):
                if v.type != "Real":
                    raise FMUError(f"{self.fmu.path}: {causality} {v.name!r} is of type "
                                   f"{v.type}; only Real inputs and outputs are supported")
                ident = _identifier(v.name)
                names[ident] = v.name
                self.add(ident, cls(v.description, unit=v.unit or "1"))
        object.__setattr__(self, "_function", None)
        object.__setattr__(self, "_indicators", None)
        object.__setattr__(self, "_locals", None)
        events = None
        if self._event_info is not None:
            events = FMUEvents(self, *self._event_info)
        object.__setattr__(self, "fmu_events", events)

    # -- the FMU as a casadi Function -----------------------------------------------------
    def _me_function(self):
        if self._function is None:
            object.__setattr__(self, "_function", _MEFunction(self))
        return self._function

    def equations(self):
        md = self.fmu.description
        if md.model_exchange is None:
            raise FMUError(f"{self.fmu.path}: a Co-Simulation-only FMU cannot become part of "
                           "a model's equations; couple it with acausal.fmi.cosim.cosimulate")
        f = self._me_function()
        x = [getattr(self, n) for n in self.state_names]
        u = [getattr(self, n).__SX__() for n in self.input_names]
        p = [getattr(self, v.name) for v in self._parameters]
        arg = ca.vertcat(time, *x, *u, *p)
        out = f(arg)
        eqs = [der(xi) == out[i] for i, xi in enumerate(x)]
        eqs += [getattr(self, ident).__SX__() == out[len(x) + j]
                for j, ident in enumerate(self.output_names)]
        if self.local_names:
            # Evaluated only where they are reported (no equation depends on them).
            if self._locals is None:
                vr = {v.name: v.value_reference for v in self.fmu.description.variables}
                refs = [vr[n] for n in self.local_names]
                object.__setattr__(self, "_locals", _MEReadout(
                    f, "locals", len(refs), lambda v: f.values(v, refs)))
            values = self._locals(arg)
            eqs += [getattr(self, n) == values[k] for k, n in enumerate(self.local_names)]
        if self.fmu_events is not None and self.fmu_events.n_indicators:
            if self._indicators is None:
                n = self.fmu_events.n_indicators
                object.__setattr__(self, "_indicators", _MEReadout(
                    f, "indicators", n, lambda v: f.indicators(v, n)))
            z = self._indicators(arg)
            # FMI: an event occurs when z_i > 0 changes to z_i <= 0 or back.
            for i in range(self.fmu_events.n_indicators):
                self.event(z[i] > 0)
        return super().equations() + eqs

    def event_handlers(self):
        """The objects through which :func:`acausal.simulate` drives this component's
        events (see :mod:`acausal.simulation`): its :class:`FMUEvents` when the FMU has any."""
        return [] if self.fmu_events is None else [self.fmu_events]


class _MEFunction(ca.Callback):
    """``[xdot; y] = F([t; x; u; p])`` evaluated by one Model Exchange instance."""

    def __init__(self, comp):
        ca.Callback.__init__(self)
        md = comp.fmu.description
        self.instance = comp._instance
        vr = {v.name: v.value_reference for v in md.variables}
        self.state_vr = [vr[n] for n in md.states]
        self.der_vr = [vr[n] for n in md.derivatives]
        self.in_vr = [vr[n] for n in comp.input_names.values()]
        self.out_vr = [vr[n] for n in comp.output_names.values()]
        self.par_vr = [v.value_reference for v in comp._parameters]
        self.nx, self.nu, self.np = len(self.state_vr), len(self.in_vr), len(self.par_vr)
        self.ny = len(self.out_vr)
        self.n_in_total = 1 + self.nx + self.nu + self.np
        self.p_set = None
        self.path = comp.fmu.path
        self._forward = []
        self.source = {"states": "finite differences", "inputs": "finite differences",
                       "parameters": "finite differences"}
        self.construct(f"fmu_{_identifier(md.model_name)}", {})
        if md.model_exchange["directional_derivatives"]:
            self._check_directional(comp)
        comp.jacobian_source = dict(self.source)

    def get_n_in(self):
        return 1

    def get_n_out(self):
        return 1

    def get_sparsity_in(self, i):
        return ca.Sparsity.dense(self.n_in_total, 1)

    def get_sparsity_out(self, i):
        return ca.Sparsity.dense(self.nx + self.ny, 1)

    def _load(self, v):
        v = np.asarray(v, dtype=float).ravel()
        t, x = v[0], v[1:1 + self.nx]
        u = v[1 + self.nx:1 + self.nx + self.nu]
        p = v[1 + self.nx + self.nu:]
        inst = self.instance
        if self.np and (self.p_set is None or np.any(p != self.p_set)):
            inst.set_parameters(self.par_vr, p)
            self.p_set = p.copy()
        inst.set_time(t)
        if self.nx:
            inst.set_states(x)
        inst.set_real(self.in_vr, u)

    def evaluate(self, v):
        self._load(v)
        inst = self.instance
        xdot = inst.get_derivatives() if self.nx else np.zeros(0)
        y = inst.get_real(self.out_vr)
        return np.concatenate([xdot, y])

    def eval(self, arg):
        return [ca.DM(self.evaluate(arg[0]))]

    def indicators(self, v, n):
        """The FMU's ``n`` event indicators at ``v = [t; x; u; p]``."""
        self._load(v)
        return self.instance.get_event_indicators(n)

    def values(self, v, refs):
        """The FMU's Real variables ``refs`` (value references) at ``v = [t; x; u; p]``."""
        self._load(v)
        return self.instance.get_real(refs)

    # -- derivatives ----------------------------------------------------------------------
    def directional(self, v, columns):
        """Columns of d[xdot; y]/d[t; x; u; p] by the FMU's directional derivatives."""
        self._load(v)
        known = [None] + self.state_vr + self.in_vr + self.par_vr
        unknown = self.der_vr + self.out_vr
        out = np.zeros((self.nx + self.ny, len(columns)))
        for k, c in enumerate(columns):
            out[:, k] = self.instance.directional_derivative(unknown, [known[c]], [1.0])
        return out

    def finite_differences(self, v, columns):
        v = np.asarray(v, dtype=float).ravel()
        out = np.zeros((self.nx + self.ny, len(columns)))
        for k, c in enumerate(columns):
            e = 1e-6 * (1.0 + abs(v[c]))
            vp, vm = v.copy(), v.copy()
            vp[c] += e
            vm[c] -= e
            out[:, k] = (self.evaluate(vp) - self.evaluate(vm)) / (2 * e)
        return out

    def groups(self):
        nx, nu = self.nx, self.nu
        return {"states": list(range(1, 1 + nx)),
                "inputs": list(range(1 + nx, 1 + nx + nu)),
                "parameters": list(range(1 + nx + nu, self.n_in_total))}

    def _check_directional(self, comp):
        """Use the FMU's directional derivatives per column group where they agree with
        finite differences at the start point (perturbed off zero, so that a Jacobian that
        vanishes at rest does not pass by accident)."""
        md = comp.fmu.description
        start = {v.name: v.start for v in md.variables}
        v0 = np.concatenate([[0.0],
                             [start.get(n) or 0.0 for n in md.states],
                             [start.get(n) or 0.0 for n in comp.input_names.values()],
                             [p.start for p in comp._parameters]])
        rng = np.random.default_rng(0)
        v0[1:1 + self.nx + self.nu] += 0.1 * rng.standard_normal(self.nx + self.nu)
        for group, cols in self.groups().items():
            if not cols:
                continue
            try:
                ad = self.directional(v0, cols)
            except FMUError:
                continue
            fd = self.finite_differences(v0, cols)
            scale = np.max(np.abs(fd), initial=0.0) + 1e-8
            if np.max(np.abs(ad - fd), initial=0.0) <= DERIVATIVE_CHECK_RTOL * scale:
                self.source[group] = "fmu"
        self.evaluate(v0)

    def forward(self, v, seeds):
        """d[xdot; y]/d[t; x; u; p] times each column of ``seeds``: the FMU's directional
        derivatives for the groups where they were verified, a central difference along the
        seed elsewhere (the time column always)."""
        v = np.asarray(v, dtype=float).ravel()
        seeds = np.asarray(seeds, dtype=float).reshape(self.n_in_total, -1)
        out = np.zeros((self.nx + self.ny, seeds.shape[1]))
        known = [None] + self.state_vr + self.in_vr + self.par_vr
        unknown = self.der_vr + self.out_vr
        exact = [c for group, cols in self.groups().items() if self.source[group] == "fmu"
                 for c in cols]
        rest = np.ones(self.n_in_total, dtype=bool)
        rest[exact] = False
        for k in range(seeds.shape[1]):
            seed = seeds[:, k]
            if not np.any(seed):
                continue
            if exact and np.any(seed[exact]):
                self._load(v)
                out[:, k] += self.instance.directional_derivative(
                    unknown, [known[c] for c in exact], seed[exact])
            direction = np.where(rest, seed, 0.0)
            if np.any(direction):
                e = 1e-6 * (1.0 + np.linalg.norm(v[rest])) / np.linalg.norm(direction)
                out[:, k] += (self.evaluate(v + e * direction)
                              - self.evaluate(v - e * direction)) / (2 * e)
        return out

    def has_forward(self, nfwd):
        return True

    def get_forward(self, nfwd, name, inames, onames, opts):
        fwd = _MEForward(name, self, nfwd)
        self._forward.append(fwd)   # casadi does not own Python callbacks
        return fwd


class _MEForward(ca.Callback):
    """Forward derivatives of :class:`_MEFunction`: inputs v, the nominal output (unused)
    and ``nfwd`` seed columns; second derivatives by finite differences."""

    def __init__(self, name, fun, nfwd):
        ca.Callback.__init__(self)
        self.fun, self.nfwd = fun, nfwd
        self.construct(name, {"enable_fd": True})

    def get_n_in(self):
        return 3

    def get_n_out(self):
        return 1

    def get_sparsity_in(self, i):
        n, m = self.fun.n_in_total, self.fun.nx + self.fun.ny
        return [ca.Sparsity.dense(n, 1), ca.Sparsity.dense(m, 1),
                ca.Sparsity.dense(n, self.nfwd)][i]

    def get_sparsity_out(self, i):
        return ca.Sparsity.dense(self.fun.nx + self.fun.ny, self.nfwd)

    def eval(self, arg):
        return [ca.DM(self.fun.forward(arg[0], arg[2]))]


class _MEReadout(ca.Callback):
    """A vector that the instance of ``fun`` reports at ``[t; x; u; p]`` (its event
    indicators, its locals): ``read(v)`` gives its ``n`` values. Only relations and
    reported variables use these, so derivatives are finite differences (for fits to a
    local)."""

    def __init__(self, fun, what, n, read):
        ca.Callback.__init__(self)
        self.fun, self.n, self.read = fun, n, read
        self.construct(f"{fun.name()}_{what}", {"enable_fd": True})

    def get_n_in(self):
        return 1

    def get_n_out(self):
        return 1

    def get_sparsity_in(self, i):
        return ca.Sparsity.dense(self.fun.n_in_total, 1)

    def get_sparsity_out(self, i):
        return ca.Sparsity.dense(self.n, 1)

    def eval(self, arg):
        return [ca.DM(self.read(arg[0]))]


class FMUEvents:
    """The events of an imported Model Exchange FMU, driven by :func:`acausal.simulate`.

    An event handler in the sense of :mod:`acausal.simulation`: the simulator calls
    :meth:`start` before initializing the model, :meth:`handle_event` at every event of the
    model (with the FMU's states and inputs at the event), :meth:`completed_step` at
    accepted output points, and :meth:`stop` at the end of the run. The FMU is reset and
    initialized at the start of every run, so that its discrete states do not carry over
    from an earlier one.

    Attributes
    ----------
    n_indicators : int
        Number of event indicators (each an event condition of the component).
    completed_step_needed : bool
        Whether the FMU wants ``completedIntegratorStep`` calls.
    stop_requested : bool
        The FMU asked to terminate the simulation (``terminateSimulation``).
    """

    def __init__(self, component, n_indicators, completed_step_needed):
        self.component = component
        self.n_indicators = n_indicators
        self.completed_step_needed = completed_step_needed
        self.stop_requested = False
        # (t0, tf, parameters) of the run's initialization (None: still the import's), the
        # FMU's next time event, and (t, values) of its last event iteration.
        self._initialized = self._next = self._last = None

    # -- what the simulator reads (hierarchical names in the model) ---------------------
    @property
    def name(self):
        return f"{self.component.path} (imported from {self.component.fmu.path})"

    @property
    def states(self):
        """The FMU's states, which :meth:`handle_event` may re-initialize."""
        comp = self.component
        return [comp.quantity(n).path for n in comp.state_names]

    @property
    def variables(self):
        """What :meth:`handle_event` is given: the FMU's states, then its inputs."""
        comp = self.component
        return self.states + [getattr(comp, i).quantity.path for i in comp.input_names]

    @property
    def parameters(self):
        comp = self.component
        return [comp.quantity(v.name).path for v in comp._parameters]

    # -- the protocol ---------------------------------------------------------------------
    def start(self, t0, tf, parameters):
        """Reset the FMU and initialize it at ``t0`` with these parameter values."""
        info = self._initialize(t0, tf, parameters)
        if info.terminate:
            raise FMUError(f"{self.name}: the FMU requested to terminate the simulation "
                           f"during its initialization at t={t0:g}")
        self.stop_requested = False

    def stop(self):
        """End of the run: the FMU goes back to its initialization (at the start time and
        parameters of the run), where evaluations outside simulate() expect it."""
        if self._initialized is not None:
            self._initialize(*self._initialized)

    def _initialize(self, t0, tf, parameters):
        fun, inst = self.component._me_function(), self.component._instance
        inst.reset()
        inst.set_real(fun.par_vr, parameters)
        inst.setup(t0, tf)
        info = inst.exit_initialization()
        fun.p_set = np.array(parameters, dtype=float)
        self._initialized = (t0, tf, fun.p_set)
        self._next, self._last = info.next_event_time, None
        return info

    def next_time_event(self):
        """The FMU's next time event (``nextEventTime``), or None."""
        return self._next

    def handle_event(self, t, values):
        """The FMU's event iteration at ``t``: enter event mode, update the discrete states
        until the FMU needs no more iterations, back to continuous-time mode.

        Called once per iteration of the model's event iteration; a repeated call at the
        same instant with the same states and inputs does nothing.

        Returns
        -------
        numpy.ndarray or None
            None when the call did nothing, else the FMU's continuous states after the
            event (from ``getContinuousStates`` when it reports that it changed them).
        """
        fun, inst = self.component._me_function(), self.component._instance
        values = np.asarray(values, dtype=float)
        if self._last is not None and self._last[0] == t and np.array_equal(self._last[1],
                                                                            values):
            return None
        self._set_point(t, values)
        inst.enter_event_mode()
        info = inst.update_discrete_states()
        x = inst.get_states() if info.states_changed else values[:fun.nx]
        inst.enter_continuous_time_mode()
        self._next = info.next_event_time
        self.stop_requested = info.terminate
        self._last = (t, np.concatenate([x, values[fun.nx:]]))
        return x

    def completed_step(self, t, values):
        """``completedIntegratorStep`` at an accepted point; True when the FMU asks for an
        event there (a step event)."""
        if not self.completed_step_needed:
            return False
        self._set_point(t, np.asarray(values, dtype=float))
        enter, terminate = self.component._instance.completed_integrator_step()
        self.stop_requested = self.stop_requested or terminate
        return enter

    def _set_point(self, t, values):
        fun, inst = self.component._me_function(), self.component._instance
        inst.set_time(t)
        if fun.nx:
            inst.set_states(values[:fun.nx])
        inst.set_real(fun.in_vr, values[fun.nx:])


def _me_instance(fmu, params, values):
    """An initialized Model Exchange instance with the given parameter values, and the
    :class:`~acausal.fmi.binding.EventInfo` of its initialization."""
    inst = Instance(fmu, "me", _identifier(fmu.description.model_name))
    try:
        inst.set_real([v.value_reference for v in params], values)
        inst.setup(0.0)
        return inst, inst.exit_initialization()
    except BaseException:
        inst.close()   # a refused FMU keeps no instance of its binary
        raise


def import_fmu(path, **parameters):
    """Import an FMU (FMI 2.0 or 3.0) as a component.

    Parameters
    ----------
    path : str or path-like
        The ``.fmu`` file. It is extracted into a private temporary folder after the checks
        of :mod:`acausal.fmi.safety`.
    **parameters
        Values of FMU parameters by their FMU names (``**{"inertia.J": 2.0}``).

    Returns
    -------
    FMUComponent
        Add it to a model (``m.plant = import_fmu("plant.fmu")``) and connect its signals;
        see the module documentation.

    Raises
    ------
    FMUError
        A malformed, unsafe or foreign-platform FMU, naming the file and the entry or
        variable concerned.
    """
    fmu = open_fmu(path)
    try:
        return _component(fmu, parameters)
    except BaseException:
        fmu.close()   # a refused FMU leaves no extracted files behind
        raise


def _local_names(md, reals, taken):
    """The continuous Real variables of a Model Exchange FMU that become reported variables
    of its component: all but states, derivatives, parameters, inputs and names already
    taken (an output whose FMU name is an identifier is its RealOutput)."""
    if md.model_exchange is None:
        return []
    derivatives = set(md.derivatives)
    return [v.name for v in reals
            if v.causality in ("local", "output") and v.variability == "continuous"
            and v.name not in taken and v.name not in derivatives
            and not (v.causality == "output" and v.name.isidentifier())]


def _component(fmu, parameters):
    md = fmu.description
    reals = [v for v in md.variables if v.type == "Real"]
    params = [v for v in reals if v.causality == "parameter"]
    states = md.states
    names = {v.name for v in params}
    for name in parameters:
        if name not in names:
            raise FMUError(f"{fmu.path}: {name!r} is not a parameter of the FMU (parameters: "
                           f"{', '.join(v.name for v in params) or 'none'})")
    for v in params:
        if v.start is None:
            raise FMUError(f"{fmu.path}: parameter {v.name!r} has no start value")
    instance, x0, event_info = None, {}, None
    if md.model_exchange is not None:
        # The FMU's own initialization gives the initial states (at these parameter values).
        instance, info = _me_instance(fmu, params,
                                      [parameters.get(v.name, v.start) for v in params])
        x0 = dict(zip(states, instance.get_states(), strict=False))
        n_indicators, completed_step = md.model_exchange_events
        discrete = any(v.variability == "discrete" and v.causality != "parameter"
                       for v in md.variables)
        if n_indicators or discrete or info.next_event_time is not None:
            event_info = (n_indicators, completed_step)
    namespace = {"fmu": fmu, "_parameters": params, "state_names": list(states),
                 "jacobian_source": {}, "_instance": instance, "_event_info": event_info}
    for v in params:
        namespace[v.name] = Parameter(v.start, unit=v.unit or "1", description=v.description,
                                      min=v.min, max=v.max)
    by_name = {v.name: v for v in reals}
    for n in states:
        v = by_name[n]
        namespace[n] = Variable(x0.get(n, v.start or 0.0), unit=v.unit or "1",
                                description=v.description, fixed=True, nominal=v.nominal)
    namespace["local_names"] = _local_names(md, reals, namespace)
    for n in namespace["local_names"]:
        v = by_name[n]
        namespace[n] = Variable(unit=v.unit or "1", description=v.description)
    cls = type(_identifier(md.model_name) or "FMU", (FMUComponent,), namespace)
    component = cls(**parameters)
    if instance is not None:
        weakref.finalize(component, instance.close)
    return component
