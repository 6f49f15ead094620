"""Drive-train examples of Modelica.Mechanics (MSL 4.0.0) with events: lossy gears, a
one-way clutch, a clutch and brake in a drive train, a gear shift by clutch and brake, a
rolling wheel, and the preloaded spool of Translational.

Rebuilt one-to-one (instance names, parameters, start values, connections) so the results
can be compared with the MSL reference results (see :mod:`library.examples.msl_compare`).
Each builder carries the experiment of the MSL example (stop time and output interval;
the tolerance is 1e-6, MSL's default, as none of these examples gives one).
"""

import math

from acausal import Model, connect, start
from library import conversion, rotational as rot, signals, translational as tr

from .experiment import with_experiment

__all__ = ["rolling_wheel", "lossy_gear_demo1", "lossy_gear_demo2", "lossy_gear_demo3",
           "one_way_clutch", "one_way_clutch_disengaged", "rotational_friction",
           "simple_gear_shift", "pre_load"]


def rolling_wheel():
    """Rotational.Examples.RollingWheel: a torque step drives a wheel against square drag.

    ``torqueStep`` (10 N.m from t = 0.1 s) turns ``inertia`` (1 kg.m2, at rest at 0),
    which drives ``mass`` (1 kg) through ``idealRollingWheel`` (radius 1 m); a
    ``quadraticSpeedDependentForce`` (``f_nominal`` = -10 N at 5 m/s, acting against the
    direction of motion) brakes the mass, so the speed tends to 5 m/s:
    ``v = 5*tanh(t - 0.1)``.

    MSL's ``Rotational.Components.IdealRollingWheel`` is
    :class:`library.conversion.IdealRollingWheel` here.
    """
    m = Model("RollingWheel")
    m.idealRollingWheel = conversion.IdealRollingWheel(radius=1)
    m.inertia = rot.Inertia(J=1, phi=0.0, w=0.0)
    m.torqueStep = rot.TorqueStep(step_torque=10, offset_torque=0, start_time=0.1,
                                  use_support=False)
    m.mass = tr.Mass(L=0, m=1)
    m.quadraticSpeedDependentForce = tr.QuadraticSpeedDependentForce(
        f_nominal=-10, force_direction=False, v_nominal=5)
    connect(m.torqueStep.flange, m.inertia.flange_a)
    connect(m.inertia.flange_b, m.idealRollingWheel.flangeR)
    connect(m.idealRollingWheel.flangeT, m.mass.flange_a)
    connect(m.quadraticSpeedDependentForce.flange, m.mass.flange_b)
    return with_experiment(m, stop_time=5.0, interval=1e-3)


def _lossy_gear_drive(m, w_nominal):
    """The common part of LossyGearDemo1 and 2: gear, inertias, sources, fixed."""
    m.gear = rot.LossyGear(ratio=2, loss_table=[[0, 0.5, 0.5, 0, 0]], use_support=True)
    m.Inertia1 = rot.Inertia(J=1)
    m.Inertia2 = rot.Inertia(J=1.5, phi=start(0.0, fixed=True, nominal=w_nominal[0]),
                             w=start(0.0, fixed=True, nominal=w_nominal[1]))
    m.torque1 = rot.Torque(use_support=True)
    m.torque2 = rot.Torque(use_support=True)
    m.DriveSine = signals.Sine(amplitude=10, f=1)
    m.load = signals.Ramp(height=5, duration=2, offset=-10)
    m.fixed = rot.Fixed()


