"""Generated large networks: the fast paths keep the structure of small ones, and are right.

Models come from benchmarks/models.py (chains and 2-D lattices of masses with springs and
dampers), the same the benchmarks use.
"""

import sys
from pathlib import Path

import casadi as ca
import numpy as np
import pytest
from scipy.linalg import expm

from acausal import build, simulate

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
from models import chain, lattice  # noqa: E402


def _counts(rm):
    stats = rm.statistics
    return np.array([rm.nx, stats["equations"], stats["aliases"], stats["after_aliases"],
                     len(stats["dummies"]), stats["differentiated"]])


def test_chain_reduces_the_same_way_at_any_size():
    """Every added element adds the same states, equations, aliases and dummies."""
    small, step, large = (build(chain(n)) for n in (5, 6, 200))
    increment = _counts(step) - _counts(small)
    assert np.array_equal(_counts(large), _counts(small) + 195 * increment)
    # The same kind of state for every element: mass velocity and damper elongation.
    kinds = lambda rm: sorted({name.split(".", 1)[1] for name in rm.state_names})  # noqa
    assert kinds(small) == kinds(large) == ["s_rel", "v"]
    assert large.is_ode and all(kind == "explicit" for _, kind in large.statistics["blocks"])


def test_chain_ode_jacobian_is_sparse():
    """Each state derivative depends on a few neighbouring states only (the spring's
    elongation is recognised as the damper's, not recomputed from absolute positions)."""
    n = 300
    rm = build(chain(n))
    nnz = ca.jacobian_sparsity(rm.ode, rm.x).nnz()
    assert nnz <= 6 * rm.nx


def test_lattice_with_loops_matches_matrix_exponential():
    """A 4x3 lattice (closed loops of links: index reduction picks dummies numerically)."""
    nx, ny, c, d, m = 4, 3, 1e3, 1.0, 1.0
    res = simulate(lattice(nx, ny, c=c, d=d, m=m), stop_time=0.2, interval=0.01,
                   rtol=1e-10, atol=1e-12)
    cells = [(i, j) for i in range(nx) for j in range(ny)]
    idx = {cell: k for k, cell in enumerate(cells)}
    n = len(cells)
    stiffness, damping = np.zeros((n, n)), np.zeros((n, n))

    def link(a, b):
        for mat, value in ((stiffness, c), (damping, d)):
            mat[a, a] += value
            if b is not None:
                mat[b, b] += value
                mat[a, b] -= value
                mat[b, a] -= value

    for (i, j), k in idx.items():
        link(k, idx[i - 1, j] if i > 0 else None)
        if j > 0:
            link(k, idx[i, j - 1])
    a = np.block([[np.zeros((n, n)), np.eye(n)], [-stiffness / m, -damping / m]])
    x0 = np.zeros(2 * n)
    x0[idx[0, 0]] = 0.01
    worst = 0.0
    for k, t in enumerate(res.time):
        x = expm(a * t) @ x0
        worst = max(worst, max(abs(res[f"mass_{i}_{j}.s"][k] - x[idx[i, j]]) for i, j in cells))
    assert worst < 1e-9   # 1e-7 of the 0.01 m initial displacement


def _lattice_links(nx, ny):
    """(flange_a mass or None for the wall, flange_b mass) of each link, as models.lattice
    numbers them."""
    links = []
    for i in range(nx):
        for j in range(ny):
            links.append(((i - 1, j) if i > 0 else None, (i, j)))
            if j > 0:
                links.append(((i, j - 1), (i, j)))
    return links


@pytest.mark.parametrize("nx, ny", [(4, 3), (40, 25)])
def test_lattice_reduces_the_same_way_at_any_size(nx, ny):
    """Every mass keeps its velocity; the relative positions kept as states are one per
    mass and form a spanning tree of the links (wall included): a closed loop of links as
    states would leave the constraints singular."""
    rm = build(lattice(nx, ny))
    n, links = nx * ny, _lattice_links(nx, ny)
    kinds = sorted({name.split(".", 1)[1] for name in rm.state_names})
    assert kinds == ["s_rel", "v"] and rm.nx == 2 * n
    # Each link not to the wall is a constraint s_rel = s_b - s_a, differentiated once.
    assert rm.statistics["differentiated"] == len(rm.statistics["dummies"]) == len(links) - ny
    root = {cell: cell for cell in [None] + [(i, j) for i in range(nx) for j in range(ny)]}

    def find(cell):
        while root[cell] != cell:
            cell = root[cell]
        return cell

    tree = [links[int(name[4:].split(".")[0])] for name in rm.state_names
            if name.endswith(".s_rel")]
    for a, b in tree:
        assert find(a) != find(b)
        root[find(a)] = find(b)
    assert len(tree) == n
    assert rm.is_ode and all(kind == "explicit" for _, kind in rm.statistics["blocks"])


