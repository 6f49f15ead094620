"""Signal sources (MSL Modelica.Blocks.Sources): Real sources with the output ``y``, the
Boolean sources (``BooleanConstant``, ``BooleanStep``, ``BooleanPulse``, ``BooleanTable``)
with a :class:`~acausal.BooleanOutput` ``y``.

Real sources share ``offset`` (the output before ``start_time``) and ``start_time`` [s].
Blocks whose output jumps or has a corner at a known time report it from
:meth:`~acausal.Component.time_events`, so that the simulator restarts integration there
(the Boolean sources at each switching instant, exactly).
"""

import itertools
import math

import casadi as ca
import numpy as np

from acausal import Component, Parameter, RealOutput, time
from acausal.errors import ModelError, ParameterError
from acausal.inputs import EXTRAPOLATIONS, TIME_EVENTS

from .interfaces import SO, PartialBooleanSource, SignalSource

__all__ = [
    "Constant", "Step", "Ramp", "Sine", "Cosine", "ExpSine", "Pulse", "Trapezoid", "TimeTable",
    "CombiTimeTable",
    "KinematicPTP", "KinematicPTP2",
    "BooleanConstant", "BooleanStep", "BooleanPulse", "BooleanTable",
    "PULSE_EVENT_PERIODS",
]

#: How many pulse edges an unbounded Pulse reports as time events.
PULSE_EVENT_PERIODS = 500


class Constant(SO):
    """Constant signal ``y = k``.

    Parameters
    ----------
    k : float
        Constant output value.
    """

    k = Parameter(1.0, description="Constant output value")

    def equations(self):
        return super().equations() + [self.y == self.k]


class Step(SignalSource):
    """Step ``y = offset + (0 before start_time, else height)``.

    Parameters
    ----------
    height : float
        Height of step.
    offset, start_time : float
        See :class:`SignalSource`.
    """

    height = Parameter(1.0, description="Height of step")

    def equations(self):
        return super().equations() + [
            self.y == self.offset + ca.if_else(time < self.start_time, 0, self.height)]

    def time_events(self):
        return (self.start_time,)


class Ramp(SignalSource):
    """Ramp from ``offset`` to ``offset + height`` between start_time and start_time + duration.

    Parameters
    ----------
    height : float
        Height of ramp.
    duration : float
        Duration of ramp [s], >= 0 (0 gives a step).
    offset, start_time : float
        See :class:`SignalSource`.
    """

    height = Parameter(1.0, description="Height of ramp")
    duration = Parameter(2.0, unit="s", min=0.0,
                         description="Duration of ramp (= 0.0 gives a Step)")

    def equations(self):
        t0, t1 = self.start_time, self.start_time + self.duration
        # if_else does not evaluate the unselected branch's value, so duration = 0 is safe.
        rising = (time - t0) * self.height / self.duration
        return super().equations() + [
            self.y == self.offset + ca.if_else(
                time < t0, 0, ca.if_else(time < t1, rising, self.height))]

    def time_events(self):
        return (self.start_time, self.start_time + self.duration)


class Sine(SignalSource):
    """Sine ``y = offset + amplitude*sin(2*pi*f*(time - start_time) + phase)`` after start_time.

    Parameters
    ----------
    amplitude : float
        Amplitude of sine wave.
    f : float
        Frequency of sine wave [Hz].
    phase : float
        Phase of sine wave [rad].
    offset, start_time : float
        See :class:`SignalSource`.
    continuous : bool, keyword-only
        If True, the output before start_time is ``offset + amplitude*sin(phase)`` so that it
        does not jump (MSL's ``continuous``); otherwise it is ``offset``.
    """

    amplitude = Parameter(1.0, description="Amplitude of sine wave")
    f = Parameter(1.0, unit="Hz", description="Frequency of sine wave")
    phase = Parameter(0.0, unit="rad", description="Phase of sine wave")
    _wave = staticmethod(ca.sin)

    def __init__(self, *, continuous=False, **kwargs):
        super().__init__(**kwargs)
        self.continuous = bool(continuous)

    def equations(self):
        wave = self.amplitude * self._wave(2 * math.pi * self.f * (time - self.start_time)
                                           + self.phase)
        before = self.amplitude * self._wave(self.phase) if self.continuous else 0
        return super().equations() + [
            self.y == self.offset + ca.if_else(time < self.start_time, before, wave)]

    def time_events(self):
        # The output jumps at start_time unless it is continuous; the slope always kinks.
        return (self.start_time,)


class Cosine(Sine):
    """Cosine ``y = offset + amplitude*cos(2*pi*f*(time - start_time) + phase)`` after start_time.

    Parameters are those of :class:`Sine`.
    """

    _wave = staticmethod(ca.cos)


