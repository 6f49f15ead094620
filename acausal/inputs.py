"""Top-level input signals: one semantics for every consumer of a reduced model.

:func:`~acausal.simulate`, :func:`~acausal.fit`, :func:`~acausal.optimize` and
:func:`~acausal.sweep` take ``inputs={"name": spec}`` for a model's top-level
``RealInput``\\ s, and turn each ``spec`` into a signal here, the same way:

- a number: a constant;
- ``(times, values)``: a :class:`InputTable` with the default extrapolation;
- a :class:`InputTable`: linear interpolation with an ``extrapolation`` outside the table
  named as in MSL's ``CombiTimeTable`` -- ``"HoldLastPoint"`` (the default: the first or
  last value is held), ``"LastTwoPoints"`` (the first or last segment continues),
  ``"Periodic"`` (the table repeats with period ``times[-1] - times[0]``) or
  ``"NoExtrapolation"`` (a run that leaves the table is an error);
- a callable: ``f(t)`` written with casadi operations (``lambda t: ca.sin(2 * t)``),
  called once with a symbolic time.

The default differs from ``CombiTimeTable``'s (``LastTwoPoints``): holding is what fmpy
does with an input table, and a measured input that continues its last slope is rarely
meant.

A repeated time in a table is a jump: left of it the values before, from it on the values
after. Jumps are time events of the run (the integrator restarts there and the result has
the values just before and just after); with ``time_events="Always"`` every point of the
table is one (MSL's default for ``CombiTimeTable``: the kinks are met exactly). The default
is ``"AtDiscontinuities"``: a sampled signal of thousands of points would otherwise restart
the integrator thousands of times, and its error control meets the kinks to its tolerance.
"""

import numbers

import casadi as ca
import numpy as np

from .errors import ParameterError

__all__ = ["InputTable", "InputSignals", "EXTRAPOLATIONS", "TIME_EVENTS"]

#: Extrapolation outside a table, MSL's ``Modelica.Blocks.Types.Extrapolation`` names.
EXTRAPOLATIONS = ("HoldLastPoint", "LastTwoPoints", "Periodic", "NoExtrapolation")
#: Which points of a table are time events, MSL's ``Modelica.Blocks.Types.TimeEvents``.
TIME_EVENTS = ("Always", "AtDiscontinuities", "NoTimeEvents")


