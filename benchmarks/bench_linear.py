"""Linear analysis: linearize() and modes(k=10) of chains against hand-written casadi +
scipy on the same reduced model (prints a table).

Run: ``python benchmarks/bench_linear.py [N ...]`` (default 100 1000 10000 masses). The
baseline is what a casadi user writes: ``ca.jacobian(rm.ode, rm.x)`` as a Function,
evaluated at the start state into a scipy sparse matrix, and
``scipy.sparse.linalg.eigs(A, k=20, sigma=...)`` on it. linearize() also builds the input
and output Jacobians and checks the operating point (the initial state is solved); the
"max diff" column is the largest difference of the ten lowest natural frequencies.
"""

import sys
import time
from pathlib import Path

import casadi as ca
import numpy as np
from scipy.sparse import csc_matrix
from scipy.sparse.linalg import eigs

sys.path.insert(0, str(Path(__file__).resolve().parent))
from models import chain  # noqa: E402

from acausal import linearize, modes  # noqa: E402
from acausal.reduced import reduced_model  # noqa: E402


def best(fn, rounds=3):
    times, out = [], None
    for _ in range(rounds):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return min(times), out


def baseline(rm):
    x0, z0 = rm.initial_state(rm.parameter_values, rm.start_values)
    jac = ca.Function("A", rm.arguments(), [ca.jacobian(rm.ode, rm.x)])
    a = jac(0.0, x0, z0, np.zeros(rm.u.numel()), rm.parameter_values, rm.d_start)
    sp = a.sparsity()
    return csc_matrix((np.array(a.nonzeros()), sp.row(), sp.colind()), shape=a.shape)


def lowest(a, k=10):
    lam = eigs(a, k=2 * k, sigma=-1e-8 * abs(a).max(), which="LM", return_eigenvectors=False)
    return np.sort(np.abs(lam[lam.imag >= 0]))[:k]


def main(sizes):
    print("| masses | linearize [s] | hand-written A [s] | ratio | modes(k=10) [s] | "
          "hand-written eigs [s] | ratio | max diff [rad/s] |")
    print("|---|---|---|---|---|---|---|---|")
    for n in sizes:
        rm = reduced_model(chain(n))
        rounds = 1 if n >= 10000 else 3
        t_lin, _ = best(lambda: linearize(rm, inputs=[], outputs=[]), rounds)
        t_base, a = best(lambda: baseline(rm), rounds)
        t_modes, md = best(lambda: modes(rm, k=10), rounds)
        t_eigs, ref = best(lambda: lowest(baseline(rm)), rounds)
        diff = np.max(np.abs(md.frequencies - ref))
        print(f"| {n} | {t_lin:.3f} | {t_base:.3f} | {t_lin / t_base:.2f} | {t_modes:.3f} | "
              f"{t_eigs:.3f} | {t_modes / t_eigs:.2f} | {diff:.1e} |", flush=True)


if __name__ == "__main__":
    main([int(a) for a in sys.argv[1:]] or [100, 1000, 10000])
