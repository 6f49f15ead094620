"""The ``acausal`` command: simulate, fit, export, check, inspect and draw models from the shell.

Models are named ``FILE.py:OBJECT`` (or ``package.module:OBJECT``), where OBJECT is a
:class:`~acausal.Model` instance or a function that takes no arguments and returns one.
Exit codes: 0 success, 1 a check failed or the model is in error (or a file could not be
written after all), 2 usage error (an unknown file or object, a malformed option, an output
path that cannot be written). Every error is one line on stderr naming what failed.
"""

import argparse
import importlib
import importlib.util
import json
import math
import os
import sys
import tempfile
import textwrap
from contextlib import contextmanager

from .atomic import atomic_path
from .errors import AcausalError, DataError
from .fmi.check import DEFAULT_TOLERANCE

__all__ = ["main", "build_parser", "load_model", "read_data", "fit_summary", "model_info",
           "UsageError", "EXIT_OK", "EXIT_FAILED", "EXIT_USAGE"]

EXIT_OK, EXIT_FAILED, EXIT_USAGE = 0, 1, 2


class UsageError(Exception):
    """The command line is wrong (unknown file or object, malformed option)."""


# -- loading models -------------------------------------------------------------------------

def _import_target(target):
    if target.endswith(".py") or os.path.sep in target or os.path.isfile(target):
        path = os.path.abspath(target)
        if not os.path.isfile(path):
            raise UsageError(f"no such file: {target}")
        # The script's folder goes on sys.path so it can import its neighbours.
        folder = os.path.dirname(path)
        if folder not in sys.path:
            sys.path.insert(0, folder)
        name = "_acausal_user_" + os.path.splitext(os.path.basename(path))[0]
        spec = importlib.util.spec_from_file_location(name, path)
        module = importlib.util.module_from_spec(spec)
        sys.modules[name] = module
        spec.loader.exec_module(module)
        return module
    try:
        return importlib.import_module(target)
    except ModuleNotFoundError as exc:
        if exc.name and target.startswith(exc.name):
            raise UsageError(f"no such file or module: {target}") from None
        raise


def load_model(spec):
    """The model named by ``FILE.py:OBJECT`` or ``package.module:OBJECT``.

    Without ``:OBJECT`` the module must hold exactly one Model instance (or a ``model``).
    """
    from .component import Component, Model
    target, _, obj_name = spec.rpartition(":") if ":" in spec else (spec, "", "")
    module = _import_target(target)
    if not obj_name:
        found = {k: v for k, v in vars(module).items()
                 if isinstance(v, Model) and not k.startswith("_")}
        if "model" in found or len(found) == 1:
            obj_name = "model" if "model" in found else next(iter(found))
        else:
            hint = (f"it defines several: {', '.join(sorted(found))}" if found else
                    "it defines none at module level")
            raise UsageError(f"{target}: name the model as {target}:OBJECT ({hint})")
    obj = module
    for part in obj_name.split("."):
        if not hasattr(obj, part):
            names = [k for k, v in vars(module).items() if not k.startswith("_") and (
                isinstance(v, Model) or getattr(v, "__module__", None) == module.__name__)]
            raise UsageError(f"{target} has no {obj_name!r}; candidates: "
                             f"{', '.join(sorted(names)[:20]) or 'none'}")
        obj = getattr(obj, part)
    if callable(obj) and not isinstance(obj, Component):
        try:
            obj = obj()
        except TypeError as exc:
            if "argument" not in str(exc):
                raise
            raise UsageError(f"{spec}: {obj_name}() must be callable without arguments "
                             f"({exc})") from None
    if not isinstance(obj, Component):
        raise UsageError(f"{spec} is {type(obj).__name__}, not a Model (or a function "
                         "returning one)")
    return obj


def _model_name(model):
    return getattr(model, "model_name", None) or type(model).__name__


def _parse_params(items, option="--param", example="spring.c=4"):
    params = {}
    for item in items or []:
        name, eq, value = item.partition("=")
        try:
            if not eq or not name.strip():
                raise ValueError
            params[name.strip()] = float(value)
        except ValueError:
            raise UsageError(f"{option} {item!r}: write name=value with a number, e.g. "
                             f"{option} {example}") from None
    return params


def _split_names(text):
    return [n.strip() for n in text.split(",") if n.strip()] if text else None


