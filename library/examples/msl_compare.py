"""Run an MSL example and judge it against the MSL reference result.

::

    python -m library.examples.msl_compare Translational.Oscillator
    python -m library.examples.msl_compare --all --out results/

For each example: build it (:mod:`~library.examples.msl_translational`,
:mod:`~library.examples.msl_rotational`, :mod:`~library.examples.msl_hybrid`,
:mod:`~library.examples.msl_drives`), simulate it
with its experiment, write the signals listed in the reference's ``comparisonSignals.txt``
to ``<out>/<Example>.csv`` (columns named exactly as in the reference), and run the judge
``tools/msl_compare.py`` of the shared folder on it. The judge's report is printed; the exit
status is 0 only when every signal of every example passed.

The shared folder (holding ``reference/msl`` and ``tools/msl_compare.py``) is given with
``--shared`` or found as ``<repository>/../shared``.
"""

import argparse
import contextlib
import importlib
import importlib.util
import io
import os
import sys
from dataclasses import dataclass
from pathlib import Path

__all__ = ["EXAMPLES", "Verdict", "find_shared", "load_judge", "build_example",
           "compare", "main"]

#: MSL example (reference folder name) -> (module in library.examples, builder).
EXAMPLES = {
    "Translational.SignConvention": ("msl_translational", "sign_convention"),
    "Translational.Accelerate": ("msl_translational", "accelerate"),
    "Translational.Damper": ("msl_translational", "damper"),
    "Translational.Oscillator": ("msl_translational", "oscillator"),
    "Rotational.First": ("msl_rotational", "first"),
    "Rotational.ElasticBearing": ("msl_rotational", "elastic_bearing"),
    "Translational.ElastoGap": ("msl_hybrid", "elasto_gap"),
    "Translational.Brake": ("msl_hybrid", "brake"),
    "Translational.Friction": ("msl_hybrid", "friction"),
    "Rotational.Backlash": ("msl_hybrid", "backlash"),
    "Rotational.CoupledClutches": ("msl_hybrid", "coupled_clutches"),
    "Rotational.GenerationOfFMUs": ("msl_fmus", "generation_of_fmus"),
    "Rotational.RollingWheel": ("msl_drives", "rolling_wheel"),
    "Rotational.LossyGearDemo1": ("msl_drives", "lossy_gear_demo1"),
    "Rotational.LossyGearDemo2": ("msl_drives", "lossy_gear_demo2"),
    "Rotational.LossyGearDemo3": ("msl_drives", "lossy_gear_demo3"),
    "Rotational.OneWayClutch": ("msl_drives", "one_way_clutch"),
    "Rotational.OneWayClutchDisengaged": ("msl_drives", "one_way_clutch_disengaged"),
    "Rotational.Friction": ("msl_drives", "rotational_friction"),
    "Rotational.SimpleGearShift": ("msl_drives", "simple_gear_shift"),
    "Translational.PreLoad": ("msl_drives", "pre_load"),
}

_REPO = Path(__file__).resolve().parents[2]


@dataclass
class Verdict:
    """Outcome of one comparison.

    Attributes
    ----------
    example : str
        Reference folder name, e.g. ``"Translational.Oscillator"``.
    passed : bool
        True when the judge passed every compared signal.
    report : str
        The judge's output (one line per signal, then ``"N passed, M failed"``).
    csv : pathlib.Path
        The result file that was judged.
    """

    example: str
    passed: bool
    report: str
    csv: Path


def find_shared(shared=None):
    """The shared folder: ``shared`` if given, else ``<repository>/../shared``.

    Returns None when it does not hold ``reference/msl`` and ``tools/msl_compare.py``.
    """
    path = Path(shared) if shared is not None else _REPO.parent / "shared"
    if (path / "reference" / "msl").is_dir() and (path / "tools" / "msl_compare.py").is_file():
        return path
    return None


def load_judge(shared):
    """Import ``tools/msl_compare.py`` of the shared folder as a module."""
    path = Path(shared) / "tools" / "msl_compare.py"
    spec = importlib.util.spec_from_file_location("_msl_judge", path)
    judge = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(judge)
    return judge


