"""The ``acausal`` command, run as a subprocess on model files written into tmp_path."""

import csv
import importlib
import os
import subprocess
import sys
import textwrap

import pytest

OSCILLATOR = textwrap.dedent("""
    from acausal import Model, connect
    from library import translational as tr


    def make():
        m = Model("oscillator")
        m.fixed = tr.Fixed(s0=0.0)
        m.spring = tr.Spring(c=4.0)
        m.damper = tr.Damper(d=0.4)
        m.mass = tr.Mass(m=0.1, s=0.1, v=0.0)
        connect(m.fixed.flange, m.spring.flange_a)
        connect(m.spring.flange_b, m.mass.flange_a)
        connect(m.fixed.flange, m.damper.flange_a)
        connect(m.damper.flange_b, m.mass.flange_a)
        return m


    model = make()
""")

BROKEN = textwrap.dedent("""
    from acausal import Model, Parameter, connect
    from library import translational as tr
    from library.translational.interfaces import PartialCompliant


    class WrongSpring(PartialCompliant):
        c = Parameter(1.0, unit="N/m")

        def equations(self):
            return super().equations() + [self.f == self.c * self.s_rel ** 2]


    def make():
        m = Model("wrong")
        m.fixed = tr.Fixed()
        m.spring = WrongSpring()
        m.mass = tr.Mass(m=1.0, s=0.1, v=0.0)
        connect(m.fixed.flange, m.spring.flange_a)
        connect(m.spring.flange_b, m.mass.flange_a)
        return m
""")


def run(*args, cwd):
    env = dict(os.environ, ACAUSAL_PROGRESS="0", MPLBACKEND="Agg")
    return subprocess.run([sys.executable, "-m", "acausal.cli", *map(str, args)], cwd=cwd,
                          capture_output=True, text=True, env=env, timeout=600)


@pytest.fixture
def osc(tmp_path):
    path = tmp_path / "osc.py"
    path.write_text(OSCILLATOR)
    return path


def _has_export():
    try:
        return hasattr(importlib.import_module("acausal.fmi"), "export_fmu")
    except ImportError:
        return False


needs_export = pytest.mark.skipif(not _has_export(), reason="acausal.fmi.export_fmu missing")


def test_help_teaches(tmp_path):
    r = run("--help", cwd=tmp_path)
    assert r.returncode == 0
    for word in ("simulate", "fit", "export", "check", "info", "diagram", "demo", "examples:",
                 "exit codes"):
        assert word in r.stdout
    r = run("simulate", "--help", cwd=tmp_path)
    assert r.returncode == 0 and "--param NAME=VALUE" in r.stdout and "examples:" in r.stdout


def test_no_command_is_usage_error(tmp_path):
    assert run(cwd=tmp_path).returncode == 2
    assert run("simulate", cwd=tmp_path).returncode == 2