def _experiment_options(model, args):
    """Simulation options: the command line, else the model's experiment, else defaults."""
    exp = getattr(model, "experiment", None)
    stop = args.stop_time if args.stop_time is not None else getattr(exp, "stop_time", 1.0)
    start = args.start_time if args.start_time is not None else getattr(exp, "start_time", 0.0)
    interval = args.interval if args.interval is not None else getattr(
        exp, "interval", (stop - start) / 500)
    rtol = args.rtol if args.rtol is not None else getattr(exp, "tolerance", 1e-6)
    atol = args.atol if args.atol is not None else rtol * getattr(exp, "atol_factor", 1e-2)
    return {"start_time": start, "stop_time": stop, "interval": interval, "rtol": rtol,
            "atol": atol}


def _output(path, option):
    """Check, before any work, that the output ``path`` given by ``option`` can be written:
    its folder created and a file made in it. Else a :class:`UsageError` naming the path
    and the reason. Returns ``path``."""
    folder = os.path.dirname(os.path.abspath(path))
    if os.path.isdir(path):
        raise UsageError(f"{option} {path}: cannot write it: it is a folder")
    _output_folder(folder, f"{option} {path}")
    return path


def _output_folder(folder, what):
    """Create ``folder`` and try a file in it; a :class:`UsageError` on ``what`` if not."""
    try:
        os.makedirs(folder, exist_ok=True)
    except OSError as exc:
        blocking = _existing_file_on_the_way(folder)
        reason = (f"{blocking} is a file, not a folder" if blocking else
                  f"cannot create the folder {folder} ({exc.strerror or exc})")
        raise UsageError(f"{what}: cannot write it: {reason}") from None
    try:
        with tempfile.NamedTemporaryFile(dir=folder, prefix=".acausal_probe_"):
            pass
    except OSError as exc:
        raise UsageError(f"{what}: cannot write in {folder}: {exc.strerror or exc}") from None


def _existing_file_on_the_way(folder):
    """The nearest existing ancestor of ``folder`` (itself included) when it is not a
    folder, else None: what makes creating ``folder`` fail with "File exists"."""
    head = folder
    while not os.path.lexists(head) and os.path.dirname(head) != head:
        head = os.path.dirname(head)
    return head if os.path.lexists(head) and not os.path.isdir(head) else None


@contextmanager
def _writing(path):
    """Turn an OSError while writing ``path`` (a disk filling up after :func:`_output`
    succeeded) into one line naming it."""
    try:
        yield
    except OSError as exc:
        raise AcausalError(f"cannot write {path}: {exc.strerror or exc}") from None


def _check_names(res, names):
    missing = [n for n in names if n not in res]
    if missing:
        raise UsageError(f"--signals: {', '.join(missing)} not in the model; variables "
                         f"include {', '.join(res.names[:12])}")


# -- simulate -------------------------------------------------------------------------------

def _cmd_simulate(args):
    from .reduced import reduced_model
    from .simulation import simulate
    for path, option in ((args.csv, "--csv"), (args.plot, "--plot")):
        if path:
            _output(path, option)
    model = load_model(args.model)
    params = _parse_params(args.param)
    opts = _experiment_options(model, args)
    rm = reduced_model(model)
    res = simulate(rm, parameters=params, integrator=args.integrator, **opts)
    names = _split_names(args.signals)
    if names:
        _check_names(res, names)
    shown = names or list(rm.state_names)
    print(f"simulated {_model_name(model)} from t = {opts['start_time']:g} to "
          f"{opts['stop_time']:g} s ({len(res.time)} points, {rm.nx} states, "
          f"rtol {opts['rtol']:g})")
    width = max((len(n) for n in shown), default=0)
    for n in shown:
        print(f"  {n:<{width}}  final {res[n][-1]: .6g} {res.unit(n)}".rstrip())
    if args.csv:
        with _writing(args.csv):
            res.to_csv(args.csv, names=names)
        print(f"wrote {args.csv}")
    if args.plot:
        with _writing(args.plot):
            _plot(res, shown, args.plot)
        print(f"wrote {args.plot}")
    return EXIT_OK


def _plot(res, names, path, reference=None, title=None):
    try:
        import matplotlib
    except ImportError:
        raise AcausalError("plotting needs matplotlib: pip install 'acausal[plot]'") from None
    matplotlib.use("Agg")
    fig = res.plot(names, reference=reference)
    if title:
        fig.suptitle(title)
        fig.tight_layout()
    fig.savefig(path, dpi=120)
    import matplotlib.pyplot as plt
    plt.close(fig)


# -- export / check -------------------------------------------------------------------------

def _fmi():
    """The FMI package, or a clear error when this installation lacks it."""
    try:
        return importlib.import_module("acausal.fmi")
    except ImportError as exc:
        raise AcausalError(f"FMU export is not available in this installation "
                           f"(acausal.fmi cannot be imported: {exc})") from None


