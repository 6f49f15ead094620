"""The fast paths of flatten, units, alias elimination, index reduction and BLT give what the
general ones give.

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
from acausal.flat import has_calls, join
from acausal.flattening import flatten
from acausal.reduced import _initial_incidence
from acausal.structure.aliases import eliminate_aliases
from acausal.structure.blt import _colour_groups, _gather, _permuted, _sparsity
from acausal.structure.index import reduce_index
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


def test_symbol_table_gathers_known_symbols_and_appends_new_ones():
    flat = flatten(chain(3))
    table = flat.symbol_table
    fresh = flat.variables[0].derivative().derivative()   # not in the table yet
    wanted = [flat.variables[4], fresh, *flat.derivatives(), flat.parameters[1], fresh]
    expected = ca.vertcat(*[q.sym for q in wanted])
    assert ca.is_equal(table.column(wanted), expected)
    assert ca.is_equal(table.column([fresh]), fresh.sym)   # appended once, found again
    assert table.column([]).shape == (0, 1)


def test_join_equals_vertcat():
    x, y = ca.SX.sym("x", 3), ca.SX.sym("y", 2)
    sparse = ca.SX(4, 1)
    sparse[1] = y[0]
    for parts in ([x, y * 2], [x, sparse, y], [ca.SX(0, 1), x], [x]):
        joined = join(parts)
        assert joined.sparsity() == ca.vertcat(*parts).sparsity()
        assert ca.is_equal(joined, ca.vertcat(*parts))


class _Squared(ca.Callback):
    """An external function: SX calls it through a call node."""

    def __init__(self):
        ca.Callback.__init__(self)
        self.construct("squared", {})

    def get_n_in(self):
        return 1

    def get_n_out(self):
        return 1

    def eval(self, arg):
        return [arg[0] ** 2]


class _CalledSpring(tr.Spring):
    def equations(self):
        return super().equations()[:-1] + [self.f == self.c * _SQUARED(self.s_rel)]


_SQUARED = _Squared()


def test_flat_model_knows_whether_it_calls_functions():
    assert not flatten(chain(3)).calls
    m = Model("called")
    m.fixed = tr.Fixed()
    m.spring = _CalledSpring(c=2.0)
    m.mass = tr.Mass(m=1.0, s=0.1, v=0.0)
    connect(m.fixed.flange, m.spring.flange_a)
    connect(m.spring.flange_b, m.mass.flange_a)
    flat = flatten(m)
    assert flat.calls and has_calls([flat.residuals])


@pytest.mark.parametrize("name", sorted(MODELS))
def test_index_incidence_and_blt_pivots_are_those_of_the_jacobian(name):
    """The incidence index reduction hands on, and the pivots BLT computes by directional
    derivatives per group of rows, are the Jacobian's structure and diagonal."""
    flat = flatten(MODELS[name]())
    al = eliminate_aliases(flat)
    known = ([q.sym for q in flat.parameters], [q.value for q in flat.parameters])
    idx = reduce_index(al.residuals, al.origins, al.variables, known,
                       symbols=flat.symbol_table)
    unknowns = ca.vertcat(*[q.sym for q in idx.unknowns + idx.states])
    rowind, cols = idx.incidence
    expected = ca.jacobian_sparsity(idx.residuals, unknowns).get_crs()
    assert np.array_equal(rowind, expected[0])
    assert [sorted(cols[a:b]) for a, b in zip(rowind[:-1], rowind[1:])] == [
        sorted(expected[1][a:b]) for a, b in zip(expected[0][:-1], expected[0][1:])]
    g, z = idx.residuals, ca.vertcat(*[q.sym for q in idx.unknowns])
    sp = ca.jacobian_sparsity(g, z)
    assert _sparsity(idx.incidence, len(idx.unknowns)).is_equal(sp)
    _, rowperm, colperm, rowblock, _, _, _ = sp.btf()
    gp, zp = g[rowperm], z[colperm]
    prow, pcols = _permuted(sp, rowperm, colperm)
    assert prow.tolist() == list(ca.jacobian_sparsity(gp, zp).get_crs()[0])
    single = np.asarray(rowblock[:-1])[np.diff(rowblock) == 1]
    groups = _colour_groups(prow, pcols, single)
    assert sorted(i for group in groups for i in group) == sorted(single.tolist())
    for group in groups:
        members = set(group)
        for i in group:   # no member depends on another member's unknown
            assert not members & (set(pcols[prow[i]:prow[i + 1]].tolist()) - {i})
    pivots = _gather(gp.numel(), groups, [
        ca.jtimes(gp[group], zp[group], ca.DM.ones(len(group))) for group in groups])
    diagonal = ca.diag(ca.jacobian(gp, zp))
    np.testing.assert_allclose(_values([pivots[single.tolist()]], flat),
                               _values([diagonal[single.tolist()]], flat), rtol=1e-12)


def test_initial_incidence_is_the_jacobian_sparsity_in_casadi_order():
    flat = flatten(lattice(3, 3))
    al = eliminate_aliases(flat)
    known = ([q.sym for q in flat.parameters], [q.value for q in flat.parameters])
    idx = reduce_index(al.residuals, al.origins, al.variables, known,
                       symbols=flat.symbol_table)
    unknowns = ca.vertcat(*[q.sym for q in idx.unknowns + idx.states])
    conditions = ca.vertcat(*[q.sym for q in al.variables[::3]]) - 1.0
    ne = idx.residuals.numel()
    rows, cols = _initial_incidence(idx.incidence, conditions, unknowns, ne)
    ri, ci = ca.jacobian_sparsity(ca.vertcat(idx.residuals, conditions),
                                  unknowns).get_triplet()
    assert rows.tolist() == list(ri) and cols.tolist() == list(ci)


@pytest.mark.parametrize("general", [False, True])
def test_piecewise_functions_of_unit_slope_are_no_aliases(general):
    """y = |u|, max(u, 0), min(max(u, -2), 2) and if u > 0 then u else -u have slope +-1
    wherever u is positive, but a slope that depends on u makes no alias (the alias pass
    once read them as y = u from two random positive points). On both paths."""
    from acausal import Component, RealInput, Variable, simulate
    from library import signals

    class Shapes(Component):
        y_abs, y_max, y_clip, y_if = (Variable() for _ in range(4))

        def __init__(self, **kwargs):
            super().__init__(**kwargs)
            self.u = RealInput("Input")

        def equations(self):
            u = self.u
            return [self.y_abs == ca.fabs(u), self.y_max == ca.fmax(u, 0),
                    self.y_clip == ca.fmin(ca.fmax(u, -2), 2),
                    self.y_if == ca.if_else(u > 0, u, -u)]

    m = Model("shapes")
    m.sine = signals.Sine(amplitude=3.0, f=1.0)
    m.shapes = Shapes()
    connect(m.sine.y, m.shapes.u)
    flat = flatten(m)
    al = eliminate_aliases(_general(flat) if general else flat)
    assert not {q.path for q, _ in al.aliases} & {"shapes.y_abs", "shapes.y_max",
                                                   "shapes.y_clip", "shapes.y_if"}
    res = simulate(m, stop_time=1.0, interval=0.01)
    u = 3.0 * np.sin(2 * np.pi * res.time)
    for name, expected in (("y_abs", np.abs(u)), ("y_max", np.maximum(u, 0)),
                           ("y_clip", np.clip(u, -2, 2)), ("y_if", np.abs(u))):
        np.testing.assert_allclose(res[f"shapes.{name}"], expected, rtol=0, atol=1e-12)
