"""The continuous examples of Modelica.Mechanics.Translational.Examples (MSL 4.0.0).

Each builder rebuilds one example with this library: the same components under the same
instance names, the same parameters, start values and connections, so that its results
line up column by column with the MSL reference results
(``../shared/reference/msl/Translational.<Name>``, see :mod:`library.examples.msl_compare`).
The experiment is the one the reference was computed with (stop time, output interval,
tolerance 1e-6).
"""

from acausal import Model, connect
from library import signals, translational as tr

from .experiment import with_experiment

__all__ = ["sign_convention", "accelerate", "damper", "oscillator"]


def sign_convention():
    """Translational.Examples.SignConvention: one force, three equivalent wirings.

    A unit force accelerates a 1 kg mass of length 1 m from rest: pushing ``flange_a``
    (system 1), pulling ``flange_b`` (system 2), or with the force's arrow against the
    mass's (system 3). Each mass ends at ``s = 0.5`` m, ``v = 1`` m/s.

    ``force3`` has no support (MSL's ``useSupport=false``), so MSL drops its connection to
    ``fixed``; ``fixed`` stays in the model unconnected, as in the original.
    """
    m = Model("SignConvention")
    m.mass1 = tr.Mass(L=1, s=0.0, v=0.0, m=1)
    m.force1 = tr.Force()
    m.constant1 = signals.Constant(k=1)
    m.mass2 = tr.Mass(L=1, s=0.0, v=0.0, m=1)
    m.force2 = tr.Force()
    m.constant2 = signals.Constant(k=1)
    m.mass3 = tr.Mass(L=1, s=0.0, v=0.0, m=1)
    m.force3 = tr.Force(use_support=False)
    m.constant3 = signals.Constant(k=1)
    m.fixed = tr.Fixed()
    connect(m.constant1.y, m.force1.f)
    connect(m.constant2.y, m.force2.f)
    connect(m.constant3.y, m.force3.f)
    connect(m.force1.flange, m.mass1.flange_a)
    connect(m.force2.flange, m.mass2.flange_b)
    connect(m.mass3.flange_b, m.force3.flange)
    return with_experiment(m, stop_time=1.0, interval=5e-4)


def accelerate():
    """Translational.Examples.Accelerate: a mass moved by a prescribed acceleration of 1 m/s2.

    ``accelerate.s`` and ``accelerate.v`` start at 0 (fixed, as in MSL's source).
    """
    m = Model("Accelerate")
    m.accelerate = tr.Accelerate()
    m.mass = tr.Mass(L=1, m=1)
    m.constantAcc = signals.Constant(k=1)
    connect(m.accelerate.flange, m.mass.flange_a)
    connect(m.constantAcc.y, m.accelerate.a_ref)
    return with_experiment(m, stop_time=1.0, interval=5e-4)


def damper():
    """Translational.Examples.Damper: Damper vs Spring + Damper vs SpringDamper.

    Three 1 kg masses start at ``s = 3`` m with ``v = 10`` m/s towards fixed points at
    4.5 m: one through a damper (d = 25 N.s/m), one through a damper and a spring
    (c = 1 N/m, ``s_rel0`` = 1 m) in parallel, one through the equivalent SpringDamper.
    The compared signals are the relative states of the compliant elements.
    """
    m = Model("Damper")
    m.mass1 = tr.Mass(L=1, s=3.0, v=10.0, m=1)
    m.damper1 = tr.Damper(d=25)
    m.fixed1 = tr.Fixed(s0=4.5)
    m.mass2 = tr.Mass(L=1, s=3.0, v=10.0, m=1)
    m.damper2 = tr.Damper(d=25)
    m.fixed2 = tr.Fixed(s0=4.5)
    m.mass3 = tr.Mass(L=1, s=3.0, v=10.0, m=1)
    m.fixed3 = tr.Fixed(s0=4.5)
    m.spring2 = tr.Spring(s_rel0=1, c=1)
    m.springDamper3 = tr.SpringDamper(s_rel0=1, d=25, c=1)
    connect(m.mass1.flange_b, m.damper1.flange_a)
    connect(m.mass2.flange_b, m.damper2.flange_a)
    connect(m.damper2.flange_b, m.spring2.flange_b)
    connect(m.damper2.flange_a, m.spring2.flange_a)
    connect(m.mass3.flange_b, m.springDamper3.flange_a)
    connect(m.damper1.flange_b, m.fixed1.flange)
    connect(m.damper2.flange_b, m.fixed2.flange)
    connect(m.springDamper3.flange_b, m.fixed3.flange)
    return with_experiment(m, stop_time=1.0, interval=5e-4)


def oscillator():
    """Translational.Examples.Oscillator: sine-forced mass-spring(-damper) at resonance.

    Two 1 kg masses (length 1 m, at rest at ``s = -0.5`` m) hang on springs
    (c = 1e4 N/m, ``s_rel0`` = 1 m) from fixed points at 1 m and are driven by a unit sine
    force of 15.9155 Hz, the undamped resonance ``sqrt(c/m)/(2 pi)``. The second has a
    damper (d = 10 N.s/m) in parallel with its spring, which bounds its amplitude.
    """
    m = Model("Oscillator")
    m.mass1 = tr.Mass(L=1, s=-0.5, v=0.0, m=1)
    m.spring1 = tr.Spring(s_rel0=1, c=10000)
    m.fixed1 = tr.Fixed(s0=1)
    m.force1 = tr.Force()
    m.sine1 = signals.Sine(f=15.9155)
    m.mass2 = tr.Mass(L=1, s=-0.5, v=0.0, m=1)
    m.spring2 = tr.Spring(s_rel0=1, c=10000)
    m.fixed2 = tr.Fixed(s0=1)
    m.force2 = tr.Force()
    m.sine2 = signals.Sine(f=15.9155)
    m.damper1 = tr.Damper(d=10)
    connect(m.mass1.flange_b, m.spring1.flange_a)
    connect(m.spring2.flange_a, m.damper1.flange_a)
    connect(m.mass2.flange_b, m.spring2.flange_a)
    connect(m.damper1.flange_b, m.spring2.flange_b)
    connect(m.sine1.y, m.force1.f)
    connect(m.sine2.y, m.force2.f)
    connect(m.spring1.flange_b, m.fixed1.flange)
    connect(m.force2.flange, m.mass2.flange_a)
    connect(m.force1.flange, m.mass1.flange_a)
    connect(m.spring2.flange_b, m.fixed2.flange)
    return with_experiment(m, stop_time=1.0, interval=5e-4)