def _cmd_export(args):
    if args.output:
        _output(args.output, "-o")
    model = load_model(args.model)
    fmi = _fmi()
    if not hasattr(fmi, "export_fmu"):
        raise AcausalError("FMU export is not available yet: acausal.fmi has no export_fmu")
    out = args.output or _output(os.path.join("fmu_out", f"{_model_name(model)}.fmu"), "-o")
    with _writing(out):
        path = fmi.export_fmu(model, out, fmi_version=args.fmi)
    print(f"wrote {path} (FMI {args.fmi}, Model Exchange + Co-Simulation)")
    if args.check:
        return _report_check(_check(path, model=model, stop_time=args.stop_time,
                                    tolerance=args.tolerance))
    print(f"check it with: acausal check {path}")
    return EXIT_OK


def _report_check(check):
    """Print an :class:`~acausal.fmi.FMUCheck`; its exit code."""
    print(check)
    return EXIT_OK if check.ok else EXIT_FAILED


def _check(path, **options):
    if not os.path.isfile(path):
        raise UsageError(f"no such FMU: {path}")
    return _fmi().check_fmu(path, **options)


def _cmd_check(args):
    model = names = None
    if args.against:
        model = load_model(args.against)
        names = _split_names(args.signals)
    opts = _experiment_options(model, args) if model is not None else {
        "stop_time": args.stop_time, "interval": args.interval}
    return _report_check(_check(args.fmu, model=model, names=names,
                                stop_time=opts["stop_time"], interval=opts["interval"],
                                tolerance=args.tolerance))


# -- fit ------------------------------------------------------------------------------------

def read_data(path):
    """A CSV file of measurements as ``{"time": array, name: array, ...}`` for :func:`fit`.

    The header names the columns: ``time`` and model variables (``mass.s``). Values are
    numbers; an empty cell is NaN (which :func:`~acausal.fit` refuses, naming the signal).
    """
    import csv

    import numpy as np
    if not os.path.isfile(path):
        raise UsageError(f"--data: no such file: {path}")
    with open(path, newline="") as fh:
        rows = [row for row in csv.reader(fh) if row and any(c.strip() for c in row)]
    if not rows:
        raise DataError(f"{path} is empty")
    header = [h.strip() for h in rows[0]]
    if "time" not in header:
        raise DataError(f"{path}: no 'time' column (the header is {', '.join(header)})")
    if len(set(header)) != len(header):
        raise DataError(f"{path}: repeated column names in the header")
    values = np.full((len(rows) - 1, len(header)), np.nan)
    for k, row in enumerate(rows[1:]):
        if len(row) != len(header):
            raise DataError(f"{path}, line {k + 2}: {len(row)} values for {len(header)} "
                            "columns")
        for j, cell in enumerate(row):
            if cell.strip():
                try:
                    values[k, j] = float(cell)
                except ValueError:
                    raise DataError(f"{path}, line {k + 2}, column {header[j]}: {cell!r} is "
                                    "not a number") from None
    return {name: values[:, j] for j, name in enumerate(header)}


def _parse_unknowns(items):
    """``NAME`` or ``NAME=GUESS`` items as {name: guess or None} (None: the model's value)."""
    unknowns = {}
    for item in items:
        name, eq, value = (s.strip() for s in item.partition("="))
        try:
            if not name or (eq and not value):
                raise ValueError
            unknowns[name] = float(value) if eq else None
        except ValueError:
            raise UsageError(f"--param {item!r}: write NAME or NAME=GUESS with a number, e.g. "
                             "--param spring.c=3") from None
    return unknowns


def fit_summary(est):
    """What ``acausal fit --json`` prints, as a dict."""
    return {
        "parameters": {n: {"estimate": float(est.parameters[n]),
                           "standard_error": float(est.standard_errors[n]),
                           "confidence_interval": [float(v) for v in
                                                   est.confidence_intervals[n]]}
                       for n in est.parameter_names},
        "confidence": est.confidence, "status": est.status, "success": est.success,
        "iterations": est.iterations, "simulations": est.simulations,
        "cost": float(est.cost), "residuals": len(est.residuals), "method": est.method,
        "seconds": round(est.time, 3)}


def _cmd_fit(args):
    from .estimation import fit
    if args.plot:
        _output(args.plot, "--plot")
    model = load_model(args.model)
    data = read_data(args.data)
    unknowns = _parse_unknowns(args.param)
    weights = _parse_params(args.weight, "--weight", "mass.s=1000") if args.weight else None
    est = fit(model, data, unknowns, weights=weights, method=args.method,
              start_time=args.start_time)
    if args.json:
        print(json.dumps(fit_summary(est), indent=2))
    else:
        signals = [n for n in data if n != "time"]
        print(f"fitted {', '.join(est.parameter_names)} of {_model_name(model)} to "
              f"{args.data} ({len(data['time'])} samples of {', '.join(signals)}; "
              f"{args.method.replace('_', ' ')}, {est.time:.2g} s)")
        print(est.summary())
        rms = math.sqrt(2 * est.cost / len(est.residuals))
        print(f"rms of the {'weighted ' if weights else ''}residuals: {rms:.3g}; "
              f"{'converged' if est.success else 'NOT converged'}")
    if args.plot:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        with _writing(args.plot):
            plt.close(est.plot(filename=args.plot))
        if not args.json:
            print(f"wrote {args.plot}")
    return EXIT_OK if est.success else EXIT_FAILED


