"""A DAE handed to casadi's SUNDIALS integrators together with a Jacobian built here.

casadi's cvodes and idas ask their DAE function's ``factory`` for the functions they
evaluate: ``daeF`` (the rates and residuals) and ``jacF`` (their Jacobian with respect to
the states and implicit algebraics), which an SX function derives symbolically. A
:class:`casadi.Callback` may answer those requests itself: :class:`JacobianOracle` answers
``jacF`` with a function of a Jacobian computed otherwise (the reduced model's
:class:`acausal.structure.paths.PathJacobian`) and hands every other request to the SX
function, so the integrator evaluates SX functions only, never the callback. A request in
another form (another casadi version) gets casadi's own derivation: slower to set up, the
same numbers.
"""

import casadi as ca

__all__ = ["JacobianOracle", "JACOBIAN_OUTPUTS"]

#: The outputs of casadi's ``jacF`` request, in its order.
JACOBIAN_OUTPUTS = ("jac:ode:x", "jac:alg:x", "jac:ode:z", "jac:alg:z")


class JacobianOracle(ca.Callback):
    """The DAE function ``dae`` (casadi's integrator scheme) with the Jacobian blocks
    ``jac`` (``[d ode/dx, d alg/dx, d ode/dz, d alg/dz]``, expressions over the inputs of
    ``dae``, which are symbols).

    The integrator keeps only casadi's reference to the callback's internals: the Python
    object must outlive it (keep it next to the integrator).

    Attributes
    ----------
    served : bool
        Whether the integrator took the Jacobian from here.
    """

    def __init__(self, dae, jac):
        ca.Callback.__init__(self)
        self.dae = dae
        names = [n.replace(":", "_") for n in JACOBIAN_OUTPUTS]
        self.jacobian = ca.Function("jacF", dae.sx_in(), jac, dae.name_in(), names)
        self.served = False
        self.construct(dae.name(), {})

    def get_n_in(self):
        return self.dae.n_in()

    def get_n_out(self):
        return self.dae.n_out()

    def get_name_in(self, i):
        return self.dae.name_in(i)

    def get_name_out(self, i):
        return self.dae.name_out(i)

    def get_sparsity_in(self, i):
        return self.dae.sparsity_in(i)

    def get_sparsity_out(self, i):
        return self.dae.sparsity_out(i)

    def eval(self, arg):
        # Only reached if casadi evaluates the oracle itself rather than what its factory
        # made: correct, through Python.
        return self.dae.call(arg)

    def get_factory(self, name, s_in, s_out, aux, opts):
        if (name == "jacF" and list(s_in) == self.dae.name_in()
                and tuple(s_out) == JACOBIAN_OUTPUTS):
            self.served = True
            return self.jacobian
        return self.dae.factory(name, s_in, s_out, aux, opts)