def lossy_gear_demo1():
    """Rotational.Examples.LossyGearDemo1: gear efficiency may lead to stuck motion.

    ``Inertia1`` (1 kg.m2), driven by ``torque1`` = 10 sin(2 pi t) N.m (``DriveSine``),
    drives ``Inertia2`` (1.5 kg.m2, at rest at 0) through ``gear``, a LossyGear of ratio 2
    with mesh efficiency 0.5 both ways and no bearing friction (support on ``fixed``);
    ``torque2`` applies the ``load`` ramp from -10 N.m to -5 N.m in 2 s to Inertia2. The
    gear rolls backward, sticks and rolls forward (all modes) within 0.5 s.

    MSL's ``PowerLoss`` (the power lost in the gear) is ``gear.lossPower``.
    """
    m = Model("LossyGearDemo1")
    _lossy_gear_drive(m, (1e-3, 1e-2))
    connect(m.Inertia1.flange_b, m.gear.flange_a)
    connect(m.gear.flange_b, m.Inertia2.flange_a)
    connect(m.torque1.flange, m.Inertia1.flange_a)
    connect(m.torque2.flange, m.Inertia2.flange_b)
    connect(m.DriveSine.y, m.torque1.tau)
    connect(m.load.y, m.torque2.tau)
    connect(m.fixed.flange, m.gear.support)
    connect(m.fixed.flange, m.torque1.support)
    connect(m.fixed.flange, m.torque2.support)
    return with_experiment(m, stop_time=0.5, interval=1e-3)


def lossy_gear_demo2():
    """Rotational.Examples.LossyGearDemo2: LossyGear combined with BearingFriction.

    LossyGearDemo1 with a ``bearingFriction`` (friction torque 0.5 + 0.5 |w| N.m, table
    ``[[0, 0.5], [1, 1]]``, support on ``fixed``) between ``torque1`` and ``Inertia1``.
    When both friction elements stick, their torques are not unique (the motion is).

    MSL's ``PowerLoss`` (the power lost in the gear) is ``gear.lossPower``.
    """
    m = Model("LossyGearDemo2")
    _lossy_gear_drive(m, (1e-4, 1e-3))
    m.bearingFriction = rot.BearingFriction(tau_pos=[[0, 0.5], [1, 1]], use_support=True)
    connect(m.torque2.flange, m.Inertia2.flange_b)
    connect(m.Inertia2.flange_a, m.gear.flange_b)
    connect(m.gear.flange_a, m.Inertia1.flange_b)
    connect(m.Inertia1.flange_a, m.bearingFriction.flange_b)
    connect(m.bearingFriction.flange_a, m.torque1.flange)
    connect(m.DriveSine.y, m.torque1.tau)
    connect(m.load.y, m.torque2.tau)
    connect(m.gear.support, m.fixed.flange)
    connect(m.fixed.flange, m.torque2.support)
    connect(m.fixed.flange, m.bearingFriction.support)
    connect(m.torque1.support, m.fixed.flange)
    return with_experiment(m, stop_time=0.5, interval=1e-3)


def lossy_gear_demo3():
    """Rotational.Examples.LossyGearDemo3: a LossyGear whose driving side is not obvious.

    Two inertias of 1e-3 kg.m2 turning at 10 rad/s are coupled by ``gear`` (ratio 1,
    efficiencies 0.25, bearing friction 0.625 N.m and 2.5 N.m); ``torque1`` (``step``,
    height 0) drives nothing, ``torque2`` gets a 1 N.m ``step1`` at t = 0.5 s. The
    friction stops both inertias (at 500 rad/s2: at t = 0.02 s) and the gear stays stuck.
    """
    m = Model("LossyGearDemo3")
    m.gear = rot.LossyGear(ratio=1, loss_table=[[0, 0.25, 0.25, 0.625, 2.5]],
                           use_support=False)
    m.Inertia1 = rot.Inertia(w=start(10.0), J=0.001)
    m.torque1 = rot.Torque(use_support=False)
    m.torque2 = rot.Torque(use_support=False)
    m.step = signals.Step(height=0)
    m.step1 = signals.Step(start_time=0.5, height=1, offset=0)
    m.Inertia2 = rot.Inertia(J=0.001, phi=0.0, w=10.0)
    connect(m.Inertia1.flange_b, m.gear.flange_a)
    connect(m.torque1.flange, m.Inertia1.flange_a)
    connect(m.step.y, m.torque1.tau)
    connect(m.gear.flange_b, m.Inertia2.flange_a)
    connect(m.Inertia2.flange_b, m.torque2.flange)
    connect(m.step1.y, m.torque2.tau)
    return with_experiment(m, stop_time=1.0, interval=1e-3)