# -- info / diagram -------------------------------------------------------------------------

def model_info(model):
    """What ``acausal info`` prints, as a dict (also written by ``--json``)."""
    from .flattening import flatten
    from .reduced import build
    from .units import check_units
    flat = flatten(model)
    tree, per_component = [], {}
    stack = [(model, 0)]
    while stack:
        c, depth = stack.pop()
        if c is not model:
            tree.append({"path": c.path, "class": type(c).__name__, "depth": depth})
        stack.extend((k, depth + 1) for k in reversed(c.components()))
    for o in flat.origins:
        key = "connections" if o.where.startswith("connect(") else o.where
        per_component[key] = per_component.get(key, 0) + 1
    try:
        check_units(flat)
        units = "consistent"
    except AcausalError as exc:
        units = str(exc)
    rm = build(model)
    stats = dict(rm.statistics)
    blocks = stats.pop("blocks", [])
    kinds = {}
    for _size, kind in blocks:
        kinds[kind] = kinds.get(kind, 0) + 1
    return {
        "model": _model_name(model), "components": tree,
        "counts": {"components": len(tree), "variables": len(flat.variables),
                   "equations": len(flat.equations), "parameters": len(flat.parameters),
                   "inputs": len(flat.inputs), "outputs": len(flat.outputs)},
        "equations_per_component": per_component,
        "units": units,
        "states": list(rm.state_names), "implicit": list(rm.algebraic_names),
        "parameters": {n: [float(v), rm.info[n].unit] for n, v in
                       zip(rm.parameter_names, rm.parameter_values, strict=True)},
        "bindings": dict(rm.bindings),
        "structure": stats,
        "blt": {"blocks": len(blocks), "by_kind": kinds,
                "largest": max((s for s, _ in blocks), default=0),
                "sizes": [s for s, _ in blocks]},
    }


def _cmd_info(args):
    info = model_info(load_model(args.model))
    if args.json:
        print(json.dumps(info, indent=2))
        return EXIT_OK if info["units"] == "consistent" else EXIT_FAILED
    c, s, b = info["counts"], info["structure"], info["blt"]
    print(f"model {info['model']}: {c['components']} components, {c['variables']} variables, "
          f"{c['equations']} equations, {c['parameters']} parameters, {c['inputs']} inputs, "
          f"{c['outputs']} outputs")
    print("components:")
    for comp in info["components"]:
        n = info["equations_per_component"].get(comp["path"], 0)
        print(f"  {'  ' * (comp['depth'] - 1)}{comp['path']:<28} {comp['class']:<22} "
              f"{n} equations")
    print(f"  connection equations: {info['equations_per_component'].get('connections', 0)}")
    print(f"units: {info['units']}")
    print(f"structure: {s.get('aliases', 0)} aliases eliminated -> {s.get('after_aliases')} "
          f"equations; {s.get('differentiated', 0)} differentiated by index reduction; dummy "
          f"derivatives: {', '.join(s.get('dummies', [])) or 'none'}")
    print(f"states ({len(info['states'])}): {', '.join(info['states']) or 'none'}")
    print(f"implicit algebraics ({len(info['implicit'])}): "
          f"{', '.join(info['implicit']) or 'none (explicit ODE)'}")
    kinds = ", ".join(f"{v} {k}" for k, v in sorted(info["blt"]["by_kind"].items()))
    print(f"BLT: {b['blocks']} blocks ({kinds or 'none'}), largest {b['largest']} equations")
    big = [k for k, size in enumerate(b["sizes"]) if size > 1]
    if big:
        print("  blocks of more than one equation: " + ", ".join(
            f"#{k + 1} ({b['sizes'][k]})" for k in big[:20]))
    print("parameters:")
    for name, (value, unit) in info["parameters"].items():
        print(f"  {name} = {value:g} {unit if unit != '1' else ''}".rstrip())
    if info["bindings"]:
        print("calculated parameters:")
        for name, binding in info["bindings"].items():
            print(f"  {name} = {binding}")
    return EXIT_OK if info["units"] == "consistent" else EXIT_FAILED


