"""The numerical services of a reduced model, built lazily in one place.

A :class:`~acausal.ReducedModel` is plain data (casadi expressions with fixed signatures).
What its consumers -- simulation, estimation, FMU export, sweeps, linear analysis -- derive
from it numerically lives here, on ``rm.services`` (a :class:`ModelServices`, created on first
use and not pickled: a sweep's worker rebuilds what it needs):

- the dynamics' state Jacobian (:class:`DynamicsJacobian`): its sparsity, the solver's state
  order, the linear solver, and its expressions through the
  :class:`~acausal.structure.paths.PathJacobian` where the paths pass made one;
- the state nominals (scaling), the index of reported names;
- the initial system's residual, Jacobian and block order, and the bounded cache of solved
  initial states;
- the small functions of checks (bindings, rates at the start, redundant conditions, time
  events);
- bounded caches that consumers fill with what they build per setting
  (:meth:`ModelServices.cached`: a simulation's set-ups by inputs).

Everything is a :func:`functools.cached_property` (built once, on first access) or an entry
of a bounded cache: one mechanism. The numeric primitives the services are built of
(:class:`Numeric` evaluation into numpy memory, :class:`BlockOrder` sparse LU, :func:`newton`)
are here too.
"""

import threading
from functools import cached_property

import casadi as ca
import numpy as np

__all__ = ["ModelServices", "DynamicsJacobian", "Numeric", "BlockOrder", "newton", "keep",
           "solver_order", "SMALL_SYSTEM"]

#: Below this many states the solver keeps the model's order of states and casadi's
#: default linear solver.
SMALL_SYSTEM = 32
#: Initial states kept per reduced model, by (t0, inputs, parameters, starts, discretes).
MAX_CACHED_INITIAL_STATES = 8


