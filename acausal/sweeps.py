"""Batch runs of one model over many parameter values: ``sweep()``.

The model is reduced once in the calling process and shipped to the workers as a pickled
:class:`~acausal.ReducedModel` (casadi SX pickled inside one casadi pickle context, so the
symbols shared between its expressions stay shared). Measured on a 20-mass chain: 0.23 MB,
3 ms to pack, 6 ms to unpack, against 84 ms to rebuild it from its components (200 masses:
2.3 MB, 34 ms, 29 ms against 0.7 s). It also works for models no importable function
builds. Serialized casadi Functions would not do: simulate() builds its integrators from
the SX expressions. Each worker unpacks a model once and keeps it, keyed by a digest.

Workers evaluate only the requested outputs, not every variable of the model; runs are
grouped into a few chunks per worker so that the per-task cost of an executor (pickling,
scheduling, a round trip to a Dask scheduler) is paid per chunk, not per run.
"""

import concurrent.futures as cf
import dataclasses
import hashlib
import inspect
import itertools
import math
import multiprocessing
import os
import pickle
import re
import threading
import warnings

import casadi as ca
import numpy as np

from .errors import ModelError, ParameterError
from .experiment import run_settings
from .progress import progress
from .reduced import reduced_model
from .simulation import simulate

__all__ = ["sweep"]

#: Chunks per worker: enough for load balancing and a moving progress bar, few enough that
#: the per-task overhead stays small against the runs themselves.
CHUNKS_PER_WORKER = 4

_REDUCERS = {
    "final": lambda t, v: v[-1],
    "max": lambda t, v: np.max(v),
    "min": lambda t, v: np.min(v),
    # Time average, so that extra points at events do not weigh more than others.
    "mean": lambda t, v: (np.trapezoid(v, t) / (t[-1] - t[0]) if t[-1] > t[0] else v[-1]),
}

# Models unpacked in this (worker) process, by digest of their pickled form; a long-lived
# Dask worker sees many sweeps, so only the most recent few are kept.
_MODELS = {}
_MODELS_KEPT = 4
_MODELS_LOCK = threading.Lock()   # a thread pool's workers share the cache


def sweep(model, parameters, outputs=None, executor=None, reduce="final", trajectories=False,
          max_workers=None, show_progress=None, **options):
    """Simulate many variants of one model and tabulate a summary of each run.

    Parameters
    ----------
    model : Model or ReducedModel
        Reduced once here, then shipped to the workers.
    parameters : dict, list of dict or pandas.DataFrame
        The variants. A dict maps parameter (or fixed start value) names to lists of values
        and gives their full grid (the last name varies fastest; a scalar is one value for
        every run). A list of dicts or a DataFrame gives one run per entry or row; a name
        missing from an entry keeps the model's value.
    outputs : list of str, optional
        Variables to summarize (default: the states).
    executor : None, "serial", concurrent.futures.Executor or distributed.Client
        Where runs are executed: ``None`` (default) a pool of processes on this machine,
        started for this call, with ``max_workers`` workers (default: the cores available);
        ``"serial"`` this process; any ``concurrent.futures.Executor``; or a Dask
        ``distributed.Client``, to which the model is scattered once. A given executor or
        client is left open. A model with imported FMUs (their binaries are loaded in this
        process) runs in this process: by default one run after another, with a warning;
        an executor is refused.
    reduce : {"final", "max", "min", "mean"} or callable
        Summary of each output over a run: the final value, extremes, the time average, or
        ``reduce(time, values) -> float``.
    trajectories : bool or "array"
        Also return the trajectories: ``True`` gives a dict run index -> Result (successful
        runs only); ``"array"`` a numpy array of shape (runs, time points, outputs) on the
        output grid ``table.attrs["time"]``, NaN for failed runs (at an event exactly on a
        grid point, the value after the event).
    max_workers : int, optional
        Number of processes of the default pool.
    show_progress : bool, optional
        Force the progress bar on or off (default: on when writing to a terminal).
    **options
        Passed to :func:`~acausal.simulate` for every run: ``stop_time``, ``interval``,
        ``rtol``, ``atol``, ``start_time``, ``inputs``, ``integrator``, ``max_steps``.

    Returns
    -------
    table : pandas.DataFrame
        One row per run (index ``run``): a column per swept name, a column per output with
        its summary (NaN when the run failed), and ``error`` (None, or the exception type
        and message of a failed run). ``table.attrs`` holds ``time`` (the output grid) and
        ``outputs``.
    trajectories : dict or numpy.ndarray
        Only when ``trajectories`` is requested: ``(table, trajectories)`` is returned.

    Raises
    ------
    ParameterError
        A swept name is neither a parameter nor a fixed start value, or ``parameters`` is
        malformed. Failures of single runs (a value out of bounds, an integrator failure)
        are not raised but recorded in ``error``.
    ModelError
        An output is not a variable of the model.
    """
    pd = _pandas()
    rm = reduced_model(model)
    _check_options(options)
    runs = _variants(parameters, pd)
    names = list(dict.fromkeys(k for run in runs for k in run))
    _check_names(rm, names)
    outputs = list(rm.state_names if outputs is None else
                   [outputs] if isinstance(outputs, str) else outputs)
    _check_outputs(rm, outputs)
    reducer = _reducer(reduce)
    if trajectories not in (False, True, "array"):
        raise ParameterError(f"trajectories must be False, True or 'array', got {trajectories!r}")
    keep_results = trajectories is True
    grid = _grid(rm, options)

    shipped = rm if keep_results else _reporting(rm, outputs)
    records = _execute(shipped, list(enumerate(runs)), outputs, keep_results, options,
                       executor, max_workers, show_progress)
    return _tabulate(pd, rm, runs, names, outputs, reducer, trajectories, grid, records)


