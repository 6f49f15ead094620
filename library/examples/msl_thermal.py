"""The heat-loss examples of Modelica.Mechanics (MSL 4.0.0): mechanical losses sent through
the elements' heat ports (``useHeatPort=true``) into a thermal network.

Rebuilt one-to-one from their Modelica source (instance names, parameters, start values,
connections); the experiment is the one of the source's annotation. The first law judges
them: the heat stored in the capacitors plus the heat sent to the fixed temperatures equals
the elements' ``lossPower`` integrated over time.
"""

from acausal import Model, connect
from library import rotational as rot, signals, thermal as th, translational as tr

from .experiment import with_experiment

__all__ = ["translational_heat_losses", "rotational_heat_losses",
           "translational_eddy_current_brake", "rotational_eddy_current_brake",
           "ALPHA20_COPPER"]

#: Temperature coefficient of copper at 20 degC [1/K]
#: (Modelica.Electrical.Machines.Thermal.Constants.alpha20Copper).
ALPHA20_COPPER = 3.920e-3


def translational_heat_losses():
    """Translational.Examples.HeatLosses: the heat ports of a translational train.

    ``force`` (``sine1``: 20 N at 1 Hz) pushes ``mass1`` (1 kg, L = 0.1 m, held back by
    ``damper`` and, in contact from the start, by ``elastoGap`` against ``fixed2``), which
    drives through ``springDamper`` ``mass2``, ``supportFriction``, ``spring``, ``mass3``,
    ``brake`` (engaged by ``sine2``: 10 at 2 Hz, free while it is negative),
    ``springDamper1`` and ``massWithStopAndFriction`` (stops at 0 and 0.4 m). Every lossy
    element has its heat port on ``convection.solid``; ``convection`` (``Gc`` = ``const`` =
    20 W/K) passes the heat to ``TAmbient`` (25 degC), so the total heat flow of the train
    is ``convection.fluid.Q_flow`` (MSL's documentation).
    """
    m = Model("HeatLosses")
    m.mass1 = tr.Mass(m=1, s=0.0, L=0.1, v=0.0)
    m.springDamper = tr.SpringDamper(s_rel=0.0, v_rel=0.0, c=100, d=10, use_heat_port=True)
    m.damper = tr.Damper(d=10, use_heat_port=True)
    m.elastoGap = tr.ElastoGap(c=100, d=20, s_rel0=-0.02, use_heat_port=True)
    m.fixed1 = tr.Fixed()
    m.force = tr.Force()
    m.sine1 = signals.Sine(f=1, amplitude=20)
    m.mass2 = tr.Mass(m=1, L=0.1)
    m.supportFriction = tr.SupportFriction(use_heat_port=True)
    m.spring = tr.Spring(c=100, s_rel=0.0)
    m.mass3 = tr.Mass(m=1, L=0.1, v=0.0)
    m.brake = tr.Brake(fn_max=10, use_heat_port=True)
    m.sine2 = signals.Sine(amplitude=10, f=2)
    m.massWithStopAndFriction = tr.MassWithStopAndFriction(
        L=0.1, m=1, F_prop=0.5, F_Coulomb=1, F_Stribeck=2, fexp=2, smin=0, smax=0.4, v=0.0,
        use_heat_port=True)
    m.convection = th.Convection()
    m.const = signals.Constant(k=20)
    m.TAmbient = th.celsius.FixedTemperature(T=25)
    m.fixed2 = tr.Fixed()
    m.springDamper1 = tr.SpringDamper(c=10000, d=1000, use_heat_port=True, s_rel=0.0)
    connect(m.mass1.flange_b, m.springDamper.flange_a)
    connect(m.sine1.y, m.force.f)
    connect(m.force.flange, m.mass1.flange_a)
    connect(m.mass1.flange_a, m.damper.flange_a)
    connect(m.damper.flange_b, m.fixed1.flange)
    connect(m.springDamper.flange_b, m.mass2.flange_a)
    connect(m.mass2.flange_b, m.supportFriction.flange_a)
    connect(m.supportFriction.flange_b, m.spring.flange_a)
    connect(m.spring.flange_b, m.mass3.flange_a)
    connect(m.mass3.flange_b, m.brake.flange_a)
    connect(m.sine2.y, m.brake.f_normalized)
    connect(m.elastoGap.flange_b, m.mass1.flange_a)
    connect(m.const.y, m.convection.Gc)
    connect(m.TAmbient.port, m.convection.fluid)
    connect(m.elastoGap.flange_a, m.fixed2.flange)
    connect(m.elastoGap.heatPort, m.convection.solid)
    connect(m.damper.heatPort, m.convection.solid)
    connect(m.springDamper.heatPort, m.convection.solid)
    connect(m.supportFriction.heatPort, m.convection.solid)
    connect(m.brake.heatPort, m.convection.solid)
    connect(m.massWithStopAndFriction.heatPort, m.convection.solid)
    connect(m.brake.flange_b, m.springDamper1.flange_a)
    connect(m.springDamper1.flange_b, m.massWithStopAndFriction.flange_a)
    connect(m.springDamper1.heatPort, m.convection.solid)
    return with_experiment(m, stop_time=2.0, interval=1e-3)


