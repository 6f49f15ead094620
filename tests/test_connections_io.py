"""Signal connections Modelica allows (spec 9.3): an input of a composite driving inputs of
its parts, one output driving several inputs, inputs of siblings sharing a connection set
that one signal drives; and the sets it refuses (no driver, two drivers, two outputs)."""

import math

import numpy as np
import pytest

from acausal import Component, Model, RealInput, connect, simulate
from acausal.errors import ConnectError
from library import signals, translational as tr

AMPLITUDE, FREQUENCY = 3.0, 1.0
RUN = dict(stop_time=1.5, interval=1e-2, rtol=1e-10, atol=1e-12)


class Driven(Component):
    """A force on a mass, commanded through the composite's own input ``u``."""

    def __init__(self, mass=2.0, **kwargs):
        super().__init__(**kwargs)
        self.u = RealInput("Force command", unit="N")
        self.force = tr.Force()
        self.mass = tr.Mass(m=mass, s=0.0, v=0.0)
        connect(self.u, self.force.f)
        connect(self.force.flange, self.mass.flange_a)


class Outer(Component):
    """Two levels: the outer input drives the input of a Driven inside."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.u = RealInput("Force command", unit="N")
        self.inner = Driven()
        connect(self.u, self.inner.u)


def sine_position(t, m):
    """Position of a mass m from rest under F = A sin(w t)."""
    w = 2 * math.pi * FREQUENCY
    return AMPLITUDE / (m * w) * (t - np.sin(w * t) / w)


def direct():
    m = Model("direct")
    m.sine = signals.Sine(amplitude=AMPLITUDE, f=FREQUENCY)
    m.force = tr.Force()
    m.mass = tr.Mass(m=2.0, s=0.0, v=0.0)
    connect(m.sine.y, m.force.f)
    connect(m.force.flange, m.mass.flange_a)
    return simulate(m, **RUN)


def test_an_input_of_a_composite_drives_the_input_of_its_part_as_a_direct_connection():
    reference = direct()
    m = Model("nested")
    m.sine = signals.Sine(amplitude=AMPLITUDE, f=FREQUENCY)
    m.outer = Outer()
    connect(m.sine.y, m.outer.u)
    res = simulate(m, **RUN)
    np.testing.assert_allclose(res["outer.inner.mass.s"], reference["mass.s"],
                               rtol=0, atol=1e-12)
    np.testing.assert_allclose(res["outer.inner.u"], res["sine.y"], rtol=0, atol=1e-12)
    np.testing.assert_allclose(res["outer.u"], res["sine.y"], rtol=0, atol=1e-12)
    np.testing.assert_allclose(reference["mass.s"], sine_position(reference.time, 2.0),
                               rtol=1e-7, atol=1e-9)


def test_a_top_level_input_drives_inputs_of_two_sub_models():
    class Top(Model):
        def __init__(self):
            super().__init__("top")
            self.u = RealInput("Force command", unit="N")
            self.a = Driven(mass=1.0)
            self.b = Driven(mass=4.0)
            connect(self.u, self.a.u)
            connect(self.u, self.b.u)

    res = simulate(Top(), inputs={"u": 2.0}, **RUN)
    t = res.time
    np.testing.assert_allclose(res["a.mass.s"], 2.0 / 1.0 * t**2 / 2, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(res["b.mass.s"], 2.0 / 4.0 * t**2 / 2, rtol=1e-9, atol=1e-12)


def fan_out(siblings):
    """One sine driving the force inputs of two masses: from the output to each input, or
    to the first input and from there to the second (inputs of siblings in one set)."""
    m = Model("fan")
    m.sine = signals.Sine(amplitude=AMPLITUDE, f=FREQUENCY)
    m.f1, m.f2 = tr.Force(), tr.Force()
    m.m1, m.m2 = tr.Mass(m=1.0, s=0.0, v=0.0), tr.Mass(m=2.0, s=0.0, v=0.0)
    connect(m.sine.y, m.f1.f)
    connect(m.f1.f if siblings else m.sine.y, m.f2.f)
    connect(m.f1.flange, m.m1.flange_a)
    connect(m.f2.flange, m.m2.flange_a)
    return simulate(m, **RUN)


def test_one_output_drives_several_inputs():
    res = fan_out(siblings=False)
    for name, mass in (("m1.s", 1.0), ("m2.s", 2.0)):
        np.testing.assert_allclose(res[name], sine_position(res.time, mass), rtol=1e-7,
                                   atol=1e-9)


def test_inputs_of_siblings_in_one_driven_set_equal_the_fan_out():
    fan, chained = fan_out(siblings=False), fan_out(siblings=True)
    for name in ("m1.s", "m2.s", "f2.f"):
        np.testing.assert_allclose(chained[name], fan[name], rtol=0, atol=1e-12)


def test_a_set_of_inputs_without_a_driver_is_refused_naming_them():
    m = Model("undriven")
    m.f1, m.f2 = tr.Force(), tr.Force()
    m.m1, m.m2 = tr.Mass(m=1.0), tr.Mass(m=1.0)
    connect(m.f1.f, m.f2.f)
    connect(m.f1.flange, m.m1.flange_a)
    connect(m.f2.flange, m.m2.flange_a)
    with pytest.raises(ConnectError, match=r"connect\(f1\.f, f2\.f\).*no signal drives"):
        simulate(m, stop_time=0.1)


def test_two_drivers_and_two_sibling_outputs_are_refused():
    m = Model("two")
    m.a, m.b = signals.Constant(k=1.0), signals.Constant(k=2.0)
    with pytest.raises(ConnectError, match="a.y to b.y: both are signal outputs"):
        connect(m.a.y, m.b.y)
    m.f1, m.f2 = tr.Force(), tr.Force()
    m.m1, m.m2 = tr.Mass(m=1.0), tr.Mass(m=1.0)
    connect(m.a.y, m.f1.f)
    connect(m.b.y, m.f2.f)
    connect(m.f1.f, m.f2.f)   # joins the two driven sets
    connect(m.f1.flange, m.m1.flange_a)
    connect(m.f2.flange, m.m2.flange_a)
    with pytest.raises(ConnectError, match=r"more than one signal drives .*\(a\.y, b\.y\)"):
        simulate(m, stop_time=0.1)
