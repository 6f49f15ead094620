"""The MSL mechanics examples (continuous and hybrid) against the MSL reference results.

Each example is simulated with its experiment (tolerance 1e-6, as the reference), its
compared signals are written to CSV and the shared judge (``tools/msl_compare.py``: tube
1e-3 of the horizon in time, 2e-3 of each signal's range in value) must pass every signal.
Runs only where ``<repository>/../shared`` holds the reference results.
"""

import re

import pytest

from library.examples import msl_compare

SHARED = msl_compare.find_shared()

pytestmark = [
    pytest.mark.msl,
    pytest.mark.skipif(SHARED is None, reason="MSL reference results not found at "
                       "<repository>/../shared/reference/msl"),
]

CONTINUOUS = ["Translational.SignConvention", "Translational.Accelerate",
              "Translational.Damper", "Translational.Oscillator",
              "Rotational.First", "Rotational.ElasticBearing", "Rotational.GenerationOfFMUs"]

#: Examples with state and time events; their friction elements' ``mode``,
#: ``startForward`` and ``startBackward`` are among the compared signals.
HYBRID = ["Translational.ElastoGap", "Translational.Brake", "Translational.Friction",
          "Rotational.Backlash", "Rotational.CoupledClutches"]


@pytest.mark.parametrize("example", CONTINUOUS + HYBRID)
def test_example_passes_the_judge(example, tmp_path):
    verdict = msl_compare.compare(example, out_dir=tmp_path, shared=SHARED)
    print(verdict.report)
    summary = verdict.report.strip().splitlines()[-1]
    passed, failed = map(int, re.fullmatch(r"(\d+) passed, (\d+) failed", summary).groups())
    signals = (SHARED / "reference" / "msl" / example / "comparisonSignals.txt").read_text()
    expected = len([s for s in signals.split() if s.lower() != "time"])
    assert verdict.passed, verdict.report
    assert (passed, failed) == (expected, 0)


def test_command_line_prints_the_verdict(tmp_path, capsys):
    status = msl_compare.main(["Translational.Accelerate", "--out", str(tmp_path)])
    out = capsys.readouterr().out
    assert status == 0
    assert out.strip().splitlines()[-1] == "2 passed, 0 failed"
    header = (tmp_path / "Translational.Accelerate.csv").read_text().splitlines()[0]
    assert header == "time,accelerate.s,accelerate.v"


@pytest.fixture(scope="module")
def generation_fmus(tmp_path_factory):
    from library.examples import msl_fmus
    return msl_fmus.export_parts(tmp_path_factory.mktemp("generation_of_fmus"))


def _judge(result, aliases, out_csv):
    """Write the compared signals under the reference's names and run the judge."""
    import contextlib
    import io

    import numpy as np

    data = np.column_stack([result.time] + [result[v] for v in aliases.values()])
    np.savetxt(out_csv, data, delimiter=",", header=",".join(["time", *aliases]),
               comments="", fmt="%.17g")
    buffer = io.StringIO()
    with contextlib.redirect_stdout(buffer):
        status = msl_compare.load_judge(SHARED).main(
            [str(out_csv), str(SHARED / "reference" / "msl" / "Rotational.GenerationOfFMUs")])
    return status, buffer.getvalue()


def test_generation_of_fmus_cosimulated_the_msl_way(generation_fmus, tmp_path):
    """Each block exported as an FMU, the rest of the example as one more FMU, coupled by
    the co-simulation master (Gauss-Seidel, linear extrapolation, algebraic loop solved)."""
    from library.examples import msl_fmus
    res = msl_fmus.cosimulate_fmus(generation_fmus)
    status, report = _judge(res, msl_fmus.COMPARED_ALIASES, tmp_path / "cosim.csv")
    print(report)
    assert status == 0, report
    assert report.strip().splitlines()[-1] == "10 passed, 0 failed"


def test_generation_of_fmus_imported_into_the_dae(generation_fmus, tmp_path):
    """The four block FMUs imported back as Model Exchange components of the model."""
    from library.examples import msl_fmus
    m = msl_fmus.imported_fmus(generation_fmus)
    res = m.experiment.run(m)
    status, report = _judge(res, msl_fmus.IMPORTED_ALIASES, tmp_path / "imported.csv")
    print(report)
    assert status == 0, report
