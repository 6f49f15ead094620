"""Models with implicit algebraic variables (``nz > 0``) in an FMU.

A reduced model keeps the unknowns of its nonlinear algebraic blocks as ``z``, with residuals
``alg(t, x, z, u, p, d) = 0`` (``simulate()`` hands them to IDAS). The FMU has no DAE
solver, so its model functions take ``z`` as the solution of those residuals, computed by
Newton's method inside the generated code: casadi's ``fast_newton`` rootfinder, which
generates C, started at every evaluation from the model's guess ``z_guess``; derivatives of
``z`` follow from the implicit function theorem. Sparsity patterns and dependency lists
replace ``z`` by a surrogate that depends on every known the residuals depend on, a
superset of the true pattern.

``fast_newton`` returns its last iterate when it runs out of iterations, converged or not
(no solution, a singular Jacobian, NaN). So the solution is checked where it is used: each
residual must be within :data:`CHECK_TOLERANCE` of the size of its terms,
``|r_i| <= CHECK_TOLERANCE * (1 + sum_j |dr_i/dv_j * v_j|)`` over ``v = (z, t, x, u, p,
d)`` (large terms that cancel leave a rounding error of their size), or the generated
function fails (an assertion in the generated C returns nonzero; NaN never passes). The runtime then
evaluates ``am_loop`` (the residuals, their bounds and z at the same point) to log the
unknown that diverged, or the residual that failed and the unknowns it contains.
"""

import casadi as ca

from ..listing import listing

__all__ = ["ImplicitModel", "StructuralView"]

#: Newton iterations per evaluation; the residuals are solved to 1e-12 (absolute).
MAX_ITERATIONS = 50
TOLERANCE = 1e-12
#: Residuals at the returned solution must be below this, relative to the size of their terms.
CHECK_TOLERANCE = 1e-8


class ImplicitModel:
    """How the model functions of a model with implicit algebraic variables are written.

    Parameters
    ----------
    rm : ReducedModel
        With ``rm.nz > 0``.

    Attributes
    ----------
    t, x, u, p, d, s : casadi.MX
        The inputs of the lifted functions.
    loop : casadi.Function
        ``am_loop(t, x, u, p, d) -> (r, bound, z)``: the residuals at the solution Newton's
        method returns, the bound each must stay below, and that solution (no check
        inside: for the runtime's message after a model function refused).
    row_unknowns : list of str
        Per residual, the implicit variables it contains (for that message).
    """

    def __init__(self, rm):
        self.rm = rm
        self.t, self.x, self.u, self.p, self.d, self.s = (
            ca.MX.sym(name, e.numel()) for name, e in
            (("t", rm.t), ("x", rm.x), ("u", rm.u), ("p", rm.p), ("d", rm.d), ("s", rm.s)))
        known = ca.vertcat(rm.t, rm.x, rm.u, rm.p, rm.d)
        residual = ca.Function("am_alg", [rm.z, known], [rm.alg])
        solve = ca.rootfinder("am_z", "fast_newton", residual,
                              {"abstol": TOLERANCE, "abstolStep": TOLERANCE,
                               "max_iter": MAX_ITERATIONS})
        v = ca.vertcat(rm.z, known)
        bound = CHECK_TOLERANCE * (1 + ca.mtimes(ca.fabs(ca.jacobian(rm.alg, v)), ca.fabs(v)))
        # A count of the residuals within their bounds: a comparison with NaN is false.
        within = ca.sum1(ca.fabs(rm.alg) <= bound)
        measure = ca.Function("am_z_check", [rm.z, known], [rm.alg, bound, within])
        args = ca.vertcat(self.t, self.x, self.u, self.p, self.d)
        z = solve(ca.DM(rm.z_guess), args)
        r, b, count = measure(z, args)
        self.z = z.attachAssert(count == rm.nz, "Newton's method for the implicit "
                                "algebraic variables did not converge")
        self.loop = ca.Function("am_loop", [self.t, self.x, self.u, self.p, self.d],
                                [r, b, z], ["t", "x", "u", "p", "d"], ["r", "bound", "z"])
        rows = ca.jacobian_sparsity(rm.alg, rm.z)
        rowind, col = rows.get_crs()
        self.row_unknowns = [listing([rm.algebraic_names[c]
                                      for c in col[rowind[i]:rowind[i + 1]]], 4)
                             for i in range(rm.nz)]
        # Every known the residuals depend on: z may depend on each of them.
        cols = sorted(set(ca.jacobian_sparsity(rm.alg, known).get_col()))
        self._surrogate = ca.sum1(known[cols]) if cols else ca.SX(0)

    def lift(self, expr):
        """An SX expression over (t, x, z, u, p, d, s) as MX over (t, x, u, p, d, s), with z
        the solution of the algebraic residuals."""
        rm = self.rm
        # A call depends on all its arguments: s only where the expression uses it.
        with_s = rm.s.numel() > 0 and ca.depends_on(expr, rm.s)
        args = [rm.t, rm.x, rm.z, rm.u, rm.p, rm.d] + ([rm.s] if with_s else [])
        f = ca.Function("lifted", args, [expr])
        return f(self.t, self.x, self.z, self.u, self.p, self.d,
                 *([self.s] if with_s else []))

    def structural(self, expr):
        """``expr`` with z replaced by the surrogate: its sparsity in (t, x, u, p, d) is that
        of the expression with z eliminated, or a superset."""
        rm = self.rm
        return ca.substitute(expr, rm.z, ca.repmat(self._surrogate, rm.nz, 1))



class StructuralView:
    """A reduced model whose expressions have their implicit variables replaced by the
    surrogate of :class:`ImplicitModel` (for layouts and sparsity patterns); every other
    attribute is the model's."""

    _EXPRESSIONS = ("ode", "vars", "relations", "crossings", "when_conditions",
                    "start_residuals")

    def __init__(self, rm, implicit):
        object.__setattr__(self, "_rm", rm)
        for name in self._EXPRESSIONS:
            value = getattr(rm, name)
            object.__setattr__(self, name, None if value is None
                               else implicit.structural(value))

    def __getattr__(self, name):
        return getattr(self._rm, name)