class ModelServices:
    """What consumers of one reduced model compute from it, each built on first use.

    Parameters
    ----------
    rm : ReducedModel
    """

    def __init__(self, rm):
        self.rm = rm
        self._caches = {}
        self._lock = threading.Lock()

    @cached_property
    def jacobian(self):
        """The :class:`DynamicsJacobian`: simulation, estimation and FMU export all take
        the state order, linear solver and Jacobian expressions from this one object."""
        return DynamicsJacobian(self.rm)

    @cached_property
    def state_nominals(self):
        """Nominal value of each state (1 where none is declared): the integrators work on
        x / nominal, so that the absolute tolerance is relative to each state's size."""
        rm = self.rm
        return np.array([rm.info[n].nominal or 1.0 for n in rm.state_names])

    @cached_property
    def state_rows(self):
        """State name -> its row in ``rm.x``."""
        return {n: k for k, n in enumerate(self.rm.state_names)}

    @cached_property
    def name_index(self):
        """Reported variable name -> its row in ``rm.vars``."""
        return {n: k for k, n in enumerate(self.rm.names)}

    @cached_property
    def initial_system(self):
        """Residual, sparse Jacobian (both :class:`Numeric` over (unknowns, parameters))
        and :class:`BlockOrder` of the initial system in (x, w)."""
        rm = self.rm
        unknowns = ca.vertcat(rm.x, rm.w)
        pars = ca.vertcat(rm.t, rm.u, rm.p, rm.s, rm.d)
        res = ca.Function("init_residual", [unknowns, pars], [rm.init_system])
        jac = ca.Function("init_jacobian", [unknowns, pars],
                          [ca.jacobian(rm.init_system, unknowns)])
        return Numeric(res), Numeric(jac), BlockOrder(jac.sparsity_out(0))

    @cached_property
    def exact_starts(self):
        """``(state rows, start indices)`` of the states whose fixed start value is a
        selected initial condition on the state itself (see
        :meth:`~acausal.ReducedModel.exact_starts`)."""
        rm = self.rm
        row_of = {n: i for i, n in enumerate(rm.state_names)}
        red = set(rm.redundant_starts)
        pairs = [(row_of[name], k) for k, name in enumerate(rm.start_names)
                 if k not in red and name in row_of]
        rows, starts = (list(a) for a in zip(*pairs, strict=True)) if pairs else ([], [])
        return np.array(rows, dtype=int), np.array(starts, dtype=int)

    @cached_property
    def binding_function(self):
        """Bound parameters' values as a function of ``p``."""
        rm = self.rm
        return ca.Function("bindings", [rm.p], [rm.bound_expressions])

    @cached_property
    def rates_function(self):
        """The state derivatives at one point (:class:`Numeric` over (t, x, z, u, p, d))."""
        rm = self.rm
        return Numeric(ca.Function("rates0", rm.arguments(), [ca.densify(rm.ode)]))

    @cached_property
    def redundant_function(self):
        """Residuals of the redundant initial equations and fixed starts over
        (t, x, z, u, p, d, s)."""
        rm = self.rm
        starts = (rm.start_residuals[rm.redundant_starts] if rm.redundant_starts
                  else ca.SX(0, 1))
        return ca.Function("redundant", rm.arguments() + [rm.s],
                           [rm.redundant_initial_residuals, starts])

    @cached_property
    def event_time_function(self):
        """The parameter-dependent time events as a function of ``p``."""
        rm = self.rm
        return ca.Function("time_events", [rm.p], [rm.timed_events])

    def cached(self, kind, key, make, limit):
        """The value of the bounded cache ``kind`` under ``key``, made by ``make()`` the
        first time (the oldest entry goes once ``limit`` are kept)."""
        with self._lock:
            cache = self._caches.setdefault(kind, {})
            if key in cache:
                return cache[key]
        value = make()
        with self._lock:
            return keep(cache, key, value, limit)

    def lookup(self, kind, key):
        """The entry of the bounded cache ``kind`` under ``key``, or None."""
        return self._caches.get(kind, {}).get(key)

    def store(self, kind, key, value, limit):
        """Keep ``value`` under ``key`` in the bounded cache ``kind``; returns it."""
        with self._lock:
            return keep(self._caches.setdefault(kind, {}), key, value, limit)

    def entries(self, kind):
        """The values kept in the bounded cache ``kind`` (oldest first)."""
        return list(self._caches.get(kind, {}).values())

    def forget(self, kind):
        """Empty the bounded cache ``kind`` (a benchmark's first run)."""
        with self._lock:
            self._caches.pop(kind, None)

    def prepare(self):
        """Build what every simulation of the model shares: the solver's order of the
        states, the initial system's functions and the dynamics' Jacobian through its
        differences of chains (the build benchmark times them as the first run's
        structural set-up)."""
        # Each property is built and cached on first access.
        _ = self.jacobian.order
        _ = self.initial_system
        if self.rm.path_jacobian is not None:
            _ = self.jacobian.path_blocks


class DynamicsJacobian:
    """The state Jacobian of a reduced model's dynamics, as its consumers need it.

    Parameters
    ----------
    rm : ReducedModel
    """

    def __init__(self, rm):
        self.rm = rm

    @cached_property
    def sparsity(self):
        """Sparsity of d ode / d x."""
        return ca.jacobian_sparsity(self.rm.ode, self.rm.x)

    @cached_property
    def _permutation(self):
        order = solver_order(self.sparsity)
        position = np.empty_like(order)
        position[order] = np.arange(self.rm.nx)
        return order, position

    @property
    def order(self):
        """Solver state ``j`` is state ``order[j]`` (:func:`solver_order`)."""
        return self._permutation[0]

    @property
    def position(self):
        """State ``k`` is solver state ``position[k]``."""
        return self._permutation[1]

    def solver_options(self, plugin):
        """Integrator options for the states in :attr:`order`: with cvodes, a sparse LU
        (casadi's csparse) from SMALL_SYSTEM states on, 1.4-2.9x faster than casadi's
        default sparse QR on lattices; on small systems the QR is ~15 % faster."""
        return ({"linear_solver": "csparse"} if plugin == "cvodes"
                and self.rm.nx >= SMALL_SYSTEM else {})

    @cached_property
    def path_blocks(self):
        """``[d ode/d(x, z), d alg/d(x, z)]`` through the model's
        :class:`~acausal.structure.paths.PathJacobian`, or None without one (then casadi's
        own Jacobian costs no more)."""
        rm = self.rm
        if rm.path_jacobian is None:
            return None
        return rm.path_jacobian.jacobians(ca.vertcat(rm.x, rm.z))

    def ode_x(self):
        """d ode / d x as an expression over (t, x, z, u, p, d), through the path
        Jacobian where there is one. Meant for models without implicit unknowns z (with
        them it is the partial derivative at fixed z)."""
        blocks = self.path_blocks
        if blocks is None:
            return ca.jacobian(self.rm.ode, self.rm.x)
        # In casadi's pattern, which consumers (the FMU's sparse LU) take as the structure.
        return ca.project(blocks[0][:, :self.rm.nx], self.sparsity)