def _one_way_clutch_train(m):
    m.inertiaIn = rot.Inertia(J=1, phi=0.0, w=-0.5)
    m.inertiaOut = rot.Inertia(J=1, phi=0.0, w=0.0)
    # startForward(fixed=true), stuck(fixed=true) with MSL's start false: pre() of both
    # is 0 at the initialization, the Discrete start values of the library's element.
    m.oneWayClutch = rot.OneWayClutch(peak=25, fn_max=3)
    m.torque = rot.Torque()


def one_way_clutch():
    """Rotational.Examples.OneWayClutch: a drive train with an actively engaged one-way clutch.

    ``inertiaIn`` (1 kg.m2, starting at -0.5 rad/s) is driven by ``torque`` = 10 sin(6 pi t)
    N.m (``signalTorque``) and drives ``inertiaOut`` (1 kg.m2, at rest) through
    ``oneWayClutch`` (peak 25, ``fn_max`` = 3 N); ``signalEngagement`` pulses the clutch
    (amplitude 1, 50 % of a 1.3 s period from t = 0.3 s). The freewheel locks when
    inertiaIn would overtake inertiaOut and lets inertiaOut run ahead; while engaged, the
    clutch's friction drags the two together.
    """
    m = Model("OneWayClutch")
    _one_way_clutch_train(m)
    m.signalTorque = signals.Sine(amplitude=10, f=3)
    m.signalEngagement = signals.Pulse(amplitude=1, width=50, period=1.3, start_time=0.3)
    connect(m.torque.flange, m.inertiaIn.flange_a)
    connect(m.signalTorque.y, m.torque.tau)
    connect(m.inertiaIn.flange_b, m.oneWayClutch.flange_a)
    connect(m.oneWayClutch.flange_b, m.inertiaOut.flange_a)
    connect(m.signalEngagement.y, m.oneWayClutch.f_normalized)
    return with_experiment(m, stop_time=2.0, interval=1e-3)


def one_way_clutch_disengaged():
    """Rotational.Examples.OneWayClutchDisengaged: a drive train with a disengaged one-way
    clutch, i.e. a pure freewheel.

    As :func:`one_way_clutch`, with ``signalTorque`` = 0.3 + 10 sin(4 pi t) N.m, a
    ``torqueLoad`` of -0.3 N.m on ``inertiaOut`` and ``signalEngagement`` = 0: the clutch
    transmits torque only while the freewheel is locked (its breakaway torque is the tiny
    ``1e-4*mu0*cgeo*fn_max``).
    """
    m = Model("OneWayClutchDisengaged")
    _one_way_clutch_train(m)
    m.torqueLoad = rot.ConstantTorque(tau_constant=-0.3)
    # MSL binds offset = -torqueLoad.tau_constant.
    m.signalTorque = signals.Sine(amplitude=10, offset=0.3, f=2)
    m.signalEngagement = signals.Constant(k=0)
    connect(m.torque.flange, m.inertiaIn.flange_a)
    connect(m.signalTorque.y, m.torque.tau)
    connect(m.inertiaIn.flange_b, m.oneWayClutch.flange_a)
    connect(m.oneWayClutch.flange_b, m.inertiaOut.flange_a)
    connect(m.signalEngagement.y, m.oneWayClutch.f_normalized)
    connect(m.inertiaOut.flange_b, m.torqueLoad.flange)
    return with_experiment(m, stop_time=2.0, interval=1e-3)


