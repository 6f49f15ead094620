"""The event iteration of a hybrid simulation run, at the start and at every event.

:class:`EventIteration` works on the discrete vector ``d`` of a run (the held relations,
the ``pre()`` values, ``initial()``): it finds the relations consistent with the equations
at an instant (:func:`acausal.events.consistent_conditions`), initializes the model
(:meth:`EventIteration.initialize`), and iterates Modelica's event iteration
(:meth:`EventIteration.iterate`): pre() values updated, fired reinits and event handlers
acting, until nothing changes; a mode whose equations are singular is an error. The
mixed system's theory is in :mod:`acausal.events`.
"""

import casadi as ca
import numpy as np

from .errors import SimulationError
from .events import InconsistentModes, consistent_conditions, relation_ties, rounded_relations
from .services import Numeric

__all__ = ["EventIteration", "EventFunctions", "MAX_EVENT_ITERATIONS", "SINGULAR_RCOND"]

#: Event iterations at one instant before giving up (chattering or inconsistent modes).
MAX_EVENT_ITERATIONS = 50
#: A mode-dependent linear block whose Jacobian has a reciprocal condition number below
#: this is singular in the current mode.
SINGULAR_RCOND = 1e-12


class EventFunctions:
    """A hybrid model's event functions of ``(t, x, z, p, d)``: relations, their ties,
    crossings, when-conditions, reinits, the discrete values and the switched blocks'
    Jacobians, with the inputs replaced by ``u_expr`` (an expression in time)."""

    def __init__(self, rm, u_expr):
        args = [rm.t, rm.x, rm.z, rm.p, rm.d]
        sub = lambda e: ca.substitute(e, rm.u, u_expr)  # noqa: E731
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