def build_example(name):
    """Build the model of an MSL example by its reference folder name."""
    try:
        module, builder = EXAMPLES[name]
    except KeyError:
        raise KeyError(f"unknown MSL example {name!r}; known: {', '.join(EXAMPLES)}") from None
    return getattr(importlib.import_module(f"library.examples.{module}"), builder)()


def _signals(reference_dir):
    with open(reference_dir / "comparisonSignals.txt") as fh:
        return [s.strip() for s in fh if s.strip() and s.strip().lower() != "time"]


def compare(name, out_dir=".", shared=None, tolerance=None):
    """Simulate one MSL example, write its compared signals and judge them.

    Parameters
    ----------
    name : str
        Reference folder name, a key of :data:`EXAMPLES`.
    out_dir : str or path-like
        Where ``<name>.csv`` is written (created if missing).
    shared : str or path-like, optional
        The shared folder (default: found by :func:`find_shared`).
    tolerance : float, optional
        Relative tolerance of the run (default: the example's experiment, 1e-6 as the
        reference).

    Returns
    -------
    Verdict
    """
    shared_dir = find_shared(shared)
    if shared_dir is None:
        raise FileNotFoundError(
            f"no shared folder with reference/msl and tools/msl_compare.py at "
            f"{shared or _REPO.parent / 'shared'}")
    reference_dir = shared_dir / "reference" / "msl" / name
    if not reference_dir.is_dir():
        raise FileNotFoundError(f"no reference result for {name} in {reference_dir.parent} "
                                "(the drive-train examples are judged by their physics: "
                                "tests/test_msl_drives.py)")
    model = build_example(name)
    result = model.experiment.run(model, tolerance=tolerance)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    csv = out / f"{name}.csv"
    result.to_csv(os.fspath(csv), names=_signals(reference_dir))
    judge = load_judge(shared_dir)
    buffer = io.StringIO()
    with contextlib.redirect_stdout(buffer):
        status = judge.main([os.fspath(csv), os.fspath(reference_dir)])
    return Verdict(name, status == 0, buffer.getvalue(), csv)


def main(argv=None):
    """Command line entry point; returns the exit status."""
    parser = argparse.ArgumentParser(
        prog="python -m library.examples.msl_compare",
        description="Simulate MSL examples and judge them against the MSL reference results.")
    parser.add_argument("examples", nargs="*", metavar="EXAMPLE",
                        help=f"reference folder names: {', '.join(EXAMPLES)}")
    parser.add_argument("--all", action="store_true", help="run every example")
    parser.add_argument("--out", default=".", help="folder for the result CSVs (default: .)")
    parser.add_argument("--shared", default=None,
                        help="shared folder (default: <repository>/../shared)")
    parser.add_argument("--tolerance", type=float, default=None,
                        help="relative tolerance of the runs (default: each experiment's)")
    args = parser.parse_args(argv)
    names = list(EXAMPLES) if args.all else args.examples
    if not names:
        parser.error("name an example or give --all")
    unknown = [n for n in names if n not in EXAMPLES]
    if unknown:
        parser.error(f"unknown example(s) {', '.join(unknown)}; known: {', '.join(EXAMPLES)}")
    if find_shared(args.shared) is None:
        parser.error(f"no reference results: {args.shared or _REPO.parent / 'shared'} lacks "
                     "reference/msl and tools/msl_compare.py (give --shared)")
    references = find_shared(args.shared) / "reference" / "msl"
    missing = [n for n in names if not (references / n).is_dir()]
    if args.all:   # the examples that have reference results
        names = [n for n in names if n not in missing]
    elif missing:
        parser.error(f"no reference result for {', '.join(missing)} in {references}")
    failed = 0
    for name in names:
        verdict = compare(name, args.out, args.shared, args.tolerance)
        print(f"== {name} ({verdict.csv})")
        print(verdict.report, end="")
        failed += not verdict.passed
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