def _tabulate(pd, rm, runs, names, outputs, reducer, trajectories, grid, records):
    """sweep()'s return value from the ``records`` of the runs: the table of swept values,
    summaries and errors, with the results or the trajectories' array if asked for."""
    defaults = dict(zip(rm.parameter_names, rm.parameter_values, strict=False))
    defaults.update(zip(rm.start_names, rm.start_values, strict=False))
    table = {n: [run.get(n, defaults[n]) for run in runs] for n in names}
    summary = {o: np.full(len(runs), np.nan) for o in outputs}
    errors = [None] * len(runs)
    results = {}
    array = np.full((len(runs), len(grid), len(outputs)), np.nan) if trajectories == "array" \
        else None
    for index, error, time, values, result in records:
        if error is None:
            error = _summarize(summary, index, outputs, reducer, time, values)
        errors[index] = error
        if error is None and result is not None:
            results[index] = result
        if error is None and array is not None:
            rows = np.searchsorted(time, grid + 1e-12 * max(1.0, abs(grid[-1])), "right") - 1
            array[index] = values[np.clip(rows, 0, len(time) - 1)]
    table.update(summary)
    # object dtype keeps None for successful runs (a string dtype would turn it into NaN)
    table["error"] = pd.Series(errors, dtype=object)
    df = pd.DataFrame(table)
    df.index.name = "run"
    df.attrs["time"] = grid
    df.attrs["outputs"] = outputs
    if trajectories is True:
        return df, results
    if trajectories == "array":
        return df, array
    return df


def _summarize(summary, index, outputs, reducer, time, values):
    """Enter the summaries of run ``index`` into ``summary``; the error of a failed
    reducer (its summaries NaN), else None."""
    try:
        for k, o in enumerate(outputs):
            summary[o][index] = float(reducer(time, values[:, k]))
    except Exception as exc:  # a user's reducer must not abort the sweep either
        for o in outputs:
            summary[o][index] = np.nan
        return f"reduce failed: {type(exc).__name__}: {exc}"
    return None


# -- set-up ---------------------------------------------------------------------------------
def _pandas():
    try:
        import pandas as pd
    except ImportError:
        raise ImportError("sweep() returns a pandas DataFrame; install pandas "
                          "(pip install acausal[pandas])") from None
    return pd


def _check_options(options):
    if "parameters" in options:
        raise ParameterError("give fixed parameter values as scalars in sweep(parameters=...)")
    allowed = set(inspect.signature(simulate).parameters) - {"model", "parameters"}
    unknown = sorted(set(options) - allowed)
    if unknown:
        raise TypeError(f"sweep() got unknown simulate options {unknown}; "
                        f"allowed: {', '.join(sorted(allowed))}")


def _variants(parameters, pd):
    """The runs as a list of dicts name -> value."""
    if isinstance(parameters, pd.DataFrame):
        # NaN is how a table says "not given": the model's value is kept.
        return [{str(k): v for k, v in row.items() if not (isinstance(v, float) and v != v)}
                for row in parameters.to_dict(orient="records")]
    if isinstance(parameters, dict):
        axes = [(name, [values] if np.isscalar(values) else list(values))
                for name, values in parameters.items()]
        empty = [name for name, values in axes if not values]
        if empty:
            raise ParameterError(f"no values given for {empty}")
        keys = [name for name, _ in axes]
        return [dict(zip(keys, combo, strict=True)) for combo in
                itertools.product(*(values for _, values in axes))]
    if isinstance(parameters, (list, tuple)) and all(isinstance(p, dict) for p in parameters):
        return [dict(p) for p in parameters]
    raise ParameterError("parameters must be a dict name -> values (grid), a list of dicts "
                         f"(samples) or a pandas DataFrame, got {type(parameters).__name__}")


