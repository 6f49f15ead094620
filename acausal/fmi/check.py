"""``check_fmu``: validate an FMU with fmpy and compare its ME and CS runs with ``simulate()``."""

import os
import tempfile
import zipfile
from dataclasses import dataclass, field

import numpy as np

from ..errors import FMUError

__all__ = ["FMUCheck", "check_fmu", "compare_signals"]


@dataclass
class FMUCheck:
    """Outcome of :func:`check_fmu`.

    Attributes
    ----------
    problems : list of str
        From ``fmpy.validation.validate_fmu`` and the binary checks (``ldd -r``, ``nm -D``).
    errors : dict
        ``{"ModelExchange": {name: error}, "CoSimulation": {...}}``: the largest deviation
        from the native simulation divided by the signal's range (by ``max(1, |x|)`` for a
        constant signal).
    tolerance : float
        The bound the errors are checked against.
    """

    path: str
    problems: list = field(default_factory=list)
    errors: dict = field(default_factory=dict)
    tolerance: float = 1e-5

    def worst(self, interface):
        """(name, error) of the largest error of one interface."""
        errs = self.errors.get(interface, {})
        if not errs:
            return None, 0.0
        name = max(errs, key=errs.get)
        return name, errs[name]

    @property
    def ok(self):
        return not self.problems and all(
            e <= self.tolerance for errs in self.errors.values() for e in errs.values())

    def __str__(self):
        lines = [f"{self.path}: {'OK' if self.ok else 'FAILED'}"]
        lines += [f"  problem: {p}" for p in self.problems]
        for interface in self.errors:
            name, err = self.worst(interface)
            lines.append(f"  {interface}: largest error {err:.2e} of range ({name})")
        return "\n".join(lines)


def compare_signals(time, values, ref_time, ref_values, event_window=0.0):
    """Largest deviation of ``values`` from ``ref_values`` relative to the reference's range.

    The reference is interpolated linearly onto ``time`` when the grids differ.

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
    span = float(np.ptp(ref)) if len(ref) else 0.0
    peak = float(np.max(np.abs(ref), initial=0.0))
    scale = span if span > 1e-9 * max(1.0, peak) else max(1.0, peak)
    if event_window > 0:
        dev = np.min([np.abs(val - np.interp(time + shift, ref_time, ref))
                      for shift in (0.0, -event_window, event_window)], axis=0)
        # Values that hold only between events closer than the window (a startForward that
        # is true for a nanosecond): any reference output point in the window counts too.
        lo = np.searchsorted(ref_time, time - event_window, side="left")
        hi = np.searchsorted(ref_time, time + event_window, side="right")
        for k in np.flatnonzero((dev > 0) & (hi > lo)):
            dev[k] = min(dev[k], float(np.min(np.abs(val[k] - ref[lo[k]:hi[k]]))))
        return float(np.max(dev, initial=0.0)) / scale
    if len(time) != len(ref_time) or not np.allclose(time, ref_time, rtol=0, atol=1e-12):
        ref = np.interp(time, ref_time, ref)
    return float(np.max(np.abs(val - ref), initial=0.0)) / scale


def check_fmu(path, model=None, stop_time=1.0, interval=None, parameters=None,
              names=None, rtol=1e-9, tolerance=1e-5, interfaces=("ModelExchange",
                                                                 "CoSimulation"),
              event_window=None):
    """Validate an FMU and, given its model, compare it with the native simulation.

    Parameters
    ----------
    path : str
        The ``.fmu``.
    model : Model or ReducedModel, optional
        The model it was exported from; without it only the static checks run.
    stop_time, interval : float
        Horizon and output (= communication) interval [s] (default 500 intervals).
    parameters : dict, optional
        Parameter and start values applied to both the FMU and the native run.
    names : list of str, optional
        Variables to compare (default: every variable, at most 200: then states and
        outputs).
    rtol : float
        Relative tolerance of the FMU runs (fmpy's CVode and the FMU's own integrator) and
        of the native run.
    tolerance : float
        Bound for the errors (relative to each signal's range).
    event_window : float, optional
        For hybrid models: how far apart [s] the FMU and the native run may place an event
        (see :func:`compare_signals`; default ``1e-6 * stop_time``, 0 for continuous models).

    Returns
    -------
    FMUCheck
    """
    from fmpy import read_model_description, simulate_fmu
    from fmpy.validation import validate_fmu

    from ..simulate import reduced_model, simulate
    from .build import binary_problems

    path = os.fspath(path)
    if not os.path.isfile(path):
        raise FMUError(f"{path} does not exist")
    check = FMUCheck(path=path, tolerance=tolerance)
    check.problems += validate_fmu(path)
    md = read_model_description(path)
    check.problems += _binary_problems(path, md, binary_problems)
    if model is None:
        return check
    rm = reduced_model(model)
    interval = interval or stop_time / 500
    if names is None:
        names = list(rm.names) if len(rm.names) <= 200 else list(
            dict.fromkeys(rm.state_names + rm.output_names))
    window = event_window if event_window is not None else (
        1e-6 * stop_time if rm.is_hybrid else 0.0)
    native = simulate(rm, stop_time=stop_time, interval=interval, rtol=rtol,
                      atol=rtol * 1e-2, parameters=parameters)
    for interface in interfaces:
        result = simulate_fmu(path, fmi_type=interface, stop_time=stop_time,
                              output_interval=interval, relative_tolerance=rtol,
                              start_values=dict(parameters or {}), output=names)
        check.errors[interface] = {
            n: compare_signals(result["time"], result[n], native.time, native[n],
                               event_window=window)
            for n in names}
    return check


def _binary_problems(path, md, binary_problems):
    prefix = "fmi2" if md.fmiVersion == "2.0" else "fmi3"
    identifier = (md.coSimulation or md.modelExchange).modelIdentifier
    with tempfile.TemporaryDirectory() as tmp, zipfile.ZipFile(path) as zf:
        libs = [n for n in zf.namelist() if n.startswith("binaries/")
                and os.path.basename(n).startswith(identifier + ".")]
        problems = [] if libs else [f"no binary for {identifier} in the FMU"]
        for name in libs:
            problems += [f"{name}: {p}" for p in binary_problems(zf.extract(name, tmp), prefix)]
    return problems
