"""Continuous-time blocks (MSL Modelica.Blocks.Continuous): integrator, lags, PI, PID, LimPID.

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

from acausal import Parameter, RealInput, Variable, der
from acausal.errors import ParameterError, ParameterTypeError

from .signals import SISO, SO

__all__ = ["Init", "SimpleController", "Integrator", "FirstOrder", "SecondOrder", "Derivative",
           "PI", "PID", "LimPID"]

#: MSL's Modelica.Constants.small: the least a time constant may be.
SMALL = 1e-60


class Init(enum.Enum):
    """Initialization of a block's states (MSL Modelica.Blocks.Types.Init)."""

    NoInit = "no initialization (the model determines the states)"
    SteadyState = "the states' derivatives are zero"
    InitialState = "the states start at their start parameters"
    InitialOutput = "the output starts at y_start"


class SimpleController(enum.Enum):
    """The parts of a controller (MSL Modelica.Blocks.Types.SimpleController)."""

    P = "proportional"
    PI = "proportional and integral"
    PD = "proportional and derivative"
    PID = "proportional, integral and derivative"


def _checked(value, kind, owner, name):
    if not isinstance(value, kind):
        raise ParameterTypeError(f"{owner}: {name} must be a library.continuous."
                                 f"{kind.__name__}, got {value!r}")
    return value


class _InitType:
    """Mixin: MSL's ``initType`` (``self.init_type``) applied to the block's states."""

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


class _Continuous(_InitType, SISO):
    """A SISO block with states and MSL's ``initType``."""

    def __init__(self, *, init_type=Init.InitialState, **kwargs):
        super().__init__(**kwargs)
        self.init_type = _checked(init_type, Init, type(self).__name__, "init_type")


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


class LimPID(_InitType, SO):
    """P, PI, PD or PID controller with limited output, anti-windup compensation and
    set-point weighting (MSL Blocks.Continuous.LimPID).

    Inputs ``u_s`` (set point) and ``u_m`` (measurement), output ``y``:
    ``v = k (P + I + D)`` with ``P = wp u_s - u_m``; ``der(x_i) = (u_s - u_m + (y -
    v)/(k Ni))/Ti``, ``I = x_i`` (the integrator is driven back while the output is
    limited); ``der(x_d) = (wd u_s - u_m - x_d)/Tf``, ``D = Td/Tf (wd u_s - u_m - x_d)``,
    ``Tf = max(Td/Nd, 1e-14)``; ``y = min(max(v, yMin), yMax)``.

    Parameters
    ----------
    controller_type : SimpleController, keyword-only
        Which parts the controller has (default PID).
    k : float
        Gain of controller, non-zero.
    Ti, Td : float
        Time constants of the integrator [s], > 0, and of the derivative block [s], >= 0.
    yMax, yMin : float
        Limits of the output (``yMin`` defaults to ``-yMax``, as in MSL).
    wp, wd : float
        Set-point weights of the proportional and derivative parts (0..1).
    Ni : float
        ``Ni*Ti`` is the time constant of the anti-windup compensation.
    Nd : float
        The higher Nd, the more ideal the derivative block.
    xi_start, xd_start, y_start : float
        Start values of the integrator and derivative states, and of the output.
    init_type : Init, keyword-only
        MSL's initialization (default ``InitialState``); ``InitialOutput`` sets
        ``k (P + I + D) = y_start`` with the derivative block in steady state.

    Variables: ``controlError`` = ``u_s - u_m``; ``x_i``, ``x_d`` the states (0 where the
    controller has no integral or derivative part).
    """

    k = Parameter(1.0, description="Gain of controller, must be non-zero")
    Ti = Parameter(0.5, unit="s", min=SMALL, description="Time constant of Integrator block")
    Td = Parameter(0.1, unit="s", min=0.0, description="Time constant of Derivative block")
    yMax = Parameter(1.0, description="Upper limit of output")
    yMin = Parameter(None, description="Lower limit of output")
    wp = Parameter(1.0, min=0.0, description="Set-point weight for Proportional block (0..1)")
    wd = Parameter(0.0, min=0.0, description="Set-point weight for Derivative block (0..1)")
    Ni = Parameter(0.9, min=100 * 2.220446049250313e-16,
                   description="Ni*Ti is time constant of anti-windup compensation")
    Nd = Parameter(10.0, min=100 * 2.220446049250313e-16,
                   description="The higher Nd, the more ideal the derivative block")
    xi_start = Parameter(0.0, description="Initial or guess value for integrator output "
                                          "(= integrator state)")
    xd_start = Parameter(0.0, description="Initial or guess value for state of derivative "
                                          "block")
    y_start = Parameter(0.0, description="Initial value of output")
    controlError = Variable(description="Control error (set point - measurement)")
    x_i = Variable(description="State of the integrator (0 without one)")
    x_d = Variable(description="State of the derivative block (0 without one)")

    def __init__(self, *, controller_type=SimpleController.PID, init_type=Init.InitialState,
                 **kwargs):
        super().__init__(**kwargs)
        name = type(self).__name__
        self.controller_type = _checked(controller_type, SimpleController, name,
                                        "controller_type")
        self.init_type = _checked(init_type, Init, name, "init_type")
        self.u_s = RealInput("Connector of setpoint input signal")
        self.u_m = RealInput("Connector of measurement input signal")
        self.with_I = controller_type in (SimpleController.PI, SimpleController.PID)
        self.with_D = controller_type in (SimpleController.PD, SimpleController.PID)
        self._limits("yMin", "yMax")
        if self._value("k") == 0:
            raise ParameterError(f"{name}: the controller gain k must be non-zero")

    def _parts(self):
        """The unlimited output ``k (P + I + D)`` and the derivative part's rate equation."""
        u_s, u_m = self.u_s, self.u_m
        total, eqs = self.wp * u_s - u_m, []
        if self.with_D:
            tf = ca.fmax(self.Td / self.Nd, 1e-14)
            error_d = self.wd * u_s - u_m
            eqs.append(der(self.x_d) == (error_d - self.x_d) / tf)
            total = total + self.Td / tf * (error_d - self.x_d)
        else:
            eqs.append(self.x_d == 0)
        if self.with_I:
            total = total + self.x_i
        return self.k * total, eqs

    def equations(self):
        unlimited, eqs = self._parts()
        eqs = super().equations() + eqs + [
            self.controlError == self.u_s - self.u_m,
            self.y == ca.fmin(ca.fmax(unlimited, self.yMin), self.yMax),
        ]
        eqs.append(der(self.x_i) == (self.u_s - self.u_m
                                     + (self.y - unlimited) / (self.k * self.Ni)) / self.Ti
                   if self.with_I else self.x_i == 0)
        return eqs

    def _states(self):
        return ([(self.x_i, self.xi_start)] if self.with_I else []) + (
            [(self.x_d, self.xd_start)] if self.with_D else [])

    def _initial_output(self):
        # MSL: the unlimited output at y_start, the derivative block in steady state.
        unlimited, _ = self._parts()
        return [unlimited == self.y_start] + ([der(self.x_d) == 0] if self.with_D else [])