def _linearization(args):
    from .linear import linearize
    model = load_model(args.model)
    inputs = _split_names(args.inputs) if args.inputs else None
    outputs = _split_names(args.outputs) if args.outputs else None
    params = _parse_params(args.param or [])
    return linearize(model, inputs=inputs, outputs=outputs, parameters=params)


def _cmd_linearize(args):
    from .linear import modes
    lin = _linearization(args)
    print(f"{lin!r}")
    print("poles: " + (", ".join(f"{p:.6g}" for p in lin.poles()) or "none"))
    md = modes(load_model(args.model), parameters=_parse_params(args.param or []))
    print("modes (natural frequency [rad/s], [Hz], damping ratio):")
    for w, f, zeta in zip(md.frequencies, md.frequencies_hz, md.damping_ratios, strict=True):
        print(f"  {w:.6g} rad/s  {f:.6g} Hz  zeta = {zeta:.6g}")
    for u in lin.input_names:
        for y in lin.output_names:
            num, den = lin.transfer_function(u, y)
            print(f"{y}/{u} = ({_polynomial(num)}) / ({_polynomial(den)})")
    return EXIT_OK


def _polynomial(coefficients):
    n = len(coefficients) - 1
    terms = [f"{c:.6g}" + (f" s^{n - k}" if n - k > 1 else " s" if n - k == 1 else "")
             for k, c in enumerate(coefficients) if c != 0]
    return " + ".join(terms) or "0"


def _cmd_bode(args):
    lin = _linearization(args)
    if not lin.input_names or not lin.output_names:
        raise UsageError("a Bode plot needs at least one input and one output "
                         "(--inputs, --outputs)")
    out = _output(args.output or f"{_model_name(load_model(args.model))}_bode.png", "-o")
    import matplotlib
    matplotlib.use("Agg")
    mag, _ = lin.bode()
    with _writing(out), atomic_path(out, suffix=os.path.splitext(out)[1] or ".png") as tmp:
        mag.figure.savefig(tmp, format=os.path.splitext(out)[1][1:] or "png")
    print(f"wrote {out}")
    return EXIT_OK


def _cmd_diagram(args):
    from .diagram import diagram
    if args.output:
        _output(args.output, "-o")
    model = load_model(args.model)
    out = args.output or _output(f"{_model_name(model)}.svg", "-o")
    with _writing(out):
        written = diagram(model, out)
    print(f"wrote {written}")
    return EXIT_OK


# -- demo -----------------------------------------------------------------------------------

#: The demo's model, found by name (the core does not import the component library).
DEMO_MODEL = "library.examples.textbook:damped_oscillator"


def oscillator():
    """The textbook's damped oscillator (m = 0.1 kg, c = 4 N/m, d = 0.4 N.s/m, x0 = 0.1 m):
    :data:`DEMO_MODEL`, named "oscillator" (the demo's FMU and messages)."""
    model = load_model(DEMO_MODEL)
    model.model_name = "oscillator"
    return model


def _cmd_demo(args):
    import numpy as np

    from .progress import progress
    from .reduced import reduced_model
    from .simulation import simulate
    out = args.out
    if os.path.lexists(out) and not os.path.isdir(out):
        raise UsageError(f"--out {out}: cannot write in it: it is a file, not a folder")
    _output_folder(os.path.abspath(out), f"--out {out}")
    ok = True
    if args.no_progress:
        # Also for the bars of the simulation and export run inside the demo.
        os.environ["ACAUSAL_PROGRESS"] = "0"
    with progress(total=4, desc="demo") as bar:
        model = oscillator()
        res = simulate(model, stop_time=3.0, interval=1e-3, rtol=1e-8, atol=1e-10)
        t = res.time
        # Closed form of m x'' + d x' + c x = 0, x(0) = 0.1, x'(0) = 0: decay 2/s, 6 rad/s.
        exact = 0.1 * np.exp(-2 * t) * (np.cos(6 * t) + np.sin(6 * t) / 3)
        error = float(np.max(np.abs(res["mass.s"] - exact)))
        sim_ok = error < 1e-6
        ok &= sim_ok
        print(f"1. simulated the oscillator for 3 s ({len(t)} points, states "
              f"{', '.join(reduced_model(model).state_names)})")
        print(f"   max |x - x0 e^(-2t) (cos 6t + sin(6t)/3)| = {error:.2e} m "
              f"{'ok' if sim_ok else 'FAILED (> 1e-6)'}")
        bar.update()
        plot = os.path.join(out, "oscillator.png")
        _plot(res, ["mass.s", "mass.v"], plot,
              reference={"time": t, "mass.s": exact},
              title="textbook oscillator: simulation and closed form (dashed)")
        print(f"2. plotted mass.s, mass.v against the closed form: {plot}")
        bar.update()
        fmu = os.path.join(out, "oscillator.fmu")
        try:
            fmi = _fmi()
            path = fmi.export_fmu(model, fmu, fmi_version=args.fmi)
        except (AcausalError, AttributeError) as exc:
            print(f"3. FMU export FAILED: {exc}")
            print("summary: simulation and plot done; FMU export unavailable")
            return EXIT_FAILED
        print(f"3. exported FMI {args.fmi} FMU (Model Exchange + Co-Simulation): {path}")
        bar.update()
        check = _check(path, model=model, stop_time=3.0, interval=1e-2,
                       names=["mass.s", "mass.v"], tolerance=args.tolerance)
        print("4. checked with fmpy:")
        ok &= _report_check(check) == EXIT_OK
        bar.update()
    print(f"summary: {'all checks passed' if ok else 'some checks FAILED'}; "
          f"outputs in {out}/")
    return EXIT_OK if ok else EXIT_FAILED