class ExpSine(SignalSource):
    """Exponentially damped sine after start_time.

    ``y = offset + amplitude*exp(-(time - start_time)*damping)*sin(2*pi*f*(time - start_time)
    + phase)``.

    Parameters
    ----------
    amplitude : float
        Amplitude of sine wave.
    f : float
        Frequency of sine wave [Hz].
    phase : float
        Phase of sine wave [rad].
    damping : float
        Damping coefficient of sine wave [s-1].
    offset, start_time : float
        See :class:`SignalSource`.
    """

    amplitude = Parameter(1.0, description="Amplitude of sine wave")
    f = Parameter(2.0, unit="Hz", description="Frequency of sine wave")
    phase = Parameter(0.0, unit="rad", description="Phase of sine wave")
    damping = Parameter(1.0, unit="s-1", description="Damping coefficient of sine wave")

    def equations(self):
        dt = time - self.start_time
        wave = (self.amplitude * ca.exp(-dt * self.damping)
                * ca.sin(2 * math.pi * self.f * dt + self.phase))
        return super().equations() + [
            self.y == self.offset + ca.if_else(time < self.start_time, 0, wave)]

    def time_events(self):
        return (self.start_time,)


def _pulse_high(start_time, period, width, n_period):
    """True (1) during the first ``width`` % of each of ``n_period`` periods (all when < 0)
    from ``start_time`` on."""
    # A tiny guard keeps (k*period)/period from rounding down to k - 1 at an edge.
    count = ca.floor((time - start_time) / period + 1e-12)
    in_period = time - (start_time + count * period)
    active = ca.logic_and(time >= start_time, ca.logic_or(n_period < 0, count < n_period))
    return ca.logic_and(active, in_period < period * width / 100)


def _pulse_edges(start_time, period, width, n):
    """The rising and falling edges of :func:`_pulse_high` as time events: expressions of
    the parameters (they move with them), their number fixed by ``n`` (a number; those of
    :data:`PULSE_EVENT_PERIODS` periods when < 0)."""
    periods = PULSE_EVENT_PERIODS if n < 0 else int(n)
    high = period * width / 100
    events = []
    for k in range(periods):
        events += [start_time + k * period, start_time + k * period + high]
    events.append(start_time + periods * period)
    return tuple(events)


class Pulse(SignalSource):
    """Rectangular pulses: ``amplitude`` during the first ``width`` % of each period.

    Parameters
    ----------
    amplitude : float
        Amplitude of pulse.
    width : float
        Width of pulse in % of period, in (0, 100].
    period : float
        Time for one period [s], > 0.
    n_period : float
        Number of periods (< 0 means infinite number of periods).
    offset, start_time : float
        See :class:`SignalSource`.

    Notes
    -----
    MSL counts periods with a discrete variable; here the period count is
    ``floor((time - start_time)/period)``, which gives the same output. With an unbounded
    number of periods only the first :data:`PULSE_EVENT_PERIODS` periods' edges are reported
    as time events; later edges are still in the output but the integrator steps over them
    without a restart.
    """

    amplitude = Parameter(1.0, description="Amplitude of pulse")
    width = Parameter(50.0, min=1e-60, max=100.0, description="Width of pulse in % of period")
    period = Parameter(1.0, unit="s", min=1e-60, description="Time for one period")
    n_period = Parameter(-1.0,
                         description="Number of periods (< 0 means infinite number of periods)")

    def equations(self):
        high = _pulse_high(self.start_time, self.period, self.width, self.n_period)
        return super().equations() + [
            self.y == self.offset + ca.if_else(high, self.amplitude, 0)]

    def time_events(self):
        n = self._value("n_period")
        if n is None:
            raise ModelError(f"{self.path}: n_period fixes the number of time events and "
                             "cannot be bound to other parameters; give it a number")
        return _pulse_edges(self.start_time, self.period, self.width, n)


