"""Dimensional analysis: unit strings, and the check of every equation of a model."""

import importlib
import inspect
import re

import pytest

from acausal import Component, Model, Parameter, Variable, connect, der, flatten
from acausal.errors import ModelError, UnitError
from acausal.units import DIMENSIONLESS, Dimension, check_units, parse_unit
from library import translational as tr
from library.translational.interfaces import PartialCompliant


@pytest.mark.parametrize("unit, base", [
    ("N.m", "kg.m2/s2"), ("J", "kg.m2/s2"), ("kg.m2", "kg.m2"), ("m/s2", "m/s2"),
    ("N.s/m", "kg/s"), ("rad/s", "1/s"), ("1", "1"), ("W", "kg.m2/s3"),
    ("Pa", "kg/(m.s2)"), ("m.s-2", "m/s2"), ("N/(m.s)", "kg/s3"), ("mm", "m"),
    ("kN.m/rad", "kg.m2/s2"), ("N.m.s/rad", "kg.m2/s"), ("Hz", "1/s"),
])
def test_parse_unit(unit, base):
    assert parse_unit(unit).base_string() == base


def test_dimension_algebra():
    m, s = Dimension.base("m"), Dimension.base("s")
    assert m / s / s == parse_unit("m/s2")
    assert (m * m) ** 0.5 == m
    assert parse_unit("rad") == DIMENSIONLESS
    assert str(parse_unit("N")) == "kg.m/s2 (N)"


@pytest.mark.parametrize("bad", ["furlong", "m//s", "N.(m", "m^2"])
def test_unreadable_unit(bad):
    with pytest.raises(UnitError, match=re.escape(repr(bad))):
        parse_unit(bad)


class WrongSpring(PartialCompliant):
    """A spring whose law forgets a factor: N/m times m2 is not N."""

    c = Parameter(1.0, unit="N/m")

    def equations(self):
        return super().equations() + [self.f == self.c * self.s_rel ** 2]


class Drag(PartialCompliant):
    """exp() of a length is meaningless."""

    k = Parameter(1.0, unit="N")

    def equations(self):
        return super().equations() + [self.f == self.k * (2.718 ** self.s_rel)]


def _with(element):
    m = Model("check")
    m.fixed = tr.Fixed()
    m.el = element
    m.mass = tr.Mass(m=1.0, s=0.1, v=0.0)
    connect(m.fixed.flange, m.el.flange_a)
    connect(m.el.flange_b, m.mass.flange_a)
    return m


def test_mismatched_equation_names_component_equation_and_units():
    with pytest.raises(UnitError) as info:
        check_units(flatten(_with(WrongSpring())))
    msg = str(info.value)
    assert "el, equation 4" in msg
    assert "f-(c*sq(s_rel))" in msg
    assert "kg.m/s2 (N)" in msg and "kg.m2/s2" in msg
    assert isinstance(info.value, ModelError)


def test_function_argument_must_be_dimensionless():
    with pytest.raises(UnitError, match="exponent of pow"):
        check_units(flatten(_with(Drag())))


def test_literals_adapt_and_derivatives_carry_per_second():
    class Ok(Component):
        x = Variable(unit="m")
        v = Variable(unit="m/s")
        w = Parameter(2.0, unit="rad/s")

        def equations(self):
            return [der(self.x) == self.v, 0 == self.v + 2 * self.w * self.x - 0.5 * self.v]

    m = Model("ok")
    m.ok = Ok(x=0.1)
    check_units(flatten(m))


def test_connection_of_different_units_is_reported():
    class Odd(Component):
        a = Variable(unit="m")
        b = Variable(unit="s")

        def equations(self):
            return [self.a == 1.0, self.a == self.b]

    m = Model("odd")
    m.odd = Odd()
    with pytest.raises(UnitError, match=r"odd, equation 2: .* in m and s"):
        check_units(flatten(m))


def _example_models():
    for modname in ["library.examples.textbook", "library.examples.msl_translational",
                    "library.examples.msl_rotational"]:
        try:
            mod = importlib.import_module(modname)
        except ImportError:
            continue
        for name, fn in inspect.getmembers(mod, inspect.isfunction):
            if fn.__module__ != modname or name.startswith("_"):
                continue
            params = inspect.signature(fn).parameters.values()
            if all(p.default is not p.empty for p in params):
                yield pytest.param(fn, id=f"{modname.rsplit('.', 1)[1]}.{name}")


@pytest.mark.parametrize("builder", list(_example_models()))
def test_library_examples_are_consistent(builder):
    model = builder()
    if isinstance(model, Model):
        check_units(flatten(model))


def test_large_model_checks_quickly():
    import time

    m = Model("chain")
    m.fixed = tr.Fixed()
    prev = m.fixed.flange
    for i in range(1000):
        s = m.add(f"s{i}", tr.Spring(c=1.0))
        k = m.add(f"m{i}", tr.Mass(m=1.0, s=float(i), v=0.0))
        connect(prev, s.flange_a)
        connect(s.flange_b, k.flange_a)
        prev = k.flange_b
    flat = flatten(m)
    t0 = time.perf_counter()
    check_units(flat)
    assert time.perf_counter() - t0 < 5.0
