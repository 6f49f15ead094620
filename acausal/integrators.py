"""The integrators of one simulation run: made for its settings, cached on its set-up, run
into numpy memory.

:class:`Integrators` holds a run's integrator settings (casadi plugin, tolerances, step
limit, compilation) and makes casadi's integrators from the set-up's scaled dynamics: those
of a continuous run over its output grid (:meth:`Integrators.continuous`, the parameters
folded in as constants where that pays), and those of a hybrid run over scaled time
(:meth:`Integrators.scaled_time`: a window of output intervals, a single step). Both are
cached on the set-up (:class:`acausal.simulation._Setup`) by everything they are built
from. :meth:`Integrators.solve` runs one and turns a solver failure into a
:class:`~acausal.SimulationError` that says where and why.
"""

import re

import casadi as ca
import numpy as np

from .compiled import compiled_dae
from .errors import SimulationError
from .integrator_oracle import JacobianOracle
from .solver_messages import failure_time, recording
from .watch import OutputWatch

__all__ = ["Integrators", "SUNDIALS", "WINDOW"]

#: casadi's integrator plugins that take a Jacobian from their DAE's factory.
SUNDIALS = ("cvodes", "idas")
#: Output points of one integrator call in a continuous run: a longer run calls one
#: integrator over this many uniform points window after window (casadi's set-up of an
#: integrator grows with its grid: ~0.9 s per million points).
WINDOW = 10000
#: Output points reordered at a time (see :meth:`Integrators.solve`).
REORDER_BLOCK = 64


