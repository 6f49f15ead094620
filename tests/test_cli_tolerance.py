"""One default bound for the FMU-vs-native comparison, settable everywhere (issue #22,
point 2): check_fmu(tolerance=...) and the --tolerance of acausal check, export --check
and demo."""

import inspect

import pytest

from acausal import cli
from acausal.fmi import check as check_module
from acausal.fmi.check import DEFAULT_TOLERANCE, FMUCheck, check_fmu


def test_one_default():
    assert DEFAULT_TOLERANCE == 1e-4
    assert inspect.signature(check_fmu).parameters["tolerance"].default == DEFAULT_TOLERANCE
    assert FMUCheck(path="x.fmu").tolerance == DEFAULT_TOLERANCE
    parser = cli.build_parser()
    for argv in (["check", "x.fmu"], ["export", "m.py:model"], ["demo"]):
        assert parser.parse_args(argv).tolerance == DEFAULT_TOLERANCE, argv
        assert parser.parse_args([*argv, "--tolerance", "3e-4"]).tolerance == 3e-4, argv


@pytest.mark.parametrize("given, expected", [([], DEFAULT_TOLERANCE),
                                             (["--tolerance", "2e-3"], 2e-3)])
def test_check_against_passes_the_tolerance(given, expected, tmp_path, monkeypatch, capsys):
    (tmp_path / "x.fmu").write_bytes(b"")
    seen = {}

    def fake_check(path, **options):
        seen.update(options)
        return FMUCheck(path=path, tolerance=options["tolerance"])

    monkeypatch.setattr(check_module, "check_fmu", fake_check)
    monkeypatch.setattr("acausal.fmi.check_fmu", fake_check)
    code = cli.main(["check", str(tmp_path / "x.fmu"), "--against",
                     "library.examples.textbook:damped_oscillator", *given])
    assert code == cli.EXIT_FAILED          # the stand-in's empty check did not pass
    assert seen["tolerance"] == expected
    assert seen["model"] is not None and seen["stop_time"] == 3.0   # the model's experiment
    assert "check FAILED" in capsys.readouterr().out