class Trapezoid(SignalSource):
    """Trapezoidal pulses: in each period the output rises from ``offset`` by ``amplitude``
    in ``rising``, stays for ``width``, falls back in ``falling`` (MSL Blocks.Sources.Trapezoid).

    Parameters
    ----------
    amplitude : float
        Amplitude of trapezoid.
    rising, width, falling : float
        Rising duration, width duration and falling duration of trapezoid [s], >= 0.
    period : float
        Time for one period [s], > 0 (at least rising + width + falling).
    n_period : float
        Number of periods (< 0 means infinite number of periods).
    offset, start_time : float
        See :class:`SignalSource`.

    Every corner is a time event (of an unbounded train, those of the first
    :data:`PULSE_EVENT_PERIODS` periods, as :class:`Pulse`).
    """

    amplitude = Parameter(1.0, description="Amplitude of trapezoid")
    rising = Parameter(0.0, unit="s", min=0.0, description="Rising duration of trapezoid")
    width = Parameter(0.5, unit="s", min=0.0, description="Width duration of trapezoid")
    falling = Parameter(0.0, unit="s", min=0.0, description="Falling duration of trapezoid")
    period = Parameter(1.0, unit="s", min=1e-60, description="Time for one period")
    n_period = Parameter(-1.0,
                         description="Number of periods (< 0 means infinite number of periods)")

    def equations(self):
        count = ca.floor((time - self.start_time) / self.period + 1e-12)
        tau = time - (self.start_time + count * self.period)   # time within the period
        t1 = self.rising
        t2, t3 = t1 + self.width, t1 + self.width + self.falling
        # if_else does not evaluate the unselected branch: zero durations are safe.
        shape = ca.if_else(
            tau < t1, self.amplitude * tau / self.rising,
            ca.if_else(tau < t2, self.amplitude,
                       ca.if_else(tau < t3, self.amplitude * (t3 - tau) / self.falling, 0)))
        active = ca.logic_and(time >= self.start_time,
                              ca.logic_or(self.n_period < 0, count < self.n_period))
        return super().equations() + [self.y == self.offset + ca.if_else(active, shape, 0)]

    def time_events(self):
        t0, period = self.start_time, self.period
        corners = (0, self.rising, self.rising + self.width,
                   self.rising + self.width + self.falling)
        n = self._value("n_period")
        if n is None:
            raise ModelError(f"{self.path}: n_period fixes the number of time events and "
                             "cannot be bound to other parameters; give it a number")
        periods = PULSE_EVENT_PERIODS if n < 0 else int(n)
        events = [t0 + k * period + c for k in range(periods) for c in corners]
        events.append(t0 + periods * period)
        return tuple(events)


class TimeTable(SignalSource):
    """Linear interpolation in a table of ``(time, y)`` rows (MSL Blocks.Sources.TimeTable).

    Parameters
    ----------
    table : sequence of (float, float)
        Rows ``(t, y)`` with non-decreasing ``t`` [s]; two rows with the same time make a jump
        (the later row holds from that time on). Outside the table the first or last interval
        is extrapolated linearly, as in MSL.
    offset : float
        Added to the table value; also the output before start_time.
    start_time : float
        Output y = offset for time < start_time [s].
    shift_time : float, optional
        Shift of the table's time column [s]; defaults to ``start_time`` as in MSL.

    The table is data of the model structure: changing it means creating a new block.
    """

    shift_time = Parameter(None, unit="s", description="Shift time of first table column")

    def __init__(self, table, *, shift_time=None, **kwargs):
        super().__init__(**kwargs)
        rows = [(float(t), float(v)) for t, v in table]
        if not rows:
            raise ParameterError("TimeTable: the table needs at least one (time, y) row")
        if any(b[0] < a[0] for a, b in itertools.pairwise(rows)):
            raise ParameterError("TimeTable: the times in the table's first column must be "
                                 "non-decreasing")
        self.table = rows
        if shift_time is None:   # MSL's default shiftTime = startTime, bound or not
            bound = self.quantity("start_time").binding is not None
            shift_time = self.start_time if bound else self._value("start_time")
        self._apply_arguments({"shift_time": shift_time})

    def _interpolation(self, t):
        rows = self.table
        segments = [(a, b) for a, b in itertools.pairwise(rows) if b[0] > a[0]]
        if not segments:
            # One row, or all rows at one instant: the last value holds.
            return ca.SX(rows[-1][1])
        expr = None
        for (ta, ya), (tb, yb) in reversed(segments):
            line = ya + (yb - ya) * (t - ta) / (tb - ta)
            expr = line if expr is None else ca.if_else(t < tb, line, expr)
        return expr

    def equations(self):
        value = self._interpolation(time - self.shift_time)
        return super().equations() + [
            self.y == self.offset + ca.if_else(time < self.start_time, 0, value)]

    def time_events(self):
        return (self.start_time,) + tuple(self.shift_time + t for t, _ in self.table)


#: MSL's Modelica.Blocks.Types.Smoothness values that CombiTimeTable implements.
SMOOTHNESS = ("LinearSegments", "ConstantSegments", "ContinuousDerivative")