def test_lattice_ode_is_the_hand_built_linear_system():
    """The reduced 15x12 lattice (180 masses, 165 closed loops of links) is M x'' = -K x - D x' in
    its own states: for state vectors T x of positions and velocities x, the ODE's change
    equals T A times the change of x (T: velocities, and s_b - s_a for each kept link)."""
    nx, ny, c, d, m = 15, 12, 1e3, 1.0, 1.0
    rm = build(lattice(nx, ny, c=c, d=d, m=m))
    cells = [(i, j) for i in range(nx) for j in range(ny)]
    idx = {cell: k for k, cell in enumerate(cells)}
    links, n = _lattice_links(nx, ny), len(cells)
    stiffness = np.zeros((n, n))
    for a, b in links:
        kb = idx[b]
        stiffness[kb, kb] += 1.0
        if a is not None:
            ka = idx[a]
            stiffness[ka, ka] += 1.0
            stiffness[ka, kb] -= 1.0
            stiffness[kb, ka] -= 1.0
    a_hand = np.block([[np.zeros((n, n)), np.eye(n)],
                       [-c * stiffness / m, -d * stiffness / m]])
    t_map = np.zeros((rm.nx, 2 * n))
    for row, name in enumerate(rm.state_names):
        comp, var = name.split(".")
        if var == "v":
            i, j = (int(k) for k in comp.split("_")[1:])
            t_map[row, n + idx[i, j]] = 1.0
        else:
            a, b = links[int(comp[4:])]
            t_map[row, idx[b]] += 1.0
            if a is not None:
                t_map[row, idx[a]] -= 1.0
    ode = rm.function("ode")
    p, _ = rm.parameter_vector()
    rng = np.random.default_rng(0)
    x1, x2 = rng.normal(size=2 * n), rng.normal(size=2 * n)
    rate = [np.asarray(ode(0.0, t_map @ x, [], [], p, rm.d_start)).ravel() for x in (x1, x2)]
    assert np.allclose(rate[0] - rate[1], t_map @ a_hand @ (x1 - x2), rtol=1e-10, atol=1e-8)


def _lu_fill(rm, order):
    """Nonzeros of the LU factors of I - 0.01*J, J the ODE Jacobian at random states,
    factored in the given order without reordering and with diagonal pivots (as casadi's
    csparse does)."""
    from scipy.sparse import csc_matrix, identity
    from scipy.sparse.linalg import splu

    p, _ = rm.parameter_vector(None)
    jac = ca.Function("J", [rm.x, rm.p], [ca.jacobian(rm.ode, rm.x)])(
        np.random.default_rng(0).random(rm.nx), p).sparse()
    m = csc_matrix(identity(rm.nx) - 0.01 * jac)[order][:, order].tocsc()
    lu = splu(m, permc_spec="NATURAL", diag_pivot_thresh=0.0)
    return lu.L.nnz + lu.U.nnz


@pytest.mark.parametrize("make", [lambda: chain(300), lambda: lattice(12, 12)])
def test_solver_order_keeps_the_newton_matrix_sparse(make):
    """The integrator's state order (acausal.services.solver_order) is a permutation under
    which the LU of the Newton matrix stays within 2.5 times the Jacobian's nonzeros (1.1 on
    the chain, 1.9 on the 12x12 lattice); in the build order the chain's LU fills in
    densely."""
    from acausal.services import solver_order

    rm = build(make())
    jac = ca.jacobian_sparsity(rm.ode, rm.x)
    order = solver_order(jac)
    assert sorted(order.tolist()) == list(range(rm.nx))
    fill = _lu_fill(rm, order)
    assert fill <= 2.5 * (jac.nnz() + rm.nx)
    if rm.name.startswith("chain"):
        assert _lu_fill(rm, np.arange(rm.nx)) > 20 * fill


def test_simulation_in_solver_order_is_the_same_solution():
    """States integrated in the solver's order come back in the model's order: a lattice's
    result equals the matrix exponential of its linear system (as above) state by state."""
    rm = build(lattice(6, 6))
    res = simulate(rm, stop_time=0.5, interval=0.05, rtol=1e-10, atol=1e-12)
    p, s = rm.parameter_vector(None)
    x0, _ = rm.initial_state(p, s)
    a = np.array(ca.Function("A", [rm.x, rm.p], [ca.jacobian(rm.ode, rm.x)])(x0, p))
    b = np.array(ca.Function("f0", [rm.x, rm.p], [rm.ode])(np.zeros(rm.nx), p)).ravel()
    for k, t in enumerate(res.time):
        # x(t) = expm(A t) x0 + A^-1 (expm(A t) - I) b for the affine system dx/dt = A x + b
        e = expm(a * t)
        exact = e @ x0 + np.linalg.solve(a, (e - np.eye(rm.nx)) @ b)
        got = np.array([res[n][k] for n in rm.state_names])
        assert np.max(np.abs(got - exact)) < 1e-8