# -- parser ---------------------------------------------------------------------------------

def _add_sim_options(p, horizon_only=False):
    g = p.add_argument_group("simulation (defaults: the model's experiment, if it has one)")
    g.add_argument("--stop-time", type=float, metavar="T", help="end time [s] (default 1)")
    g.add_argument("--start-time", type=float, metavar="T", help="start time [s] (default 0)")
    g.add_argument("--interval", type=float, metavar="DT",
                   help="output interval [s] (default: 500 intervals)")
    if horizon_only:
        p.set_defaults(rtol=None, atol=None)
        return
    g.add_argument("--rtol", type=float, help="relative tolerance (default 1e-6)")
    g.add_argument("--atol", type=float, help="absolute tolerance (default rtol/100)")


def _add_tolerance(p, what):
    """The ``--tolerance`` option of the commands that run ``check_fmu``: its default."""
    p.add_argument("--tolerance", type=float, default=DEFAULT_TOLERANCE, metavar="TOL",
                   help=f"{what}, relative to each signal's range, beyond the FMU solver's "
                        f"resolution rtol*(nominal + max|x|) (default {DEFAULT_TOLERANCE:g}, "
                        "as check_fmu)")


def _formatter(prog):
    return argparse.RawDescriptionHelpFormatter(prog, max_help_position=30)


def _sub(subparsers, name, help, description, examples):
    return subparsers.add_parser(
        name, help=help, formatter_class=_formatter,
        description=textwrap.dedent(description).strip(),
        epilog="examples:\n" + textwrap.indent(textwrap.dedent(examples).strip(), "  "))


MODEL_HELP = ("FILE.py:OBJECT or package.module:OBJECT; OBJECT is a Model or a function "
              "without arguments returning one")