def _akima_slopes(tt, values):
    """The slopes at the rows of MSL's ContinuousDerivative (Akima 1970) spline through
    ``(tt, values)`` (strictly increasing ``tt``, three rows or more), with MSL's end
    conditions: two divided differences extrapolated linearly beyond each end, and the
    mean of the two neighbouring differences where Akima's weights both vanish."""
    d = np.diff(values) / np.diff(tt)
    d = np.concatenate([[3 * d[0] - 2 * d[1], 2 * d[0] - d[1]], d,
                        [2 * d[-1] - d[-2], 3 * d[-1] - 2 * d[-2]]])
    w_left, w_right = np.abs(d[3:] - d[2:-1]), np.abs(d[1:-2] - d[:-3])
    total = w_left + w_right
    with np.errstate(invalid="ignore", divide="ignore"):
        weighted = (w_left * d[1:-2] + w_right * d[2:-1]) / total
    return np.where(total > 0, weighted, 0.5 * (d[1:-2] + d[2:-1]))


class CombiTimeTable(Component):
    """Table look-up with respect to time (MSL Blocks.Sources.CombiTimeTable), several
    columns at once.

    The table's first column is the time ``t_k`` in units of ``timeScale``, relative to
    ``shift_time``: row ``k`` holds at ``time = shift_time + timeScale*t_k``. Output ``yi``
    (``y1``, ``y2``, ... for MSL's ``y[1]``, ``y[2]``, ...) interpolates column
    ``columns[i - 1]`` (1-based, as in MSL) plus ``offset``; before ``start_time`` every
    output is ``offset``. A time given twice is a jump: from that time on the later row
    holds. Outside the table the ``extrapolation`` applies; a one-row table is constant.

    Parameters
    ----------
    table : array_like, keyword-only
        Rows ``[t, v1, v2, ...]``, at least two columns, ``t`` non-decreasing, no time more
        than twice (MSL ``table``). Data of the model structure, as ``columns``: changing
        them means creating a new block.
    file_name : str or os.PathLike, keyword-only
        Instead of ``table``: a CSV file of such rows (numbers separated by commas, lines
        starting with ``#`` are comments), MSL's ``tableOnFile``.
    columns : sequence of int, keyword-only
        Columns of the table to interpolate, 1-based (column 1 is the time); default all
        others, ``2 .. ncols``.
    smoothness : {"LinearSegments", "ConstantSegments", "ContinuousDerivative"}, keyword-only
        Linear interpolation (default), the value of the row at or before the time, or
        MSL's Akima spline (continuous first derivative; times strictly increasing; tables
        of two rows are linear, as in MSL; ``LastTwoPoints`` continues the end slopes).
        MSL's monotone and modified Akima variants are not implemented.
    extrapolation : {"LastTwoPoints", "HoldLastPoint", "Periodic", "NoExtrapolation"}, keyword-only
        Outside the table: the first or last two rows continued linearly (the default, also
        for constant segments, as MSL), the first or last row held, the table repeated
        with period ``t_max - t_min``, or an error when the run leaves the table.
    time_events : {"Always", "AtDiscontinuities", "NoTimeEvents"}, keyword-only
        Which table times are time events: every row (default), the jumps only, or none
        (MSL's ``timeEvents``; constant segments are always events at every row). A
        periodic table reports those of its first :data:`PULSE_EVENT_PERIODS` periods.
        ``start_time`` is always one.
    timeScale : float
        Time scale of the first table column [s], > 0 (3600 for a table in hours).
    offset : float
        Offset of all output signals.
    start_time : float
        Output = offset for time < start_time [s].
    shift_time : float
        Shift time of the first table column [s]; defaults to ``start_time``, as in MSL.
    """

    unit_generic = True
    timeScale = Parameter(1.0, unit="s", min=1e-60, description="Time scale of first table column")
    offset = Parameter(0.0, description="Offset of output signals")
    start_time = Parameter(0.0, unit="s", description="Output = offset for time < start_time")
    shift_time = Parameter(None, unit="s", description="Shift time of first table column")

    def __init__(self, *, table=None, file_name=None, columns=None,
                 smoothness="LinearSegments", extrapolation="LastTwoPoints",
                 time_events="Always", shift_time=None, **kwargs):
        super().__init__(**kwargs)
        rows = self._rows(table, file_name)
        self.columns = self._columns(rows, columns)
        for option, value, names in (("smoothness", smoothness, SMOOTHNESS),
                                     ("extrapolation", extrapolation, EXTRAPOLATIONS),
                                     ("time_events", time_events, TIME_EVENTS)):
            if value not in names:
                raise ParameterError(f"CombiTimeTable: {option}={value!r} is not one of "
                                     f"{', '.join(names)}")
        if extrapolation == "Periodic" and rows[-1, 0] == rows[0, 0]:
            raise ParameterError("CombiTimeTable: a periodic table must span some time")
        if smoothness == "ContinuousDerivative" and np.any(np.diff(rows[:, 0]) <= 0):
            raise ParameterError("CombiTimeTable: with smoothness 'ContinuousDerivative' the "
                                 "times must be strictly increasing (no jumps)")
        if smoothness == "ContinuousDerivative" and len(rows) <= 2:
            smoothness = "LinearSegments"   # MSL: too few rows for a spline
        self.table, self.smoothness = rows, smoothness
        self.extrapolation = extrapolation
        # MSL: constant segments are events at every row, whatever time_events says.
        self.time_event_kind = "Always" if smoothness == "ConstantSegments" else time_events
        for i in range(1, len(self.columns) + 1):
            self.add(f"y{i}", RealOutput(f"Connector of Real output signal {i}"))
        if shift_time is None:   # MSL's default shiftTime = startTime, bound or not
            bound = self._quantities["start_time"].binding is not None
            shift_time = self.start_time if bound else self._quantities["start_time"].value
        self._apply_arguments({"shift_time": shift_time})

    @staticmethod
    def _rows(table, file_name):
        if (table is None) == (file_name is None):
            raise ParameterError("CombiTimeTable: give either table= or file_name=")
        try:
            if file_name is not None:
                rows = np.loadtxt(file_name, delimiter=",", comments="#", ndmin=2)
            else:
                rows = np.atleast_2d(np.asarray(table, dtype=float))
        except (OSError, ValueError) as exc:
            source = f"file {str(file_name)!r}" if file_name is not None else "table"
            raise ParameterError(f"CombiTimeTable: cannot read the {source}: {exc}") from None
        if rows.ndim != 2 or rows.shape[0] < 1 or rows.shape[1] < 2:
            raise ParameterError("CombiTimeTable: the table needs rows [t, v1, ...] of at "
                                 f"least two columns, got shape {rows.shape}")
        if not np.all(np.isfinite(rows)):
            raise ParameterError("CombiTimeTable: the table must be finite")
        steps = np.diff(rows[:, 0])
        if np.any(steps < 0):
            raise ParameterError("CombiTimeTable: the times in the first column must be "
                                 "non-decreasing")
        if np.any((steps[1:] == 0) & (steps[:-1] == 0)):
            raise ParameterError("CombiTimeTable: a time may be given twice (a jump), not "
                                 "more")
        return rows

    @staticmethod
    def _columns(rows, columns):
        ncols = rows.shape[1]
        picked = list(range(2, ncols + 1)) if columns is None else [int(c) for c in columns]
        if not picked or any(c < 2 or c > ncols for c in picked):
            raise ParameterError(f"CombiTimeTable: columns must be within 2..{ncols} (column "
                                 f"1 is the time), got {list(columns)}")
        return picked

    def _value(self, values, tau):
        """The interpolated column ``values`` at table time ``tau``."""
        tt = self.table[:, 0]
        n = len(tt)
        if n == 1:
            return ca.SX(float(values[0]))
        if self.extrapolation == "Periodic":
            # No guard against rounding at a period boundary: the left limit of the event
            # there is evaluated one float below it and must still be in the old period.
            period = tt[-1] - tt[0]
            tau = tau - period * ca.floor((tau - tt[0]) / period)

        def line(k):
            return values[k] + (values[k + 1] - values[k]) * (tau - tt[k]) / (tt[k + 1] - tt[k])

        spline = self.smoothness == "ContinuousDerivative"
        slopes = _akima_slopes(tt, values) if spline else None

        def segment(k):
            if self.smoothness == "ConstantSegments":
                return float(values[k])
            if not spline:
                return line(k)
            # MSL's cubic Hermite coefficients of segment k, in Horner form.
            dx, dt = tt[k + 1] - tt[k], tau - tt[k]
            d = (values[k + 1] - values[k]) / dx
            c1 = (3 * d - 2 * slopes[k] - slopes[k + 1]) / dx
            c0 = (slopes[k] + slopes[k + 1] - 2 * d) / dx**2
            return values[k] + ((c0 * dt + c1) * dt + slopes[k]) * dt

        # From the last row back: the first segment [t_k, t_k+1) holding tau is selected;
        # a jump (t_k = t_k+1) is no segment, so from its time on the later row holds.
        inside = ca.SX(float(values[-1]))
        for k in range(n - 2, -1, -1):
            if tt[k + 1] > tt[k]:
                inside = ca.if_else(tau < tt[k + 1], segment(k), inside)
        if self.extrapolation in ("Periodic", "NoExtrapolation"):
            return inside
        if self.extrapolation == "HoldLastPoint":
            left, right = float(values[0]), float(values[-1])
        elif spline:   # the end slopes continued
            left = values[0] + slopes[0] * (tau - tt[0])
            right = values[-1] + slopes[-1] * (tau - tt[-1])
        else:   # LastTwoPoints, for constant segments too (MSL)
            left = line(0) if tt[1] > tt[0] else float(values[0])
            right = line(n - 2) if tt[-1] > tt[-2] else float(values[-1])
        return ca.if_else(tau < tt[0], left, ca.if_else(tau > tt[-1], right, inside))

    def equations(self):
        tau = (time - self.shift_time) / self.timeScale
        if self.extrapolation == "NoExtrapolation" and len(self.table) > 1:
            self.assert_(ca.logic_or(time < self.start_time, ca.logic_and(
                tau >= self.table[0, 0], tau <= self.table[-1, 0])),
                "the time left the table and extrapolation is 'NoExtrapolation'")
        return super().equations() + [
            getattr(self, f"y{i}") == self.offset + ca.if_else(
                time < self.start_time, 0, self._value(self.table[:, c - 1], tau))
            for i, c in enumerate(self.columns, start=1)]

    def time_events(self):
        tt = self.table[:, 0]
        if self.time_event_kind == "NoTimeEvents" or len(tt) == 1:
            times = []
        elif self.time_event_kind == "Always":
            times = sorted(set(tt))
        else:
            times = sorted(set(tt[1:][np.diff(tt) == 0]))
        if self.extrapolation == "Periodic" and self.time_event_kind != "NoTimeEvents":
            # One period [t_min, t_max): t_max is the next period's t_min, an event where
            # the table's ends differ (the output jumps there).
            period = tt[-1] - tt[0]
            picked = self.table[:, [c - 1 for c in self.columns]]
            ends_differ = bool(np.any(picked[0] != picked[-1]))
            one = {t for t in times if t < tt[-1]}
            if self.time_event_kind == "Always" or ends_differ:
                one.add(tt[0])
            times = sorted(t + k * period for k in range(PULSE_EVENT_PERIODS) for t in one)
        return (self.start_time,) + tuple(self.shift_time + self.timeScale * float(t)
                                          for t in times)


