"""``check_fmu``: validate an FMU with fmpy, run it in ME and CS, compare with ``simulate()``.

Used by ``acausal check``, ``acausal export --check`` and ``acausal demo``; ``str()`` of the
:class:`FMUCheck` is the report they print.
"""

import os
import tempfile
from dataclasses import dataclass, field

import numpy as np

from ..errors import FMUError
from .safety import parse_xml, safe_extract

__all__ = ["FMUCheck", "check_fmu", "compare_signals", "signal_deviation", "DEFAULT_TOLERANCE"]

_INTERFACES = ("ModelExchange", "CoSimulation")

#: Default bound of :func:`check_fmu` and of ``acausal check``, ``acausal export --check``
#: and ``acausal demo`` (``--tolerance``): the largest deviation of an FMU's signal from the
#: native run, beyond what the FMU's solver resolves for it (``rtol * (nominal + largest
#: |value|)``), relative to the signal's range. fmpy's Model Exchange runs at the check's
#: ``rtol=1e-9`` leave global errors up to ~1e-5 of range (8.1e-6 on MSL's translational
#: Oscillator, 7.4e-6 on Rotational.First): 1e-4 keeps a margin of 10 above them, while a
#: real mismatch (a parameter 10 % off) shows as ~1e-1.
DEFAULT_TOLERANCE = 1e-4


@dataclass
class FMUCheck:
    """Outcome of :func:`check_fmu`.

    Attributes
    ----------
    path : str
    model, fmi_version : str
        From the model description (``None`` when it cannot be read).
    counts : dict
        Number of states, inputs, outputs, parameters and variables of the FMU.
    problems : list of str
        From ``fmpy.validation.validate_fmu``, the binary checks (``ldd -r``, ``nm -D``), an
        unreadable or refused archive and compared names the FMU does not have.
    runs : dict
        Per interface simulated with fmpy: ``{"points": int, "error": str or None}``; an
        error is a failed run or non-finite values.
    errors : dict
        ``{"ModelExchange": {name: error}, "CoSimulation": {...}}``: the largest deviation
        from the native simulation beyond the FMU solver's resolution of the signal, divided
        by the signal's range (see :func:`signal_deviation`); empty without a model.
    times : dict
        ``{"ModelExchange": {name: t}, ...}``: the time [s] of each of those deviations.
    tolerance : float
        The bound the errors are checked against.
    """

    path: str
    model: str = None
    fmi_version: str = None
    counts: dict = field(default_factory=dict)
    problems: list = field(default_factory=list)
    runs: dict = field(default_factory=dict)
    errors: dict = field(default_factory=dict)
    times: dict = field(default_factory=dict)
    tolerance: float = DEFAULT_TOLERANCE

    def worst(self, interface):
        """(name, error) of the largest error of one interface."""
        errs = self.errors.get(interface, {})
        if not errs:
            return None, 0.0
        name = max(errs, key=errs.get)
        return name, errs[name]

    def interface_ok(self, interface):
        """Whether one interface ran, stayed finite and (if compared) within tolerance."""
        run = self.runs.get(interface, {})
        return (not run.get("error") and
                all(e <= self.tolerance for e in self.errors.get(interface, {}).values()))

    @property
    def ok(self):
        return (not self.problems and self.model is not None and bool(self.runs)
                and all(self.interface_ok(i) for i in self.runs))

    def __str__(self):
        lines = [f"FMU {self.path}: model {self.model or '?'}, FMI {self.fmi_version or '?'}"]
        if self.counts:
            lines.append("  " + ", ".join(f"{v} {k}" for k, v in self.counts.items()))
        if self.problems:
            lines.append(f"  validation: {len(self.problems)} problem(s)")
            lines += [f"    - {p}" for p in self.problems]
        else:
            lines.append("  validation (fmpy): ok")
        for interface, run in self.runs.items():
            detail = f"{run.get('points', 0)} points"
            if self.errors.get(interface):
                name, err = self.worst(interface)
                at = self.times.get(interface, {}).get(name)
                where = f"{name} at t = {at:.6g} s" if at is not None else name
                detail += (f", largest deviation from native {err:.2e} of range ({where})"
                           + (f" > {self.tolerance:g}" if err > self.tolerance else "")
                           if err > 0 else ", every signal equal to native within the "
                           "solver's resolution")
            if run.get("error"):
                detail += f": {run['error']}"
            status = "ok" if self.interface_ok(interface) else "FAILED"
            lines.append(f"  simulate {interface}: {status} ({detail})")
        if not self.runs and self.model is not None:
            lines.append("  simulate: FAILED (the FMU supports neither Model Exchange nor "
                         "Co-Simulation)")
        lines.append("check passed" if self.ok else "check FAILED")
        return "\n".join(lines)