def build_parser():
    """The argparse parser of the ``acausal`` command."""
    parser = argparse.ArgumentParser(
        prog="acausal", formatter_class=_formatter,
        description="Acausal (Modelica-style) modeling of 1-D mechanics: simulate and fit "
                    "models, export and check FMUs, inspect and draw models.",
        epilog=textwrap.dedent("""\
            examples:
              acausal demo    # simulate, export and check the textbook oscillator
              acausal simulate model.py:model --stop-time 3 --plot x.png
              acausal simulate library.examples.textbook:damped_oscillator --csv out.csv
              acausal info library.examples.msl_rotational:first
              acausal diagram model.py:make -o model.svg
              acausal export model.py:model --fmi 2.0 -o fmu_out/model.fmu
              acausal check fmu_out/model.fmu
              acausal fit model.py:model --data measured.csv --param spring.c --param damper.d
              acausal linearize model.py:model --inputs f --outputs x

            exit codes: 0 ok, 1 a check failed or the model has an error, 2 usage error
            (also an output path that cannot be written: named with the reason).
            Progress bars (long simulations, fits, exports) are shown on terminals only;
            ACAUSAL_PROGRESS=0 switches them off.
            Run `acausal COMMAND --help` for the options and examples of each command."""))
    parser.add_argument("--version", action="version", version=f"acausal {_version()}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    _add_simulate(sub)
    _add_export(sub)
    _add_check(sub)
    _add_fit(sub)
    _add_info(sub)
    _add_diagram(sub)
    _add_linearize(sub)
    _add_bode(sub)
    _add_demo(sub)
    return parser


def _add_simulate(sub):
    """Add the ``acausal simulate`` command to the subparsers ``sub``."""
    p = _sub(sub, "simulate", "simulate a model; print final values, write CSV and plots", """
        Simulate a model natively (casadi/SUNDIALS) and print the final values of its states
        (or of --signals). Parameters and fixed start values can be changed without editing
        the model file.""", """
        acausal simulate osc.py:model --stop-time 3 --interval 0.001
        acausal simulate osc.py:make --param spring.c=8 --param mass.s=0.2 --csv out.csv
        acausal simulate osc.py:model --plot osc.png --signals mass.s,mass.v""")
    p.add_argument("model", help=MODEL_HELP)
    _add_sim_options(p)
    p.add_argument("--param", action="append", metavar="NAME=VALUE",
                   help="parameter or fixed start value, e.g. spring.c=4 (repeatable)")
    p.add_argument("--signals", metavar="A,B", help="variables to print, write and plot")
    p.add_argument("--csv", metavar="OUT.csv", help="write time and the variables as CSV")
    p.add_argument("--plot", metavar="OUT.png", help="plot the variables (PNG/SVG/PDF)")
    p.add_argument("--integrator", help="casadi integrator (default cvodes, idas for DAEs)")
    p.set_defaults(func=_cmd_simulate)


def _add_export(sub):
    """Add the ``acausal export`` command to the subparsers ``sub``."""
    p = _sub(sub, "export", "export a model as an FMU (FMI 2.0 or 3.0, ME + CS)", """
        Compile a model into a self-contained FMU (Model Exchange and Co-Simulation in one
        archive) with the system C compiler.""", """
        acausal export osc.py:model
        acausal export osc.py:model --fmi 3.0 -o fmu_out/osc3.fmu --check""")
    p.add_argument("model", help=MODEL_HELP)
    p.add_argument("--fmi", choices=["2.0", "3.0"], default="2.0", help="FMI version")
    p.add_argument("-o", "--output", metavar="PATH.fmu",
                   help="where to write (default fmu_out/<model name>.fmu)")
    p.add_argument("--check", action="store_true",
                   help="run `acausal check --against` the model on the result")
    p.add_argument("--stop-time", type=float, metavar="T", help="horizon of --check")
    _add_tolerance(p, "largest deviation --check allows")
    p.set_defaults(func=_cmd_export)


def _add_check(sub):
    """Add the ``acausal check`` command to the subparsers ``sub``."""
    p = _sub(sub, "check", "validate an FMU with fmpy and simulate it (ME and CS)", """
        Validate an FMU with fmpy (modelDescription, units, structure), simulate it in Model
        Exchange and Co-Simulation with fmpy, and report. With --against, compare the
        curves with a native simulation of the model.""", """
        acausal check fmu_out/oscillator.fmu
        acausal check fmu_out/oscillator.fmu --against osc.py:model --signals mass.s""")
    p.add_argument("fmu", help="the .fmu file")
    _add_sim_options(p, horizon_only=True)
    p.add_argument("--against", metavar="FILE.py:OBJECT",
                   help="native model to compare the FMU's results with")
    p.add_argument("--signals", metavar="A,B", help="variables to compare (default: common)")
    _add_tolerance(p, "largest deviation allowed")
    p.set_defaults(func=_cmd_check)


def _add_fit(sub):
    """Add the ``acausal fit`` command to the subparsers ``sub``."""
    p = _sub(sub, "fit", "estimate parameters from measured data (IPOPT, exact sensitivities)", """
        Fit parameters (and fixed start values such as mass.s) to measurements by least
        squares and print the estimates with standard errors and confidence intervals.
        The CSV has a header: a `time` column and columns named as model variables
        (mass.s, inertia.w, ...). Data that cannot determine the parameters (e.g. m, c and
        d from a free response) are reported as not identifiable.""", """
        acausal fit osc.py:model --data measured.csv --param spring.c --param damper.d
        acausal fit osc.py:make --data measured.csv --param spring.c=3 --plot fit.png
        acausal fit osc.py:model --data measured.csv --param damper.d --json""")
    p.add_argument("model", help=MODEL_HELP)
    p.add_argument("--data", required=True, metavar="DATA.csv",
                   help="measurements: a time column and model variables")
    p.add_argument("--param", action="append", required=True, metavar="NAME[=GUESS]",
                   help="parameter or fixed start value to estimate, with an initial guess "
                        "(default: the model's value); repeatable")
    p.add_argument("--weight", action="append", metavar="NAME=W",
                   help="residual weight of a signal, 1/sigma of its noise (default 1)")
    p.add_argument("--method", choices=["single_shooting", "multiple_shooting"],
                   default="single_shooting", help="how the model is integrated")
    p.add_argument("--start-time", type=float, default=0.0, metavar="T",
                   help="start of the experiment [s] (default 0)")
    p.add_argument("--plot", metavar="OUT.png", help="plot data against the fitted model")
    p.add_argument("--json", action="store_true", help="print the estimates as JSON")
    p.set_defaults(func=_cmd_fit)


def _add_info(sub):
    """Add the ``acausal info`` command to the subparsers ``sub``."""
    p = _sub(sub, "info", "show components, equations, chosen states and the BLT structure", """
        Flatten and reduce a model and describe it: component tree with equation counts,
        the dimensional check, alias elimination, index reduction, chosen states, BLT
        blocks, parameters.""", """
        acausal info osc.py:model
        acausal info library.examples.msl_rotational:first --json""")
    p.add_argument("model", help=MODEL_HELP)
    p.add_argument("--json", action="store_true", help="print the same information as JSON")
    p.set_defaults(func=_cmd_info)


def _add_diagram(sub):
    """Add the ``acausal diagram`` command to the subparsers ``sub``."""
    p = _sub(sub, "diagram", "draw the component network with Graphviz", """
        Draw components as boxes with their flanges and signal ports and connections as
        lines: translational blue, rotational red, signals green dashed (output -> input).
        .svg/.png/.pdf need Graphviz's `dot`; .dot works without it.""", """
        acausal diagram osc.py:model -o osc.svg
        acausal diagram library.examples.msl_rotational:first -o first.dot""")
    p.add_argument("model", help=MODEL_HELP)
    p.add_argument("-o", "--output", metavar="OUT.svg",
                   help="output file (default <model name>.svg)")
    p.set_defaults(func=_cmd_diagram)


def _add_linear_options(p):
    p.add_argument("model", help=MODEL_HELP)
    p.add_argument("--inputs", help="comma-separated top-level inputs (default: all)")
    p.add_argument("--outputs", help="comma-separated outputs or variables (default: the "
                                     "top-level outputs)")
    p.add_argument("--param", action="append", metavar="NAME=VALUE",
                   help="parameter or fixed start value (repeatable)")


def _add_linearize(sub):
    """Add the ``acausal linearize`` command to the subparsers ``sub``."""
    p = _sub(sub, "linearize", "poles, modes and transfer functions at the start point", """
        Linearize the model at its initialized start (exact casadi Jacobians) and print
        its poles, natural frequencies, damping ratios and the transfer function of every
        input/output pair.""", """
        acausal linearize library.examples.textbook:damped_oscillator
        acausal linearize model.py:model --inputs f --outputs x""")
    _add_linear_options(p)
    p.set_defaults(func=_cmd_linearize)


def _add_bode(sub):
    """Add the ``acausal bode`` command to the subparsers ``sub``."""
    p = _sub(sub, "bode", "Bode plot of the linearized model", """
        Linearize the model at its initialized start and plot magnitude [dB] and phase
        [deg] of every input/output pair.""", """
        acausal bode model.py:model --inputs f --outputs x -o bode.png""")
    _add_linear_options(p)
    p.add_argument("-o", "--output", help="image file (default MODEL_bode.png)")
    p.set_defaults(func=_cmd_bode)


def _add_demo(sub):
    """Add the ``acausal demo`` command to the subparsers ``sub``."""
    p = _sub(sub, "demo", "simulate, plot, export and check the textbook oscillator", """
        The main job in one command: build the textbook's damped oscillator (m = 0.1 kg,
        c = 4 N/m, d = 0.4 N.s/m, x0 = 0.1 m), simulate 3 s and compare with the closed form
        x0 e^(-2t) (cos 6t + sin(6t)/3), plot it, export OUT/oscillator.fmu and check it with
        fmpy (validation, Model Exchange and Co-Simulation against the native result).""", """
        acausal demo
        acausal demo --out /tmp/demo --fmi 3.0""")
    p.add_argument("--out", default="fmu_out", help="output folder (default fmu_out)")
    p.add_argument("--fmi", choices=["2.0", "3.0"], default="2.0", help="FMI version")
    _add_tolerance(p, "largest FMU deviation from native")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=_cmd_demo)


def _version():
    try:
        from importlib.metadata import version
        return version("acausal")
    except Exception:  # not installed as a distribution (running from a checkout)
        return "unknown"


def main(argv=None):
    """Run the command line; returns the exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help(sys.stderr)
        return EXIT_USAGE
    try:
        return args.func(args)
    except UsageError as exc:
        print(f"acausal {args.command}: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except AcausalError as exc:
        kind = "error" if type(exc) is AcausalError else type(exc).__name__
        print(f"acausal {args.command}: {kind}: {exc}", file=sys.stderr)
        return EXIT_FAILED
    except OSError as exc:
        # A file the command reads or writes that the checks above did not foresee: still
        # one line, naming the file.
        where = f"{exc.filename}: " if exc.filename else ""
        print(f"acausal {args.command}: error: {where}{exc.strerror or exc}", file=sys.stderr)
        return EXIT_FAILED
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
