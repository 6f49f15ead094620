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

import numpy as np

from .errors import SimulationError

__all__ = ["InconsistentModes", "consistent_conditions", "ChatterGuard", "MAX_SEARCH_BITS",
           "CHATTER_EVENTS"]

#: Relations searched exhaustively when the fixed-point iteration of the mixed system
#: cycles (2**n evaluations at most).
MAX_SEARCH_BITS = 14
#: Fixed-point iterations of the mixed system before its cycle is searched.
MAX_MIXED_ITERATIONS = 100
#: Events in a row, all within one output interval, that count as chattering
#: (OpenModelica's limit: 100 state events in a row within less than the output step).
CHATTER_EVENTS = 100


class InconsistentModes(SimulationError):
    """No combination of the held relations is consistent with the equations."""


def consistent_conditions(evaluate, start, preference=None, names=None):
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
            return _search(evaluate, history[seen[key]:], start, preference, names)
        seen[key] = len(history)
        history.append(c1)
        c = c1
    return _search(evaluate, history[-2:], start, preference, names)


def _search(evaluate, cycle, start, preference, names):
    """The consistent relations among the combinations of those that change in ``cycle``."""
    stack = np.array(cycle)
    bits = np.nonzero(np.any(stack != stack[0], axis=0))[0]
    involved = ", ".join(_names(names, bits))
    if len(bits) > MAX_SEARCH_BITS:
        raise InconsistentModes(
            f"the event iteration cycles through {len(bits)} relations ({involved}); too "
            f"many to search for a consistent combination (at most {MAX_SEARCH_BITS})")
    start = np.asarray(start, dtype=float)
    best, best_key = None, None
    for values in itertools.product((0.0, 1.0), repeat=len(bits)):
        c = stack[0].copy()
        c[bits] = values
        if not np.array_equal(np.asarray(evaluate(c), dtype=float), c):
            continue
        key = (preference(c) if preference else 0, int(np.sum(c != start)))
        if best_key is None or key < best_key:
            best, best_key = c, key
    if best is None:
        raise InconsistentModes(
            f"no combination of the relations {involved} is consistent with the equations "
            "(each choice of modes implies another)")
    return best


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
