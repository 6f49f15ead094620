"""start(value, fixed=, nominal=): the per-instance modifier of a variable."""

import numpy as np
import pytest

from acausal import Model, ParameterError, connect, simulate, start
from acausal.reduced import reduced_model
from library import translational as tr

AMPLITUDE = 1e-7    # m: far below the absolute tolerance's unit scale


def tiny_oscillator(nominal=None):
    m = Model("tiny")
    m.fixed = tr.Fixed()
    m.spring = tr.Spring(c=4.0)
    m.mass = tr.Mass(m=1.0, s=start(AMPLITUDE, fixed=True, nominal=nominal),
                     v=start(0.0, fixed=True, nominal=nominal and 2 * nominal))
    connect(m.fixed.flange, m.spring.flange_a)
    connect(m.spring.flange_b, m.mass.flange_a)
    return m


def _error(model):
    res = simulate(model, stop_time=5.0, interval=0.01, rtol=1e-8, atol=1e-8)
    exact = AMPLITUDE * np.cos(2.0 * res.time)      # omega = sqrt(c/m) = 2
    return np.max(np.abs(res["mass.s"] - exact)) / AMPLITUDE


def test_nominal_scales_the_state_tolerance():
    rm = reduced_model(tiny_oscillator(nominal=1e-7))
    assert rm.info["mass.s"].nominal == pytest.approx(1e-7)
    scaled, unscaled = _error(tiny_oscillator(1e-7)), _error(tiny_oscillator())
    # atol 1e-8 on a 1e-7 m motion resolves it to ~10 %; scaled by the nominal to ~rtol.
    assert scaled < 1e-5
    assert unscaled > 100 * scaled


def test_modifier_keeps_the_declared_start_when_only_nominal_is_given():
    sd = tr.SpringDamper(c=1.0, d=1.0, v_rel=start(nominal=1e-3))
    q = sd._quantities["v_rel"]
    assert (q.value, q.fixed, q.nominal) == (0.0, False, 1e-3)


@pytest.mark.parametrize("bad", [0.0, -1.0, float("nan")])
def test_invalid_nominal_is_named(bad):
    with pytest.raises(ParameterError, match="nominal of SpringDamper.v_rel"):
        tr.SpringDamper(c=1.0, d=1.0, v_rel=start(nominal=bad))


def test_state_select_modifier_is_checked():
    with pytest.raises(ParameterError, match="state_select of SpringDamper.s_rel"):
        tr.SpringDamper(c=1.0, d=1.0, s_rel=start(state_select="sometimes"))


def _square(state_select=None):
    """Four masses in a square of spring-dampers (a closed loop of relative positions)."""
    from acausal import StateSelect
    m = Model("square")
    m.wall = tr.Fixed()
    masses = [m.add(f"mass{i}", tr.Mass(m=1.0, s=0.0, v=0.0)) for i in range(4)]
    links = [(m.wall.flange, masses[0]), (masses[0].flange_b, masses[1]),
             (masses[1].flange_b, masses[2]), (masses[2].flange_b, masses[3]),
             (masses[3].flange_b, masses[0])]
    for k, (flange, mass) in enumerate(links):
        options = {} if state_select is None else {"state_select": StateSelect[state_select]}
        link = m.add(f"link{k}", tr.SpringDamper(c=10.0, d=1.0, **options))
        connect(flange, link.flange_a)
        connect(link.flange_b, mass.flange_a)
    return m


def test_state_select_option_of_relative_states():
    """MSL's stateSelect of SpringDamper: prefer (default) keeps relative positions as
    states where the loop allows; avoid lets the masses' absolute positions be the states."""
    prefer = reduced_model(_square()).state_names
    avoid = reduced_model(_square("avoid")).state_names
    assert sum(n.endswith(".s_rel") for n in prefer) == 4
    assert sorted(avoid) == sorted([f"mass{i}.{q}" for i in range(4) for q in "sv"])