def _ptp_phases(deltaq, qd_max, qdd_max):
    """Of a point-to-point move over ``deltaq`` within the limits, on the path from 0 to 1:
    (acceleration ends, deceleration starts, movement ends) after the start, and the path
    acceleration limit."""
    distance = ca.fabs(deltaq)
    sd_max = qd_max / distance               # path speed limit
    sdd_max = qdd_max / distance
    t1 = ca.sqrt(1 / sdd_max)                # accelerating all the way to half way
    ta = sd_max / sdd_max
    coasting = ta < t1
    accel_end = ca.if_else(coasting, ta, t1)
    decel_start = ca.if_else(coasting, 1 / sd_max, t1)
    return accel_end, decel_start, decel_start + accel_end, sdd_max


class KinematicPTP(SO):
    """Acceleration of a point-to-point move as fast as the kinematic limits allow (MSL
    Blocks.Sources.KinematicPTP, one axis): ``y = deltaq * sdd``, the path accelerating at
    its limit, coasting at the speed limit if it reaches it, and decelerating to rest after
    the distance ``deltaq``. Integrated twice (rot.Accelerate, tr.Accelerate) it moves a
    flange by ``deltaq``.

    Parameters
    ----------
    deltaq : float
        Distance to move.
    qd_max : float
        Maximum velocity der(q), > 0.
    qdd_max : float
        Maximum acceleration der(qd), > 0.
    start_time : float
        Time instant at which movement starts [s].

    With ``Ta = qd_max/qdd_max``: when ``Ta**2 >= |deltaq|/qdd_max`` the speed limit is not
    reached (accelerate for ``T1 = sqrt(|deltaq|/qdd_max)``, decelerate as long); otherwise
    accelerate for ``Ta``, coast until ``Tv = |deltaq|/qd_max``, decelerate until ``Tv + Ta``.
    The switching instants are time events.
    """

    deltaq = Parameter(1.0, description="Distance to move")
    qd_max = Parameter(1.0, min=1e-60, description="Maximum velocity der(q)")
    qdd_max = Parameter(1.0, min=1e-60, description="Maximum acceleration der(qd)")
    start_time = Parameter(0.0, unit="s", description="Time instant at which movement starts")

    def _phases(self):
        return _ptp_phases(self.deltaq, self.qd_max, self.qdd_max)

    def equations(self):
        accel_end, decel_start, end, sdd_max = self._phases()
        tau = time - self.start_time
        sdd = ca.if_else(tau < 0, 0, ca.if_else(
            tau < accel_end, sdd_max, ca.if_else(
                tau < decel_start, 0, ca.if_else(tau < end, -sdd_max, 0))))
        return super().equations() + [self.y == self.deltaq * sdd]

    def time_events(self):
        accel_end, decel_start, end, _ = self._phases()
        t0 = self.start_time
        return (t0, t0 + accel_end, t0 + decel_start, t0 + end)


