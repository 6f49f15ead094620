"""The hybrid examples of Modelica.Mechanics (MSL 4.0.0): contact, friction, stops, backlash
and clutches, with state and time events.

Rebuilt one-to-one (instance names, parameters, start values, connections) so the results
can be compared with the MSL reference results (``../shared/reference/msl/<Name>``, see
:mod:`library.examples.msl_compare`), including the friction elements' ``mode``,
``startForward`` and ``startBackward``. The experiment is the one the reference was computed
with (stop time, output interval 5e-4 s or 5e-3 s, tolerance 1e-6).
"""

import math

import numpy as np

from acausal import Model, connect, start
from library import rotational as rot, signals, translational as tr

from .experiment import with_experiment

__all__ = ["elasto_gap", "brake", "friction", "backlash", "coupled_clutches",
           "stribeck_friction_table"]


def elasto_gap(d=1.5):
    """Translational.Examples.ElastoGap: a mass between two springs vs between two gaps.

    ``mass1`` (1 kg, starting at s = 2 m at rest) hangs between ``springDamper1`` and
    ``springDamper2`` (c = 10 N/m, d = 1.5 N.s/m, s_rel0 = 1 m), attached to rods 2 m left
    and right of ``fixed``; ``mass2`` sits likewise between ``elastoGap1`` and
    ``elastoGap2`` (same c and d, s_rel0 = 1.5 m), which push only in contact. The gaps
    open and close with state events.

    Parameters
    ----------
    d : float
        Damping constant [N.s/m] (a top-level parameter of the MSL model; its elements
        give d = 1.5 literally).
    """
    m = Model("ElastoGap")
    m.fixed = tr.Fixed()
    m.rod1 = tr.Rod(L=2)
    m.rod2 = tr.Rod(L=2)
    m.springDamper1 = tr.SpringDamper(c=10, s_rel0=1, s_rel=start(1.0), d=1.5)
    m.springDamper2 = tr.SpringDamper(c=10, s_rel0=1, s_rel=start(1.0), d=1.5)
    m.mass1 = tr.Mass(s=2.0, L=0, m=1, v=0.0)
    m.elastoGap1 = tr.ElastoGap(c=10, s_rel=start(1.5), s_rel0=1.5, d=1.5)
    m.elastoGap2 = tr.ElastoGap(c=10, s_rel=start(1.5), s_rel0=1.5, d=1.5)
    m.mass2 = tr.Mass(s=2.0, L=0, m=1, v=0.0)
    connect(m.rod1.flange_b, m.fixed.flange)
    connect(m.fixed.flange, m.rod2.flange_a)
    connect(m.springDamper1.flange_a, m.rod1.flange_a)
    connect(m.springDamper2.flange_b, m.rod2.flange_b)
    connect(m.springDamper1.flange_b, m.mass1.flange_a)
    connect(m.mass1.flange_b, m.springDamper2.flange_a)
    connect(m.rod1.flange_a, m.elastoGap1.flange_a)
    connect(m.rod2.flange_b, m.elastoGap2.flange_b)
    connect(m.elastoGap1.flange_b, m.mass2.flange_a)
    connect(m.mass2.flange_b, m.elastoGap2.flange_a)
    return with_experiment(m, stop_time=5.0, interval=5e-3)


def brake():
    """Translational.Examples.Brake: two masses sliding at 1 m/s are braked from t = 0.1 s.

    A step of height 2 at t = 0.1 s drives the normalized normal force of ``brake``
    (grounded) and ``brake1`` (its support connected to ``fixed``), both with
    ``fn_max`` = 1 N and mu = 0.5: each mass decelerates at 1 m/s2 and sticks at
    t = 1.1 s.
    """
    m = Model("Brake")
    m.brake = tr.Brake(fn_max=1, use_support=False)
    m.mass1 = tr.Mass(m=1, s=0.0, v=1.0)
    m.step = signals.Step(start_time=0.1, height=2)
    m.brake1 = tr.Brake(fn_max=1, use_support=True)
    m.mass2 = tr.Mass(m=1, s=0.0, v=1.0)
    m.fixed = tr.Fixed()
    connect(m.mass1.flange_b, m.brake.flange_a)
    connect(m.step.y, m.brake.f_normalized)
    connect(m.mass2.flange_b, m.brake1.flange_a)
    connect(m.step.y, m.brake1.f_normalized)
    connect(m.fixed.flange, m.brake1.support)
    return with_experiment(m, stop_time=2.0, interval=5e-4)


