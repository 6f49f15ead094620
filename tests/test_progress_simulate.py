"""simulate()'s progress bar over simulated time (issue #22, point 8): it follows one long
solver call, ``progress=False`` switches it off, it is off when not on a terminal or in a
notebook, and it changes no number."""

import sys
import threading
import types

import numpy as np
import pytest

import acausal.progress as progress_module
import acausal.simulation as simulation
import acausal.watch as watch
from acausal import Model, connect, simulate
from acausal.progress import progress_enabled
from acausal.reduced import reduced_model
from library import translational as tr
from library.examples import msl_hybrid


def chain(n=40):
    m = Model(f"chain{n}")
    m.fixed = tr.Fixed()
    previous = m.fixed.flange
    for i in range(1, n + 1):
        spring = m.add(f"spring{i}", tr.SpringDamper(c=1e4, d=1.0))
        mass = m.add(f"mass{i}", tr.Mass(m=1.0, s=0.1 * i + (0.05 if i == n else 0.0), v=0.0))
        connect(previous, spring.flange_a)
        connect(spring.flange_b, mass.flange_a)
        previous = mass.flange_b
    return m


class Recorder:
    """A shown bar that records its total and each update with the thread it came from."""

    shown = True

    def __init__(self, total):
        self.total, self.updates = total, []

    def update(self, n=1):
        self.updates.append((threading.current_thread().name, n))

    def close(self):
        pass

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False


@pytest.fixture
def bars(monkeypatch):
    """simulate()'s bars, recorded (where enabled is not False)."""
    made = []
    real = simulation.progress_bar

    def fake(total=None, enabled=None, **kwargs):
        if enabled is False:
            return real(enabled=False)
        made.append(Recorder(total))
        return made[-1]

    monkeypatch.setattr(simulation, "progress_bar", fake)
    return made


OPTIONS = {"stop_time": 6.0, "interval": 1e-3, "rtol": 1e-10, "atol": 1e-12}


def test_bar_follows_one_solver_call(bars, monkeypatch):
    rm = reduced_model(chain())
    simulate(rm, stop_time=0.01)                  # the set-up, outside what is watched
    monkeypatch.setattr(watch, "PERIOD", 0.002)
    res = simulate(rm, progress=True, **OPTIONS)
    bar = bars[-1]
    assert bar.total == 6.0                       # simulated seconds, not output intervals
    steps = [n for _, n in bar.updates]
    assert all(n > 0 for n in steps)
    assert sum(steps) == pytest.approx(6.0, abs=1e-12)
    watched = [k for k, (name, _) in enumerate(bar.updates) if name == "acausal-progress"]
    # Seen from the watching thread during the single solver call (no time event), each
    # at an output point, before the final report of the main thread.
    assert len(watched) >= 3, bar.updates
    assert watched == list(range(len(watched)))
    assert bar.updates[-1][0] == "MainThread" or len(watched) == len(bar.updates)
    shown = np.cumsum(steps)[:len(watched)]
    assert np.all(np.abs(shown / 1e-3 - np.round(shown / 1e-3)) < 1e-6)
    # Watched or not, the same numbers.
    quiet = simulate(rm, progress=False, **OPTIONS)
    assert np.array_equal(res["mass40.s"], quiet["mass40.s"])
    assert np.array_equal(res["mass1.v"], quiet["mass1.v"])


def test_progress_false_starts_no_bar_and_no_thread(bars, monkeypatch):
    def refuse(*args, **kwargs):
        raise AssertionError("a watching thread was started")

    monkeypatch.setattr(watch.threading, "Thread", refuse)
    res = simulate(chain(5), progress=False, stop_time=1.0)
    assert bars == [] and res.time[-1] == 1.0


def test_off_by_default_when_not_a_terminal(monkeypatch, capsys):
    # pytest's stderr is no terminal: the default bar is the silent one, nothing watched.
    monkeypatch.delenv("ACAUSAL_PROGRESS", raising=False)
    monkeypatch.setattr(simulation, "DELAY", 0.0)

    def refuse(*args, **kwargs):
        raise AssertionError("a watching thread was started")

    monkeypatch.setattr(watch.threading, "Thread", refuse)
    simulate(chain(5), stop_time=1.0)
    assert capsys.readouterr().err == ""


def test_tqdm_bar_shows_simulated_time(monkeypatch, capsys):
    pytest.importorskip("tqdm")
    monkeypatch.setattr(simulation, "DELAY", 0.0)
    simulate(chain(5), stop_time=3.0, interval=1e-3, progress=True)
    err = capsys.readouterr().err
    assert "simulate chain5" in err and "0/3 s" in err   # of 3 simulated seconds
    assert progress_module._open == 0


def test_hybrid_run_reaches_the_stop_time(bars):
    model = msl_hybrid.brake()
    res = simulate(model, progress=True)
    bar = bars[-1]
    stop = model.experiment.stop_time
    assert bar.total == stop and res.time[-1] == stop
    assert sum(n for _, n in bar.updates) == pytest.approx(stop, abs=1e-12)
    assert len(bar.updates) > 1                   # window by window


def test_notebook_counts_as_interactive(monkeypatch):
    kernel = types.ModuleType("ipykernel.iostream")

    class OutStream:
        def isatty(self):
            return False

    kernel.OutStream = OutStream
    monkeypatch.setitem(sys.modules, "ipykernel.iostream", kernel)
    monkeypatch.delenv("ACAUSAL_PROGRESS", raising=False)
    assert progress_enabled(stream=OutStream())
    assert not progress_enabled(stream=types.SimpleNamespace(isatty=lambda: False))
    monkeypatch.setenv("ACAUSAL_PROGRESS", "0")
    assert not progress_enabled(stream=OutStream())


def test_default_delay():
    # A bar appears once a run has lasted 2 s; quicker runs print nothing.
    assert progress_module.DELAY == simulation.DELAY == 2.0