class Integrators:
    """The integrators of one run of the reduced model ``rm`` with the parameter vector
    ``p``, made from (and cached on) the :class:`~acausal.simulation._Setup` ``setup``."""

    def __init__(self, rm, p, setup, plugin, rtol, atol, max_steps, compile=False):
        self.rm, self.p, self.setup = rm, p, setup
        self.plugin = plugin or ("cvodes" if rm.is_ode else "idas")
        self.opts = {"abstol": atol, "reltol": rtol}
        if self.plugin in ("cvodes", "idas"):
            self.opts["max_num_steps"] = max_steps
        self.opts.update(rm.services.jacobian.solver_options(self.plugin))
        # Integrators are cached by everything they are built from besides the set-up.
        self.compile = bool(compile)
        self.settings = (self.plugin, tuple(sorted(self.opts.items())), self.compile)

    def continuous(self, name, t0, grid, shifted=False):
        """The integrator of a continuous run from t0 over grid, and its parameter argument.

        The first parameter vector run with these settings, and any vector run before, gets
        an integrator with the parameters folded into the dynamics as constants (measured on
        the chain: 12 % less time per step; on a 30x30 lattice with 7111 parameters it is
        also built in half the time); a further new vector gets the general integrator, so
        that sweeps and fits, which change the parameters every run, build nothing more.

        With ``shifted`` its time is the time since a window's start, which is its last
        parameter (append it to the parameter argument): one integrator over ``grid`` runs
        every window of a long run (:data:`WINDOW`), so that its set-up does not grow with
        the number of output points.
        """
        rm, setup = self.rm, self.setup
        key = (name, self.settings, float(t0), np.asarray(grid, dtype=float).tobytes(),
               shifted)
        folded_key = key + (self.p.tobytes(),)
        start = ca.SX.sym("t_start") if shifted else ca.SX(0, 1)
        t = rm.t + start if shifted else rm.t   # the model's time
        jac = self.jacobian() or []
        if (folded_key in setup.integrators or setup.seen(folded_key)
                or not setup.seen(key)):
            def make():
                # Calling the dynamics on the values folds them (with casadi's constant
                # simplifications) in half the time of a substitution.
                args = [rm.t, setup.xi, rm.z, rm.p]
                fold = ca.Function("fold", args, [setup.ode, setup.alg] + jac)
                return self.new(name, self._dae(*fold(t, setup.xi, rm.z, ca.DM(self.p)),
                                                parameters=start), t0, grid)
            return setup.integrator(folded_key, make), np.zeros(0)

        def make_general():
            exprs = [setup.ode, setup.alg] + jac
            if shifted:
                exprs = ca.substitute(exprs, [rm.t], [t])
            return self.new(name, self._dae(*exprs, parameters=ca.vertcat(rm.p, start)),
                            t0, grid)
        return setup.integrator(key, make_general), self.p

    def _dae(self, ode, alg, *jac, parameters):
        """The DAE dict of the set-up's states over the model's time symbol."""
        dae = {"x": self.setup.xi, "t": self.rm.t, "ode": ode}
        if parameters.numel():
            dae["p"] = parameters
        if self.rm.nz:
            dae.update(z=self.rm.z, alg=alg)
        if jac:
            dae["jac"] = list(jac)
        return dae

    def scaled_time(self, name, dae, taus):
        """The integrator ``name`` of the DAE dict ``dae`` over scaled time from 0 to the
        output points ``taus`` (a hybrid run's window or step), cached by name."""
        return self.setup.integrator((name, self.settings),
                                     lambda: self.new(name, dae, 0.0, taus))

    def jacobian(self):
        """The set-up's Jacobian blocks if this run's integrators take them (casadi's
        SUNDIALS plugins), else None."""
        if self.plugin not in SUNDIALS:
            return None
        return self.setup.jacobian(self.rm)

    def new(self, name, dae, t0, grid):
        """A casadi integrator of the DAE dict ``dae``; its entry "jac" (Jacobian blocks,
        see :meth:`acausal.simulation._Setup.jacobian`) goes to the integrator through a
        :class:`JacobianOracle`, kept on the integrator as ``oracle``."""
        jac = dae.get("jac")
        oracle = None
        if self.compile:
            dae = compiled_dae(_dae_function(dae), jac or None)
        elif jac and self.plugin in SUNDIALS:
            dae = oracle = JacobianOracle(_dae_function(dae), jac)
        try:
            integrator = ca.integrator(name, self.plugin, dae, float(t0), list(grid),
                                       self.opts)
        except RuntimeError as exc:
            lines = [line for line in str(exc).splitlines() if line.strip()]
            raise SimulationError(
                f"cannot set up the integrator {self.plugin!r} for {self.rm.name}: "
                f"{lines[-1] if lines else exc}") from None
        # casadi holds the callback's internals only: the Python object lives with the
        # integrator.
        integrator.oracle = oracle
        return integrator

    def solve(self, integrator, p, x, z, n, ta, tb, start=False, offset=0.0, watch=None):
        """Run an integrator with n output points: (X, Z) arrays of shape (nx, n), (nz, n);
        with ``start``, n + 1 points, the first the start (x, z) itself.

        ``watch(k)``, if given, is called from a thread while the solver runs with the
        number ``k`` of output points it has reached (see :class:`~acausal.watch.OutputWatch`).

        Through a function buffer writing into numpy memory: converting the DM outputs
        costs far more than integrating a mid-size model. The arrays are views of the
        solver's output where the states need no reordering or scaling (copies of a
        trajectory cost ~10 % of integrating a 1000-mass chain). ``offset``: the model's
        time at the integrator's time 0 (a shifted window's start), for messages.
        """
        rm, setup = self.rm, self.setup
        buf, evaluate = integrator.buffer()
        x_solver = (x / setup.nominal)[setup.order]
        args = [x_solver, np.array(z, dtype=float), np.array(p, dtype=float)]
        for k, a in enumerate(args):
            buf.set_arg(k, memoryview(a))
        k = int(start)
        xf, zf = np.empty((n + k, rm.nx)), np.empty((n + k, rm.nz))
        buf.set_res(0, memoryview(xf[k:]))
        if rm.nz:
            buf.set_res(1, memoryview(zf[k:]))
        if start:
            xf[0], zf[0] = x_solver, z
        with recording() as messages, OutputWatch(xf[k:, 0], watch):
            try:
                evaluate()
            except RuntimeError as exc:
                self._fail(ta, tb, exc, messages, offset)
        if setup.reordered:
            # In place, a block of points at a time: a copy of the whole trajectory would
            # double its memory (800 MB for a 100,000-mass chain's 500 points).
            for a in range(0, len(xf), REORDER_BLOCK):
                xf[a:a + REORDER_BLOCK] = xf[a:a + REORDER_BLOCK][:, setup.position]
        if setup.scaled:
            xf *= setup.nominal
        return xf.T, zf.T

    def _fail(self, ta, tb, exc, messages, offset=0.0):
        loops = self.rm.algebraic_loops
        # Where an implicit algebraic loop exists, losing its solution is the usual cause.
        hint = (" -- a nonlinear algebraic loop solved along with the states may have no "
                f"solution there: {' | '.join(loops)}" if loops else "")
        t = failure_time(messages)
        t = None if t is None else t + offset
        lines = [line.strip() for text in messages for line in text.splitlines()
                 if line.strip()]
        said = f" ({lines[-1]})" if lines else ""
        where = (f"at t={t:g}, integrating from t={ta:g} to t={tb:g}" if t is not None
                 else f"between t={ta:g} and t={tb:g}")
        flag = re.sub(r"^.*?\.cpp:\d+:\s*", "", str(exc).splitlines()[-1])
        raise SimulationError(
            f"integration of {self.rm.name} failed {where} ({self.plugin}): "
            f"{flag}{said}{hint}") from None


def _dae_function(dae):
    """A DAE dict as a casadi Function in the integrator's scheme (t, x, z, p, u) ->
    (ode, alg, quad, zero), the form a compiled function is given to the integrator in."""
    empty = ca.SX(0, 1)
    inputs = [dae["t"], dae["x"], dae.get("z", ca.SX.sym("z", 0)),
              dae.get("p", ca.SX.sym("p", 0)), ca.SX.sym("u", 0)]
    return ca.Function("dae", inputs, [dae["ode"], dae.get("alg", empty), empty, empty],
                       ca.dyn_in(), ca.dyn_out())