class InputTable:
    """A signal given by a table of (time, value) points, linear in between.

    Parameters
    ----------
    times, values : array_like
        Equal length >= 2, times non-decreasing; a time given twice is a jump.
    extrapolation : str
        Outside the table: one of :data:`EXTRAPOLATIONS` (default ``"HoldLastPoint"``).
    time_events : str
        Points that are time events: one of :data:`TIME_EVENTS` (default
        ``"AtDiscontinuities"``: the jumps, and the period boundaries of a periodic table
        whose ends differ).
    name : str, optional
        For messages (the input's name when given through ``inputs=``).
    """

    def __init__(self, times, values, extrapolation="HoldLastPoint",
                 time_events="AtDiscontinuities", name=None):
        self.name = name
        what = f"input {name!r}" if name else "InputTable"
        try:
            tt, vv = (np.asarray(a, dtype=float).ravel() for a in (times, values))
        except (TypeError, ValueError):
            raise ParameterError(f"{what}: times and values must be numbers") from None
        if len(tt) != len(vv) or len(tt) < 2 or np.any(np.diff(tt) < 0):
            raise ParameterError(f"{what}: give (times, values) of equal length >= 2 with "
                                 "non-decreasing times")
        if not np.all(np.isfinite(tt) & np.isfinite(vv)):
            raise ParameterError(f"{what}: times and values must be finite")
        if extrapolation not in EXTRAPOLATIONS:
            raise ParameterError(f"{what}: extrapolation={extrapolation!r} is not one of "
                                 f"{', '.join(EXTRAPOLATIONS)}")
        if time_events not in TIME_EVENTS:
            raise ParameterError(f"{what}: time_events={time_events!r} is not one of "
                                 f"{', '.join(TIME_EVENTS)}")
        if tt[-1] == tt[0]:
            raise ParameterError(f"{what}: the table spans no time")
        repeated = np.diff(tt) == 0
        if np.any(repeated[1:] & repeated[:-1]):
            raise ParameterError(f"{what}: a time may be given twice (a jump), not more")
        self.times, self.values = tt, vv
        self.extrapolation, self.time_events = extrapolation, time_events
        # Pieces between jumps, each strictly increasing (one point at a jump on an end).
        cuts = np.flatnonzero(repeated) + 1
        self.jumps = tt[cuts]
        self._pieces = list(zip(np.split(tt, cuts), np.split(vv, cuts), strict=True))

    @property
    def period(self):
        return self.times[-1] - self.times[0]

    def _wrapped(self, t):
        """Time mapped into the table for a periodic table."""
        if self.extrapolation != "Periodic":
            return t
        t0 = self.times[0]
        return t0 + (t - t0) - self.period * ca.floor((t - t0) / self.period)

    def expression(self, t):
        """The signal as a casadi expression of the time symbol ``t`` (SX or MX)."""
        t = self._wrapped(t)
        # Only LastTwoPoints continues the end segments; a periodic table is evaluated
        # inside itself, and NoExtrapolation is refused before a run leaves the table.
        hold = self.extrapolation != "LastTwoPoints"
        pieces = [self._piece(t, k, hold) for k in range(len(self._pieces))]
        value = pieces[-1]
        for jump, before in zip(self.jumps[::-1], pieces[-2::-1], strict=True):
            value = ca.if_else(t < jump, before, value)
        return value

    def _piece(self, t, k, hold):
        tt, vv = self._pieces[k]
        if len(tt) == 1:
            return type(t)(float(vv[0]))
        # A casadi lookup table (binary search, cost independent of its length); outside
        # its range it continues the end segments linearly.
        lookup = ca.interpolant(f"table_{id(self)}_{k}", "linear", [tt.tolist()], vv.tolist())
        first, last = k == 0, k == len(self._pieces) - 1
        if hold or not first:
            t = ca.fmax(t, tt[0])
        if hold or not last:
            t = ca.fmin(t, tt[-1])
        return lookup(t)

    def __call__(self, t):
        """The signal's values at numeric times ``t`` (an array of the same shape)."""
        t = np.asarray(t, dtype=float)
        sym = ca.SX.sym("t")
        f = ca.Function("table", [sym], [self.expression(sym)])
        return np.array(f.map(t.size)(t.ravel())).reshape(t.shape)

    def check_horizon(self, t0, tf):
        """Raise ParameterError when the run [t0, tf] leaves a table that may not be
        extrapolated."""
        if self.extrapolation == "NoExtrapolation" and (
                t0 < self.times[0] or tf > self.times[-1]):
            raise ParameterError(
                f"input {self.name!r}: the run from t={t0:g} to t={tf:g} leaves the table "
                f"[{self.times[0]:g}, {self.times[-1]:g}] and extrapolation is "
                "'NoExtrapolation'")

    def events(self, t0, tf):
        """The time events of the table strictly inside (t0, tf), sorted."""
        if self.time_events == "NoTimeEvents":
            return []
        base = self.times if self.time_events == "Always" else self.jumps
        if self.extrapolation == "Periodic":
            # Period boundaries are discontinuities where the ends of the table differ.
            if self.time_events == "Always" or self.values[0] != self.values[-1]:
                base = np.append(base, self.times[0])
            k0 = int(np.floor((t0 - self.times[0]) / self.period)) - 1
            k1 = int(np.ceil((tf - self.times[0]) / self.period)) + 1
            base = np.concatenate([base + k * self.period for k in range(k0, k1 + 1)])
        return sorted({float(e) for e in base if t0 < e < tf})


