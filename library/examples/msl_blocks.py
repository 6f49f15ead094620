"""Modelica.Blocks.Examples.PID_Controller (MSL 4.0.0), rebuilt one-to-one.

Instance names, parameters, start values and connections as in MSL; MSL's top-level
``initial equation der(spring.w_rel) = 0`` is the model's :meth:`initial_equations`.
"""

import math

from acausal import Model, connect, der, start
from library import continuous, rotational as rot, signals

from .experiment import with_experiment

__all__ = ["pid_controller"]


class _PIDController(Model):
    def initial_equations(self):
        return [der(self.spring.w_rel) == 0]


def pid_controller(driveAngle=math.pi / 2):
    """Blocks.Examples.PID_Controller: a drive train whose speed a LimPID controls.

    A KinematicPTP profile (start 0.5 s, distance ``driveAngle``, speed and acceleration
    limits 1) integrated gives the reference speed of ``inertia1``; a PI ``LimPID`` (k =
    100, Ti = 0.1, torque limit 12 N.m, anti-windup Ni = 0.1) drives it through ``torque``;
    a spring-damper couples the load ``inertia2``, on which a constant 10 N.m acts. The
    controller starts in steady state (its integrator at rest) and so does the drive:
    ``inertia1`` at angle 0 with zero acceleration, and the spring's relative acceleration
    zero. That leaves the spring's relative speed free; MSL leaves its start value (0) to
    the tool, which fixes it; here ``w_rel=start(0.0, fixed=True)``.

    Parameters
    ----------
    driveAngle : float
        Reference distance to move [rad].
    """
    m = _PIDController("PID_Controller")
    m.PI = continuous.LimPID(k=100, Ti=0.1, yMax=12, Ni=0.1,
                             init_type=continuous.Init.SteadyState,
                             controller_type=continuous.SimpleController.PI)
    m.inertia1 = rot.Inertia(J=1, phi=0.0, a=0.0)
    m.torque = rot.Torque()
    m.spring = rot.SpringDamper(c=1e4, d=100, w_rel=start(0.0, fixed=True))
    m.inertia2 = rot.Inertia(J=2)
    m.kinematicPTP = signals.KinematicPTP(start_time=0.5, deltaq=driveAngle, qd_max=1,
                                          qdd_max=1)
    m.integrator = continuous.Integrator(init_type=continuous.Init.InitialState)
    m.speedSensor = rot.SpeedSensor()
    m.loadTorque = rot.ConstantTorque(tau_constant=10)
    connect(m.spring.flange_b, m.inertia2.flange_a)
    connect(m.inertia1.flange_b, m.spring.flange_a)
    connect(m.torque.flange, m.inertia1.flange_a)
    connect(m.kinematicPTP.y, m.integrator.u)
    connect(m.speedSensor.flange, m.inertia1.flange_b)
    connect(m.loadTorque.flange, m.inertia2.flange_b)
    connect(m.PI.y, m.torque.tau)
    connect(m.speedSensor.w, m.PI.u_m)
    connect(m.integrator.y, m.PI.u_s)
    return with_experiment(m, stop_time=4.0, interval=0.002)