def rotational_friction(startTime=0.5):
    """Rotational.Examples.Friction: a drive train with clutch and brake.

    ``inertia3`` (1 kg.m2, 100 rad/s) is driven by ``torque`` = 200 sin(100 t) N.m
    (``sine`` times ``step2``, which switches it off at ``startTime``) and drags
    ``inertia2`` (0.05 kg.m2, 90 rad/s) through the engaged ``clutch`` (``fn_max`` = 160 N,
    mu = 0.5); ``spring`` (c = 160 N.m/rad, d = 1 N.m.s/rad) ties inertia2 to ``brake``
    and ``inertia1`` (1 kg.m2, 90 rad/s). At ``startTime`` the ``brake`` (``fn_max`` =
    1600 N, support on ``fixed``) is engaged by ``step`` and the train comes to rest.

    MSL's outputs ``tMotor``, ``tClutch``, ``tBrake``, ``tSpring`` are ``torque.tau``,
    ``clutch.tau``, ``brake.tau``, ``spring.tau``.

    Parameters
    ----------
    startTime : float
        Start time of the steps [s].
    """
    m = Model("Friction")
    m.torque = rot.Torque(use_support=True)
    m.inertia3 = rot.Inertia(J=1, phi=0.0, w=100.0)
    m.clutch = rot.Clutch(fn_max=160)
    m.inertia2 = rot.Inertia(J=0.05, phi=0.0, w=90.0)
    m.spring = rot.SpringDamper(c=160, d=1)
    m.inertia1 = rot.Inertia(J=1, phi=0.0, w=90.0)
    m.brake = rot.Brake(fn_max=1600, use_support=True)
    m.const = signals.Constant(k=1)
    m.step = signals.Step(start_time=startTime)
    m.step2 = signals.Step(height=-1, offset=1, start_time=startTime)
    m.sine = signals.Sine(amplitude=200, f=50 / math.pi)
    m.product = signals.Product()
    m.fixed = rot.Fixed()
    connect(m.torque.flange, m.inertia3.flange_a)
    connect(m.inertia3.flange_b, m.clutch.flange_a)
    connect(m.clutch.flange_b, m.inertia2.flange_a)
    connect(m.inertia2.flange_b, m.spring.flange_a)
    connect(m.spring.flange_b, m.brake.flange_a)
    connect(m.brake.flange_b, m.inertia1.flange_a)
    connect(m.sine.y, m.product.u1)
    connect(m.step2.y, m.product.u2)
    connect(m.product.y, m.torque.tau)
    connect(m.const.y, m.clutch.f_normalized)
    connect(m.step.y, m.brake.f_normalized)
    connect(m.torque.support, m.fixed.flange)
    connect(m.brake.support, m.fixed.flange)
    return with_experiment(m, stop_time=3.0, interval=1e-3)


def simple_gear_shift():
    """Rotational.Examples.SimpleGearShift: a two-speed gear shifted by a clutch and a brake.

    ``engine`` (1 kg.m2), driven by ``torqueStep`` (20 N.m from t = 0.5 s), turns the sun
    of ``idealPlanetary`` (ratio 75/50), whose carrier drives ``load`` (10 kg.m2, at rest
    at 0) against ``quadraticSpeedDependentTorque`` (-20 N.m at 100 rpm). First ``brake``
    (cgeo = 2, ``fn_max`` = 100 N, grounded) holds the ring: ratio 1/2.5. From t = 2 s
    ``ramp`` engages ``clutch`` (sun to ring, same cgeo and fn_max) in 0.1 s while
    ``feedback`` = 1 - ramp releases the brake: ratio 1.

    MSL's outputs ``wEngine`` and ``wLoad`` are ``engine.w`` and ``load.w``; its
    ``gearRatio`` is ``load.w/max(engine.w, 1e-6)``.
    """
    m = Model("SimpleGearShift")
    m.torqueStep = rot.TorqueStep(offset_torque=0, start_time=0.5, step_torque=20)
    m.engine = rot.Inertia(J=1)
    m.idealPlanetary = rot.IdealPlanetary(ratio=75 / 50)
    m.load = rot.Inertia(J=10, phi=0.0, w=0.0)
    m.quadraticSpeedDependentTorque = rot.QuadraticSpeedDependentTorque(
        w_nominal=10.471975511966, tau_nominal=-20)
    m.clutch = rot.Clutch(cgeo=2, fn_max=100, phi_rel=0.0, w_rel=0.0)
    m.brake = rot.Brake(cgeo=2, fn_max=100)
    m.feedback = signals.Feedback()
    m.const1 = signals.Constant(k=1)
    m.ramp = signals.Ramp(height=1, offset=0, start_time=2, duration=0.1)
    connect(m.torqueStep.flange, m.engine.flange_a)
    connect(m.quadraticSpeedDependentTorque.flange, m.load.flange_b)
    connect(m.feedback.y, m.brake.f_normalized)
    connect(m.engine.flange_b, m.idealPlanetary.sun)
    connect(m.idealPlanetary.sun, m.clutch.flange_a)
    connect(m.idealPlanetary.ring, m.clutch.flange_b)
    connect(m.idealPlanetary.ring, m.brake.flange_a)
    connect(m.idealPlanetary.carrier, m.load.flange_a)
    connect(m.const1.y, m.feedback.u1)
    # MSL connects feedback.u2 to clutch.f_normalized (two inputs) and ramp.y to the
    # latter; the library refuses an input-to-input connection, so ramp.y feeds both: the
    # same connection set {ramp.y, feedback.u2, clutch.f_normalized}.
    connect(m.ramp.y, m.feedback.u2)
    connect(m.ramp.y, m.clutch.f_normalized)
    return with_experiment(m, stop_time=5.0, interval=1e-2)


