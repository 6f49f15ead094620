"""Small friction models shared by the hybrid tests (native and FMU): each once looped
forever at one instant or failed before the event iteration solved its mixed system."""

from acausal import Model, connect
from library import rotational as rot
from library import signals

__all__ = ["clutch", "brake_release", "bearings", "lossy_gear"]


def clutch(J2=1.0, w2=-1.0):
    """An engaged clutch between inertia1 (1 kg.m2, at rest) and inertia2 (J2 at w2): it
    slides until the relative speed reaches 0 and locks for good."""
    m = Model("clutch_lock")
    m.inertia1 = rot.Inertia(J=1, phi=0.0, w=0.0)
    m.clutch = rot.Clutch(fn_max=10)
    m.inertia2 = rot.Inertia(J=J2, phi=0.0, w=w2)
    m.engage = signals.Constant(k=1)
    connect(m.inertia1.flange_b, m.clutch.flange_a)
    connect(m.clutch.flange_b, m.inertia2.flange_a)
    connect(m.engage.y, m.clutch.f_normalized)
    return m


def brake_release():
    """An inertia braked to rest before the Step releases the brake at 0.163 s."""
    m = Model("brake_release")
    m.inertia = rot.Inertia(J=0.1907, phi=0.024, w=1.67)
    m.brake = rot.Brake(fn_max=28.89, cgeo=1.259, mu_pos=[[0.0, 0.756]])
    m.step = signals.Step(height=-1.0, offset=1.0, start_time=0.163)
    connect(m.inertia.flange_b, m.brake.flange_a)
    connect(m.step.y, m.brake.f_normalized)
    return m


def bearings():
    """Two bearing frictions coupled by a pre-loaded spring, the first driven by -1.539
    N.m: they slide, stick and end stuck in a static equilibrium."""
    m = Model("bearings")
    m.i1 = rot.Inertia(J=1.604, phi=0.0557, w=0.189)
    m.i2 = rot.Inertia(J=0.1994, phi=-0.00476, w=0.0)
    m.spring = rot.Spring(c=75.56, phi_rel0=-0.00518)
    m.f1 = rot.BearingFriction(tau_pos=[[0, 1.336]])
    m.f2 = rot.BearingFriction(tau_pos=[[0, 1.881]])
    m.tau = rot.ConstantTorque(tau_constant=-1.539)
    connect(m.i1.flange_b, m.spring.flange_a)
    connect(m.spring.flange_b, m.i2.flange_a)
    connect(m.f1.flange_a, m.i1.flange_a)
    connect(m.f2.flange_a, m.i2.flange_b)
    connect(m.tau.flange, m.i1.flange_a)
    return m


def lossy_gear():
    """A speed-dependent loss table (eta and bearing friction interpolated in w_a [rad/s])
    whose losses exceed the 1 N.m drive: it rolls from w_a = 1 and sticks at 1.73 s. The
    initial system divides by eta at its guess 0."""
    m = Model("lossy")
    m.i1 = rot.Inertia(J=1, phi=0.0, w=1.0)
    m.gear = rot.LossyGear(ratio=2, loss_table=[[0, 0.8, 0.8, 1, 1], [1, 0.7, 0.7, 2, 2]])
    m.i2 = rot.Inertia(J=1, phi=0.0)
    m.tau = rot.ConstantTorque(tau_constant=1.0)
    connect(m.i1.flange_b, m.gear.flange_a)
    connect(m.gear.flange_b, m.i2.flange_a)
    connect(m.tau.flange, m.i1.flange_a)
    return m
