"""fit() and optimize() against their baselines, each measured in the same run.

Four tables:

1. **oscillator** (m = 0.1, c = 4, d = 0.4): spring.c and damper.d from 201 noisy samples of
   its free response (sigma = 1e-3 m), from the same guess, repeated fits in one process:
   ``fit()`` (IPOPT, Gauss-Newton Hessian from exact forward sensitivities; a simulation
   with sensitivities counts as one), ``least_squares + simulate()`` (what a user would
   write around :func:`acausal.simulate`, 2-point finite differences, every residual
   evaluation one simulation) and ``least_squares + integrator`` (the same around one
   prebuilt casadi integrator).
2. **first fit after build**: the same fit as the first thing a fresh process does after
   ``build()`` (data loaded from a file, so nothing has warmed casadi's plugins), against
   ``least_squares + simulate()`` in its own fresh process, its import of
   scipy.optimize included; and whether the fit imported scipy.stats.
3. **chain10**: a 10-mass chain (m = 1, k = 100, d = 1, 1 N on the last mass, the first
   displaced 1 cm), its 10 spring stiffnesses from the 10 positions at 201 samples over 10 s
   (sigma = 1e-4 m), guesses 80..116 N/m; fit() against both least_squares variants.
4. **optimize**: the oscillator released with d = 0.1; minimize the integral of x^2 over
   30 s in d within (0.01, 5). Defaults against explicit single shooting (intervals=1, the
   issue's baseline) and the former default (20 multiple-shooting intervals with the
   limited-memory Hessian, here capped at 30 iterations).

Times are the best of a few runs, wall clock and CPU (process) time: on a 2-core machine
shared with other work the wall clock of one run is up to 5x its CPU time, while the CPU
times of both sides stay comparable. OpenBLAS is held to one thread: with more, an SVD of
least_squares' 2010x10 Jacobian took between 1 and 160 ms depending on the other load.

Run: ``python benchmarks/bench_fit.py``
"""

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import inspect  # noqa: E402
import math  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import casadi as ca  # noqa: E402
import numpy as np  # noqa: E402
from scipy.optimize import least_squares  # noqa: E402

from acausal import Model, build, connect, fit, simulate  # noqa: E402
from acausal.estimation import integral, optimize  # noqa: E402
from library import translational as tr  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from models import chain  # noqa: E402

__all__ = ["main"]

ROOT = Path(__file__).resolve().parents[1]
SIGMA = 1e-3
GUESS = {"spring.c": 3.0, "damper.d": 0.3}
N_CHAIN = 10


def oscillator(d=0.4):
    m = Model("oscillator")
    m.fixed = tr.Fixed(s0=0.0)
    m.spring = tr.Spring(c=4.0)
    m.damper = tr.Damper(d=d)
    m.mass = tr.Mass(m=0.1, s=0.1, v=0.0)
    connect(m.fixed.flange, m.spring.flange_a)
    connect(m.spring.flange_b, m.mass.flange_a)
    connect(m.fixed.flange, m.damper.flange_a)
    connect(m.damper.flange_b, m.mass.flange_a)
    return m


def loaded_chain():
    m = chain(N_CHAIN, c=100.0, d=1.0, m=1.0)
    m.force = tr.ConstantForce(f_constant=1.0)
    connect(m.force.flange, getattr(m, f"mass{N_CHAIN - 1}").flange_b)
    return m


