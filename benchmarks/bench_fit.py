"""fit() against scipy.optimize.least_squares with finite differences, on the oscillator.

Estimates spring.c and damper.d of the textbook oscillator from 200 noisy samples of its
free response (sigma = 1e-3 m) from the same initial guess, and prints wall time, number of
model simulations and the estimates of:

- ``fit()``: IPOPT, Gauss-Newton Hessian from exact forward sensitivities (a simulation
  with sensitivities counts as one);
- ``least_squares + simulate()``: what a user would write around :func:`acausal.simulate`,
  2-point finite differences (every residual evaluation is one simulation);
- ``least_squares + integrator``: the same with one prebuilt casadi integrator, so that the
  comparison is not dominated by simulate()'s per-call set-up.

Run: ``python benchmarks/bench_fit.py``
"""

import time

import casadi as ca
import numpy as np
from scipy.optimize import least_squares

from acausal import Model, connect, fit, simulate
from acausal.reduced import reduced_model
from library import translational as tr

__all__ = ["main"]

SIGMA = 1e-3
GUESS = {"spring.c": 3.0, "damper.d": 0.3}
TRUE = {"spring.c": 4.0, "damper.d": 0.4}


def oscillator():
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


def measurements(model):
    t = np.linspace(0.0, 3.0, 200)
    res = simulate(model, stop_time=3.0, interval=3.0 / 199, rtol=1e-11, atol=1e-13)
    y = res["mass.s"] + SIGMA * np.random.default_rng(0).standard_normal(len(t))
    return t, y


def run_fit(model, t, y):
    est = fit(model, {"time": t, "mass.s": y}, GUESS, weights={"mass.s": 1 / SIGMA})
    return est.parameters, est.simulations, est.iterations


def run_scipy_simulate(model, t, y):
    names = list(GUESS)
    calls = [0]

    def residuals(theta):
        calls[0] += 1
        res = simulate(model, stop_time=3.0, interval=3.0 / 199, rtol=1e-8, atol=1e-10,
                       parameters=dict(zip(names, theta)))
        return (res["mass.s"] - y) / SIGMA

    sol = least_squares(residuals, list(GUESS.values()), jac="2-point", x_scale="jac",
                        xtol=1e-10, ftol=1e-10, gtol=1e-10)
    return dict(zip(names, sol.x)), calls[0], sol.nfev


def run_scipy_integrator(model, t, y):
    rm = reduced_model(model)
    names = list(GUESS)
    index = [rm.parameter_names.index(n) for n in names]
    F = ca.integrator("F", "cvodes", {"x": rm.x, "p": rm.p, "t": rm.t, "ode": rm.ode},
                      0.0, t[1:].tolist(), {"abstol": 1e-10, "reltol": 1e-8})
    out = ca.Function("out", [rm.t, rm.x, rm.z, rm.u, rm.p],
                      [rm.vars[rm.names.index("mass.s")]]).map(len(t))
    calls = [0]

    def residuals(theta):
        calls[0] += 1
        p = np.array(rm.parameter_values)
        p[index] = theta
        x0, z0 = rm.initial_state(p, rm.start_values)
        X = np.column_stack([x0, np.array(F(x0=x0, p=p)["xf"])])
        s = np.array(out(t[None, :], X, np.zeros((rm.nz, len(t))),
                         np.zeros((rm.u.numel(), len(t))), np.tile(p[:, None], len(t))))
        return (s.ravel() - y) / SIGMA

    sol = least_squares(residuals, list(GUESS.values()), jac="2-point", x_scale="jac",
                        xtol=1e-10, ftol=1e-10, gtol=1e-10)
    return dict(zip(names, sol.x)), calls[0], sol.nfev


def timed(fn, *args, repeat=3):
    best, out = np.inf, None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn(*args)
        best = min(best, time.perf_counter() - t0)
    return best, out


def main():
    model = oscillator()
    t, y = measurements(model)
    reduced_model(model)        # structural reduction is shared; not part of any timing
    rows = []
    wall, (est, sims, iters) = timed(run_fit, model, t, y)
    rows.append(("fit() IPOPT Gauss-Newton, exact sens.", wall, sims, f"{iters} iterations",
                 est))
    for label, fn in (("least_squares + simulate(), FD", run_scipy_simulate),
                      ("least_squares + integrator, FD", run_scipy_integrator)):
        wall, (est, sims, nfev) = timed(fn, model, t, y)
        rows.append((label, wall, sims, f"{nfev} residual evals", est))
    print(f"oscillator: fit spring.c, damper.d from 200 samples (sigma {SIGMA:g} m), "
          f"guess {GUESS}")
    print(f"{'method':<40}{'time [s]':>10}{'simulations':>13}  {'':<22}"
          f"{'spring.c':>10}{'damper.d':>10}")
    for label, wall, sims, note, est in rows:
        print(f"{label:<40}{wall:>10.3f}{sims:>13d}  {note:<22}"
              f"{est['spring.c']:>10.5f}{est['damper.d']:>10.5f}")
    ref = rows[0][4]
    for label, _, _, _, est in rows[1:]:
        diff = max(abs(est[n] / ref[n] - 1) for n in ref)
        print(f"largest relative difference to fit(): {diff:.1e} ({label})")


if __name__ == "__main__":
    main()