def solver_order(jac):
    """An order of the states in which the solver's sparse LU of its Newton matrix
    ``I - gamma*J`` fills in little (casadi's csparse factors in the given order).

    ``jac`` is the sparsity of the state Jacobian ``J``. Mechanics has states whose rates
    depend on none of their own kind: the positions (``der(s_rel) = v_rel``). As many of
    them as share no Jacobian entry come first; eliminating them leaves a Schur complement on
    the others with the pattern of ``J_rr + J_rf J_fr`` (the stiffness couplings, local in
    the model's topology), ordered by multiple minimum degree (SuperLU's, through scipy).
    Measured on a 30x30 lattice, LU nonzeros of the Newton matrix: MSL's relative states
    69k with reverse Cuthill-McKee -> 57k, integration 0.164 -> 0.129 s (the positions
    written by hand in their natural order: 61k, 0.121 s); absolute positions 46k -> 27k;
    100x100 lattice 1.70M -> 1.24M (ordering 0.34 s). In the build order the chain's LU is
    dense.

    Returns the permutation as an integer array: solver state ``j`` is state ``order[j]``.
    Systems of fewer than SMALL_SYSTEM states keep their order (any LU of them is cheap).
    """
    from scipy.sparse import csr_matrix, identity
    from scipy.sparse.linalg import splu

    n = jac.size1()
    if n < SMALL_SYSTEM:
        return np.arange(n)
    rows, cols = jac.get_triplet()
    a = csr_matrix((np.ones(len(rows)), (rows, cols)), shape=(n, n))
    coupled = (a + a.T).tocsr()
    blocked = a.diagonal() != 0
    first = []
    for k in range(n):
        if not blocked[k]:
            first.append(k)
            blocked[coupled.indices[coupled.indptr[k]:coupled.indptr[k + 1]]] = True
    first = np.array(first, dtype=int)
    rest = np.setdiff1d(np.arange(n), first)
    if not rest.size:
        return first
    schur = a[rest][:, rest] + a[rest][:, first] @ a[first][:, rest]
    schur = (schur + schur.T).tocsc()
    # SuperLU orders without looking at the values; these make its factorization (which
    # comes with the ordering) pivot-free.
    schur.data[:] = 1.0 / (schur.nnz + 1)
    lu = splu((schur + identity(rest.size)).tocsc(), permc_spec="MMD_AT_PLUS_A",
              diag_pivot_thresh=0.0, options={"SymmetricMode": True})
    return np.concatenate([first, rest[np.argsort(lu.perm_c)]])


#: Largest initial system for which a singular Newton step falls back to least squares.
DENSE_FALLBACK = 2000


def keep(cache, key, value, limit):
    """Store ``value`` under ``key`` in a dict used as a bounded cache (the oldest entry
    goes when it is full); returns ``value``."""
    if len(cache) >= limit:
        cache.pop(next(iter(cache)))
    cache[key] = value
    return value


def newton(res, jac, order, guess, pv, tol, max_iter=50):
    """Newton's method with a sparse LU in ``order`` (a :class:`BlockOrder` of the
    Jacobian): returns (solution, residual).

    Full steps first (initial systems of mechanics are linear up to power terms such as
    f*v, for which full steps converge in two iterations while a monotone line search
    crawls); damped steps only if full steps fail to converge.
    """
    for damped in (False, True):
        x, r = newton_run(res, jac, order, np.array(guess, dtype=float), pv, tol, max_iter,
                           damped)
        if np.max(np.abs(r), initial=0.0) <= tol * (1 + np.max(np.abs(x), initial=0.0)):
            break
    return x, r