def rotational_heat_losses():
    """Rotational.Examples.HeatLosses: the heat ports of a drive train.

    ``torque`` (``sine``: 20 N.m at 5 Hz) drives ``inertia1`` (2 kg.m2, held by
    ``damper`` to ``fixed``), then through ``springDamper`` ``inertia2``,
    ``elastoBacklash`` (1 mrad), ``inertia3``, ``bearingFriction``, ``spring3``,
    ``inertia4``, ``lossyGear`` (ratio 2, mesh efficiency 0.8 falling to 0.7 at 1 rad/s,
    bearing friction 1 to 2 N.m), ``clutch``, ``inertia5``, ``oneWayClutch``, ``inertia6``
    and ``brake``; ``sine2`` (1 at 0.2 Hz) engages clutch, one-way clutch and brake. Every
    lossy element has its heat port on ``convection.solid``; ``convection`` (``Gc`` =
    ``const`` = 20 W/K) passes the heat to ``TAmbient`` (25 degC), so the total heat flow
    of the drive train is ``convection.fluid.Q_flow`` (MSL's documentation).

    ``oneWayClutch``'s ``startForward(fixed=true)`` and ``stuck(fixed=true)`` with MSL's
    start false are the library element's Discrete start values (pre() = 0 at the
    initialization).
    """
    m = Model("HeatLosses")
    m.sine = signals.Sine(f=5, amplitude=20)
    m.torque = rot.Torque()
    m.inertia1 = rot.Inertia(J=2, phi=0.0, w=0.0)
    m.damper = rot.Damper(use_heat_port=True, d=10)
    m.fixed = rot.Fixed()
    m.convection = th.Convection()
    m.TAmbient = th.celsius.FixedTemperature(T=25)
    m.const = signals.Constant(k=20)
    m.springDamper = rot.SpringDamper(c=1e4, d=20, use_heat_port=True)
    m.inertia2 = rot.Inertia(J=2, phi=0.0, w=0.0)
    m.elastoBacklash = rot.ElastoBacklash(c=1e5, d=100, use_heat_port=True, b=0.001)
    m.inertia3 = rot.Inertia(J=2, phi=0.0, w=0.0)
    m.bearingFriction = rot.BearingFriction(use_heat_port=True)
    m.spring3 = rot.Spring(c=1e4)
    m.inertia4 = rot.Inertia(J=2, phi=0.0, w=0.0)
    m.lossyGear = rot.LossyGear(ratio=2, loss_table=[[0, 0.8, 0.8, 1, 1], [1, 0.7, 0.7, 2, 2]],
                                use_heat_port=True)
    m.clutch = rot.Clutch(use_heat_port=True, fn_max=10, phi_rel=0.0, w_rel=0.0)
    m.inertia5 = rot.Inertia(J=2)
    m.sine2 = signals.Sine(f=0.2, amplitude=1)
    m.inertia6 = rot.Inertia(J=2)
    m.oneWayClutch = rot.OneWayClutch(phi_rel=0.0, w_rel=0.0, fn_max=1, use_heat_port=True)
    m.brake = rot.Brake(fn_max=2, use_heat_port=True)
    connect(m.sine.y, m.torque.tau)
    connect(m.torque.flange, m.inertia1.flange_a)
    connect(m.inertia1.flange_b, m.damper.flange_b)
    connect(m.damper.flange_a, m.fixed.flange)
    connect(m.damper.heatPort, m.convection.solid)
    connect(m.TAmbient.port, m.convection.fluid)
    connect(m.const.y, m.convection.Gc)
    connect(m.inertia1.flange_b, m.springDamper.flange_a)
    connect(m.springDamper.heatPort, m.convection.solid)
    connect(m.springDamper.flange_b, m.inertia2.flange_a)
    connect(m.elastoBacklash.flange_a, m.inertia2.flange_b)
    connect(m.elastoBacklash.heatPort, m.convection.solid)
    connect(m.elastoBacklash.flange_b, m.inertia3.flange_a)
    connect(m.inertia3.flange_b, m.bearingFriction.flange_a)
    connect(m.convection.solid, m.bearingFriction.heatPort)
    connect(m.spring3.flange_b, m.inertia4.flange_a)
    connect(m.bearingFriction.flange_b, m.spring3.flange_a)
    connect(m.inertia4.flange_b, m.lossyGear.flange_a)
    connect(m.lossyGear.heatPort, m.convection.solid)
    connect(m.lossyGear.flange_b, m.clutch.flange_a)
    connect(m.clutch.heatPort, m.convection.solid)
    connect(m.clutch.flange_b, m.inertia5.flange_a)
    connect(m.sine2.y, m.clutch.f_normalized)
    connect(m.inertia5.flange_b, m.oneWayClutch.flange_a)
    connect(m.oneWayClutch.flange_b, m.inertia6.flange_a)
    connect(m.sine2.y, m.oneWayClutch.f_normalized)
    connect(m.inertia6.flange_b, m.brake.flange_a)
    connect(m.sine2.y, m.brake.f_normalized)
    connect(m.oneWayClutch.heatPort, m.convection.solid)
    connect(m.brake.heatPort, m.convection.solid)
    return with_experiment(m, stop_time=1.0, interval=1e-4)


