"""Flattening alike components through one template function gives the equations as written."""

import sys
from pathlib import Path

import casadi as ca

from acausal import Model, Parameter, connect, simulate
from acausal.flattening import _direct_equations, _walk, flatten
from acausal.variable import quantity_of
from library import translational as tr
from library.translational.interfaces import PartialCompliant

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
from models import chain, strut_chain  # noqa: E402


def test_templated_equations_equal_the_written_ones():
    model = chain(6)
    flat = flatten(model)
    k = 0
    for comp in _walk(model):
        written = _direct_equations(comp, comp.path)
        for eq in written:
            assert ca.is_equal(flat.equations[k], eq, 64), (comp.path, eq)
            k += 1


class BakedSpring(PartialCompliant):
    """A spring whose equations() reads its parameter's number (baked into the equation)."""

    c = Parameter(1.0, unit="N/m", description="Spring constant")

    def equations(self):
        factor = self._quantities["c"].value / 4.0   # a number, not a symbol
        return super().equations() + [self.f == factor * self.c * self.s_rel]


def test_numbers_read_in_python_are_not_shared_between_instances():
    m = Model("baked")
    m.fixed = tr.Fixed()
    left = m.fixed.flange
    for i, (c, s0) in enumerate([(4.0, 0.1), (4.0, 0.1), (9.0, 0.3)]):
        spring = m.add(f"spring{i}", BakedSpring(c=c))
        mass = m.add(f"mass{i}", tr.Mass(m=1.0, s=s0, v=0.0))
        connect(left, spring.flange_a)
        connect(spring.flange_b, mass.flange_a)
        left = mass.flange_b
    res = simulate(m, stop_time=0.1, interval=0.01)
    assert abs(res["spring0.f"][0] - 4.0 * 0.1) < 1e-12
    assert abs(res["spring1.f"][0]) < 1e-12
    assert abs(res["spring2.f"][0] - 9.0 * 0.2 * 9.0 / 4.0) < 1e-12


def test_bound_components_share_a_template_with_their_bindings_as_inputs():
    """Springs and dampers bound to their struts' constants (a composite in a loop): one
    template each, whose copies take the struts' parameters as inputs; every equation
    equals the written one."""
    m = strut_chain(6)
    flat = flatten(m)
    # Six of each: the first written, the second compared, four copies.
    bound = [tb for tb in flat.templates
             if any(type(quantity_of(s).owner).__name__ == "Strut"
                    for s in ca.symvar(ca.vec(tb.symbols)))]
    assert len(bound) == 2 and all(tb.rows.shape[0] == 4 for tb in bound)
    k = 0
    for comp in _walk(m):
        for eq in _direct_equations(comp, comp.path):
            assert ca.is_equal(flat.equations[k], eq, 64), (comp.path, eq)
            k += 1