def stribeck_friction_table(F_prop, F_Coulomb, F_Stribeck, fexp, v_max, nTable=100):
    """Translational.Examples.Utilities.GenerateStribeckFrictionTable.

    Rows ``[v, F_Coulomb + F_prop*v + F_Stribeck*exp(-fexp*v)]`` for ``nTable`` velocities
    equally spaced in [0, v_max] (m/s, N).
    """
    v = v_max * np.arange(nTable) / (nTable - 1)
    return np.column_stack([v, F_Coulomb + F_prop * v + F_Stribeck * np.exp(-fexp * v)])


def friction():
    """Translational.Examples.Friction: sliding masses with Stribeck friction and hard stops.

    ``stop1`` (MassWithStopAndFriction, stops at +-25 m, never reached) is driven by a
    sine force (amplitude 25 N, 0.25 Hz) and sticks and slips; ``mass`` with a
    ``supportFriction`` of the same Stribeck characteristic (as a 50-point table) is driven
    by the same force and must move the same way. ``stop2`` starts at -5 m/s between stops
    at +-0.9 m, pulled by a spring (c = 500 N/m) from ``fixed2`` at -1.75 m: it hits the
    left stop (reinit of s and v) and settles.
    """
    m = Model("Friction")
    m.stop1 = tr.MassWithStopAndFriction(L=1, s=0.0, v=0.0, smax=25, smin=-25, m=1,
                                         F_prop=1, F_Coulomb=5, F_Stribeck=10, fexp=2)
    m.force = tr.Force()
    m.sineForce = signals.Sine(amplitude=25, f=0.25)
    m.stop2 = tr.MassWithStopAndFriction(L=1, smax=0.9, smin=-0.9, F_Coulomb=3,
                                         F_Stribeck=5, s=0.0, m=1, F_prop=1, fexp=2,
                                         v=-5.0)
    m.spring = tr.Spring(s_rel0=1, c=500)
    m.fixed2 = tr.Fixed(s0=-1.75)
    m.force2 = tr.Force()
    m.mass = tr.Mass(m=1, L=1, s=0.0, v=0.0)
    m.supportFriction = tr.SupportFriction(f_pos=stribeck_friction_table(
        F_prop=1, F_Coulomb=5, F_Stribeck=10, fexp=2, v_max=12, nTable=50))
    connect(m.spring.flange_b, m.stop2.flange_a)
    connect(m.sineForce.y, m.force.f)
    connect(m.spring.flange_a, m.fixed2.flange)
    connect(m.force.flange, m.stop1.flange_a)
    connect(m.force2.flange, m.mass.flange_a)
    connect(m.mass.flange_b, m.supportFriction.flange_a)
    connect(m.sineForce.y, m.force2.f)
    return with_experiment(m, stop_time=5.0, interval=5e-4)


