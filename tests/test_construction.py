"""Construction of components: the per-class caches and the symbol registry behave as the
uncached language did."""

import gc

import pytest

from acausal import Component, Parameter, Variable
from acausal.errors import ParameterTypeError
from acausal.variable import _QUANTITY_OF, quantity_of
from library import translational as tr


def test_symbols_find_their_quantities_and_leave_with_them():
    """quantity_of() finds the Quantity of every symbol of a live component; once the
    component is gone its entries are removed (the registry holds no strong reference)."""
    mass = tr.Mass(m=2.0)
    for q in mass.quantities() + mass.flange_a.quantities():
        assert quantity_of(q.sym) is q
    before = len(_QUANTITY_OF)
    symbols = [q.sym for q in mass.quantities()]
    del mass, q
    gc.collect()
    assert all(quantity_of(s) is None for s in symbols)
    assert len(_QUANTITY_OF) <= before - len(symbols)


def test_declarations_of_a_subclass_defined_after_its_base_was_instantiated():
    """The declarations are cached per class: a subclass made after its base's first
    instance has its own and its base's, a base keeps only its own."""
    class Base(Component):
        k = Parameter(1.0, unit="N/m")

    Base()

    class Derived(Base):
        x = Variable(0.0, unit="m")

    assert list(Derived.declarations()) == ["k", "x"]
    assert list(Base.declarations()) == ["k"]
    assert Derived(k=3.0).quantity("k").value == 3.0


def test_a_bad_default_is_reported_at_every_instantiation():
    """The checked default is cached only when it is valid."""
    class Broken(Component):
        k = Parameter("stiff", unit="N/m")

    for _ in range(2):
        with pytest.raises(ParameterTypeError, match="default of Broken.k"):
            Broken()



def test_variable_table_reads_as_the_declarations_say():
    """The reduced model's info: a flat variable's entry is made from its declaration
    and instance values when read; derivatives and parameters are entries of their own;
    it pickles and iterates in the order of the reported names."""
    import pickle

    from acausal import Model, build, connect, start

    model = Model("m")
    model.fixed = tr.Fixed()
    model.spring = tr.Spring(c=4.0)
    model.mass = tr.Mass(m=0.1, s=0.1, v=start(0.0, fixed=True, nominal=2.0))
    connect(model.fixed.flange, model.spring.flange_a)
    connect(model.spring.flange_b, model.mass.flange_a)
    rm = build(model)
    info = pickle.loads(pickle.dumps(rm.info))
    v = info["mass.v"]
    assert (v.unit, v.kind, v.start, v.fixed, v.nominal) == ("m/s", "state", 0.0, True, 2.0)
    a = info["mass.a"]
    assert (a.unit, a.kind, a.start, a.fixed, a.nominal, a.min) == (
        "m/s2", "algebraic", 0.0, False, None, None)
    assert info["mass.flange_a.f"].description == "Cut force directed into flange"
    c = info["spring.c"]
    assert (c.kind, c.start, c.fixed, c.min) == ("parameter", 4.0, True, 0.0)
    assert info["der(mass.v)"].unit == "m/s/s" and info["der(mass.v)"].kind == "derivative"
    names = list(info)
    assert names[:len(rm.names) - rm.nx] == rm.names[:len(rm.names) - rm.nx]
    assert len(info) == len(names) and "spring.c" in info and "spring.k" not in info
