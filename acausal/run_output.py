"""What a simulation run reports: its output points and the expressions of the model
evaluated at them.

:class:`OutputPoints` collects the points of a hybrid run as it goes (time repeats at an
event: its left and right limits); :class:`PointFunctions` evaluates expressions of the
reduced model (its reported variables, its assertions) at one point or at every output
point of a run. A left limit at an event is evaluated at :func:`before` its time.
"""

import casadi as ca
import numpy as np

from .errors import SimulationError

__all__ = ["OutputPoints", "PointFunctions", "before", "TABLE_ELEMENTS"]

#: Inputs and outputs (numbers) of one call of the mapped function of
#: :meth:`PointFunctions.table`: its points per call are this over a point's.
TABLE_ELEMENTS = 1 << 16


class PointFunctions:
    """Expressions of the reduced model ``rm`` (over t, x, z, u, p, d) at output points of a
    run with the parameter vector ``p``; the inputs are those of the set-up ``setup``."""

    def __init__(self, rm, p, setup):
        self.rm, self.p, self.setup = rm, p, setup

    def variables(self, t, X, Z, D, left):
        """Every reported variable at every output point: array (len(t), len(names));
        the points ``left`` are left limits at an event."""
        # Built on first access to a Result: a run that reads nothing pays nothing.
        if self.setup.vars_fun is None:
            self.setup.vars_fun = self.points(self.rm.vars)
        return self.table(self.setup.vars_fun, t, X, Z, D, left)

    def column(self, t, X, Z, D, left, k):
        """Reported variable ``k`` alone at every output point (a Result's first reads:
        a state is its row of the trajectories, another variable is evaluated from its
        expression alone)."""
        rm = self.rm
        row = rm.services.state_rows.get(rm.names[k])
        if row is not None and ca.is_equal(rm.vars[k], rm.x[row]):
            return np.array(X[row], dtype=float)
        return self.table(self.points(rm.vars[k]), t, X, Z, D, left)[:, 0]

    def table(self, fun, t, X, Z, D, left):
        """The outputs of a :meth:`points` function at every output point: array
        (len(t), outputs); the points ``left`` are left limits at an event.

        A small function is mapped over chunks of points, through a function buffer that
        reads the trajectories and writes the table in place (a call per point costs ~5 us
        of Python: seconds for a million points of a small model); a large one is called
        point by point (casadi's set-up of a map grows with its inputs times its points:
        1.3 s for 501 points of a 2000-mass chain).
        """
        n = len(t)
        at = np.array(t, dtype=float)
        at[left] = [before(t[k]) for k in left]
        width = sum(fun.nnz_in(k) for k in range(fun.n_in())) + fun.nnz_out(0)
        size = min(n, TABLE_ELEMENTS // max(width, 1))
        if size <= 1:
            evaluate = self.point_function(None, fun)
            values = np.empty((n, fun.nnz_out(0)))
            for k in range(n):
                values[k] = evaluate(at[k], X[:, k], Z[:, k], D[:, k])
            return values
        # Equal chunks (one map to set up), the last one padded with copies of the last
        # point; point after point in memory: the states of one point are contiguous.
        size = -(-n // -(-n // size))
        padded = -(-n // size) * size

        def pad(c):
            return np.ascontiguousarray(np.concatenate([c, np.repeat(c[-1:], padded - n, 0)]))
        columns = [pad(at[:, None]), pad(X.T), pad(Z.T),
                   np.tile(np.array(self.p, dtype=float), (size, 1)), pad(D.T)]
        values = np.empty((padded, fun.nnz_out(0)))
        buf, evaluate = fun.map(size).buffer()
        for start in range(0, padded, size):
            # The buffer holds pointers only: these arrays live until evaluate() returns.
            chunks = [c[start:start + size] if k != 3 else c for k, c in enumerate(columns)]
            for k, a in enumerate(chunks):
                buf.set_arg(k, memoryview(a.reshape(-1)))
            buf.set_res(0, memoryview(values[start:start + size].reshape(-1)))
            evaluate()
        return values[:n]

    def points(self, exprs):
        """The casadi Function (t, x, z, p, d) -> ``exprs``, inputs substituted (dense: a
        structural zero is a value of the table too)."""
        rm = self.rm
        return ca.Function("points", [rm.t, rm.x, rm.z, rm.p, rm.d],
                           [ca.densify(ca.substitute(exprs, rm.u, self.setup.u_expr))])

    def point_function(self, exprs, fun=None):
        """``f(t, x, z, d)``: the expressions (over t, x, z, u, p, d, inputs substituted) at
        one point, as a numpy array; ``fun`` is their :meth:`points` function if built.

        Through a casadi function buffer writing straight into numpy memory (a mapped
        function over all points costs more to create, and converting its DM output to
        numpy more again).
        """
        rm = self.rm
        fun = fun or self.points(exprs)
        buf, evaluate = fun.buffer()
        inputs = [np.zeros(1), np.zeros(rm.nx), np.zeros(rm.nz), np.array(self.p, dtype=float),
                  np.zeros(rm.d.numel())]
        for k, a in enumerate(inputs):
            buf.set_arg(k, memoryview(a))
        out = np.zeros(fun.nnz_out(0))
        buf.set_res(0, memoryview(out))

        def at(t, x, z, d, alive=(fun, buf)):   # evaluate() owns neither
            # The result is the buffer itself, overwritten by the next call.
            inputs[0][0] = t
            inputs[1][:] = x
            inputs[2][:] = z
            inputs[4][:] = d
            evaluate()
            return out
        return at

    def check_assertions(self, t, X, Z, D, error=SimulationError):
        """Raise ``error`` at the first output point where an assertion of the model
        (``Component.assert_``) does not hold."""
        rm = self.rm
        if not rm.assertions.numel():
            return
        if D.shape[1] != len(t):   # continuous runs: no held values
            D = np.tile(rm.d_start[:, None], len(t))
        held = np.array(self.points(rm.assertions).map(len(t))(
            np.atleast_2d(np.asarray(t, dtype=float)), X, Z, self.p, D)) > 0.5
        bad = np.argwhere(~held)
        if bad.size:
            k, i = bad[np.argmin(bad[:, 1])]
            raise error(f"{rm.name}: assertion failed at t={t[i]:.10g}: "
                        f"{rm.assertion_messages[k]}")


class OutputPoints:
    """Collects output points (time may repeat: before and after an event).

    With ``evaluate`` (a point function of the reported variables), the variables are
    evaluated as each point is added.
    """

    def __init__(self, evaluate=None):
        self.t, self.x, self.z, self.d = [], [], [], []
        self.left = []   # indices of points that are an event's left limit
        self.evaluate, self.values = evaluate, []

    def add(self, t, x, z, d):
        self.t.append(float(t))
        self.x.append(x)
        self.z.append(z)
        self.d.append(d)
        if self.evaluate is not None:
            self.values.append(self.evaluate(t, x, z, d).copy())

    def make_left(self):
        """Mark the last point as the left limit of an event at its time."""
        k = len(self.t) - 1
        self.left.append(k)
        if self.evaluate is not None:
            self.values[k] = self.evaluate(before(self.t[k]), self.x[k], self.z[k],
                                           self.d[k]).copy()

    def arrays(self, rm):
        n = len(self.t)
        Z = np.column_stack(self.z) if rm.nz else np.zeros((0, n))
        X = np.column_stack(self.x) if rm.nx else np.zeros((0, n))
        values = np.array(self.values) if self.evaluate is not None else None
        return np.array(self.t), X, Z, np.column_stack(self.d), values


def before(t):
    """The time at which a left limit at ``t`` is evaluated: the largest float below it, so
    that switches on time (``time < t_event``) are still on their side before the event."""
    return np.nextafter(float(t), -np.inf)
