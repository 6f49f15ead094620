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
              "Rotational.First", "Rotational.ElasticBearing"]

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
