"""Modelica's event iteration: the mixed system of held relations and discrete values.

At an event instant the held relations ``c`` (the values of ``Component.event``
conditions) and the discrete variables must agree with the continuous values they
produce. Modelica solves this in two nested loops:

- the **mixed system** with the ``pre()`` values fixed: find ``c`` with ``c = R(c)``, where
  ``R`` evaluates every relation from the continuous values the equations give under ``c``
  (a friction element's path parameter ``sa`` depends on whether it is locked, and
  ``sa > tau0_max`` decides whether it starts sliding). :func:`consistent_conditions`
  iterates ``c`` to a fixed point and, when the iteration cycles (two hypotheses that
  each imply the other, e.g. "start forward" implies the torque of "start backward"),
  searches the relations that change along the cycle for the consistent combination
  that changes the discrete variables least (as OpenModelica's mixed solver "search"
  does). Nothing found is a :class:`InconsistentModes` naming the relations.
- the **event iteration** around it: once the mixed system is solved, ``pre(v) := v`` for
  every discrete ``v`` that changed, and the mixed system is solved again, until no
  discrete value changes.

:class:`ChatterGuard` bounds events per unit of time: the run stops with a named error
instead of advancing by ever smaller steps between mode flips.
"""

import itertools

import casadi as ca
import numpy as np

from .errors import InconsistentModes, SimulationError

__all__ = ["InconsistentModes", "consistent_conditions", "rounded_relations", "relation_ties",
           "ChatterGuard",
           "MAX_SEARCH_BITS", "CHATTER_EVENTS", "ROUNDING_ABS", "ROUNDING_REL"]

#: Relations searched exhaustively when the fixed-point iteration of the mixed system
#: cycles (2**n evaluations at most).
MAX_SEARCH_BITS = 14
#: Fixed-point iterations of the mixed system before its cycle is searched.
MAX_MIXED_ITERATIONS = 100
#: A relation ``a < b`` whose sides differ by at most ROUNDING_ABS + ROUNDING_REL*(|a| + |b|)
#: is at its boundary up to rounding: it is read at equality (see
#: :func:`rounded_relations`). The absolute part covers quantities that are 0 through
#: cancellation inside the solved equations (a locked gear's torque came out as -2e-15, a
#: speed summed from terms of size 4 as +-1e-15). Bands from the first-order rounding of
#: each side (its Jacobian times the variables) cost 6x the event handling of
#: CoupledClutches and found nothing the absolute part misses.
ROUNDING_ABS = 1e-14
ROUNDING_REL = 1e-13
#: Events in a row, all within one output interval, that count as chattering
#: (OpenModelica's limit: 100 state events in a row within less than the output step).
CHATTER_EVENTS = 100


def rounded_relations(relations):
    """The relations as the event iteration and the flip test read them: sides equal up to
    rounding are equal (``a < b`` is false there, ``a <= b`` true).

    A torque that is exactly 0 comes out as +4e-16 or -2e-15 depending on the modes
    assumed (LossyGearDemo3: each value of ``tau_eta >= 0`` then implies the other), and
    a speed summed from terms of size 4 is +-1e-15 of noise near 0 (SimpleGearShift's
    brake, whose ``w > 0`` flipped every 5e-13 s): those are not decisions. Holding the
    previous value there instead would reuse a value decided under other modes.

    Parameters
    ----------
    relations : casadi.SX
        Column of relations ``a < b`` / ``a <= b`` (a model's ``ReducedModel.relations``).
    """
    out = []
    for r, (a, b, band) in zip(ca.vertsplit(relations), _bands(relations), strict=True):
        if band is not None:
            r = a < b - band if r.is_op(ca.OP_LT) else a <= b + band
        out.append(r)
    return ca.vertcat(*out) if out else ca.SX(0, 1)


def relation_ties(relations):
    """1 where a relation's sides are equal up to rounding, else 0 (a column like
    ``relations``; arguments as :func:`rounded_relations`): the relations a flip test does
    not count, and the search may take either way when no combination is consistent to
    the last bit (:func:`consistent_conditions`)."""
    out = [ca.SX(0) if band is None else ca.fabs(b - a) <= band
           for a, b, band in _bands(relations)]
    return ca.vertcat(*out) if out else ca.SX(0, 1)


def _bands(relations):
    """(a, b, rounding band of b - a) of each relation; band None for a non-relation."""
    out = []
    for r in ca.vertsplit(relations):
        if not (r.is_op(ca.OP_LT) or r.is_op(ca.OP_LE)):
            out.append((None, None, None))
            continue
        a, b = r.dep(0), r.dep(1)
        out.append((a, b, ROUNDING_ABS + ROUNDING_REL * (ca.fabs(a) + ca.fabs(b))))
    return out