class InputSignals:
    """The top-level inputs of a reduced model for one run: each a constant, a
    :class:`InputTable` or a callable of time (see the module docstring).

    Parameters
    ----------
    rm : ReducedModel
    inputs : dict, optional
        Input name -> spec; inputs not given are 0.
    """

    def __init__(self, rm, inputs=None):
        inputs = dict(inputs or {})
        unknown = set(inputs) - set(rm.input_names)
        if unknown:
            raise ParameterError(f"{sorted(unknown)} are not inputs of {rm.name}; inputs: "
                                 f"{', '.join(rm.input_names) or 'none'}")
        self.names = list(rm.input_names)
        self.specs = [_signal(name, inputs.get(name, 0.0)) for name in self.names]

    @property
    def constant(self):
        """True when every input is a constant."""
        return all(isinstance(s, float) for s in self.specs)

    @property
    def tabulated(self):
        """True when some input is a table (its expression calls a lookup table)."""
        return any(isinstance(s, InputTable) for s in self.specs)

    def key(self):
        """A hashable key of constant inputs (for caches), None otherwise."""
        return tuple(zip(self.names, self.specs, strict=True)) if self.constant else None

    def expression(self, t):
        """The inputs as a column expression of the time symbol ``t`` (SX or MX)."""
        sym = type(t)
        parts = []
        for name, spec in zip(self.names, self.specs, strict=True):
            if isinstance(spec, float):
                parts.append(sym(spec))
            elif isinstance(spec, InputTable):
                parts.append(spec.expression(t))
            else:
                parts.append(_called(name, spec, t))
        return ca.vertcat(*parts) if parts else sym(0, 1)

    def function(self, sym=None):
        """``u(t)`` as a casadi Function: SX, or MX when a table is given (a lookup table
        in an MX graph is one node whatever its length), or of type ``sym``."""
        sym = sym or (ca.MX if self.tabulated else ca.SX)
        t = sym.sym("t")
        return ca.Function("u", [t], [self.expression(t)])

    def check_horizon(self, t0, tf):
        """Raise ParameterError for a table the run leaves without extrapolation."""
        for spec in self.specs:
            if isinstance(spec, InputTable):
                spec.check_horizon(t0, tf)

    def events(self, t0, tf):
        """The inputs' time events strictly inside (t0, tf), sorted."""
        found = set()
        for spec in self.specs:
            if isinstance(spec, InputTable):
                found.update(spec.events(t0, tf))
        return sorted(found)


def _signal(name, spec):
    if isinstance(spec, numbers.Real) and not isinstance(spec, bool):
        value = float(spec)
        if not np.isfinite(value):
            raise ParameterError(f"input {name!r}: a constant must be finite, got {spec!r}")
        return value
    if isinstance(spec, InputTable):
        if spec.name is None:
            spec.name = name
        return spec
    if callable(spec):
        return spec
    if isinstance(spec, (tuple, list)) and len(spec) == 2:
        return InputTable(*spec, name=name)
    raise ParameterError(f"input {name!r}: give a number, (times, values), a InputTable or "
                         f"a function of time, got {type(spec).__name__}")


def _called(name, fun, t):
    try:
        value = fun(t)
        value = type(t)(value) if not isinstance(value, type(t)) else value
    except Exception as exc:   # a user's function: any failure is reported as its own
        raise ParameterError(f"input {name!r}: the function of time cannot be evaluated "
                             f"on a casadi symbol ({type(exc).__name__}: {exc}); write it "
                             "with casadi operations, e.g. lambda t: ca.sin(2 * t)") from None
    if value.numel() != 1:
        raise ParameterError(f"input {name!r}: the function of time must return a scalar, "
                             f"got shape {value.shape}")
    if value.is_constant() and not np.isfinite(float(ca.evalf(value))):
        # float() of a casadi symbol is NaN: the function did not stay symbolic.
        raise ParameterError(f"input {name!r}: the function of time is not finite on a "
                             "casadi symbol; write it with casadi operations, e.g. "
                             "lambda t: ca.sin(2 * t)")
    if any(not ca.is_equal(v, t) for v in ca.symvar(value)):
        raise ParameterError(f"input {name!r}: the function of time depends on symbols "
                             "other than time")
    return value
