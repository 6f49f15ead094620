"""The fast paths of flatten, units and alias elimination give what the general ones give.

Alias elimination reads the form of template copies and connection equations from their
structure (sparse matrices) instead of inspecting every equation with casadi; stripping that
structure from the flat model forces the general path, which must find the same classes,
representatives, values and remaining equations.
"""

import dataclasses
import sys
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from acausal import Model, connect
from acausal.errors import UnitError
from acausal.flatten import flatten
from acausal.structure.aliases import eliminate_aliases
from acausal.units import check_units
from library import translational as tr
from library.examples import msl_translational, textbook

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
from models import chain, lattice  # noqa: E402


def _rigid_row():
    """Masses joined by rods (rigid: position aliases through parameter offsets) and a
    spring with both flanges on one rigid body (its elongation is a constant)."""
    m = Model("rigid_row")
    m.fixed = tr.Fixed(s0=0.2)
    left = m.fixed.flange
    for i in range(4):
        mass = m.add(f"mass{i}", tr.Mass(m=1.0 + i, L=0.1))
        rod = m.add(f"rod{i}", tr.Rod(L=0.3))
        connect(left, mass.flange_a)
        connect(mass.flange_b, rod.flange_a)
        left = rod.flange_b
    m.end = tr.Mass(m=1.0, L=0.1, s=1.0, v=0.0)
    m.spring = tr.Spring(c=5.0)
    m.damper = tr.Damper(d=1.0)
    connect(left, m.end.flange_a)
    connect(m.end.flange_b, m.spring.flange_a)
    connect(m.fixed.flange, m.spring.flange_b)
    connect(m.end.flange_b, m.damper.flange_a)
    connect(m.fixed.flange, m.damper.flange_b)
    return m


MODELS = {
    "chain": lambda: chain(6),
    "lattice": lambda: lattice(3, 3),
    "rigid_row": _rigid_row,
    "oscillator": textbook.damped_oscillator,
    "msl_damper": msl_translational.damper,
}


def _general(flat):
    return dataclasses.replace(flat, templates=[], connections=None, _equations=None)


def _values(exprs, flat, seed=3):
    """Numeric values of SX expressions at random values of every symbol they contain."""
    column = ca.vertcat(*exprs) if exprs else ca.SX(0, 1)
    syms = ca.symvar(column)
    f = ca.Function("f", [ca.vertcat(*syms)] if syms else [], [column])
    rng = np.random.default_rng(seed)
    args = [rng.uniform(0.5, 1.5, len(syms))] if syms else []
    return np.array(f.call(args)[0]).ravel()


@pytest.mark.parametrize("name", sorted(MODELS))
def test_alias_elimination_from_structure_equals_inspection(name):
    flat = flatten(MODELS[name]())
    assert flat.templates or name in ("oscillator", "msl_damper")
    fast = eliminate_aliases(flat)
    slow = eliminate_aliases(_general(flat))
    assert [q.path for q in fast.variables] == [q.path for q in slow.variables]
    assert [q.path for q, _ in fast.aliases] == [q.path for q, _ in slow.aliases]
    assert [o.describe() for o in fast.origins] == [o.describe() for o in slow.origins]
    np.testing.assert_allclose(_values([e for _, e in fast.aliases], flat),
                               _values([e for _, e in slow.aliases], flat), rtol=1e-12)
    np.testing.assert_allclose(_values(fast.equations, flat), _values(slow.equations, flat),
                               rtol=1e-12, atol=1e-12)


def test_flat_symbols_are_the_variables_and_parameters():
    flat = flatten(chain(4))
    assert ca.is_equal(flat.symbols, ca.vertcat(*[q.sym for q in flat.variables]))
    assert ca.is_equal(flat.parameter_symbols, ca.vertcat(*[q.sym for q in flat.parameters]))
    assert flat.variable_paths == [q.path for q in flat.variables]
    assert flat.parameter_paths == [q.path for q in flat.parameters]


def test_template_rows_and_connection_rows_are_the_flat_equations():
    flat = flatten(chain(5))
    for block in flat.templates:
        n = block.rows.shape[0]
        out = block.function.map(n)(block.symbols, ca.SX.sym("t"), ca.SX.sym("i"))
        # Copies do not use time: their residuals are the flat equations at their rows.
        for j in range(n):
            for k in range(block.rows.shape[1]):
                assert ca.is_equal(out[k, j], flat.equations[block.rows[j, k]], 64)
    rows = flat.connections
    xs = flat.symbols
    for k, r in enumerate(rows.rows):
        lo, hi = rows.indptr[k], rows.indptr[k + 1]
        expr = sum(c * xs[int(j)] for j, c in zip(rows.cols[lo:hi], rows.coefs[lo:hi]))
        assert _values([expr - flat.equations[r]], flat) == pytest.approx(0.0, abs=1e-14)


def test_signal_connection_of_different_units_is_reported():
    m = Model("units")
    m.mass = tr.Mass(m=1.0, s=0.0, v=0.0)
    m.sensor = tr.PositionSensor()
    m.force = tr.Force()
    connect(m.mass.flange_b, m.sensor.flange)
    connect(m.force.flange, m.mass.flange_a)
    connect(m.sensor.s, m.force.f)
    with pytest.raises(UnitError, match="connect"):
        check_units(flatten(m))