def backlash():
    """Rotational.Examples.Backlash: an inertia on a spring-damper vs on elastic backlashes.

    Three 5 kg.m2 inertias start at rest at 90 degrees, each tied to a fixed point:
    ``inertia1`` through a ``springDamper`` (c = 2e4 N.m/rad, d = 50 N.m.s/rad),
    ``inertia2`` through an ``elastoBacklash`` and ``inertia3`` through an
    ``elastoBacklash2`` with the same c and d and a backlash of 45 degrees. The backlash
    oscillations make many state events.
    """
    m = Model("Backlash")
    quarter = math.pi / 2
    m.fixed1 = rot.Fixed()
    m.springDamper = rot.SpringDamper(c=20e3, d=50)
    m.inertia1 = rot.Inertia(J=5, w=0.0, phi=quarter)
    m.fixed2 = rot.Fixed()
    m.elastoBacklash = rot.ElastoBacklash(c=20e3, d=50, b=math.pi / 4)
    m.inertia2 = rot.Inertia(J=5, w=0.0, phi=quarter)
    m.fixed3 = rot.Fixed()
    m.elastoBacklash2 = rot.ElastoBacklash2(c=20e3, d=50, b=math.pi / 4)
    m.inertia3 = rot.Inertia(J=5, w=0.0, phi=quarter)
    connect(m.springDamper.flange_b, m.inertia1.flange_a)
    connect(m.elastoBacklash.flange_b, m.inertia2.flange_a)
    connect(m.fixed1.flange, m.springDamper.flange_a)
    connect(m.fixed2.flange, m.elastoBacklash.flange_a)
    connect(m.elastoBacklash2.flange_b, m.inertia3.flange_a)
    connect(m.fixed3.flange, m.elastoBacklash2.flange_a)
    return with_experiment(m, stop_time=1.0, interval=5e-4)


def coupled_clutches(f=0.2, T2=0.4, T3=0.9):
    """Rotational.Examples.CoupledClutches: a drive train with three coupled clutches.

    Four 1 kg.m2 inertias in a row, joined by ``clutch1``..``clutch3`` (peak 1.1,
    ``fn_max`` = 20 N); ``J1`` starts at 10 rad/s, driven by a sine torque (10 N.m,
    5 Hz). ``clutch1`` is engaged by a cosine of frequency ``f`` (it releases when that
    turns negative), ``clutch2`` and ``clutch3`` by steps at ``T2`` and ``T3``. The
    clutches slip, lock and release: the classic variable-structure benchmark.

    Parameters
    ----------
    f : float
        Frequency of the sine function that engages clutch1 [Hz].
    T2, T3 : float
        Times when clutch2 and clutch3 are engaged [s].
    """
    m = Model("CoupledClutches")
    m.J1 = rot.Inertia(J=1, phi=0.0, w=10.0)
    m.torque = rot.Torque(use_support=True)
    m.clutch1 = rot.Clutch(peak=1.1, fn_max=20)
    m.sin1 = signals.Sine(amplitude=10, f=5)
    m.step1 = signals.Step(start_time=T2)
    m.J2 = rot.Inertia(J=1, phi=0.0, w=0.0)
    m.clutch2 = rot.Clutch(peak=1.1, fn_max=20)
    m.J3 = rot.Inertia(J=1, phi=0.0, w=0.0)
    m.clutch3 = rot.Clutch(peak=1.1, fn_max=20)
    m.J4 = rot.Inertia(J=1, phi=0.0, w=0.0)
    m.sin2 = signals.Sine(amplitude=1, f=f, phase=math.pi / 2)
    m.step2 = signals.Step(start_time=T3)
    m.fixed = rot.Fixed()
    connect(m.torque.flange, m.J1.flange_a)
    connect(m.J1.flange_b, m.clutch1.flange_a)
    connect(m.clutch1.flange_b, m.J2.flange_a)
    connect(m.J2.flange_b, m.clutch2.flange_a)
    connect(m.clutch2.flange_b, m.J3.flange_a)
    connect(m.J3.flange_b, m.clutch3.flange_a)
    connect(m.clutch3.flange_b, m.J4.flange_a)
    connect(m.sin1.y, m.torque.tau)
    connect(m.sin2.y, m.clutch1.f_normalized)
    connect(m.step1.y, m.clutch2.f_normalized)
    connect(m.step2.y, m.clutch3.f_normalized)
    connect(m.fixed.flange, m.torque.support)
    return with_experiment(m, stop_time=1.5, interval=5e-4)
