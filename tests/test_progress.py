"""Progress bars: drawn on terminals for simulate(), fit(), export_fmu(); silent otherwise."""

import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

import acausal.progress as progress_module
from acausal.progress import progress, progress_enabled

RUNS = textwrap.dedent("""
    import importlib
    import sys

    import numpy as np
    # No delay: a bar would be drawn at once if the output were a terminal.
    for name in ("acausal.simulation", "acausal.estimation", "acausal.fmi.export"):
        importlib.import_module(name)
        sys.modules[name].DELAY = 0.0
    from acausal import fit, simulate
    from acausal.cli import oscillator
    res = simulate(oscillator(), stop_time=3.0, interval=1e-3)
    t = np.linspace(0.0, 3.0, 40)
    fit(oscillator(), {"time": t, "mass.s": np.interp(t, res.time, res["mass.s"])},
        {"spring.c": 3.0})
    if "export" in sys.argv:
        from acausal import export_fmu
        export_fmu(oscillator(), "osc.fmu")
    print("done")
""")


def _silent_run(tmp_path, *extra):
    script = tmp_path / "runs.py"
    script.write_text(RUNS)
    # Not switched off by the environment: silence must come from stderr not being a tty.
    environment = {k: v for k, v in os.environ.items() if k != "ACAUSAL_PROGRESS"}
    r = subprocess.run([sys.executable, str(script), *extra], cwd=tmp_path,
                       capture_output=True, text=True, env=environment, timeout=600)
    assert r.returncode == 0, r.stderr
    return r


def test_silent_when_not_a_terminal(tmp_path):
    """stderr is a pipe here: simulate, fit and export print no bar."""
    from acausal.fmi.build import find_compiler
    try:
        find_compiler()
        extra = ("export",)
    except Exception:  # no compiler: the simulate and fit bars are still checked
        extra = ()
    r = _silent_run(tmp_path, *extra)
    assert r.stdout.strip() == "done" and r.stderr == ""


def test_switched_off_by_the_environment(monkeypatch):
    class Terminal:
        def isatty(self):
            return True

    monkeypatch.delenv("ACAUSAL_PROGRESS", raising=False)
    assert progress_enabled(stream=Terminal())
    monkeypatch.setenv("ACAUSAL_PROGRESS", "0")
    assert not progress_enabled(stream=Terminal())
    assert not progress_enabled(stream=Terminal(), enabled=None)
    assert progress_enabled(enabled=True)


def test_one_bar_at_a_time(monkeypatch, capsys):
    """A bar inside a shown bar (a simulation inside a sweep) stays silent."""
    pytest.importorskip("tqdm")
    monkeypatch.setattr(sys.stderr, "isatty", lambda: True, raising=False)
    monkeypatch.delenv("ACAUSAL_PROGRESS", raising=False)
    with progress(total=2, desc="outer") as outer:
        assert outer.shown
        with progress(total=2, desc="inner") as inner:
            assert not inner.shown
        outer.update(2)
    assert progress_module._open == 0
    with progress(total=1, desc="again") as bar:
        assert bar.shown


def test_bars_of_simulate_and_fit_when_shown(monkeypatch, capsys):
    """On a terminal (forced here, no delay) simulate() and fit() draw their bars."""
    pytest.importorskip("tqdm")
    from acausal import fit, simulate
    from acausal.cli import oscillator
    monkeypatch.setattr(progress_module, "progress_enabled",
                        lambda enabled=None, stream=None: enabled is not False
                        and not progress_module._open)
    monkeypatch.setattr(sys.modules["acausal.simulation"], "DELAY", 0.0)
    monkeypatch.setattr(sys.modules["acausal.estimation"], "DELAY", 0.0)
    res = simulate(oscillator(), stop_time=3.0, interval=1e-3)
    err = capsys.readouterr().err
    assert "simulate oscillator" in err and "/3 s" in err   # simulated time
    t = np.linspace(0.0, 3.0, 40)
    est = fit(oscillator(), {"time": t, "mass.s": np.interp(t, res.time, res["mass.s"])},
              {"spring.c": 3.0})
    err = capsys.readouterr().err
    assert "fit" in err and "iteration" in err and "objective" in err
    assert abs(est.parameters["spring.c"] - 4.0) < 1e-4
    assert progress_module._open == 0
