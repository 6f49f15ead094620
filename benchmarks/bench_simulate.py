"""Simulation speed of acausal against hand-written casadi ODEs of the same system.

Usage: python benchmarks/bench_simulate.py [CASE ...]
(default 10 100 1000 1000:avoid lattice10x10 lattice30x30 lattice30x30:avoid; a number N
is the chain of N masses; ":avoid" gives the dampers (chain) or links (lattice) MSL's
stateSelect = avoid, so that the masses' absolute positions are the states instead of the
dampers' elongations or a spanning tree of the links' ones)

All sides integrate a model of benchmarks/models.py (the chain: n masses, each tied to its
left neighbour by a spring and a damper; the lattice: every mass tied to its left and lower
neighbour by a spring-damper, the left column to a wall) with cvodes at the same tolerances
and linear solver (csparse) on the same output grid, in this process, timed interleaved
(:func:`best_interleaved`). "acausal" is ``simulate()`` on an already built model (the
build is timed by bench_build.py): initialization and integration; the Result computes its
variables on first access, timed separately in "+ all vars" (every reported variable of the
model on every output point). Baseline "positions" integrates the masses' positions and
velocities; "same states" (where simulate() picks others, MSL's prefer) the states
simulate() picks: the elongations of the dampers, or of a spanning tree of the links, and
the masses' velocities.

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
from acausal.reduced import reduced_model
from acausal.services import solver_order

sys.path.insert(0, __file__.rsplit("/", 1)[0])
from models import chain, lattice  # noqa: E402

C, D, M = 1e3, 1.0, 1.0
STOP, INTERVAL, RTOL, ATOL = 1.0, 1e-3, 1e-6, 1e-8


def hand_written(n):
    """The chain as a hand-written casadi ODE in the masses' positions and velocities:
    (integrator, x0, the first mass's position as a function of the states)."""
    s, v = ca.SX.sym("s", n), ca.SX.sym("v", n)
    left_s = ca.vertcat(0, s[:-1])
    left_v = ca.vertcat(0, v[:-1])
    f = C * (s - left_s) + D * (v - left_v)          # force in each link
    f_right = ca.vertcat(f[1:], 0)
    a = (f_right - f) / M
    return _integrator(s, v, v, a, _start(n), s[0])


def hand_written_relative(n):
    """The chain in the states simulate() chooses with MSL's ``stateSelect = prefer`` on
    the dampers: each damper's elongation ``x`` and each mass's velocity."""
    x, v = ca.SX.sym("x", n), ca.SX.sym("v", n)
    w = v - ca.vertcat(0, v[:-1])                    # elongation rates
    f = C * x + D * w
    a = (ca.vertcat(f[1:], 0) - f) / M
    s0 = _start(n)
    return _integrator(x, v, w, a, s0 - np.concatenate([[0.0], s0[:-1]]), x[0])


def lattice_links(nx, ny):
    """The links of benchmarks/models.py's lattice in its order: (end b, end a) as mass
    numbers ``i * ny + j``, -1 for the wall; a link's elongation is ``s[b] - s[a]``."""
    links = []
    for i in range(nx):
        for j in range(ny):
            links.append((i * ny + j, (i - 1) * ny + j if i > 0 else -1))
            if j > 0:
                links.append((i * ny + j, i * ny + j - 1))
    return links


def _incidence(links, n):
    """Signed incidence (mass, link): +1 at the link's end b, -1 at its end a (not at the
    wall), so that a link's elongation is ``incidence.T @ s``."""
    rows, cols, vals = [], [], []
    for k, (b, a) in enumerate(links):
        rows.append(b), cols.append(k), vals.append(1.0)
        if a >= 0:
            rows.append(a), cols.append(k), vals.append(-1.0)
    return ca.DM.triplet(rows, cols, ca.DM(vals), n, len(links))


def _lattice_accelerations(incidence, elongation, v):
    """Each mass's acceleration: a link pulls its two ends together with its
    spring-damper force."""
    f = C * elongation + D * ca.mtimes(incidence.T, v)
    return -ca.mtimes(incidence, f) / M


def hand_written_lattice(nx, ny):
    """The lattice as a hand-written casadi ODE in the masses' positions and velocities."""
    n = nx * ny
    incidence = _incidence(lattice_links(nx, ny), n)
    s, v = ca.SX.sym("s", n), ca.SX.sym("v", n)
    a = _lattice_accelerations(incidence, ca.mtimes(incidence.T, s), v)
    return _integrator(s, v, v, a, _start(n), s[0])


def hand_written_lattice_relative(nx, ny, tree):
    """The lattice in the states simulate() chooses with MSL's ``stateSelect = prefer``:
    the elongations ``x`` of the spanning tree of links ``tree`` (link numbers) and the
    masses' velocities; the other links' elongations are sums along the tree's path between
    their ends. Integrated in simulate()'s order."""
    n, links = nx * ny, lattice_links(nx, ny)
    incidence = _incidence(links, n)
    x, v = ca.SX.sym("x", len(tree)), ca.SX.sym("v", n)
    # The tree from the wall (-1): each mass's parent and the signed state between them.
    along = {}
    for idx, k in enumerate(tree):
        b, a = links[k]
        along.setdefault(a, []).append((b, idx, 1.0))
        along.setdefault(b, []).append((a, idx, -1.0))
    parent, stack = {-1: None}, [-1]
    while stack:
        node = stack.pop()
        for other, idx, sign in along.get(node, []):
            if other not in parent:
                parent[other] = (node, idx, sign)
                stack.append(other)

    def up(node):   # the (state, sign) steps from the wall to node, from the node's end
        steps = []
        while parent[node] is not None:
            node, idx, sign = parent[node]
            steps.append((idx, sign))
        return steps

    def elongation_of(b, a):
        # s[b] - s[a] summed along the tree's path between a and b only: the common part of
        # their paths from the wall cancels (in casadi's sparsity too).
        pb, pa = up(b), up(a)
        while pb and pa and pb[-1] == pa[-1]:
            pb.pop(), pa.pop()
        return (sum(sign * x[idx] for idx, sign in pb)
                - sum(sign * x[idx] for idx, sign in pa))

    in_tree = {k: idx for idx, k in enumerate(tree)}
    elongation = ca.vertcat(*[x[in_tree[k]] if k in in_tree else elongation_of(b, a)
                              for k, (b, a) in enumerate(links)])
    rates = ca.mtimes(incidence[:, tree].T, v)
    s0 = np.append(_start(n), 0.0)   # index -1: the wall
    x0 = np.array([s0[links[k][0]] - s0[links[k][1]] for k in tree])
    return _integrator(x, v, rates, _lattice_accelerations(incidence, elongation, v), x0,
                       elongation_of(0, -1), reorder=True)


def _start(n):
    """The masses' start positions in benchmarks/models.py: the first one displaced."""
    s0 = np.zeros(n)
    s0[0] = 0.01
    return s0


def _integrator(q, v, q_rate, a, q0, first, reorder=False):
    """cvodes over the states ``(q, v)`` with rates ``(q_rate, a)``, from ``q0`` at rest:
    (integrator, x0, a function of the states giving the first mass's position).

    With the linear solver simulate() uses (casadi's default, a sparse QR, is up to 15x
    slower here). csparse factors in the given order: positions before velocities, in
    which the LU of positions and velocities does not fill in; with ``reorder``, the order
    simulate() integrates in (acausal.services.solver_order), for states whose natural
    order fills in (a spanning tree's elongations: 5x slower in theirs).
    """
    grid = np.arange(1, int(round(STOP / INTERVAL)) + 1) * INTERVAL
    x, ode = ca.vertcat(q, v), ca.vertcat(q_rate, a)
    x0 = np.concatenate([q0, np.zeros(v.numel())])
    if reorder:
        order = solver_order(ca.jacobian_sparsity(ode, x)).tolist()
        x, ode, x0 = x[order], ode[order], x0[order]
    F = ca.integrator("baseline", "cvodes", {"x": x, "ode": ode}, 0.0, grid,
                      {"abstol": ATOL, "reltol": RTOL, "linear_solver": "csparse"})
    return F, x0, ca.Function("first", [x], [first])


def case(name):
    """(model, baselines, name of the first mass's position) of a case name; baselines maps
    a label to a factory of the hand-written ODE given the built (reduced) model: the
    masses' positions and velocities, and, where simulate() chooses other states (MSL's
    ``prefer``), those same states."""
    name, _, select = name.partition(":")
    state_select = StateSelect[select or "prefer"]
    relative = state_select is StateSelect.prefer
    if name.startswith("lattice"):
        nx, ny = (int(k) for k in name[len("lattice"):].split("x"))
        model = lattice(nx, ny, c=C, d=D, m=M, state_select=state_select)
        baselines = {"positions": lambda rm: hand_written_lattice(nx, ny)}
        if relative:
            baselines["same states"] = lambda rm: hand_written_lattice_relative(
                nx, ny, _tree(rm))
        return model, baselines, "mass_0_0.s"
    n = int(name)
    baselines = {"positions": lambda rm: hand_written(n)}
    if relative:
        baselines["same states"] = lambda rm: hand_written_relative(n)
    return chain(n, c=C, d=D, m=M, state_select=state_select), baselines, "mass0.s"


def _tree(rm):
    """The links (numbers) whose elongations are states of a reduced lattice."""
    return sorted(int(name[len("link"):-len(".s_rel")]) for name in rm.state_names
                  if name.startswith("link") and name.endswith(".s_rel"))


def best_interleaved(fns, rounds=7):
    """The best time of each function (a dict of them) and its last output, calling them in
    turn round after round: a spell of load on the machine slows all of them alike instead
    of the one that happened to run then."""
    best, out = {k: float("inf") for k in fns}, {}
    for _ in range(rounds):
        for k, fn in fns.items():
            t0 = time.perf_counter()
            out[k] = fn()
            best[k] = min(best[k], time.perf_counter() - t0)
    return best, out


def main(argv):
    names = argv or ["10", "100", "1000", "1000:avoid", "lattice10x10", "lattice30x30",
                     "lattice30x30:avoid"]
    print(f"{'':>31} {'first run':^36} | {'repeated run':^36} |")
    print(f"{'case':>18} {'baseline':>12} {'baseline [s]':>13} {'acausal [s]':>12} "
          f"{'ratio':>9} | {'baseline [s]':>13} {'acausal [s]':>12} {'ratio':>9} | "
          f"{'rel. diff':>9} | {'+ all vars [s]':>14} {'compile [s]':>11} "
          f"{'compiled [s]':>12} {'ratio':>6}")
    cache = tempfile.TemporaryDirectory(prefix="acausal_bench_")
    os.environ["ACAUSAL_CACHE"] = cache.name
    for name in names:
        model, baselines, first_s = case(name)
        rm = reduced_model(model)   # built once, outside the timing
        run = lambda: simulate(rm, stop_time=STOP, interval=INTERVAL,  # noqa: E731
                               rtol=RTOL, atol=ATOL)
        run_compiled = lambda: simulate(rm, stop_time=STOP, interval=INTERVAL,  # noqa: E731
                                        rtol=RTOL, atol=ATOL, compile=True)
        t0 = time.perf_counter()
        run_compiled()
        t_compile = time.perf_counter() - t0

        def first_run():
            rm.services.forget("simulation set-ups")
            rm.services.forget("initial states")
            return run()
        first = {"acausal": first_run}
        again = {"acausal": run, "compiled": run_compiled, "all vars": lambda: run().values}
        for label, factory in baselines.items():
            # The baseline as a casadi user runs it: build the integrator, call it.
            first[label] = lambda factory=factory: (lambda F, x0, f: (F(x0=x0), f))(
                *factory(rm))
            F, x0, _ = factory(rm)
            again[label] = lambda F=F, x0=x0: F(x0=x0)
        # Runs of a few milliseconds see more of the machine's noise: more rounds.
        rounds = 25 if rm.nx <= 400 else 7
        t_first, out = best_interleaved(first, rounds)
        run()
        t_again, _ = best_interleaved(again, rounds)
        for label in baselines:
            sol, first_position = out[label]
            expected = np.array(first_position(sol["xf"])).ravel()
            err = np.max(np.abs(out["acausal"][first_s][1:] - expected)) / np.ptp(expected)
            extra = (f"{t_again['all vars']:14.4f} {t_compile:11.2f} "
                     f"{t_again['compiled']:12.4f}"
                     if label == "positions" else f"{'':>14} {'':>11} {'':>12}")
            print(f"{name:>18} {label:>12} {t_first[label]:13.4f} {t_first['acausal']:12.4f} "
                  f"{t_first['acausal'] / t_first[label]:9.2f} | {t_again[label]:13.4f} "
                  f"{t_again['acausal']:12.4f} {t_again['acausal'] / t_again[label]:9.2f} | "
                  f"{err:9.1e} | {extra} {t_again['compiled'] / t_again[label]:6.2f}",
                  flush=True)


if __name__ == "__main__":
    main(sys.argv[1:])
