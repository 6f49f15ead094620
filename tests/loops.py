"""Nonlinear algebraic loops shared by the tests: a massless node between a nonlinear
element and a force that a separate oscillator drives."""

import casadi as ca

from acausal import Model, Parameter, connect
from library import signals
from library import translational as tr
from library.translational.interfaces import PartialCompliant

__all__ = ["SaturatingSpring", "pushed_node"]


class SaturatingSpring(PartialCompliant):
    """A spring whose force saturates: ``f = f_max tanh(s_rel / s_sat)``."""

    f_max = Parameter(1.0, unit="N", min=0.0, description="Largest force")
    s_sat = Parameter(0.1, unit="m", min=0.0, description="Stretch scale of the saturation")

    def equations(self):
        return super().equations() + [
            self.f == self.f_max * ca.tanh(self.s_rel / self.s_sat)]


def pushed_node(name, element, push, mass, k):
    """A node held to a wall by ``element`` and pushed by ``push`` with k times the
    position of ``mass``, which oscillates on a unit spring (the loop's known s(t))."""
    m = Model(name)
    m.wall = tr.Fixed()
    m.element = element
    m.push = push
    m.spring = tr.Spring(c=1.0)
    m.mass = mass
    m.sensor = tr.PositionSensor()
    m.gain = signals.Gain(k=k)
    connect(m.wall.flange, m.element.flange_a)
    connect(m.element.flange_b, m.push.flange)
    connect(m.wall.flange, m.spring.flange_a)
    connect(m.spring.flange_b, m.mass.flange_a)
    connect(m.mass.flange_b, m.sensor.flange)
    connect(m.sensor.s, m.gain.u)
    connect(m.gain.y, m.push.f)
    return m