def consistent_conditions(evaluate, start, preference=None, names=None, ties=None):
    """A Boolean vector ``c`` (0/1 floats) with ``evaluate(c) == c``.

    Parameters
    ----------
    evaluate : callable
        ``evaluate(c)``: every relation, evaluated from the values the equations give
        when the relations are held at ``c``.
    start : numpy.ndarray
        The first guess (the relations as held before the event).
    preference : callable, optional
        ``preference(c)``: a sortable cost of a consistent ``c`` found by the search (the
        number of discrete values it changes); lower wins, then closeness to ``start``.
    names : list of str, optional
        The relations' names, for the error message.
    ties : callable, optional
        ``ties(c)``: a Boolean mask of the relations at their boundary up to rounding
        under ``c``. Where no combination is consistent, one that differs from its
        relations only there is taken: two friction elements locked on one motion (MSL's
        LossyGearDemo2: the gear locked, its bearing at exactly its breakaway torque) have
        no consistent mode in exact arithmetic, and their motion is the same either way.

    Returns
    -------
    numpy.ndarray
        The consistent relations (a new array).
    """
    c = np.array(start, dtype=float)
    seen = {c.tobytes(): 0}
    history = [c]
    for _ in range(MAX_MIXED_ITERATIONS):
        c1 = np.asarray(evaluate(c), dtype=float).copy()
        if np.array_equal(c1, c):
            return c1
        key = c1.tobytes()
        if key in seen:
            return _search(evaluate, history[seen[key]:], start, preference, names, ties)
        seen[key] = len(history)
        history.append(c1)
        c = c1
    return _search(evaluate, history[-2:], start, preference, names, ties)


def _search(evaluate, cycle, start, preference, names, ties=None):
    """The consistent relations among the combinations of those that change in ``cycle``
    (and of the relations that those combinations flip in turn)."""
    stack = np.array(cycle)
    bits = set(np.nonzero(np.any(stack != stack[0], axis=0))[0].tolist())
    start = np.asarray(start, dtype=float)
    while True:
        involved = ", ".join(_names(names, sorted(bits)))
        if len(bits) > MAX_SEARCH_BITS:
            raise InconsistentModes(
                f"the event iteration cycles through {len(bits)} relations ({involved}); "
                f"too many to search for a consistent combination (at most "
                f"{MAX_SEARCH_BITS})")
        best, more = _combinations(evaluate, stack[0], sorted(bits), start, preference, ties)
        if best is not None or not more - bits:
            break
        bits |= more
    if best is None:
        raise InconsistentModes(
            f"no combination of the relations {involved} is consistent with the equations "
            "(each choice of modes implies another)")
    return best


def _combinations(evaluate, base, bits, start, preference, ties):
    """The best consistent combination of ``bits`` in ``base`` (None), and the relations
    outside ``bits`` that the combinations flip."""
    best, best_key, more = None, None, set()
    for values in itertools.product((0.0, 1.0), repeat=len(bits)):
        c = base.copy()
        c[bits] = values
        wrong = np.asarray(evaluate(c), dtype=float) != c
        if np.any(wrong):
            # Consistent up to rounding only: taken after every exact one.
            if ties is None or np.any(wrong & ~np.asarray(ties(c), dtype=bool)):
                more.update(np.nonzero(wrong)[0].tolist())
                continue
        key = (bool(np.any(wrong)), preference(c) if preference else 0,
               int(np.sum(c != start)))
        if best_key is None or key < best_key:
            best, best_key = c, key
    return best, more


def _names(names, bits):
    return [names[b] if names else f"relation {b}" for b in bits]


class ChatterGuard:
    """Counts events in a row that follow each other within ``window`` seconds of model
    time, and raises once there are :data:`CHATTER_EVENTS` of them.

    Parameters
    ----------
    model : str
        The model's name, for the message.
    window : float
        Total time of the events in a row below which they are chattering (the output
        interval).
    """

    def __init__(self, model, window):
        self.model, self.window = model, float(window)
        self.times, self.changes = [], []

    def event(self, t, changed):
        """Record an event at ``t`` that changed the names in ``changed`` (discrete
        variables and relations); raise :class:`SimulationError` when chattering."""
        if self.times and t - self.times[0] > self.window:
            self.times, self.changes = [], []
        self.times.append(float(t))
        self.changes.append(tuple(changed))
        if len(self.times) < CHATTER_EVENTS:
            return
        counts = {}
        for names in self.changes:
            for n in names:
                counts[n] = counts.get(n, 0) + 1
        flipping = sorted(counts, key=lambda n: -counts[n])[:8]
        components = sorted({n.rsplit(".", 1)[0] for n in flipping if "." in n})
        raise SimulationError(
            f"{self.model}: chattering: {len(self.times)} events in a row between "
            f"t={self.times[0]:.10g} and t={self.times[-1]:.10g} (less than the output "
            f"interval {self.window:g}); changing at each: {', '.join(flipping) or 'nothing'}"
            f"{' (components ' + ', '.join(components) + ')' if components else ''}")