class EventIteration:
    """The event iteration of a run of ``rm`` with parameters ``p`` and start values ``s``.

    ``functions`` are the hybrid model's :class:`EventFunctions`, ``inputs(t)`` the run's
    input values, ``handlers`` its :class:`~acausal.hybrid_run.EventHandlers`.
    """

    def __init__(self, rm, p, s, inputs, functions, handlers):
        self.rm, self.p, self.s, self.inputs = rm, p, s, inputs
        self.rel_fun, self.when_fun = functions.rel_fun, functions.when_fun
        self.reinit_fun, self.tie_fun = functions.reinit_fun, functions.tie_fun
        self.disc_fun, self.block_funs = functions.disc_fun, functions.block_funs
        self.handlers = handlers
        self.nc = len(rm.condition_names)
        self.npre = len(rm.pre_sources)

    def relations(self, t, x, z, d):
        return self.rel_fun(t, x, z, self.p, d)

    def flipped(self, t, x, z, d):
        """Whether a relation has left its held value; one whose sides are equal up to
        rounding has not (the event iteration may have held it either way there)."""
        if not self.nc:
            return False
        changed = self.relations(t, x, z, d) != d[:self.nc]
        return np.any(changed) and np.any(changed & (self.tie_fun(t, x, z, self.p, d) < 0.5))

    def with_(self, d, conditions=None, pres=None, init=None):
        """``d`` with its held relations, its pre() values or its ``initial()`` replaced."""
        d = d.copy()
        if conditions is not None:
            d[:self.nc] = conditions
        if pres is not None:
            d[self.nc:self.nc + self.npre] = pres
        if init is not None and d.size:
            d[-1] = init
        return d

    def initialize(self, t0):
        """Initial values: pre() = start values, the initial mixed system solved for the
        relations (the initial state depends on the modes they select), then the event
        iteration."""
        rm = self.rm
        d = self.with_(rm.d_start, init=1.0)
        states = {}

        def initial(c):
            key = c.tobytes()
            if key not in states:
                states[key] = rm.initial_state(self.p, self.s, self.inputs(t0), t0,
                                               self.with_(d, conditions=c))
            return states[key]

        c = self.consistent(t0, initial, d)
        d = self.with_(d, conditions=c)
        x, z = initial(c)
        pres = np.array(self.disc_fun(t0, x, z, self.p, d)).ravel()
        d = self.with_(d, pres=pres, init=0.0)
        return self.iterate(t0, x, z, d)

    def consistent(self, t, point, d):
        """The relations consistent with the equations at t for the pre() values of ``d``
        (:func:`acausal.events.consistent_conditions`); ``point(c)`` is the (x, z) the
        relations ``c`` give. Where a search is needed, the combination that changes the
        fewest discrete values wins."""
        pre = d[self.nc:self.nc + self.npre]

        def evaluate(c):
            return self.relations(t, *point(c), self.with_(d, conditions=c))

        def changes(c):
            dc = self.with_(d, conditions=c)
            return int(np.sum(np.array(self.disc_fun(t, *point(c), self.p, dc)).ravel()
                              != pre))

        def ties(c):
            return self.tie_fun(t, *point(c), self.p, self.with_(d, conditions=c)) > 0.5
        try:
            return consistent_conditions(evaluate, d[:self.nc], changes,
                                         self.rm.condition_names, ties)
        except InconsistentModes as exc:
            raise InconsistentModes(f"{self.rm.name}: at t={t:g} {exc}") from None

    def consistent_or_step(self, t, x, z, d):
        """The relations consistent with the equations at ``(x, z)`` for the pre() values
        of ``d``; where none are, the relations evaluated once from the values the held
        relations give (one round of Modelica's event iteration).

        With pre() fixed, a mode machine with hysteresis can have no consistent mode: MSL's
        locked OneWayClutch must start sliding when ``sa > tau0_max``, and sliding makes
        ``sa`` smaller than ``tau0_max``. It stays sliding through ``pre(startForward) and
        sa > tau0``, which only holds once pre(startForward) is true: a tool's event
        iteration reaches it because it updates pre() after each evaluation of the
        relations (OpenModelica's ``relationsPre``, Dymola alike), so the next round's
        mixed system has a consistent mode (rounds that never settle end in the iteration
        limit's error).
        """
        try:
            return self.consistent(t, lambda c, point=(x, z): point, d)
        except InconsistentModes:
            return np.asarray(self.relations(t, x, z, d), dtype=float).ravel()

    def iterate(self, t, x, z, d):
        """Modelica's event iteration: the mixed system (relations consistent with the
        equations, pre() values fixed) is solved, then every discrete value that changed
        becomes its pre() value, fired reinits and event handlers act, until nothing
        changes."""
        rm = self.rm
        whens_before = np.array(self.when_fun(t, x, z, self.p, d)).ravel()
        for _ in range(MAX_EVENT_ITERATIONS):
            c = self.consistent_or_step(t, x, z, d)
            d1 = self.with_(d, conditions=c)
            pres = np.array(self.disc_fun(t, x, z, self.p, d1)).ravel()
            d1 = self.with_(d1, pres=pres)
            whens = np.array(self.when_fun(t, x, z, self.p, d1)).ravel()
            fired = (whens > 0.5) & (whens_before <= 0.5)
            if np.any(fired):
                x = self.reinit(t, x, z, d1, fired)
            whens_before = whens
            x, acted = self.handlers.handle_event(t, x, z, d1)
            if np.array_equal(d1, d) and not np.any(fired) and not acted:
                self.check_regular(t, x, z, d)
                return x, z, d
            d = d1
        self.check_regular(t, x, z, d)
        raise SimulationError(
            f"{rm.name}: event iteration at t={t:g} did not converge within "
            f"{MAX_EVENT_ITERATIONS} iterations (the discrete variables "
            f"{', '.join(rm.discrete_names[:6])} keep changing)")

    def check_regular(self, t, x, z, d):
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

    def reinit(self, t, x, z, d, fired):
        """The states after the reinits of the when-clauses that ``fired``."""
        values = np.array(self.reinit_fun(t, x, z, self.p, d)).ravel()
        x = x.copy()
        k = 0
        for w, group in enumerate(self.rm.reinits):
            for i, _ in group:
                if fired[w]:
                    x[i] = values[k]
                k += 1
        return x
