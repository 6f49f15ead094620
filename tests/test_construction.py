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

