"""Forward sensitivities of sampled outputs, integrated as one explicit augmented system.

:func:`~acausal.fit` needs the weighted residuals ``r`` of every sample and their Jacobian
``dr/dtheta`` at each iterate. Differentiating through a casadi integrator makes casadi
build a forward integrator of its own, which on the 10-mass chain with 10 unknowns costs
2-3x more than integrating the same sensitivity equations

    dS/dt = f_x S + f_z S_z + f_p P,      0 = g_x S + g_z S_z + g_p P

as extra states of one DAE (``S = dx/dtheta``, ``P = dp/dtheta``), whose sensitivities
agree with casadi's to ~1e-12 there; the Jacobian is assembled directly from the
sensitivity states at the sample times, without derivatives of the integrator. The
sensitivities are in the solver's error test (as casadi's are): on that chain 1995 steps
against 1451 of the plain run; leaving them out took fewer steps but made the objective
noisy enough for IPOPT's line search to need more evaluations in all.
"""

import casadi as ca
import numpy as np

__all__ = ["ForwardSensitivities"]


class ForwardSensitivities:
    """The dynamics of one experiment augmented with their forward sensitivities.

    Parameters
    ----------
    dynamics
        The experiment's dynamics: ``dae`` (casadi DAE dict in the solver's state order),
        ``order``/``position`` (that order and its inverse, or None), ``x``, ``z``, ``p``,
        ``t`` (model-order symbols) and ``point_function``.
    p_theta : numpy.ndarray, shape (np, n)
        ``dp/dtheta``: how the parameter vector moves with the scaled unknowns.
    plugin : str
        casadi integrator plugin.
    opts : dict
        Its options.
    """

    def __init__(self, dynamics, p_theta, plugin, opts):
        self.dynamics, self.plugin, self.opts = dynamics, plugin, opts
        self.P = ca.DM(p_theta)
        self.n = p_theta.shape[1]
        dae = dynamics.dae
        x, p = dae["x"], dae["p"]
        sym = ca.SX if isinstance(x, ca.SX) else ca.MX
        self.nx = x.numel()
        self.nz = dae["z"].numel() if "z" in dae else 0
        S = sym.sym("S", self.nx, self.n)
        Sz = sym.sym("Sz", self.nz, self.n)

        def tangent(expr):
            d = ca.jacobian(expr, x) @ S + ca.jacobian(expr, p) @ self.P
            return d + ca.jacobian(expr, dae["z"]) @ Sz if self.nz else d

        self.dae = {"x": ca.vertcat(x, ca.vec(S)), "p": p, "t": dae["t"],
                    "ode": ca.vertcat(dae["ode"], ca.vec(tangent(dae["ode"])))}
        if self.nz:
            self.dae.update(z=ca.vertcat(dae["z"], ca.vec(Sz)),
                            alg=ca.vertcat(dae["alg"], ca.vec(tangent(dae["alg"]))))

    def outputs(self, rows):
        """Function (t, x, z, p, vec S, vec S_z) -> (y, vec(dy/dtheta^T)) of the output
        expressions ``rows``, in the model's state order, for mapping over samples."""
        dyn, n = self.dynamics, self.n
        pf = dyn.point_function(rows)
        sym = ca.SX if pf.is_a("SXFunction") else ca.MX
        t, x = sym.sym("t"), sym.sym("x", self.nx)
        z, p = sym.sym("z", self.nz), sym.sym("p", self.P.size1())
        S, Sz = sym.sym("S", self.nx * n), sym.sym("Sz", self.nz * n)
        y = pf(t, x, z, p)
        dy = (ca.jacobian(y, x) @ ca.reshape(S, self.nx, n)
              + ca.jacobian(y, p) @ self.P)
        if self.nz:
            dy = dy + ca.jacobian(y, z) @ ca.reshape(Sz, self.nz, n)
        return ca.Function("sensitivity_outputs", [t, x, z, p, S, Sz], [y, ca.vec(dy.T)])

    def shoot(self, x0, z0, S0, Sz0, p, bounds, times):
        """Integrate from ``(x0, z0)`` with sensitivities ``(S0, Sz0)`` over the segments
        ``bounds``; the states and sensitivities (model order, one column per time, each
        sensitivity column ``vec(S)``) at the sorted unique ``times`` after the start:
        ``(X, Z, SX, SZ)``."""
        dyn, nx, nz, n = self.dynamics, self.nx, self.nz, self.n
        order, position = dyn.order, dyn.position
        if order is not None:
            x0, S0 = x0[order], S0[order, :]
        xa, za = ca.vertcat(x0, ca.vec(S0)), ca.vertcat(z0, ca.vec(Sz0))
        cols = []
        for k, (ta, tb) in enumerate(zip(bounds[:-1], bounds[1:], strict=False)):
            out = times[(times > ta) & (times <= tb)]
            grid = out if len(out) and out[-1] == tb else np.append(out, tb)
            F = ca.integrator(f"S_{k}", self.plugin, self.dae, float(ta), grid.tolist(),
                              self.opts)
            sol = F(x0=xa, z0=za, p=p) if nz else F(x0=xa, p=p)
            if len(out):
                cols.append((sol["xf"][:, :len(out)],
                             sol["zf"][:, :len(out)] if nz else ca.MX(0, len(out))))
            xa = sol["xf"][:, -1]
            if nz:
                za = sol["zf"][:, -1]
        Xa = ca.horzcat(*[c[0] for c in cols])
        Za = ca.horzcat(*[c[1] for c in cols])
        X, SX = Xa[:nx, :], Xa[nx:, :]
        if position is not None:
            X = X[position, :]
            # vec(S) stacks the columns of S: reorder the rows within each column block.
            rows = np.concatenate([np.asarray(position) + j * nx for j in range(n)])
            SX = SX[rows.tolist(), :]
        return X, Za[:nz, :], SX, Za[nz:, :]
