"""Continuous-time signal blocks (MSL Modelica.Blocks.Continuous): integrator, lags, PI/PID.

Input ``u``, output ``y``, as :mod:`library.signals`. Each block's initialization follows
MSL's ``initType`` (:class:`Init`): ``InitialState`` fixes the states at their start
parameters (``y_start``, ``x_start``), ``SteadyState`` sets their derivatives to zero,
``InitialOutput`` fixes the output at ``y_start`` (and, where the state is the output's
derivative too, that derivative at zero), ``NoInit`` adds nothing (the model must then
determine the states otherwise). MSL's default for the lags, Derivative and PI is ``NoInit``,
which leaves the choice to the tool; OpenModelica then fixes the states at their start
values, and so do these blocks by default (``InitialState``).
"""

import enum

import casadi as ca

from acausal import Parameter, Variable, der
from acausal.errors import ParameterTypeError

from .signals import SISO

__all__ = ["Init", "Integrator", "FirstOrder", "SecondOrder", "Derivative", "PI", "PID"]

#: MSL's Modelica.Constants.small: the least a time constant may be.
SMALL = 1e-60


class Init(enum.Enum):
    """Initialization of a block's states (MSL Modelica.Blocks.Types.Init)."""

    NoInit = "no initialization (the model determines the states)"
    SteadyState = "the states' derivatives are zero"
    InitialState = "the states start at their start parameters"
    InitialOutput = "the output starts at y_start"


class _Continuous(SISO):
    """A SISO block with states and MSL's ``initType``."""

    def __init__(self, *, init_type=Init.InitialState, **kwargs):
        super().__init__(**kwargs)
        if not isinstance(init_type, Init):
            raise ParameterTypeError(f"{type(self).__name__}: init_type must be a "
                                     f"library.continuous.Init, got {init_type!r}")
        self.init_type = init_type

    def _states(self):
        """``[(state, its start parameter)]``, in MSL's order."""
        raise NotImplementedError

    def _initial_output(self):
        """Conditions of ``InitialOutput`` (the output at ``y_start``)."""
        return [self.y == self.y_start]

    def initial_equations(self):
        if self.init_type is Init.InitialState:
            return [x == start for x, start in self._states()]
        if self.init_type is Init.SteadyState:
            return [der(x) == 0 for x, _ in self._states()]
        if self.init_type is Init.InitialOutput:
            return self._initial_output()
        return []


class Integrator(_Continuous):
    """Output the integral of the input times a gain: ``der(y) = k*u``.

    Parameters
    ----------
    k : float
        Integrator gain.
    y_start : float
        Initial or guess value of output (= state).
    init_type : Init, keyword-only
        Initialization (MSL's default for the integrator: ``InitialState``).
    """

    k = Parameter(1.0, description="Integrator gain")
    y_start = Parameter(0.0, description="Initial or guess value of output (= state)")

    def _states(self):
        return [(self.y, self.y_start)]

    def equations(self):
        return super().equations() + [der(self.y) == self.k * self.u]


class FirstOrder(_Continuous):
    """First order transfer function ``y = k/(T s + 1) u``: ``der(y) = (k*u - y)/T``.

    Parameters
    ----------
    k : float
        Gain.
    T : float
        Time constant [s], > 0.
    y_start : float
        Initial or guess value of output (= state).
    init_type : Init, keyword-only
        Initialization (default ``InitialState``; see the module).
    """

    k = Parameter(1.0, description="Gain")
    T = Parameter(1.0, unit="s", min=SMALL, description="Time Constant")
    y_start = Parameter(0.0, description="Initial or guess value of output (= state)")

    def _states(self):
        return [(self.y, self.y_start)]

    def equations(self):
        return super().equations() + [der(self.y) == (self.k * self.u - self.y) / self.T]


class SecondOrder(_Continuous):
    """Second order transfer function ``y = k/((s/w)^2 + 2 D (s/w) + 1) u``.

    Parameters
    ----------
    k : float
        Gain.
    w : float
        Angular frequency [rad/s].
    D : float
        Damping.
    y_start, yd_start : float
        Initial or guess values of the output and of its derivative (the states).
    init_type : Init, keyword-only
        Initialization (default ``InitialState``; ``InitialOutput`` fixes ``y`` at
        ``y_start`` with ``der(y) = 0``).

    Variables: ``yd`` = ``der(y)``.
    """

    k = Parameter(1.0, description="Gain")
    w = Parameter(1.0, unit="rad/s", description="Angular frequency")
    D = Parameter(1.0, description="Damping")
    y_start = Parameter(0.0, description="Initial or guess value of output (= state)")
    yd_start = Parameter(0.0, description="Initial or guess value of derivative of output "
                                          "(= state)")
    yd = Variable(description="Derivative of y")

    def _states(self):
        return [(self.y, self.y_start), (self.yd, self.yd_start)]

    def _initial_output(self):
        return [self.y == self.y_start, der(self.y) == 0]

    def equations(self):
        return super().equations() + [
            self.yd == der(self.y),
            der(self.yd) == self.w * (self.w * (self.k * self.u - self.y)
                                      - 2 * self.D * self.yd),
        ]