def pre_load():
    """Translational.Examples.PreLoad: preload of a spool using ElastoGap contacts.

    A preloaded ``spring`` (c = 2e4 N/m) sits between ``springPlateA`` and
    ``springPlateB`` (10 g each), which rest on the housing (``outerContactA`` on
    ``fixedLe``, ``outerContactB`` on ``housing``) and on the ``spool`` (150 g;
    ``innerContactA`` and ``innerContactB`` through ``rod1`` .. ``rod4``); all four
    contacts are ElastoGaps with c = 1e6 N/m, d = 250 N.s/m. A viscous ``friction``
    (d = 2500 N.s/m) acts between spool and ``fixedLe``; ``force`` applies ``sineForce``
    (150 N, 0.01 Hz) to the spool. The spool stays put while the force is below the
    preload (29.4 N) and moves with the spring beyond it, the contacts opening and closing
    in pairs (state events).
    """
    m = Model("PreLoad")
    m.innerContactA = tr.ElastoGap(c=1000e3, d=250, s_rel0=0.001)
    m.innerContactB = tr.ElastoGap(c=1000e3, d=250, s_rel0=0.001)
    m.spool = tr.Mass(L=0.19, m=0.150, s=0.01475, v=0.0)
    m.fixedLe = tr.Fixed(s0=-0.0955)
    m.springPlateA = tr.Mass(m=10e-3, L=0.002, s=-0.093, v=0.0)
    m.springPlateB = tr.Mass(m=10e-3, s=-0.06925, L=0.002, v=0.0)
    m.spring = tr.Spring(c=20e3, s_rel0=0.025)
    m.outerContactA = tr.ElastoGap(c=1000e3, d=250, s_rel0=0.0015)
    m.outerContactB = tr.ElastoGap(c=1000e3, d=250, s_rel0=0.0015)
    m.rod1 = tr.Rod(L=0.007)
    m.friction = tr.Damper(d=2500)
    m.force = tr.Force()
    m.housing = tr.Rod(L=0.0305)
    m.rod3 = tr.Rod(L=0.00575)
    m.rod4 = tr.Rod(L=0.00575)
    m.rod2 = tr.Rod(L=0.007)
    m.sineForce = signals.Sine(amplitude=150, f=0.01)
    connect(m.outerContactA.flange_b, m.springPlateA.flange_a)
    connect(m.springPlateA.flange_b, m.spring.flange_a)
    connect(m.spring.flange_b, m.springPlateB.flange_a)
    connect(m.springPlateB.flange_b, m.outerContactB.flange_a)
    connect(m.outerContactB.flange_b, m.housing.flange_b)
    connect(m.springPlateA.flange_b, m.rod1.flange_a)
    connect(m.innerContactA.flange_a, m.rod3.flange_a)
    connect(m.innerContactA.flange_b, m.rod1.flange_b)
    connect(m.rod2.flange_a, m.innerContactB.flange_a)
    connect(m.rod4.flange_b, m.innerContactB.flange_b)
    connect(m.friction.flange_b, m.rod3.flange_a)
    connect(m.rod3.flange_b, m.rod4.flange_a)
    connect(m.rod2.flange_b, m.springPlateB.flange_a)
    connect(m.spool.flange_a, m.rod4.flange_a)
    connect(m.sineForce.y, m.force.f)
    connect(m.force.flange, m.spool.flange_a)
    connect(m.outerContactA.flange_a, m.fixedLe.flange)
    connect(m.housing.flange_a, m.fixedLe.flange)
    connect(m.friction.flange_a, m.fixedLe.flange)
    return with_experiment(m, stop_time=100.0, interval=0.1)
