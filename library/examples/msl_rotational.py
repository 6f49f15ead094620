"""The continuous examples of Modelica.Mechanics.Rotational.Examples (MSL 4.0.0).

Rebuilt one-to-one (instance names, parameters, start values, connections) so the results
can be compared with the MSL reference results
(``../shared/reference/msl/Rotational.<Name>``, see :mod:`library.examples.msl_compare`).
Top-level parameters of the MSL model (e.g. First's ``Jmotor``) are keyword arguments of
the builder with MSL's defaults.
"""

from acausal import Model, connect, start
from library import rotational as rot, signals

from .experiment import with_experiment

__all__ = ["first", "elastic_bearing"]


def first(amplitude=10.0, f=5.0, Jmotor=0.1, Jload=2.0, ratio=10.0, damping=10.0):
    """Rotational.Examples.First: a simple drive train with a gear in a fixed housing.

    A sine torque (supported by the housing) drives the motor inertia; an ideal gear
    (support in the housing) drives ``inertia2``, which a damper couples to the housing
    and an elastic shaft (``spring``) to the load ``inertia3``. The gear makes
    ``inertia1``'s angle depend on ``inertia2``'s: index reduction removes one pair of
    states.

    Parameters
    ----------
    amplitude : float
        Amplitude of the driving torque [N.m].
    f : float
        Frequency of the driving torque [Hz].
    Jmotor, Jload : float
        Motor and load inertia [kg.m2].
    ratio : float
        Gear ratio.
    damping : float
        Damping in the bearing of the gear [N.m.s/rad].
    """
    m = Model("First")
    m.fixed = rot.Fixed()
    m.torque = rot.Torque(use_support=True)
    m.inertia1 = rot.Inertia(J=Jmotor)
    m.idealGear = rot.IdealGear(ratio=ratio, use_support=True)
    # MSL gives inertia2 J=2 literally (not Jload).
    m.inertia2 = rot.Inertia(J=2, phi=0.0, w=0.0)
    m.spring = rot.Spring(c=1.e4, phi_rel=0.0)
    m.inertia3 = rot.Inertia(J=Jload, w=0.0)
    m.damper = rot.Damper(d=damping)
    m.sine = signals.Sine(amplitude=amplitude, f=f)
    connect(m.inertia1.flange_b, m.idealGear.flange_a)
    connect(m.idealGear.flange_b, m.inertia2.flange_a)
    connect(m.inertia2.flange_b, m.spring.flange_a)
    connect(m.spring.flange_b, m.inertia3.flange_a)
    connect(m.damper.flange_a, m.inertia2.flange_b)
    connect(m.damper.flange_b, m.fixed.flange)
    connect(m.sine.y, m.torque.tau)
    connect(m.torque.support, m.fixed.flange)
    connect(m.idealGear.support, m.fixed.flange)
    connect(m.torque.flange, m.inertia1.flange_a)
    return with_experiment(m, stop_time=1.0, interval=5e-4)


def elastic_bearing():
    """Rotational.Examples.ElasticBearing: a gearbox housing on an elastic bearing.

    A ramp torque (0 to 100 N.m in 5 s) drives ``shaft``; the ideal gear (ratio 3) drives
    the ``load`` through a ``spring``. The gear's support is not grounded but is the
    ``housing`` inertia, held by a stiff ``springDamper`` (c = 1e5 N.m/rad, d = 5
    N.m.s/rad) against ``fixed``; a ``multiSensor`` between housing and springDamper
    measures the bearing's torque, speed and power.

    The bearing's relative states are tiny (|phi_rel| < 2e-3 rad, |w_rel| < 7e-4 rad/s), so
    MSL gives them ``nominal = 1e-4`` (``phi_nominal`` of the element, and
    ``w_rel(nominal=1e-4)`` in the example), which scales the absolute tolerance of these
    states to ``atol * 1e-4``; here the same modifier is
    ``w_rel=start(0.0, fixed=True, nominal=1e-4)``. Without it, ``springDamper.w_rel``
    misses the reference by 3e-3 of its range.
    """
    m = Model("ElasticBearing")
    m.shaft = rot.Inertia(phi=0.0, J=1, w=0.0)
    m.load = rot.Inertia(J=50, w=0.0)
    m.spring = rot.Spring(c=1e3, phi_rel=0.0)
    m.fixed = rot.Fixed()
    m.springDamper = rot.SpringDamper(c=1e5, d=5, phi_rel=0.0,
                                      w_rel=start(0.0, fixed=True, nominal=1e-4))
    m.torque = rot.Torque(use_support=True)
    m.ramp = signals.Ramp(duration=5, height=100)
    m.idealGear = rot.IdealGear(ratio=3, use_support=True)
    m.housing = rot.Inertia(J=5)
    m.multiSensor = rot.MultiSensor()
    connect(m.torque.flange, m.shaft.flange_a)
    connect(m.spring.flange_b, m.load.flange_a)
    connect(m.springDamper.flange_a, m.fixed.flange)
    connect(m.shaft.flange_b, m.idealGear.flange_a)
    connect(m.idealGear.flange_b, m.spring.flange_a)
    connect(m.idealGear.support, m.housing.flange_b)
    connect(m.ramp.y, m.torque.tau)
    connect(m.fixed.flange, m.torque.support)
    connect(m.housing.flange_a, m.multiSensor.flange_b)
    connect(m.multiSensor.flange_a, m.springDamper.flange_b)
    return with_experiment(m, stop_time=10.0, interval=5e-3)