def compare_signals(time, values, ref_time, ref_values, event_window=0.0, atol=0.0):
    """Largest deviation of ``values`` from ``ref_values`` relative to the reference's range.

    See :func:`signal_deviation`, which also gives the time of that deviation.
    """
    return signal_deviation(time, values, ref_time, ref_values, event_window, atol)[0]


def signal_deviation(time, values, ref_time, ref_values, event_window=0.0, atol=0.0):
    """Largest deviation of ``values`` from ``ref_values``, and where: ``(error, time)``.

    The error is ``max(0, |value - reference| - atol)`` at the worst point divided by the
    reference's range (by ``max(1, |x|)`` for a constant signal): a deviation within
    ``atol`` (what the solver resolves for this signal) does not count, so a signal that
    moves 1e-9 is judged by what its solver can see, not by its tiny range.

    Both time grids may hold an event instant twice, its left then its right limit (as
    ``simulate()`` and fmpy's Model Exchange record events). Values at the same instant
    are compared side by side: the last of the instant (the right limit) with the
    reference's last; an earlier one (the left limit) or a single value at an event
    instant with either side, since at the instant itself an FMU may already evaluate a
    time relation with its new value. Between grid points the reference is interpolated
    linearly, never across an event (its two limits are both grid points).

    With ``event_window`` > 0 (for hybrid models) each value is compared with the reference
    at ``time`` and ``time -+ event_window`` and the smallest deviation counts: a signal that
    jumps at an event (``mode``, a velocity reset) is then judged by the values before and
    after it when the two runs place the event up to ``event_window`` apart, or when the
    event falls on an output point (where either value is right); the reference's output
    points inside the window count as well (values that hold between two close events).
    """
    ref_time = np.asarray(ref_time, dtype=float)
    ref = np.asarray(ref_values, dtype=float)
    val = np.asarray(values, dtype=float)
    time = np.asarray(time, dtype=float)
    if not len(time):
        return 0.0, None
    span = float(np.ptp(ref)) if len(ref) else 0.0
    peak = float(np.max(np.abs(ref), initial=0.0))
    scale = span if span > 1e-9 * max(1.0, peak) else max(1.0, peak)
    if event_window > 0:
        dev = _windowed_deviations(time, val, ref_time, ref, event_window)
    else:
        dev = _instant_deviations(time, val, ref_time, ref)
    dev = np.maximum(dev - atol, 0.0)
    worst = int(np.argmax(dev))
    return float(dev[worst]) / scale, float(time[worst])


def _instant_deviations(time, val, ref_time, ref):
    """|value - reference| per point, event instants compared side by side."""
    eps = 1e-12 * np.maximum(1.0, np.abs(time))
    lo = np.searchsorted(ref_time, time - eps, side="left")
    hi = np.searchsorted(ref_time, time + eps, side="right")
    dev = np.abs(val - np.interp(time, ref_time, ref))
    single = hi - lo == 1
    dev[single] = np.abs(val[single] - ref[lo[single]])
    # Whether the next point is at the same instant (then this is not its right limit).
    same_next = np.zeros(len(time), dtype=bool)
    same_next[:-1] = np.abs(np.diff(time)) <= eps[:-1]
    same_prev = np.zeros(len(time), dtype=bool)
    same_prev[1:] = same_next[:-1]
    for k in np.flatnonzero(hi - lo > 1):
        if same_prev[k] and not same_next[k]:
            dev[k] = abs(val[k] - ref[hi[k] - 1])
        else:
            dev[k] = float(np.min(np.abs(val[k] - ref[lo[k]:hi[k]])))
    return dev


def _windowed_deviations(time, val, ref_time, ref, window):
    """|value - reference| per point, the smallest within ``window`` of each point."""
    dev = np.min([np.abs(val - np.interp(time + shift, ref_time, ref))
                  for shift in (0.0, -window, window)], axis=0)
    # Values that hold only between events closer than the window (a startForward that
    # is true for a nanosecond): any reference output point in the window counts too.
    lo = np.searchsorted(ref_time, time - window, side="left")
    hi = np.searchsorted(ref_time, time + window, side="right")
    for k in np.flatnonzero((dev > 0) & (hi > lo)):
        dev[k] = min(dev[k], float(np.min(np.abs(val[k] - ref[lo[k]:hi[k]]))))
    return dev