class Numeric:
    """A casadi function evaluated into numpy memory through a function buffer
    (converting DM arguments and results costs more than evaluating a small model): the
    output's nonzeros in column-compressed order, and its sparsity as scipy wants it."""

    def __init__(self, fun):
        self.fun = fun
        sp = fun.sparsity_out(0)
        self.shape, self.row, self.colind = sp.shape, np.array(sp.row()), np.array(sp.colind())
        self._args = [np.zeros(fun.nnz_in(k)) for k in range(fun.n_in())]
        self._out = np.zeros(sp.nnz())
        # The buffer holds no reference to fun: self.fun keeps it alive.
        self._buf, self._evaluate = fun.buffer()
        for k, a in enumerate(self._args):
            self._buf.set_arg(k, memoryview(a))
        self._buf.set_res(0, memoryview(self._out))
        self._lock = threading.Lock()

    def __call__(self, *args):
        with self._lock:   # runs of one model in threads (a sweep) share the buffers
            for a, value in zip(self._args, args, strict=False):
                a[:] = value
            self._evaluate()
            return self._out.copy()

    def matrix(self, *args):
        from scipy.sparse import csc_matrix
        return csc_matrix((self(*args), self.row, self.colind), shape=self.shape)


class BlockOrder:
    """A square sparse matrix's rows and columns in block upper triangular order (casadi's
    Dulmage-Mendelsohn ``btf``, reversed), and its LU in that order: the LU pivots within
    the diagonal blocks and fills nothing outside them. Initial systems of mechanics are
    nearly all scalar blocks: the 12k unknowns of a 1000-mass chain solve in 1.3 ms, 4.5 ms
    in SuperLU's own (COLAMD) column order."""

    def __init__(self, sparsity):
        from scipy.sparse import csc_matrix

        rows, cols = sparsity.btf()[1:3]
        self.rows, self.cols = np.array(rows[::-1]), np.array(cols[::-1])
        self.shape = sparsity.shape
        # Where each nonzero of the function's (column-compressed) output goes.
        numbered = csc_matrix((np.arange(1.0, sparsity.nnz() + 1), sparsity.row(),
                               sparsity.colind()), shape=self.shape)
        permuted = numbered[self.rows][:, self.cols].tocsc()
        permuted.sort_indices()
        self.take = permuted.data.astype(int) - 1
        self.indices, self.indptr = permuted.indices, permuted.indptr

    def solve(self, nonzeros, rhs):
        """The solution of ``A y = rhs`` for the matrix with these nonzeros."""
        from scipy.sparse import csc_matrix
        from scipy.sparse.linalg import splu

        m = csc_matrix((nonzeros[self.take], self.indices, self.indptr), shape=self.shape)
        y = np.empty_like(rhs)
        y[self.cols] = splu(m, permc_spec="NATURAL").solve(rhs[self.rows])
        return y


def newton_run(res, jac, order, x, pv, tol, max_iter, damped):
    r = res(x, pv)
    for _ in range(max_iter):
        norm = np.max(np.abs(r), initial=0.0)
        if norm <= tol * (1 + np.max(np.abs(x), initial=0.0)) or not np.isfinite(norm):
            break
        nonzeros = jac(x, pv)
        try:
            step = order.solve(nonzeros, -r)
        except RuntimeError:
            # Discrete unknowns enter the Jacobian with zero derivatives, so each step
            # updates them from the previous iterate: a transient, inconsistent mode (e.g.
            # two friction elements locked on one motion) can make one Jacobian singular.
            # A least-squares step carries on to the consistent mode; for large systems
            # the caller reports the failure through the residual.
            if jac.shape[0] > DENSE_FALLBACK:
                break
            m = jac.matrix(x, pv)
            step = np.linalg.lstsq(m.toarray(), -r, rcond=None)[0]
        lam = 1.0
        trial = x + step
        rt = res(trial, pv)
        while damped and lam > 1e-4 and not np.max(np.abs(rt), initial=0.0) < norm:
            lam *= 0.5
            trial = x + lam * step
            rt = res(trial, pv)
        x, r = trial, rt
    return x, r