class Derivative(_Continuous):
    """Approximated derivative ``y = k s/(T s + 1) u``: state ``x`` with
    ``der(x) = (u - x)/T``, ``y = k/T (u - x)``.

    Parameters
    ----------
    k : float
        Gain.
    T : float
        Time constant [s], > 0 (the smaller, the closer ``y`` comes to ``k der(u)``).
    x_start : float
        Start value of state.
    y_start : float
        Start value of output (``InitialOutput``).
    init_type : Init, keyword-only
        Initialization (default ``InitialState``; see the module).
    """

    k = Parameter(1.0, description="Gains")
    T = Parameter(0.01, unit="s", min=SMALL,
                  description="Time constants (T>0 required; T=0 is ideal derivative block)")
    x_start = Parameter(0.0, description="Start value of state")
    y_start = Parameter(0.0, description="Start value of output")
    x = Variable(description="State of block")

    def _states(self):
        return [(self.x, self.x_start)]

    def equations(self):
        return super().equations() + [
            der(self.x) == (self.u - self.x) / self.T,
            self.y == self.k / self.T * (self.u - self.x),
        ]


class PI(_Continuous):
    """Proportional-integral controller ``y = k (1 + 1/(T s)) u``: ``der(x) = u/T``,
    ``y = k (x + u)``.

    Parameters
    ----------
    k : float
        Gain.
    T : float
        Time constant of the integrator [s], > 0.
    x_start : float
        Initial or guess value of state.
    y_start : float
        Initial value of output (``InitialOutput``).
    init_type : Init, keyword-only
        Initialization (default ``InitialState``; see the module).
    """

    k = Parameter(1.0, description="Gain")
    T = Parameter(1.0, unit="s", min=SMALL, description="Time Constant (T>0 required)")
    x_start = Parameter(0.0, description="Initial or guess value of state")
    y_start = Parameter(0.0, description="Initial value of output")
    x = Variable(description="State of block")

    def _states(self):
        return [(self.x, self.x_start)]

    def equations(self):
        return super().equations() + [
            der(self.x) == self.u / self.T,
            self.y == self.k * (self.x + self.u),
        ]


class PID(_Continuous):
    """PID controller in additive form ``y = k (u + 1/(Ti s) u + Td s/(1 + Td s/Nd) u)``
    (MSL Blocks.Continuous.PID): integrator state ``x_i``, ``der(x_i) = u/Ti``; derivative
    state ``x_d``, ``der(x_d) = (u - x_d)/Tf`` with ``Tf = max(Td/Nd, 100 eps)``, part
    ``Td/Tf (u - x_d)``.

    Parameters
    ----------
    k : float
        Gain.
    Ti : float
        Time constant of the integrator [s], > 0.
    Td : float
        Time constant of the derivative block [s], >= 0.
    Nd : float
        The higher Nd, the more ideal the derivative block, > 0.
    xi_start, xd_start : float
        Initial or guess values of the integrator and derivative states.
    y_start : float
        Initial value of output (``InitialOutput``).
    init_type : Init, keyword-only
        Initialization (MSL's default for the PID: ``InitialState``; ``InitialOutput`` fixes
        ``y`` at ``y_start`` with the derivative block in steady state).
    """

    k = Parameter(1.0, min=0.0, description="Gain")
    Ti = Parameter(0.5, unit="s", min=SMALL, description="Time Constant of Integrator")
    Td = Parameter(0.1, unit="s", min=0.0, description="Time Constant of Derivative block")
    Nd = Parameter(10.0, min=SMALL, description="The higher Nd, the more ideal the derivative "
                                                "block")
    xi_start = Parameter(0.0, description="Initial or guess value for integrator output "
                                          "(= integrator state)")
    xd_start = Parameter(0.0, description="Initial or guess value for state of derivative "
                                          "block")
    y_start = Parameter(0.0, description="Initial value of output")
    x_i = Variable(description="State of the integrator")
    x_d = Variable(description="State of the derivative block")

    def _states(self):
        return [(self.x_i, self.xi_start), (self.x_d, self.xd_start)]

    def _initial_output(self):
        # MSL: the output at y_start, the derivative block in steady state.
        return [self.y == self.y_start, der(self.x_d) == 0]

    def equations(self):
        tf = ca.fmax(self.Td / self.Nd, 100 * 2.220446049250313e-16)
        return super().equations() + [
            der(self.x_i) == self.u / self.Ti,
            der(self.x_d) == (self.u - self.x_d) / tf,
            self.y == self.k * (self.u + self.x_i + self.Td / tf * (self.u - self.x_d)),
        ]