class KinematicPTP2(Component):
    """Position, speed and acceleration of a point-to-point move from ``q_begin`` to
    ``q_end`` as fast as the limits allow (MSL Blocks.Sources.KinematicPTP2, one axis): the
    profile of :class:`KinematicPTP` and its integrals, in closed form. ``q`` can drive a
    ``Position(exact=True)`` source (the index reduction differentiates it into ``qd`` and
    ``qdd``).

    Parameters
    ----------
    q_begin, q_end : float
        Start and end position.
    qd_max, qdd_max : float
        Maximum speed and acceleration, > 0.
    start_time : float
        Time instant at which movement starts [s].

    Outputs ``q``, ``qd``, ``qdd``; the switching instants are time events.
    """

    unit_generic = True

    q_begin = Parameter(0.0, description="Start position")
    q_end = Parameter(1.0, description="End position")
    qd_max = Parameter(1.0, min=1e-60, description="Maximum velocity der(q)")
    qdd_max = Parameter(1.0, min=1e-60, description="Maximum acceleration der(qd)")
    start_time = Parameter(0.0, unit="s", description="Time instant at which movement starts")

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.q = RealOutput("Reference position of path planning")
        self.qd = RealOutput("Reference speed of path planning")
        self.qdd = RealOutput("Reference acceleration of path planning")

    def _phases(self):
        return _ptp_phases(self.q_end - self.q_begin, self.qd_max, self.qdd_max)

    def equations(self):
        a, b, e, sdd_max = self._phases()
        tau = time - self.start_time
        delta = self.q_end - self.q_begin

        def piecewise(before, accelerating, coasting, decelerating, after):
            return ca.if_else(tau < 0, before, ca.if_else(
                tau < a, accelerating, ca.if_else(
                    tau < b, coasting, ca.if_else(tau < e, decelerating, after))))

        s = piecewise(0, sdd_max * tau**2 / 2, sdd_max * a * (tau - a / 2),
                      1 - sdd_max * (e - tau)**2 / 2, 1)
        sd = piecewise(0, sdd_max * tau, sdd_max * a, sdd_max * (e - tau), 0)
        sdd = piecewise(0, sdd_max, 0, -sdd_max, 0)
        return super().equations() + [
            self.q == self.q_begin + delta * s,
            self.qd == delta * sd,
            self.qdd == delta * sdd,
        ]

    def time_events(self):
        a, b, e, _ = self._phases()
        t0 = self.start_time
        return (t0, t0 + a, t0 + b, t0 + e)