def _excitation_ramp(m, brake):
    """MSL 4.1's excitation: 0, then a ramp to 1 from 0.1 s to 0.2 s."""
    m.ramp = signals.Ramp(height=1, duration=0.1, offset=0, start_time=0.1)
    connect(m.ramp.y, brake.excitation)


def translational_eddy_current_brake(excitation_ramp=False):
    """Translational.Examples.EddyCurrentBrake: an eddy current brake stops a moving mass.

    ``mass`` (1 kg, starting at 20 m/s) is braked by ``eddyCurrentForce`` (``f_nominal``
    = 100 N at ``v_nominal`` = 10 m/s and TRef = 20 degC, copper's temperature
    coefficient); its losses heat ``heatCapacitor`` (C = 1 J/K, from 293.15 K), adiabatic
    during the short braking (MSL's documentation): the kinetic energy becomes heat, and as
    the brake heats its nominal speed rises.

    Parameters
    ----------
    excitation_ramp : bool
        MSL 4.1's version: the excitation is the input ``excitation``, driven by ``ramp``
        (0 until 0.1 s, 1 from 0.2 s). MSL 4.0.0 (the default) has a constant excitation 1.
    """
    m = Model("EddyCurrentBrake")
    m.eddyCurrentForce = tr.EddyCurrentForce(
        use_excitation_input=excitation_ramp, f_nominal=100, v_nominal=10, use_heat_port=True,
        TRef=293.15, alpha20=ALPHA20_COPPER)
    m.mass = tr.Mass(m=1, s=0.0, v=20.0)
    m.heatCapacitor = th.HeatCapacitor(C=1, T=293.15)
    connect(m.eddyCurrentForce.flange, m.mass.flange_a)
    connect(m.eddyCurrentForce.heatPort, m.heatCapacitor.port)
    if excitation_ramp:
        _excitation_ramp(m, m.eddyCurrentForce)
    return with_experiment(m, stop_time=1.0, interval=1e-3)


def rotational_eddy_current_brake(excitation_ramp=False):
    """Rotational.Examples.EddyCurrentBrake: an eddy current brake stops a rotating inertia.

    ``inertia`` (1 kg.m2, starting at 20 rad/s) is braked by ``eddyCurrentTorque``
    (``tau_nominal`` = 100 N.m at ``w_nominal`` = 10 rad/s and TRef = 20 degC, copper's
    temperature coefficient, no support); its losses heat ``heatCapacitor`` (C = 1 J/K,
    from 293.15 K), adiabatic during the short braking (MSL's documentation).

    Parameters
    ----------
    excitation_ramp : bool
        MSL 4.1's version: the excitation is the input ``excitation``, driven by ``ramp``
        (0 until 0.1 s, 1 from 0.2 s). MSL 4.0.0 (the default) has a constant excitation 1.
    """
    m = Model("EddyCurrentBrake")
    m.eddyCurrentTorque = rot.EddyCurrentTorque(
        use_excitation_input=excitation_ramp, tau_nominal=100, w_nominal=10,
        use_support=False, alpha20=ALPHA20_COPPER, TRef=293.15, use_heat_port=True)
    m.inertia = rot.Inertia(phi=0.0, J=1, w=20.0)
    m.heatCapacitor = th.HeatCapacitor(C=1, T=293.15)
    connect(m.eddyCurrentTorque.flange, m.inertia.flange_a)
    connect(m.eddyCurrentTorque.heatPort, m.heatCapacitor.port)
    if excitation_ramp:
        _excitation_ramp(m, m.eddyCurrentTorque)
    return with_experiment(m, stop_time=1.0, interval=1e-3)