def check_fmu(path, model=None, stop_time=None, interval=None, parameters=None,
              names=None, rtol=1e-9, tolerance=DEFAULT_TOLERANCE, interfaces=_INTERFACES,
              event_window=None, reference_rtol=None):
    """Validate an FMU, simulate it with fmpy and, given its model, compare with ``simulate()``.

    Parameters
    ----------
    path : str
        The ``.fmu``.
    model : Model or ReducedModel, optional
        The model it was exported from; without it each interface is only run and checked
        for finite values.
    stop_time : float, optional
        Horizon [s] (default: the FMU's DefaultExperiment, else 1 s).
    interval : float, optional
        Output (= communication) interval [s] (default 500 intervals).
    parameters : dict, optional
        Parameter and start values applied to both the FMU and the native run.
    names : list of str, optional
        Variables to compare (default: every variable, at most 200: then states and
        outputs).
    rtol : float
        Relative tolerance of the FMU runs (fmpy's CVode and the FMU's own integrator).
    tolerance : float
        Bound for the errors (default :data:`DEFAULT_TOLERANCE`, 1e-4, shared with the
        command line's ``--tolerance``). A signal passes when its largest deviation from
        the native run is at most ``tolerance * range + rtol * (nominal + max |value|)``:
        relative to its range, beyond what the FMU's solver resolves for it (fmpy's CVode
        sets its absolute tolerance to ``rtol * nominal``; the nominal is the FMU
        variable's, else 1). A signal that moves 1e-9 is then not a false alarm. Values at
        an event instant are compared side by side (see :func:`signal_deviation`); the
        report names the worst signal and the time of its worst deviation.
    interfaces : sequence of str
        Which of ``"ModelExchange"``, ``"CoSimulation"`` to run (those the FMU has).
    event_window : float, optional
        For hybrid models: how far apart [s] the FMU and the native run may place an event
        (see :func:`compare_signals`; default ``1e-6 * stop_time``, 0 for continuous models).
    reference_rtol : float, optional
        Relative tolerance of the native run (absolute: 1e-2 of it, times each state's
        nominal). Default ``rtol / 100`` (not below 1e-12): the reference is more accurate
        than what it judges, so the errors are the FMU's own. fmpy's CVode sets its absolute
        tolerance to ``rtol * nominal``, 100 times looser than ``simulate()``'s default.

    Returns
    -------
    FMUCheck
        A failed run, an unreadable archive or one that :func:`~acausal.fmi.safety.safe_extract`
        or :func:`~acausal.fmi.safety.parse_xml` refuses (an entry escaping the folder, XML
        entities) is reported in it, not raised; fmpy only reads what they let through.

    Raises
    ------
    FMUError
        When ``path`` does not exist.
    """
    from fmpy import read_model_description, simulate_fmu
    from fmpy.validation import validate_fmu

    from .build import binary_problems

    path = os.fspath(path)
    if not os.path.isfile(path):
        raise FMUError(f"{path} does not exist")
    check = FMUCheck(path=path, tolerance=tolerance)
    # The archive is untrusted: fmpy (its zip extraction, lxml with entities) only ever
    # sees a folder that safe_extract wrote and XML that parse_xml accepted.
    with tempfile.TemporaryDirectory(prefix="acausal_check_") as unpacked:
        md = _read_description(path, unpacked, check, read_model_description)
        if md is None:
            return check
        _validate(unpacked, md, check, validate_fmu, binary_problems)
        exp = md.defaultExperiment
        if stop_time is None:
            stop_time = float(exp.stopTime) if exp is not None and exp.stopTime else 1.0
        interval = interval or stop_time / 500
        native, window = None, 0.0
        if model is not None:
            native, names, window = _native_reference(
                model, md, check, names, stop_time, interval, parameters, rtol,
                event_window, reference_rtol)
        present = {"ModelExchange": md.modelExchange, "CoSimulation": md.coSimulation}
        nominals = {v.name: float(v.nominal) for v in md.modelVariables
                    if getattr(v, "nominal", None) not in (None, "")}
        for interface in interfaces:
            if present.get(interface) is not None:
                _run_interface(simulate_fmu, unpacked, interface, check, stop_time,
                               interval, rtol, parameters, names, native, window, nominals)
    return check