class BooleanConstant(PartialBooleanSource):
    """Constant Boolean signal ``y = k`` (MSL Blocks.Sources.BooleanConstant).

    Parameters
    ----------
    k : bool, keyword-only
        Constant output value (default True); structural: changing it means creating a new
        block.
    """

    def __init__(self, *, k=True, **kwargs):
        super().__init__(**kwargs)
        self.k = bool(k)

    def equations(self):
        return super().equations() + [self.y == float(self.k)]


class BooleanStep(PartialBooleanSource):
    """Boolean step: ``y = start_value`` before ``start_time``, ``not start_value`` from then
    on (MSL Blocks.Sources.BooleanStep, ``y = if time >= startTime then not startValue else
    startValue``); ``start_time`` is a time event.

    Parameters
    ----------
    start_time : float
        Time instant of step start [s].
    start_value : bool, keyword-only
        Output before start_time (default False).
    """

    start_time = Parameter(0.0, unit="s", description="Time instant of step start")

    def __init__(self, *, start_value=False, **kwargs):
        super().__init__(**kwargs)
        self.start_value = bool(start_value)

    def equations(self):
        after = 0.0 if self.start_value else 1.0
        return super().equations() + [
            self.y == ca.if_else(time >= self.start_time, after, 1.0 - after)]

    def time_events(self):
        return (self.start_time,)