def _check_names(rm, names):
    known = set(rm.parameter_names) | set(rm.start_names)
    unknown = [n for n in names if n not in known]
    for name in unknown:
        if name in rm.bindings:
            raise rm.bound_error(name)
    if unknown:
        raise ParameterError(
            f"{unknown} are neither parameters nor fixed start values of model {rm.name}; "
            f"parameters: {', '.join(rm.parameter_names[:20])}"
            f"{' ...' if len(rm.parameter_names) > 20 else ''}")


def _check_outputs(rm, outputs):
    known = set(rm.names) | set(rm.parameter_names)
    unknown = [o for o in outputs if o not in known]
    if unknown:
        raise ModelError(f"outputs {unknown} are not variables of model {rm.name}")


def _reporting(rm, outputs):
    """The model reporting only the outputs (and what events need).

    Evaluating every reported variable on the output grid is most of a run's time when only
    a few are summarized (for a 20-mass chain, 23 of 37 ms for 462 variables), while the
    integration does not depend on them. ``pre_sources`` index into ``vars``, so the
    variables they point at stay, behind the outputs.
    """
    index = {n: k for k, n in enumerate(rm.names)}
    keep = [index[o] for o in outputs if o in index]
    # What imported FMUs' event handlers read (by name) stays too.
    read = [index[n] for h in rm.event_handlers for n in h.variables
            if n in index and index[n] not in keep]
    keep += list(dict.fromkeys(read))
    rows = keep + list(rm.pre_sources)
    return dataclasses.replace(
        rm, vars=rm.vars[rows] if rows else ca.SX(0, 1), names=[rm.names[k] for k in rows],
        pre_sources=list(range(len(keep), len(rows))))


def _in_process_functions(rm):
    """Names of the external functions the model calls (an imported FMU's binary, loaded
    in this process): such a model cannot be shipped to other processes."""
    calls = []
    if rm.external_calls:
        exprs = [ca.vec(e) for e in (rm.ode, rm.alg, rm.vars, rm.init_system) if e.numel()]
        calls = ca.Function("calls", [], [ca.vertcat(*exprs)],
                            {"allow_free": True}).get_function()
    derivative = re.compile(r"(fwd|adj)\d+_")
    return sorted({c for c in calls if not derivative.match(c)}
                  | {h.name for h in rm.event_handlers})


def _reducer(reduce):
    if callable(reduce):
        return reduce
    if reduce in _REDUCERS:
        return _REDUCERS[reduce]
    raise ParameterError(f"reduce must be one of {sorted(_REDUCERS)} or a callable "
                         f"reduce(time, values), got {reduce!r}")


def _grid(rm, options):
    """The output grid simulate() uses for these options (without event points); a bad
    horizon is refused here rather than in every run."""
    start, stop, interval, _, _ = run_settings(
        rm.experiment, *(options.get(k) for k in ("start_time", "stop_time", "interval")))
    start, stop, interval = float(start), float(stop), float(interval)
    grid = start + interval * np.arange(int(round((stop - start) / interval)) + 1)
    if grid[-1] < stop - 1e-12 * max(1.0, abs(stop)):
        grid = np.append(grid, stop)
    grid[-1] = stop
    return grid


# -- execution ------------------------------------------------------------------------------
def _pack(rm):
    # One pickle context for the whole model keeps the symbols shared by its expressions
    # identical after unpickling (pickling an SX alone would give fresh, unrelated symbols).
    with ca.global_pickle_context():
        payload = pickle.dumps(rm, protocol=pickle.HIGHEST_PROTOCOL)
    return hashlib.sha1(payload).hexdigest(), payload


def _install(token, payload):
    """Unpack a model into this process's cache (once per process and model)."""
    with _MODELS_LOCK:
        if token not in _MODELS:
            while len(_MODELS) >= _MODELS_KEPT:
                _MODELS.pop(next(iter(_MODELS)))
            with ca.global_unpickle_context():
                _MODELS[token] = pickle.loads(payload)
        return _MODELS[token]


def _run_chunk(token, payload, runs, outputs, keep_results, options):
    """Simulate runs in a worker; ``payload`` is None when the worker was initialized with
    the model."""
    rm = _MODELS[token] if payload is None else _install(token, payload)
    return _simulate_runs(rm, runs, outputs, keep_results, options)


