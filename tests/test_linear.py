"""Linear analysis (acausal.linear) against closed forms: the seed chapter's oscillator,
a fixed-free chain's natural frequencies, a hanging mass's equilibrium."""

import numpy as np
import pytest

from acausal import (InitializationError, Model, ModelError, ParameterError, RealInput,
                     RealOutput, connect, linearize, modes, simulate, steady_state)
from library import translational as tr
from library.examples import textbook


def driven_oscillator(m=0.1, c=4.0, d=0.4):
    model = Model("driven")
    model.f = RealInput(unit="N")
    model.x = RealOutput(unit="m")
    model.fixed = tr.Fixed()
    model.spring = tr.Spring(c=c)
    model.damper = tr.Damper(d=d)
    model.mass = tr.Mass(m=m, s=0.0, v=0.0)
    model.force = tr.Force()
    model.sensor = tr.PositionSensor()
    connect(model.fixed.flange, model.spring.flange_a)
    connect(model.fixed.flange, model.damper.flange_a)
    connect(model.spring.flange_b, model.mass.flange_a)
    connect(model.damper.flange_b, model.mass.flange_a)
    connect(model.f, model.force.f)
    connect(model.force.flange, model.mass.flange_b)
    connect(model.mass.flange_b, model.sensor.flange)
    connect(model.sensor.s, model.x)
    return model


def test_the_chapter_oscillator_has_poles_minus_2_plus_minus_6j():
    lin = linearize(textbook.damped_oscillator())
    np.testing.assert_allclose(lin.poles(), [-2 - 6j, -2 + 6j], rtol=0, atol=1e-9)
    md = modes(textbook.damped_oscillator())
    np.testing.assert_allclose(md.frequencies, [np.sqrt(40.0)], rtol=1e-12)
    np.testing.assert_allclose(md.damping_ratios, [2.0 / np.sqrt(40.0)], rtol=1e-12)


def test_transfer_function_of_the_driven_oscillator():
    lin = linearize(driven_oscillator(), inputs=["f"], outputs=["x"])
    assert lin.state_names and lin.input_names == ["f"] and lin.output_names == ["x"]
    num, den = lin.transfer_function("f", "x")
    for w in (0.1, 1.0, 6.0, 20.0):
        s = 1j * w
        exact = 1.0 / (0.1 * s**2 + 0.4 * s + 4.0)
        assert abs(np.polyval(num, s) / np.polyval(den, s) / exact - 1) < 1e-9
        h = lin.frequency_response([w])[0, 0, 0]
        assert abs(h / exact - 1) < 1e-9
    assert lin.zeros("f", "x").size == 0
    sys = lin.to_scipy()
    np.testing.assert_allclose(np.sort_complex(sys.poles), lin.poles(), atol=1e-12)


def test_a_variable_as_output_and_zeros():
    """v = s' adds a zero at s = 0: v/f = s / (m s^2 + d s + c)."""
    lin = linearize(driven_oscillator(), inputs=["f"], outputs=["mass.v"])
    np.testing.assert_allclose(lin.zeros("f", "mass.v"), [0.0], atol=1e-9)
    num, den = lin.transfer_function("f", "mass.v")
    s = 2j
    assert abs(np.polyval(num, s) / np.polyval(den, s) * (0.1 * s**2 + 0.4 * s + 4) / s
               - 1) < 1e-9


def chain(n):
    """Fixed-free chain of n unit masses and unit springs."""
    model = Model("chain")
    model.fixed = tr.Fixed()
    left = model.fixed.flange
    for k in range(n):
        spring = model.add(f"spring{k}", tr.Spring(c=1.0))
        mass = model.add(f"mass{k}", tr.Mass(m=1.0, s=0.0, v=0.0))
        connect(left, spring.flange_a)
        connect(spring.flange_b, mass.flange_a)
        left = mass.flange_b
    return model


def test_chain_natural_frequencies_closed_form():
    n = 20
    exact = 2 * np.sin((2 * np.arange(1, n + 1) - 1) * np.pi / (2 * (2 * n + 1)))
    md = modes(chain(n))
    np.testing.assert_allclose(md.frequencies, exact, rtol=0, atol=1e-9)
    np.testing.assert_allclose(md.damping_ratios, 0.0, atol=1e-9)
    lowest = modes(chain(n), k=5)
    np.testing.assert_allclose(lowest.frequencies, exact[:5], rtol=0, atol=1e-9)
    # The first mode's positions: sin(j theta), j = 1..n, theta = pi / (2n + 1).
    shape = np.array([md.shapes[f"mass{j}.s"][0] for j in range(n)])
    theta = np.pi / (2 * n + 1)
    np.testing.assert_allclose(shape / shape[-1], np.sin(np.arange(1, n + 1) * theta)
                               / np.sin(n * theta), rtol=0, atol=1e-8)


def hanging_mass():
    model = Model("hanging")
    model.fixed = tr.Fixed()
    model.spring = tr.Spring(c=50.0)
    model.damper = tr.Damper(d=3.0)
    model.mass = tr.Mass(m=2.0, s=0.0, v=0.0)
    model.weight = tr.ConstantForce(f_constant=2 * 9.81)
    connect(model.fixed.flange, model.spring.flange_a)
    connect(model.fixed.flange, model.damper.flange_a)
    connect(model.spring.flange_b, model.mass.flange_a)
    connect(model.damper.flange_b, model.mass.flange_a)
    connect(model.weight.flange, model.mass.flange_b)
    return model