class Problem:
    """A least-squares problem: the model, samples ``t``, measured signals, noise, guess."""

    def __init__(self, rm, t, signals, sigma, guess, seed=0):
        self.rm, self.t, self.sigma, self.guess = rm, t, sigma, guess
        stop = float(t[-1])
        truth = simulate(rm, stop_time=stop, interval=stop / (len(t) - 1), rtol=1e-11,
                         atol=1e-13)
        rng = np.random.default_rng(seed)
        self.signals = signals
        self.Y = np.array([truth[s] + sigma * rng.standard_normal(len(t)) for s in signals])

    @property
    def data(self):
        return {"time": self.t, **dict(zip(self.signals, self.Y, strict=True))}

    def run_fit(self):
        est = fit(self.rm, self.data, self.guess,
                  weights={s: 1 / self.sigma for s in self.signals})
        return est.parameters, est.simulations, f"{est.iterations} iterations"

    def _least_squares(self, residuals):
        names = list(self.guess)
        sol = least_squares(residuals, list(self.guess.values()), jac="2-point",
                            x_scale="jac", xtol=1e-10, ftol=1e-10, gtol=1e-10)
        return dict(zip(names, sol.x, strict=True)), sol.nfev

    def run_scipy_simulate(self):
        names, calls, stop = list(self.guess), [0], float(self.t[-1])

        def residuals(theta):
            calls[0] += 1
            res = simulate(self.rm, stop_time=stop, interval=stop / (len(self.t) - 1),
                           rtol=1e-8, atol=1e-10,
                           parameters=dict(zip(names, theta, strict=True)))
            return ((np.array([res[s] for s in self.signals]) - self.Y) / self.sigma).ravel()

        est, nfev = self._least_squares(residuals)
        return est, calls[0], f"{nfev} residual evals"

    def run_scipy_integrator(self):
        rm, t, names = self.rm, self.t, list(self.guess)
        index = [rm.parameter_names.index(n) for n in names]
        F = ca.integrator("F", "cvodes", {"x": rm.x, "p": rm.p, "t": rm.t, "ode": rm.ode},
                          0.0, t[1:].tolist(), {"abstol": 1e-10, "reltol": 1e-8})
        out = ca.Function("out", [rm.t, rm.x, rm.z, rm.u, rm.p], [ca.vertcat(
            *[rm.vars[rm.names.index(s)] for s in self.signals])]).map(len(t))
        calls = [0]

        def residuals(theta):
            calls[0] += 1
            p = np.array(rm.parameter_values)
            p[index] = theta
            x0, _ = rm.initial_state(p, rm.start_values)
            X = np.column_stack([x0, np.array(F(x0=x0, p=p)["xf"])])
            s = np.array(out(t[None, :], X, np.zeros((rm.nz, len(t))),
                             np.zeros((rm.u.numel(), len(t))), np.tile(p[:, None], len(t))))
            return ((s - self.Y) / self.sigma).ravel()

        est, nfev = self._least_squares(residuals)
        return est, calls[0], f"{nfev} residual evals"


def timed(fn, repeat=3):
    """Best wall and CPU time of ``repeat`` calls, and the last call's value."""
    wall, cpu, out = np.inf, np.inf, None
    for _ in range(repeat):
        w0, c0 = time.perf_counter(), time.process_time()
        out = fn()
        wall = min(wall, time.perf_counter() - w0)
        cpu = min(cpu, time.process_time() - c0)
    return wall, cpu, out


def comparison(title, problem, repeat):
    """Print fit() against both least_squares variants on ``problem``."""
    rows = []
    for label, fn in (("fit() IPOPT Gauss-Newton, exact sens.", problem.run_fit),
                      ("least_squares + simulate(), FD", problem.run_scipy_simulate),
                      ("least_squares + integrator, FD", problem.run_scipy_integrator)):
        wall, cpu, (est, sims, note) = timed(fn, repeat)
        rows.append((label, wall, cpu, sims, note, est))
    print(title)
    first, last = next(iter(problem.guess)), list(problem.guess)[-1]
    print(f"{'method':<40}{'wall [s]':>9}{'CPU [s]':>9}{'ratio':>7}{'simulations':>13}  "
          f"{'':<20}{first:>12}{last:>12}")
    for label, wall, cpu, sims, note, est in rows:
        print(f"{label:<40}{wall:>9.3f}{cpu:>9.3f}{cpu / rows[0][2]:>7.2f}{sims:>13d}  "
              f"{note:<20}{est[first]:>12.6g}{est[last]:>12.6g}")
    ref = rows[0][5]
    for label, *_, est in rows[1:]:
        diff = max(abs(est[n] / ref[n] - 1) for n in ref)
        print(f"largest relative difference to fit(): {diff:.1e} ({label})")
    print("ratio: CPU time of the method / CPU time of fit()")


FIRST_FIT = """
import sys, time
import numpy as np
from acausal import Model, build, connect
from library import translational as tr
GUESS, SIGMA = {guess!r}, {sigma!r}
{oscillator}
rm = build(oscillator())
data = np.load({path!r})
t, y = data["t"], data["y"]
w0, c0 = time.perf_counter(), time.process_time()
{body}
print(time.perf_counter() - w0, time.process_time() - c0, "scipy.stats" in sys.modules, *est)
"""
FIT_BODY = """from acausal import fit
e = fit(rm, {"time": t, "mass.s": y}, GUESS, weights={"mass.s": 1 / SIGMA})
est = [e.parameters["spring.c"], e.parameters["damper.d"]]"""
SCIPY_BODY = """from scipy.optimize import least_squares
from acausal import simulate
def residuals(theta):
    res = simulate(rm, stop_time=3.0, interval=3.0 / 200, rtol=1e-8, atol=1e-10,
                   parameters=dict(zip(GUESS, theta)))
    return (res["mass.s"] - y) / SIGMA
sol = least_squares(residuals, list(GUESS.values()), jac="2-point", x_scale="jac",
                    xtol=1e-10, ftol=1e-10, gtol=1e-10)
est = list(sol.x)"""