def test_simulate_writes_csv_and_plot(osc, tmp_path):
    r = run("simulate", f"{osc}:model", "--stop-time", "3", "--interval", "0.01",
            "--param", "spring.c=8", "--csv", "out/res.csv", "--plot", "out/res.png",
            "--signals", "mass.s,mass.v", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert "mass.s" in r.stdout and "wrote out/res.csv" in r.stdout
    with open(tmp_path / "out" / "res.csv") as fh:
        rows = list(csv.reader(fh))
    assert rows[0] == ["time", "mass.s", "mass.v"]
    assert len(rows) == 302 and float(rows[-1][0]) == pytest.approx(3.0)
    assert float(rows[1][1]) == pytest.approx(0.1)
    png = (tmp_path / "out" / "res.png").read_bytes()
    assert png.startswith(b"\x89PNG")


def test_simulate_callable_and_module_target(osc, tmp_path):
    r = run("simulate", f"{osc}:make", "--stop-time", "0.5", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    r = run("simulate", "library.examples.textbook:damped_oscillator", "--stop-time", "0.5",
            cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert "simulated" in r.stdout


def test_usage_errors_exit_2(osc, tmp_path):
    r = run("simulate", f"{osc}:nope", cwd=tmp_path)
    assert r.returncode == 2 and "candidates: make, model" in r.stderr
    r = run("simulate", tmp_path / "missing.py", cwd=tmp_path)
    assert r.returncode == 2 and "no such file" in r.stderr
    r = run("simulate", f"{osc}:model", "--param", "spring.c", cwd=tmp_path)
    assert r.returncode == 2 and "name=value" in r.stderr
    r = run("simulate", f"{osc}:model", "--signals", "mass.q", cwd=tmp_path)
    assert r.returncode == 2 and "mass.q" in r.stderr


def test_project_errors_are_one_clean_line(osc, tmp_path):
    r = run("simulate", f"{osc}:model", "--param", "bogus.x=1", cwd=tmp_path)
    assert r.returncode == 1
    assert "Traceback" not in r.stderr and len(r.stderr.strip().splitlines()) == 1
    assert "ParameterError" in r.stderr and "bogus.x" in r.stderr


def test_unit_error_is_reported(tmp_path):
    (tmp_path / "wrong.py").write_text(BROKEN)
    r = run("info", "wrong.py:make", cwd=tmp_path)
    assert "unit mismatch in spring, equation 4" in r.stdout + r.stderr
    assert r.returncode == 1


def test_info(osc, tmp_path):
    r = run("info", f"{osc}:model", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    out = r.stdout
    assert "model oscillator: 4 components, 23 variables, 23 equations" in out
    assert "units: consistent" in out and "states (2):" in out and "BLT:" in out
    assert "spring.c = 4 N/m" in out
    r = run("info", f"{osc}:model", "--json", cwd=tmp_path)
    import json
    info = json.loads(r.stdout)
    assert info["counts"]["components"] == 4 and len(info["states"]) == 2


def test_diagram(osc, tmp_path):
    r = run("diagram", f"{osc}:model", "-o", "osc.dot", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    text = (tmp_path / "osc.dot").read_text()
    assert text.count(" -> ") == 4 and '"mass" [shape=record' in text
    import shutil
    if shutil.which("dot"):
        r = run("diagram", f"{osc}:model", cwd=tmp_path)
        assert r.returncode == 0, r.stderr
        assert "<svg" in (tmp_path / "oscillator.svg").read_text()


def test_check_missing_file(tmp_path):
    r = run("check", "nothing.fmu", cwd=tmp_path)
    assert r.returncode == 2 and "no such FMU" in r.stderr


def test_check_unreadable_fmu_fails(tmp_path):
    (tmp_path / "bad.fmu").write_text("not a zip archive")
    r = run("check", "bad.fmu", cwd=tmp_path)
    assert r.returncode == 1
    assert "refused the archive" in r.stdout and "not a readable FMU" in r.stdout
    assert "check FAILED" in r.stdout


@pytest.mark.skipif(_has_export(), reason="FMU export is available")
def test_export_without_fmi_says_so(osc, tmp_path):
    r = run("export", f"{osc}:model", cwd=tmp_path)
    assert r.returncode == 1 and "FMU export is not available" in r.stderr


@needs_export
def test_export_and_check(osc, tmp_path):
    r = run("export", f"{osc}:model", "-o", "fmu_out/osc.fmu", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    fmu = tmp_path / "fmu_out" / "osc.fmu"
    assert fmu.is_file()
    r = run("check", fmu, "--against", f"{osc}:model", "--stop-time", "3", cwd=tmp_path)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "validation (fmpy): ok" in r.stdout and "check passed" in r.stdout


@needs_export
def test_demo(tmp_path):
    r = run("demo", "--out", "fmu_out", cwd=tmp_path)
    assert r.returncode == 0, r.stdout + r.stderr
    assert (tmp_path / "fmu_out" / "oscillator.fmu").is_file()
    assert (tmp_path / "fmu_out" / "oscillator.png").read_bytes().startswith(b"\x89PNG")
    assert "all checks passed" in r.stdout
    assert "simulate ModelExchange: ok" in r.stdout and "simulate CoSimulation: ok" in r.stdout


def test_demo_without_export_still_simulates(tmp_path):
    if _has_export():
        pytest.skip("FMU export is available (test_demo covers the full run)")
    r = run("demo", "--out", "fmu_out", cwd=tmp_path)
    assert r.returncode == 1
    assert "max |x - x0 e^(-2t)" in r.stdout and " ok" in r.stdout
    assert (tmp_path / "fmu_out" / "oscillator.png").is_file()


def _write_measurements(path, sigma=1e-3, n=200):
    """200 samples of the oscillator's free response over 3 s with Gaussian noise."""
    import numpy as np

    from acausal import simulate
    from acausal.cli import oscillator
    t = np.linspace(0.0, 3.0, n)
    truth = simulate(oscillator(), stop_time=3.0, interval=1e-4, rtol=1e-11, atol=1e-13)
    y = np.interp(t, truth.time, truth["mass.s"])
    y = y + sigma * np.random.default_rng(7).standard_normal(n)
    with open(path, "w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(["time", "mass.s"])
        writer.writerows(zip(t, y, strict=True))


def test_fit_recovers_spring_and_damper(osc, tmp_path):
    _write_measurements(tmp_path / "measured.csv")
    r = run("fit", f"{osc}:make", "--data", "measured.csv", "--param", "spring.c=3",
            "--param", "damper.d=0.3", "--plot", "out/fit.png", cwd=tmp_path)
    assert r.returncode == 0, r.stdout + r.stderr
    rows = {line.split()[0]: line.split() for line in r.stdout.splitlines()
            if line.startswith(("spring.c", "damper.d"))}
    for name, truth in {"spring.c": 4.0, "damper.d": 0.4}.items():
        estimate, error = float(rows[name][1]), float(rows[name][2])
        assert abs(estimate / truth - 1) < 0.01, r.stdout
        lo, hi = (float(v) for v in " ".join(rows[name][3:]).strip("[]").split(","))
        assert lo < truth < hi and 0 < error < 0.01 * truth
    assert "Solve_Succeeded" in r.stdout and "converged" in r.stdout
    assert (tmp_path / "out" / "fit.png").read_bytes().startswith(b"\x89PNG")

    r = run("fit", f"{osc}:make", "--data", "measured.csv", "--param", "damper.d",
            "--method", "multiple_shooting", "--json", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    import json
    out = json.loads(r.stdout)
    assert abs(out["parameters"]["damper.d"]["estimate"] / 0.4 - 1) < 0.01
    assert out["success"] and out["method"] == "multiple_shooting"


def test_fit_errors(osc, tmp_path):
    _write_measurements(tmp_path / "measured.csv", n=50)
    r = run("fit", f"{osc}:make", "--data", "missing.csv", "--param", "spring.c",
            cwd=tmp_path)
    assert r.returncode == 2 and "no such file: missing.csv" in r.stderr
    r = run("fit", f"{osc}:make", "--data", "measured.csv", "--param", "spring.c=x",
            cwd=tmp_path)
    assert r.returncode == 2 and "NAME=GUESS" in r.stderr
    # Project errors: one clean line with the error's kind.
    r = run("fit", f"{osc}:make", "--data", "measured.csv", "--param", "spring.k",
            cwd=tmp_path)
    assert r.returncode == 1 and "ParameterError" in r.stderr and "spring.k" in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1
    r = run("fit", f"{osc}:make", "--data", "measured.csv", "--param", "spring.c",
            "--param", "damper.d", "--param", "mass.m", cwd=tmp_path)
    assert r.returncode == 1 and "IdentifiabilityError" in r.stderr and "mass.m" in r.stderr
    (tmp_path / "bad.csv").write_text("time,mass.q\n0,1\n1,2\n")
    r = run("fit", f"{osc}:make", "--data", "bad.csv", "--param", "spring.c", cwd=tmp_path)
    assert r.returncode == 1 and "DataError" in r.stderr and "mass.q" in r.stderr
    (tmp_path / "bad.csv").write_text("t,mass.s\n0,1\n")
    r = run("fit", f"{osc}:make", "--data", "bad.csv", "--param", "spring.c", cwd=tmp_path)
    assert r.returncode == 1 and "no 'time' column" in r.stderr