def test_hanging_mass_equilibrium():
    ss = steady_state(hanging_mass())
    assert abs(abs(ss["mass.s"]) / 0.3924 - 1) < 1e-9
    assert abs(ss["mass.v"]) < 1e-12
    # Linearized about it: the same oscillator, poles of 2 s^2 + 3 s + 50.
    lin = linearize(hanging_mass(), at=ss)
    np.testing.assert_allclose(lin.poles(), np.sort_complex(np.roots([2.0, 3.0, 50.0])),
                               atol=1e-9)
    # A point of a simulation: the same matrices for a linear model.
    res = simulate(hanging_mass(), stop_time=1.0, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(linearize(hanging_mass(), at=(res, 0.5)).A, lin.A, atol=1e-12)


def free_mass():
    model = Model("free")
    model.mass = tr.Mass(m=1.0, s=0.0, v=0.0)
    model.push = tr.ConstantForce(f_constant=0.0)
    connect(model.push.flange, model.mass.flange_a)
    return model


def test_rigid_body_mode_is_named_or_pinned():
    with pytest.raises(InitializationError, match="mass.s"):
        steady_state(free_mass())
    ss = steady_state(free_mass(), pin={"mass.s": 0.25})
    assert ss["mass.s"] == pytest.approx(0.25, abs=1e-12) and abs(ss["mass.v"]) < 1e-12


def test_bad_names_are_listed():
    with pytest.raises(ParameterError, match="inputs: f"):
        linearize(driven_oscillator(), inputs=["g"])
    with pytest.raises(ParameterError, match="'nosuch'.*outputs: x"):
        linearize(driven_oscillator(), outputs=["nosuch"])
    lin = linearize(driven_oscillator())
    with pytest.raises(ParameterError, match="inputs: f"):
        lin.transfer_function("u", "x")
    with pytest.raises(ParameterError, match="pin"):
        steady_state(free_mass(), pin={"mass.q": 0.0})
    with pytest.raises(ParameterError, match="inputs"):
        steady_state(driven_oscillator(), inputs={"u": 1.0})


def stick_slip(s0):
    """A block with Coulomb and viscous friction (MSL MassWithStopAndFriction) on a spring
    to a fixed point, released at rest from s0."""
    m = Model("stick_slip")
    m.fixed = tr.Fixed(s0=0.0)
    m.spring = tr.Spring(c=100.0, s_rel0=0.0)
    m.block = tr.MassWithStopAndFriction(m=2.0, s=s0, v=0.0, L=0.0, smin=-10, smax=10,
                                         F_prop=0.5, F_Coulomb=1.0, F_Stribeck=0.0, fexp=2.0)
    connect(m.fixed.flange, m.spring.flange_a)
    connect(m.spring.flange_b, m.block.flange_a)
    return m


def test_hybrid_model_linearizes_in_its_active_modes():
    # Stuck (spring force 0.1 N < F_Coulomb = 1 N): the block's equation is a = 0.
    lin = linearize(stick_slip(0.001))
    assert lin.modes["block.locked"] == 1.0 and lin.modes["block.mode"] == 0.0
    np.testing.assert_array_equal(lin.A, [[0.0, 1.0], [0.0, 0.0]])
    assert "block.locked=1" in repr(lin)
    # Sliding backward (10 N > 1 N): m a = -c s - F_prop v + F_Coulomb, so
    # A = [[0, 1], [-c/m, -F_prop/m]] exactly.
    res = simulate(stick_slip(0.1), stop_time=0.2, interval=1e-3)
    assert res["block.v"][np.searchsorted(res.time, 0.05)] < -0.1
    lin = linearize(stick_slip(0.1), at=(res, 0.05))
    assert lin.modes["block.mode"] == -1.0 and lin.modes["block.locked"] == 0.0
    np.testing.assert_allclose(lin.A, [[0.0, 1.0], [-50.0, -0.25]], rtol=0, atol=1e-12)
    # modes() takes the same point: a damped oscillator while sliding.
    md = modes(stick_slip(0.1), at=(res, 0.05))
    assert md.frequencies[0] == pytest.approx(np.sqrt(50.0), rel=1e-12)


def test_hybrid_steady_state_is_refused_by_name():
    with pytest.raises(ModelError, match="steady_state of hybrid models.*linearize"):
        steady_state(stick_slip(0.001))


def test_bode_plot(tmp_path):
    import matplotlib
    matplotlib.use("Agg")
    lin = linearize(driven_oscillator(), inputs=["f"], outputs=["x"])
    mag, phase = lin.bode()
    line = mag.get_lines()[0]
    w, db = line.get_data()
    k = np.argmin(np.abs(w - 1e-2))
    assert abs(db[k] - 20 * np.log10(1 / 4.0)) < 1e-3   # static gain 1/c
    assert phase.get_lines()[0].get_data()[1][-1] == pytest.approx(-180.0, abs=1.0)
    mag.figure.savefig(tmp_path / "bode.png")
    assert (tmp_path / "bode.png").stat().st_size > 5000