def _simulate_runs(rm, runs, outputs, keep_results, options):
    """Simulate runs [(index, parameters), ...]; a failing run gives its error message."""
    records = []
    for index, params in runs:
        try:
            res = simulate(rm, parameters=params, **options)
            values = np.column_stack([res[o] for o in outputs])
        except Exception as exc:  # recorded for this run; the other runs go on
            records.append((index, f"{type(exc).__name__}: {exc}", None, None, None))
        else:
            if keep_results:
                # Evaluated here, so that the Result travels as arrays (simulate() may
                # compute variables lazily, from objects that do not pickle).
                _ = res.values
            records.append((index, None, res.time, values, res if keep_results else None))
    return records


def _chunks(runs, workers):
    size = max(1, math.ceil(len(runs) / (workers * CHUNKS_PER_WORKER)))
    return [runs[k:k + size] for k in range(0, len(runs), size)]


def _is_dask_client(executor):
    return hasattr(executor, "scatter") and hasattr(executor, "get_executor")


def _execute(rm, runs, outputs, keep_results, options, executor, max_workers, show_progress):
    """Run all chunks on the chosen executor and return every run's record."""
    if not (executor is None or executor == "serial" or _is_dask_client(executor)
            or isinstance(executor, cf.Executor)):
        raise ParameterError(f"executor must be None, 'serial', a concurrent.futures.Executor "
                             f"or a distributed.Client, got {executor!r}")

    def bar():
        return progress(total=len(runs), desc=f"sweep {rm.name}", unit="run",
                        enabled=show_progress)

    local = [] if executor == "serial" else _in_process_functions(rm)
    if local and executor is not None:
        raise ParameterError(
            f"{rm.name} calls {', '.join(local)} (imported FMUs, whose binaries are loaded "
            "in this process): its runs cannot be shipped to other processes or machines; "
            "use executor=None or 'serial'")
    if local:
        warnings.warn(f"sweep: {rm.name} calls {', '.join(local)} (imported FMUs, loaded in "
                      "this process): the runs are simulated one after another here",
                      stacklevel=3)
    if executor == "serial" or local or (executor is None and len(runs) <= 1):
        records = []
        with bar() as shown:
            for run in runs:
                records.extend(_simulate_runs(rm, [run], outputs, keep_results, options))
                shown.update()
        return records
    token, payload = _pack(rm)
    if executor is None:
        workers = max(1, min(max_workers or _cores(), len(runs)))
        with cf.ProcessPoolExecutor(workers, mp_context=_process_context(),
                                    initializer=_install, initargs=(token, payload)) as pool:
            # Submitting starts the workers: before the bar, whose monitor thread would
            # otherwise be alive while forking.
            futures = _submit(pool, _chunks(runs, workers), token, None, outputs,
                              keep_results, options)
            return _collect(futures, bar())
    if _is_dask_client(executor):
        workers = max(1, sum(executor.nthreads().values()))
        shipped = executor.scatter(payload, broadcast=True, hash=False)
        futures = _submit(executor.get_executor(pure=False), _chunks(runs, workers), token,
                          shipped, outputs, keep_results, options)
        return _collect(futures, bar())
    workers = getattr(executor, "_max_workers", None) or _cores()
    futures = _submit(executor, _chunks(runs, workers), token, payload, outputs,
                      keep_results, options)
    return _collect(futures, bar())


def _cores():
    """Cores this process may run on (fewer than os.cpu_count() under an affinity mask)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not available on macOS and Windows
        return os.cpu_count() or 1


def _process_context():
    """fork where it is safe: workers start in milliseconds with casadi and the model already
    in memory, where spawn re-imports numpy/scipy/casadi/acausal in each (0.7 s here).
    With other threads alive (a Dask client, a GUI) forking can deadlock, so a fork server
    with acausal preloaded is used instead."""
    methods = multiprocessing.get_all_start_methods()
    if "fork" in methods and threading.active_count() == 1:
        return multiprocessing.get_context("fork")
    if "forkserver" in methods:
        context = multiprocessing.get_context("forkserver")
        context.set_forkserver_preload(["acausal.sweeps"])
        return context
    return multiprocessing.get_context("spawn")


def _submit(pool, chunks, token, payload, outputs, keep_results, options):
    return {pool.submit(_run_chunk, token, payload, chunk, outputs, keep_results, options):
            chunk for chunk in chunks}


def _collect(futures, bar):
    """Records of all chunks as they complete (the bar is created after the workers)."""
    records = []
    with bar:
        for future in cf.as_completed(futures):
            chunk = futures[future]
            try:
                records.extend(future.result())
            except Exception as exc:  # a worker died or could not be reached: runs failed
                records.extend((index, f"worker failed: {type(exc).__name__}: {exc}", None,
                                None, None) for index, _ in chunk)
            bar.update(len(chunk))
    return records