def first_fit(problem, repeat=3):
    """Print the first fit of a fresh process after build() against least_squares."""
    with tempfile.TemporaryDirectory() as tmp:
        path = str(Path(tmp) / "oscillator.npz")
        np.savez(path, t=problem.t, y=problem.Y[0])
        env = dict(os.environ, PYTHONPATH=os.pathsep.join(
            [str(ROOT)] + [p for p in [os.environ.get("PYTHONPATH")] if p]))
        rows = {}
        for label, body in (("fit()", FIT_BODY), ("least_squares + simulate(), FD",
                                                  SCIPY_BODY)):
            code = FIRST_FIT.format(guess=GUESS, sigma=SIGMA, path=path, body=body,
                                    oscillator=inspect.getsource(oscillator))
            runs = [subprocess.run([sys.executable, "-c", code], env=env, check=True,
                                   capture_output=True, text=True).stdout.split()
                    for _ in range(repeat)]
            rows[label] = (min(float(r[0]) for r in runs), min(float(r[1]) for r in runs),
                           runs[0][2], float(runs[0][3]), float(runs[0][4]))
    print("first fit after build(), oscillator, each in a fresh process (best of "
          f"{repeat})")
    print(f"{'method':<32}{'wall [s]':>9}{'CPU [s]':>9}{'ratio':>7}  {'scipy.stats':<12}"
          f"{'spring.c':>10}{'damper.d':>10}")
    ref = rows["fit()"][1]
    for label, (wall, cpu, stats, c, d) in rows.items():
        print(f"{label:<32}{wall:>9.3f}{cpu:>9.3f}{cpu / ref:>7.2f}  "
              f"{'imported' if stats == 'True' else 'no':<12}{c:>10.5f}{d:>10.5f}")


def optimizations(repeat=2):
    """Print optimize() with its defaults against single and multiple shooting."""
    d_opt = math.sqrt(4.0 * 0.1)
    cases = (("defaults", {}), ("intervals=1 (single shooting)", {"intervals": 1}),
             ("intervals=20, L-BFGS (former default)", {"intervals": 20, "max_iter": 30}))
    print("optimize(oscillator(d=0.1), integral('mass.s**2'), ['damper.d'], stop_time=30, "
          "bounds=(0.01, 5)); optimum d = sqrt(c m) = 0.632456")
    print(f"{'options':<40}{'wall [s]':>9}{'CPU [s]':>9}{'iterations':>12}  "
          f"{'status':<28}{'d - sqrt(0.4)':>14}")
    for label, options in cases:
        def run(options=options):
            try:
                opt = optimize(oscillator(d=0.1), integral("mass.s**2"), ["damper.d"],
                               stop_time=30.0, bounds={"damper.d": (0.01, 5.0)}, **options)
            except Exception as exc:    # the former default fails: report its status
                return getattr(exc, "status", type(exc).__name__), None, None
            return opt.status, opt.iterations, opt.parameters["damper.d"] - d_opt
        wall, cpu, (status, iterations, err) = timed(run, 1 if "former" in label else repeat)
        print(f"{label:<40}{wall:>9.2f}{cpu:>9.2f}{iterations or '-':>12}  {status:<28}"
              f"{'-' if err is None else f'{err:.1e}':>14}")


def main():
    osc = Problem(build(oscillator()), np.linspace(0.0, 3.0, 201), ["mass.s"], SIGMA, GUESS)
    comparison("oscillator: fit spring.c, damper.d from 201 samples (sigma 0.001 m), "
               f"guess {GUESS}", osc, 3)
    print()
    first_fit(osc)
    print()
    rm = build(loaded_chain())
    guess = {f"spring{i}.c": 100.0 * (0.8 + 0.04 * i) for i in range(N_CHAIN)}
    comparison(f"chain{N_CHAIN}: fit the {N_CHAIN} stiffnesses from the {N_CHAIN} positions "
               "at 201 samples over 10 s (sigma 1e-4 m)",
               Problem(rm, np.linspace(0.0, 10.0, 201),
                       [f"mass{i}.s" for i in range(N_CHAIN)], 1e-4, guess), 2)
    print()
    optimizations()


if __name__ == "__main__":
    main()