def _read_description(path, unpacked, check, read_model_description):
    """Extract the archive into ``unpacked`` and read its model description with fmpy's
    ``read_model_description``; None (the problem entered in ``check``) when the archive
    or the XML is refused."""
    try:
        safe_extract(path, unpacked)
    except FMUError as exc:
        check.problems.append(f"refused the archive: {exc}")
        return None
    description = os.path.join(unpacked, "modelDescription.xml")
    try:
        if not os.path.isfile(description):
            raise FMUError(f"{path}: no modelDescription.xml in the archive")
        with open(description, "rb") as fh:
            parse_xml(fh.read(), f"{path}: modelDescription.xml")
    except FMUError as exc:
        check.problems.append(f"cannot read modelDescription.xml: {exc}")
        return None
    try:
        return read_model_description(unpacked)
    except Exception as exc:  # fmpy raises bare Exceptions for invalid descriptions
        check.problems.append(f"cannot read modelDescription.xml: {exc}")
        return None


def _validate(unpacked, md, check, validate_fmu, binary_problems):
    """The FMU's name, version and counts, fmpy's validation and the binary checks, into
    ``check``."""
    check.model, check.fmi_version = md.modelName, md.fmiVersion
    variables = md.modelVariables
    check.counts = {
        "states": len(md.derivatives),
        "inputs": sum(v.causality == "input" for v in variables),
        "outputs": sum(v.causality == "output" for v in variables),
        "parameters": sum(v.causality == "parameter" for v in variables),
        "variables": len(variables)}
    check.problems += [str(p) for p in validate_fmu(unpacked)]
    check.problems += _binary_problems(unpacked, md, binary_problems)


def _native_reference(model, md, check, names, stop_time, interval, parameters, rtol,
                      event_window, reference_rtol):
    """The native run the FMU is compared with, the compared names (those the FMU lacks
    entered in ``check``) and the event window: ``(result, names, window)``."""
    from ..reduced import reduced_model
    from ..simulation import simulate
    rm = reduced_model(model)
    in_fmu = {v.name for v in md.modelVariables}
    if names is None:
        names = list(rm.names) if len(rm.names) <= 200 else list(
            dict.fromkeys(rm.state_names + rm.output_names))
    check.problems += [f"{n} is not a variable of the FMU" for n in names
                       if n not in in_fmu]
    names = [n for n in names if n in in_fmu]
    window = event_window if event_window is not None else (
        1e-6 * stop_time if rm.is_hybrid else 0.0)
    ref_rtol = reference_rtol or max(rtol * 1e-2, 1e-12)
    native = simulate(rm, stop_time=stop_time, interval=interval, rtol=ref_rtol,
                      atol=ref_rtol * 1e-2, parameters=parameters)
    return native, names, window


def _run_interface(simulate_fmu, unpacked, interface, check, stop_time, interval, rtol,
                   parameters, names, native, window, nominals):
    """Simulate one interface of the FMU with fmpy's ``simulate_fmu``; its run and (given
    the native run ``native``) its errors entered in ``check``."""
    run = check.runs[interface] = {"points": 0, "error": None}
    try:
        result = simulate_fmu(unpacked, fmi_type=interface, stop_time=stop_time,
                              output_interval=interval, relative_tolerance=rtol,
                              start_values=dict(parameters or {}), output=names)
    except Exception as exc:  # any failure of the binary is a failed check
        run["error"] = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        return
    run["points"] = len(result)
    columns = [c for c in result.dtype.names if c != "time"]
    if not all(np.all(np.isfinite(result[c])) for c in columns):
        run["error"] = "non-finite values"
    if native is not None:
        errors = check.errors.setdefault(interface, {})
        times = check.times.setdefault(interface, {})
        for n in names:
            # What the FMU's solver resolves for this signal: CVode's error weight
            # rtol * |x| + atol, with fmpy's atol = rtol * nominal.
            atol = rtol * (nominals.get(n, 1.0) + float(np.max(np.abs(native[n]), initial=0)))
            errors[n], times[n] = signal_deviation(result["time"], result[n], native.time,
                                                   native[n], window, atol)


def _binary_problems(unpacked, md, binary_problems):
    prefix = "fmi2" if md.fmiVersion == "2.0" else "fmi3"
    identifier = (md.coSimulation or md.modelExchange).modelIdentifier
    binaries = os.path.join(unpacked, "binaries")
    libs = sorted(os.path.relpath(os.path.join(folder, name), unpacked)
                  for folder, _, files in os.walk(binaries) for name in files
                  if name.startswith(identifier + "."))
    problems = [] if libs else [f"no binary for {identifier} in the FMU"]
    for name in libs:
        problems += [f"{name}: {p}"
                     for p in binary_problems(os.path.join(unpacked, name), prefix)]
    return problems
