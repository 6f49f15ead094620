"""tr.Move and rot.Move (MSL Sources.Move): a flange driven by position, speed and
acceleration signals; the force (torque) on it is m*a (J*a) of the given acceleration."""

import math

import casadi as ca
import numpy as np
import pytest

from acausal import Model, RealInput, connect, simulate
from library import rotational as rot, signals, translational as tr

AMPLITUDE, FREQUENCY, MASS = 0.3, 0.5, 2.5
W = 2 * math.pi * FREQUENCY
RUN = dict(stop_time=2.0, interval=0.01, rtol=1e-10, atol=1e-12)


def with_blocks(domain):
    """Move driven by Sine blocks: u1 = A sin(wt), u2 = A w cos(wt), u3 = -A w^2 sin(wt)."""
    m = Model("move_blocks")
    m.q = signals.Sine(amplitude=AMPLITUDE, f=FREQUENCY)
    m.qd = signals.Sine(amplitude=AMPLITUDE * W, f=FREQUENCY, phase=math.pi / 2)
    m.qdd = signals.Sine(amplitude=AMPLITUDE * W**2, f=FREQUENCY, phase=math.pi)
    m.move = domain.Move()
    m.body = tr.Mass(m=MASS) if domain is tr else rot.Inertia(J=MASS)
    for name, port in (("q", m.move.u1), ("qd", m.move.u2), ("qdd", m.move.u3)):
        connect(getattr(m, name).y, port)
    connect(m.move.flange, m.body.flange_a)
    return m


class WithInputs(Model):
    """Move driven by the top-level inputs s, v, a."""

    def __init__(self, domain):
        super().__init__("move_inputs")
        self.s, self.v, self.a = RealInput(), RealInput(), RealInput()
        self.move = domain.Move()
        self.body = tr.Mass(m=MASS) if domain is tr else rot.Inertia(J=MASS)
        connect(self.s, self.move.u1)
        connect(self.v, self.move.u2)
        connect(self.a, self.move.u3)
        connect(self.move.flange, self.body.flange_a)


def names(domain):
    return (("body.s", "body.v", "body.a", "move.flange.f") if domain is tr else
            ("body.phi", "body.w", "body.a", "move.flange.tau"))


@pytest.mark.parametrize("domain", [tr, rot], ids=["translational", "rotational"])
def test_move_from_blocks_follows_the_trajectory_and_the_force_is_m_times_a(domain):
    res = simulate(with_blocks(domain), **RUN)
    t = res.time
    pos, vel, acc, cut = names(domain)
    np.testing.assert_allclose(res[pos], AMPLITUDE * np.sin(W * t), rtol=0, atol=1e-12)
    np.testing.assert_allclose(res[vel], AMPLITUDE * W * np.cos(W * t), rtol=0, atol=1e-12)
    np.testing.assert_allclose(res[acc], -AMPLITUDE * W**2 * np.sin(W * t), rtol=0, atol=1e-12)
    # The body pulls on the Move's flange with -m*a (cut force into the flange).
    np.testing.assert_allclose(res[cut], MASS * AMPLITUDE * W**2 * np.sin(W * t), rtol=0,
                               atol=1e-11)


@pytest.mark.parametrize("domain", [tr, rot], ids=["translational", "rotational"])
def test_move_from_top_level_inputs_takes_u2_and_u3_as_the_derivatives(domain):
    inputs = {"s": lambda t: AMPLITUDE * ca.sin(W * t),
              "v": lambda t: AMPLITUDE * W * ca.cos(W * t),
              "a": lambda t: -AMPLITUDE * W**2 * ca.sin(W * t)}
    res = simulate(WithInputs(domain), inputs=inputs, **RUN)
    t = res.time
    pos, vel, acc, cut = names(domain)
    np.testing.assert_allclose(res[pos], AMPLITUDE * np.sin(W * t), rtol=0, atol=1e-12)
    np.testing.assert_allclose(res[vel], AMPLITUDE * W * np.cos(W * t), rtol=0, atol=1e-12)
    np.testing.assert_allclose(res[cut], MASS * AMPLITUDE * W**2 * np.sin(W * t), rtol=0,
                               atol=1e-11)


def test_move_with_inconsistent_inputs_uses_the_given_speed_and_acceleration():
    """MSL's documented use: the position given, speed and acceleration set to zero, to get
    the position-dependent terms only: the body sits at u1 and needs no force."""
    inputs = {"s": lambda t: 0.1 + t, "v": 0.0, "a": 0.0}
    res = simulate(WithInputs(tr), inputs=inputs, **RUN)
    np.testing.assert_allclose(res["body.s"], 0.1 + res.time, rtol=0, atol=1e-12)
    np.testing.assert_allclose(res["body.v"], 0.0, rtol=0, atol=1e-12)
    np.testing.assert_allclose(res["move.flange.f"], 0.0, rtol=0, atol=1e-12)


def test_move_with_support_puts_the_reaction_on_the_support():
    model = Model("supported")
    model.q = signals.Ramp(height=1.0, duration=1.0)      # s = t on [0, 1]
    model.qd = signals.Constant(k=1.0)
    model.qdd = signals.Constant(k=0.0)
    model.move = tr.Move(use_support=True)
    model.body = tr.Mass(m=MASS)
    model.ground = tr.Fixed(s0=0.25)
    connect(model.q.y, model.move.u1)
    connect(model.qd.y, model.move.u2)
    connect(model.qdd.y, model.move.u3)
    connect(model.move.flange, model.body.flange_a)
    connect(model.move.support, model.ground.flange)
    res = simulate(model, stop_time=0.5, interval=0.01, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(res["body.s"], 0.25 + res.time, rtol=0, atol=1e-12)
    np.testing.assert_allclose(res["move.s"], res.time, rtol=0, atol=1e-12)
    assert model.move.u1.unit == "m" and model.move.u3.unit == "m/s2"
