"""Simulation speed of acausal against a hand-written casadi ODE of the same system.

Usage: python benchmarks/bench_simulate.py [CASE ...]
(default 10 100 1000 1000:avoid lattice10x10 lattice30x30 lattice30x30:avoid; a number N
is the chain of N masses; ":avoid" gives the dampers (chain) or links (lattice) MSL's
stateSelect = avoid, so that the masses' absolute positions are the states instead of the
dampers' elongations or a spanning tree of the links' ones)

Both sides integrate a model of benchmarks/models.py (the chain: n masses, each tied to its
left neighbour by a spring and a damper; the lattice: every mass tied to its left and lower
neighbour by a spring-damper, the left column to a wall) with cvodes at the same tolerances
and linear solver (csparse) on the same output grid, in this process. "acausal" is ``simulate()`` on an already built model (the build is
timed by bench_build.py): initialization and integration; the Result computes its variables
on first access, timed separately in "+ all vars" (every reported variable of the model on
every output point). The baseline integrates positions and velocities of the masses.

Two ratios: "first run" builds the integrator on both sides (the baseline creates its
casadi integrator and calls it; simulate() runs with its caches cleared: set-up and initial
state); "repeated run" reuses it on both sides (the baseline calls its integrator again;
simulate() finds its integrator and initial state in the reduced model's caches). "compiled" is the
repeated run with ``compile=True`` (the dynamics as C, acausal.compiled); "compile" is its
first run with an empty cache, the C compiler included.
"""

import os
import sys
import tempfile
import time

import casadi as ca
import numpy as np

from acausal import StateSelect, simulate
from acausal.simulate import reduced_model

sys.path.insert(0, __file__.rsplit("/", 1)[0])
from models import chain, lattice  # noqa: E402

C, D, M = 1e3, 1.0, 1.0
STOP, INTERVAL, RTOL, ATOL = 1.0, 1e-3, 1e-6, 1e-8


def hand_written(n):
    """The chain as a hand-written casadi ODE: (integrator, x0)."""
    s, v = ca.SX.sym("s", n), ca.SX.sym("v", n)
    left_s = ca.vertcat(0, s[:-1])
    left_v = ca.vertcat(0, v[:-1])
    f = C * (s - left_s) + D * (v - left_v)          # force in each link
    f_right = ca.vertcat(f[1:], 0)
    a = (f_right - f) / M
    return _integrator(s, v, a)


def hand_written_lattice(nx, ny):
    """The lattice as a hand-written casadi ODE: (integrator, x0). Masses are numbered
    ``i * ny + j`` as in benchmarks/models.py; each link pulls its two ends together."""
    n = nx * ny
    s, v = ca.SX.sym("s", n), ca.SX.sym("v", n)
    ends = [(i * ny + j, (i - 1) * ny + j if i > 0 else -1)
            for i in range(nx) for j in range(ny)]
    ends += [(i * ny + j, i * ny + j - 1) for i in range(nx) for j in range(1, ny)]
    rows, cols, vals = [], [], []
    for k, (b, a) in enumerate(ends):
        rows.append(b), cols.append(k), vals.append(1.0)
        if a >= 0:
            rows.append(a), cols.append(k), vals.append(-1.0)
    # Signed incidence: (mass, link) = +1 at the link's end b, -1 at its end a (or the wall).
    incidence = ca.DM(ca.Sparsity.triplet(n, len(ends), rows, cols), vals)
    f = C * ca.mtimes(incidence.T, s) + D * ca.mtimes(incidence.T, v)
    return _integrator(s, v, -ca.mtimes(incidence, f) / M)


def _integrator(s, v, a):
    grid = np.arange(1, int(round(STOP / INTERVAL)) + 1) * INTERVAL
    # The linear solver simulate() uses (casadi's default, a sparse QR, is up to 15x slower
    # here); positions before velocities, the order in which its LU does not fill in.
    F = ca.integrator("baseline", "cvodes", {"x": ca.vertcat(s, v), "ode": ca.vertcat(v, a)},
                      0.0, grid, {"abstol": ATOL, "reltol": RTOL, "linear_solver": "csparse"})
    x0 = np.zeros(2 * s.numel())
    x0[0] = 0.01
    return F, x0


def case(name):
    """(model, baseline factory, name of the first mass's position) of a case name."""
    name, _, select = name.partition(":")
    state_select = StateSelect[select or "prefer"]
    if name.startswith("lattice"):
        nx, ny = (int(k) for k in name[len("lattice"):].split("x"))
        model = lattice(nx, ny, c=C, d=D, m=M, state_select=state_select)
        return model, lambda: hand_written_lattice(nx, ny), "mass_0_0.s"
    n = int(name)
    return (chain(n, c=C, d=D, m=M, state_select=state_select), lambda: hand_written(n),
            "mass0.s")


def _run_baseline(make):
    F, x0 = make()
    return F(x0=x0), x0


def best_of(fn, repeat=5):
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def main(argv):
    names = argv or ["10", "100", "1000", "1000:avoid", "lattice10x10", "lattice30x30",
                     "lattice30x30:avoid"]
    print(f"{'':>12} {'first run':^36} | {'repeated run':^36} |")
    print(f"{'case':>12} {'baseline [s]':>13} {'acausal [s]':>12} {'ratio':>9} | "
          f"{'baseline [s]':>13} {'acausal [s]':>12} {'ratio':>9} | {'+ all vars [s]':>14} "
          f"{'rel. diff':>9} | {'compile [s]':>11} {'compiled [s]':>12} {'ratio':>6}")
    cache = tempfile.TemporaryDirectory(prefix="acausal_bench_")
    os.environ["ACAUSAL_CACHE"] = cache.name
    for name in names:
        model, make, first_s = case(name)
        # The baseline as a casadi user runs it: build the integrator, call it.
        t_base, (sol, x0) = best_of(lambda: _run_baseline(make))
        F = make()[0]
        F(x0=x0)
        t_base_again, _ = best_of(lambda: F(x0=x0))
        rm = reduced_model(model)   # built once, outside the timing
        run = lambda: simulate(rm, stop_time=STOP, interval=INTERVAL,  # noqa: E731
                               rtol=RTOL, atol=ATOL)

        def first_run():
            rm.__dict__.pop("_simulate_setups", None)
            rm.__dict__.pop("_initial_states", None)
            return run()
        t_first, res = best_of(first_run)
        run()
        t_again, _ = best_of(run)
        t_all, _ = best_of(lambda: run().values)
        first = np.array(sol["xf"])[0, :]
        err = np.max(np.abs(res[first_s][1:] - first)) / np.ptp(first)
        t0 = time.perf_counter()
        run_compiled = lambda: simulate(rm, stop_time=STOP, interval=INTERVAL,  # noqa: E731
                                        rtol=RTOL, atol=ATOL, compile=True)
        run_compiled()
        t_compile = time.perf_counter() - t0
        t_compiled, _ = best_of(run_compiled)
        print(f"{name:>12} {t_base:13.4f} {t_first:12.4f} {t_first / t_base:9.2f} | "
              f"{t_base_again:13.4f} {t_again:12.4f} {t_again / t_base_again:9.2f} | "
              f"{t_all:14.4f} {err:9.1e} | {t_compile:11.2f} {t_compiled:12.4f} "
              f"{t_compiled / t_base_again:6.2f}", flush=True)


if __name__ == "__main__":
    main(sys.argv[1:])