class BooleanPulse(PartialBooleanSource):
    """Boolean pulses: true during the first ``width`` % of each period from ``start_time``
    on, false before (MSL Blocks.Sources.BooleanPulse, ``y = time >= pulseStart and time <
    pulseStart + Twidth``); every edge is a time event (of the first
    :data:`PULSE_EVENT_PERIODS` periods, as :class:`Pulse`).

    Parameters
    ----------
    width : float
        Width of pulse in % of period, in (0, 100].
    period : float
        Time for one period [s], > 0.
    start_time : float
        Time instant of first pulse [s].
    """

    width = Parameter(50.0, min=1e-60, max=100.0, description="Width of pulse in % of period")
    period = Parameter(1.0, unit="s", min=1e-60, description="Time for one period")
    start_time = Parameter(0.0, unit="s", description="Time instant of first pulse")

    def equations(self):
        high = _pulse_high(self.start_time, self.period, self.width, -1)
        return super().equations() + [self.y == ca.if_else(high, 1.0, 0.0)]

    def time_events(self):
        return _pulse_edges(self.start_time, self.period, self.width, -1)


#: The extrapolations BooleanTable accepts (MSL asserts against LastTwoPoints).
BOOLEAN_TABLE_EXTRAPOLATIONS = ("HoldLastPoint", "Periodic", "NoExtrapolation")


class BooleanTable(PartialBooleanSource):
    """Boolean signal toggled at the time instants of a table (MSL
    Blocks.Sources.BooleanTable): ``y = start_value`` before ``table[0]``, ``not start_value``
    in ``[table[0], table[1])``, ``start_value`` again in ``[table[1], table[2])``, and so
    on; the table's times are relative to ``shift_time``. Each instant is a time event.

    Parameters
    ----------
    table : sequence of float, keyword-only
        Strictly increasing time instants [s] (default ``(0, 1)``); data of the model
        structure, as the other keyword-only options.
    start_value : bool, keyword-only
        Output before the first instant (default False).
    extrapolation : {"HoldLastPoint", "Periodic", "NoExtrapolation"}, keyword-only
        After the last instant: the value holds (default); the pattern repeats with period
        ``table[-1] - table[0]`` (as MSL's table of constant segments, the value at
        ``table[-1]`` starts the next period; the events of the first
        :data:`PULSE_EVENT_PERIODS` periods are reported); or the run stops with an error
        outside ``[table[0], table[-1]]``.
    start_time : float, keyword-only
        Output false for time < start_time [s]; default None: none (MSL's ``-inf``).
    shift_time : float
        Shift time of table [s].
    """

    shift_time = Parameter(0.0, unit="s", description="Shift time of table")

    def __init__(self, *, table=(0.0, 1.0), start_value=False, extrapolation="HoldLastPoint",
                 start_time=None, **kwargs):
        super().__init__(**kwargs)
        times = [float(t) for t in table]
        if any(b <= a for a, b in itertools.pairwise(times)) or not np.all(np.isfinite(times)):
            raise ParameterError(f"BooleanTable: the time instants {times} must be finite and "
                                 "strictly increasing")
        if extrapolation not in BOOLEAN_TABLE_EXTRAPOLATIONS:
            raise ParameterError(f"BooleanTable: extrapolation={extrapolation!r} is not one of "
                                 f"{', '.join(BOOLEAN_TABLE_EXTRAPOLATIONS)} (MSL: "
                                 "'Unsuitable extrapolation setting.')")
        if extrapolation == "Periodic" and len(times) < 2:
            raise ParameterError("BooleanTable: a periodic table needs two instants or more")
        self.table, self.start_value = times, bool(start_value)
        self.extrapolation = extrapolation
        self.start_time = None if start_time is None else float(start_time)

    def _toggles(self, tau):
        """How many instants of the table lie at or before table time ``tau``."""
        times = self.table
        if self.extrapolation == "Periodic":
            period = times[-1] - times[0]
            tau = tau - period * ca.floor((tau - times[0]) / period)
            times = times[:-1]   # the last instant is the next period's first
        return sum((ca.if_else(tau >= t, 1, 0) for t in times), ca.SX(0))

    def equations(self):
        tau = time - self.shift_time
        odd = ca.fmod(self._toggles(tau), 2)
        y = 1 - odd if self.start_value else odd
        if self.extrapolation == "NoExtrapolation" and self.table:
            inside = ca.logic_and(tau >= self.table[0], tau <= self.table[-1])
            self.assert_(inside if self.start_time is None else
                         ca.logic_or(time < self.start_time, inside),
                         "the time left the table and extrapolation is 'NoExtrapolation'")
        if self.start_time is not None:
            y = ca.if_else(time < self.start_time, 0, y)
        return super().equations() + [self.y == y]

    def time_events(self):
        times = self.table
        if self.extrapolation == "Periodic":
            period = times[-1] - times[0]
            times = [t + k * period for k in range(PULSE_EVENT_PERIODS) for t in times[:-1]]
        start = () if self.start_time is None else (self.start_time,)
        return start + tuple(self.shift_time + t for t in times)
