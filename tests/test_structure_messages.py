"""Structural errors say what is over- or under-determined, name every component involved,
list the equations and unknowns of the faulty part with component-qualified names, and
suggest a fix (issue #22, point 9).

Each case is a model a user writes by mistake; the message is read as the user reads it.
Models that are right (a mass with a free flange, an inertia held through a gear) keep
building, and their motion is checked.
"""

import re

import numpy as np
import pytest

from acausal import (
    AcausalError,
    Component,
    Model,
    Parameter,
    StructureError,
    Variable,
    build,
    connect,
    der,
    simulate,
    time,
)
from acausal.structure.diagnosis import collapsed_matching, dulmage_mendelsohn, variable_classes
from library import rotational as rot, signals, thermal as th, translational as tr
from library.translational.interfaces import PartialTwoFlanges


def structure_message(model):
    """The message of the StructureError that building ``model`` raises."""
    with pytest.raises(StructureError) as info:
        build(model)
    err = info.value
    assert isinstance(err, AcausalError) and isinstance(err, ValueError)
    return str(err)


def components(message):
    """The components the message names as involved."""
    found = re.search(r"Components involved: (.*?)\. Fix: ", message)
    assert found, message
    return set(found.group(1).replace(" and ", ", ").split(", "))


def fix(message):
    return message.split("Fix: ", 1)[1]


def referenced(source, k):
    """``source`` driven by a constant reference ``k`` (added to ``source``'s model)."""
    model = source.parent
    const = model.add(f"{source.name}_ref", signals.Constant(k=k))
    port = source.s_ref if hasattr(source, "s_ref") else source.phi_ref
    connect(const.y, port)
    return source


# -- positions prescribed twice ----------------------------------------------------------------

@pytest.mark.parametrize("exact", [False, True])
def test_position_source_on_fixed_names_both_and_suggests_a_spring(exact):
    m = Model("m")
    m.fixed = tr.Fixed()
    m.pos = tr.Position(exact=exact)
    referenced(m.pos, 1.0)
    connect(m.pos.flange, m.fixed.flange)
    text = structure_message(m)
    assert "index reduction did not terminate" not in text
    assert text.startswith("structurally singular (over-determined in one part, "
                           "under-determined in another): the position of fixed.flange, "
                           "pos.flange is prescribed more than once (by fixed, pos")
    assert components(text) == {"fixed", "pos"}
    # The equations of the over-determined part and the aliases that tie them to `fixed`,
    # with component-qualified names; the force left undetermined.
    assert "fixed: 0 = (fixed.flange.s-fixed.s0)" in text
    assert "connect(pos.flange, fixed.flange): fixed.flange.s = pos.flange.s" in text
    if not exact:
        assert "pos: 0 = (pos.v-der(pos.s))" in text
        assert "3 equations for 2 unknowns (pos.v, pos.a)" in text
        # The filter's shared w = 2*pi*f_crit written out where it is used, not as @1.
        assert ("pos: 0 = (pos.a-((((pos.s_ref-pos.s)*(6.28319*pos.f_crit))-(1.3617*pos.v))"
                "*((6.28319*pos.f_crit)/0.618)))") in text
        assert "@" not in text
    assert re.search(r"Under-determined part: .*\((pos|fixed)\.flange\.f\)", text)
    assert fix(text) == ("two elements prescribe the position of the same flange: remove one "
                         "of them, or put a compliant element (Spring) between them")


def test_the_suggested_spring_between_source_and_fixed_builds_and_is_stretched_by_the_reference():
    m = Model("m")
    m.fixed = tr.Fixed()
    m.spring = tr.Spring(c=3.0)
    m.pos = tr.Position()
    referenced(m.pos, 0.2)
    connect(m.fixed.flange, m.spring.flange_a)
    connect(m.spring.flange_b, m.pos.flange)
    res = simulate(m, stop_time=1.0, interval=0.5, rtol=1e-10, atol=1e-12)
    # The filter (50 Hz, critically damped) has settled long before t = 1 s.
    assert abs(res["pos.flange.s"][-1] - 0.2) <= 1e-9
    assert abs(res["spring.f"][-1] - 3.0 * 0.2) <= 1e-8


def test_position_source_through_a_rod_on_fixed_names_the_rod():
    m = Model("m")
    m.fixed = tr.Fixed()
    m.rod = tr.Rod(L=0.1)
    m.pos = tr.Position()
    referenced(m.pos, 1.0)
    connect(m.fixed.flange, m.rod.flange_a)
    connect(m.rod.flange_b, m.pos.flange)
    text = structure_message(m)
    assert components(text) == {"fixed", "pos", "rod"}
    assert "rod: 0 = (rod.flange_b.s-(rod.s+(rod.L/2)))" in text
    assert "put a compliant element (Spring) between them" in fix(text)


def test_two_fixed_temperatures_on_one_port_speak_of_temperature():
    m = Model("m")
    m.t1 = th.FixedTemperature(T=300.0)
    m.t2 = th.FixedTemperature(T=310.0)
    connect(m.t1.port, m.t2.port)
    text = structure_message(m)
    assert "the temperature of t1.port, t2.port is prescribed more than once" in text
    assert "the heat flow in t1.port, t2.port is then not determined" in text
    assert components(text) == {"t1", "t2"}
    assert "put a compliant element (ThermalConductor) between them" in fix(text)


def test_position_source_on_position_source():
    m = Model("m")
    m.p1 = tr.Position()
    m.p2 = tr.Position()
    referenced(m.p1, 1.0)
    referenced(m.p2, 2.0)
    connect(m.p1.flange, m.p2.flange)
    text = structure_message(m)
    assert components(text) == {"p1", "p2"}   # not the reference signals
    assert "the position of p1.flange, p2.flange is prescribed more than once" in text
    assert "p1: 0 = (p1.v-der(p1.s))" in text and "p2: 0 = (p2.v-der(p2.s))" in text
    assert "put a compliant element (Spring) between them" in fix(text)


def test_rotational_position_source_on_fixed_speaks_of_angles():
    m = Model("m")
    m.fixed = rot.Fixed()
    m.pos = rot.Position()
    referenced(m.pos, 1.0)
    connect(m.pos.flange, m.fixed.flange)
    text = structure_message(m)
    assert components(text) == {"fixed", "pos"}
    assert "the angle of fixed.flange, pos.flange is prescribed more than once" in text
    assert "the torque in" in text and "pos: 0 = (pos.w-der(pos.phi))" in text
    assert fix(text) == ("two elements prescribe the angle of the same flange: remove one of "
                         "them, or put a compliant element (rotational Spring) between them")


def test_mass_held_by_two_position_sources():
    """Both flanges of one rigid mass prescribed: the mass's own equations tie them."""
    m = Model("m")
    m.mass = tr.Mass(m=1.0)
    m.p1 = tr.Position()
    m.p2 = tr.Position()
    referenced(m.p1, 1.0)
    referenced(m.p2, 2.0)
    connect(m.p1.flange, m.mass.flange_a)
    connect(m.p2.flange, m.mass.flange_b)
    text = structure_message(m)
    assert components(text) == {"mass", "p1", "p2"}
    assert "mass: 0 = (mass.flange_a.s-(mass.s-(mass.L/2)))" in text
    assert "6 equations for 5 unknowns" in text
    assert "remove one of them, or put a compliant element (Spring)" in fix(text)


def test_inertia_fixed_twice_through_a_gear():
    """fixed -- gear -- inertia -- fixed2: the gear ties the inertia's angle to `fixed`,
    and `fixed2` holds it too."""
    m = Model("m")
    m.fixed = rot.Fixed()
    m.gear = rot.IdealGear(ratio=2.0)
    m.inertia = rot.Inertia(J=1.0)
    m.fixed2 = rot.Fixed()
    connect(m.fixed.flange, m.gear.flange_a)
    connect(m.gear.flange_b, m.inertia.flange_a)
    connect(m.inertia.flange_b, m.fixed2.flange)
    text = structure_message(m)
    assert components(text) == {"fixed", "fixed2", "gear", "inertia"}
    assert "1 equation for 0 unknowns (none): gear: 0 = (gear.phi_a-(gear.ratio*gear.phi_b))" \
        in text
    assert "fixed2: 0 = (fixed2.flange.phi-fixed2.phi0)" in text
    assert "rotational Spring" in fix(text)


def test_inertia_held_once_through_a_gear_builds_and_stays_at_the_gear_angle():
    m = Model("m")
    m.fixed = rot.Fixed(phi0=0.4)
    m.gear = rot.IdealGear(ratio=2.0)
    m.inertia = rot.Inertia(J=1.0)
    connect(m.fixed.flange, m.gear.flange_a)
    connect(m.gear.flange_b, m.inertia.flange_a)
    res = simulate(m, stop_time=1.0, interval=0.1)
    assert np.allclose(res["inertia.phi"], 0.2, rtol=0, atol=1e-12)   # phi_a = ratio*phi_b
    assert np.allclose(res["inertia.w"], 0.0, rtol=0, atol=1e-12)


# -- forces without anything that has mass ------------------------------------------------

def test_two_force_sources_on_a_massless_flange():
    m = Model("m")
    m.f1 = tr.Force()
    m.f2 = tr.Force()
    m.r1 = signals.Constant(k=1.0)
    m.r2 = signals.Constant(k=2.0)
    connect(m.r1.y, m.f1.f)
    connect(m.r2.y, m.f2.f)
    connect(m.f1.flange, m.f2.flange)
    text = structure_message(m)
    assert components(text) == {"f1", "f2"}
    assert ("force sources act on f1.flange, f2.flange and nothing with a Mass is connected "
            "there") in text
    assert "connect(f1.flange, f2.flange): 0 = sum of f" in text
    assert re.search(r"Under-determined part: .*\((f1|f2)\.s\)", text)
    assert fix(text).startswith("put a Mass at the flange")


def test_force_sources_in_series_between_a_wall_and_a_mass():
    """The flange between two Force2 elements has no mass: the algebraic loop through it
    is singular (forces prescribed on both sides, its position free)."""
    m = Model("m")
    m.fixed = tr.Fixed()
    m.f1 = tr.Force2()
    m.f2 = tr.Force2()
    m.mass = tr.Mass(m=1.0, s=0.0, v=0.0)
    m.r1 = signals.Constant(k=1.0)
    m.r2 = signals.Constant(k=2.0)
    connect(m.r1.y, m.f1.f)
    connect(m.r2.y, m.f2.f)
    connect(m.fixed.flange, m.f1.flange_a)
    connect(m.f1.flange_b, m.f2.flange_a)
    connect(m.f2.flange_b, m.mass.flange_a)
    text = structure_message(m)
    assert {"f1", "f2"} <= components(text)
    assert "force sources act on f1.flange_b, f2.flange_a" in text
    assert "connect(f1.flange_b, f2.flange_a): 0 = sum of f" in text
    assert fix(text).startswith("put a Mass at the flange")


def test_force_source_connected_to_nothing_is_under_determined():
    m = Model("m")
    m.force = tr.Force()
    m.ref = signals.Constant(k=1.0)
    connect(m.ref.y, m.force.f)
    text = structure_message(m)
    assert text.startswith("under-determined: force.flange not connected, so no equation "
                           "determines force.s")
    assert "the zero cut force of an unconnected connector" in text
    assert components(text) == {"force"}
    assert fix(text) == "connect force.flange or remove the component"


def test_mass_with_one_free_flange_builds_and_accelerates_as_f_over_m():
    m = Model("m")
    m.mass = tr.Mass(m=0.5, s=0.0, v=0.0)
    m.force = tr.Force()
    m.ref = signals.Constant(k=2.0)
    connect(m.ref.y, m.force.f)
    connect(m.force.flange, m.mass.flange_a)   # flange_b stays free
    res = simulate(m, stop_time=1.0, interval=0.25, rtol=1e-10, atol=1e-12)
    assert np.allclose(res["mass.s"], 2.0 * res.time ** 2, rtol=0, atol=1e-8)   # a = 4
    assert np.allclose(res["mass.flange_b.f"], 0.0, rtol=0, atol=1e-12)


# -- blocks that no choice of unknowns solves ----------------------------------------------

def _gear_loop(ratio2):
    """Two inertias geared to each other twice; on a spring to ground."""
    m = Model("m")
    m.fixed = rot.Fixed()
    m.spring = rot.Spring(c=1.0)
    m.i1 = rot.Inertia(J=1.0, phi=0.1, w=0.0)
    m.i2 = rot.Inertia(J=1.0)
    m.g1 = rot.IdealGear(ratio=2.0)
    m.g2 = rot.IdealGear(ratio=ratio2)
    connect(m.fixed.flange, m.spring.flange_a)
    connect(m.spring.flange_b, m.i1.flange_a)
    connect(m.i1.flange_b, m.g1.flange_a)
    connect(m.g1.flange_b, m.i2.flange_a)
    connect(m.i2.flange_b, m.g2.flange_a)
    connect(m.g2.flange_b, m.i1.flange_a)
    return m


def test_redundant_gear_loop_names_its_gears_and_inertias():
    """Ratios 2 and 1/2 close the loop consistently: one gear constraint repeats the other
    (structurally fine, numerically singular)."""
    text = structure_message(_gear_loop(0.5))
    assert text.startswith("structurally singular: the constraints ")
    assert "g1: d/dt of (d/dt of (0 = (i1.phi-(g1.ratio*i2.phi))))" in text
    assert "cannot be solved for any choice of" in text and "der(der(i1.phi))" in text
    assert components(text) == {"g1", "g2", "i1", "i2"}
    assert "remove one of them, or make the loop compliant (a rotational Spring" in fix(text)


class _Coupling(PartialTwoFlanges):
    """A rigid constraint ``k*(s_b - s_a) = 0`` transmitting a force (not an alias)."""

    k = Parameter(1.0, unit="1")

    def equations(self):
        return [self.k * (self.flange_b.s - self.flange_a.s) == 0,
                self.flange_a.f + self.flange_b.f == 0]


def test_constraint_with_zero_coefficient_points_at_the_parameters():
    m = Model("coupled")
    m.fixed = tr.Fixed()
    m.m1 = tr.Mass(m=1.0, s=0.1, v=0.0)
    m.m2 = tr.Mass(m=3.0)
    m.spring = tr.Spring(c=10.0)
    m.coupling = _Coupling(k=0.0)
    connect(m.fixed.flange, m.spring.flange_a)
    connect(m.spring.flange_b, m.m1.flange_a)
    connect(m.m1.flange_b, m.coupling.flange_a)
    connect(m.coupling.flange_b, m.m2.flange_a)
    text = structure_message(m)
    assert text.startswith("singular: the constraints coupling: d/dt of (d/dt of (0 = ")
    assert "coupling.k*" in text
    assert components(text) == {"coupling", "m1", "m2"}
    assert fix(text).startswith("check the parameters of coupling: ")


class _Dependent(Component):
    """Two linear equations in x, y that say the same thing (and contradict each other)."""

    x = Variable(unit="m")
    y = Variable(unit="m")

    def equations(self):
        return [self.x + 2 * self.y == 1.0, 2 * self.x + 4 * self.y == 3.0]


def test_singular_algebraic_loop_names_its_component():
    m = Model("m")
    m.loop = _Dependent()
    text = structure_message(m)
    assert text.startswith("singular algebraic loop: the equations loop: 0 = ((loop.x+(2.*"
                           "loop.y))-1); loop: 0 = (((2.*loop.x)+(4*loop.y))-3) do not "
                           "determine loop.x, loop.y")
    assert components(text) == {"loop"}
    assert fix(text).startswith("the equations are dependent")


class _Missing(Component):
    """Two unknowns, one equation."""

    x = Variable(unit="m")
    y = Variable(unit="m")

    def equations(self):
        return [self.x + 2 * self.y == 1.0]


def test_component_missing_an_equation_is_under_determined():
    m = Model("m")
    m.part = _Missing()
    text = structure_message(m)
    assert text.startswith("under-determined: 1 unknown more than the equations determine. "
                           "Under-determined part: 1 unknown too many, 2 unknowns (part.x, "
                           "part.y) for 1 equation: part: 0 = ((part.x+(2.*part.y))-1)")
    assert components(text) == {"part"}
    assert fix(text).startswith("add the missing equation to one of part")


def _deep(n):
    """x0 = c*t and x_{k+1} = der(x_k), k < n - 1: index n."""
    attrs = {f"x{k}": Variable(unit="1" if k == 0 else "1/s" if k == 1 else f"1/s{k}")
             for k in range(n)}
    attrs["c"] = Parameter(1.0, unit="1/s")

    def equations(self):
        xs = [getattr(self, f"x{k}") for k in range(n)]
        return [xs[0] == self.c * time] + [xs[k + 1] == der(xs[k]) for k in range(n - 1)]

    attrs["equations"] = equations
    return type("Deep", (Component,), attrs)()


def test_index_reduction_that_does_not_terminate_lists_what_it_differentiates():
    m = Model("m")
    m.deep = _deep(11)
    text = structure_message(m)
    assert text.startswith("structurally singular: index reduction did not terminate: after "
                           "8 differentiations of deep: 0 = (deep.x0-(deep.c*time))")
    assert "deep: 0 = (deep.x7-der(deep.x6))" in text   # the equations it keeps differentiating
    assert components(text) == {"deep"}
    assert "exact=False" in fix(text)


def test_high_but_reachable_index_still_builds():
    m = Model("m")
    m.deep = _deep(5)   # x4 = d^4/dt^4 (c t) = 0
    res = simulate(m, stop_time=1.0, interval=0.5)
    assert np.allclose(res["deep.x0"], res.time, rtol=0, atol=1e-12)
    assert np.allclose(res["deep.x1"], 1.0, rtol=0, atol=1e-12)
    assert np.allclose(res["deep.x4"], 0.0, rtol=0, atol=1e-12)


# -- the decomposition itself ----------------------------------------------------------------

def test_dulmage_mendelsohn_parts_with_a_variable_and_its_derivative_as_one():
    """Equations over quantities [v, der(v), a, f1, f2] (as pos_fixed after aliases):
    0 = v, a = der(v), a = g(v), 0 = f1 + f2. Counting v and der(v) apart, every equation
    finds an unknown; as one, three equations share v and a (over-determined) and f1, f2
    share one equation (under-determined)."""
    from scipy.sparse import csr_matrix
    from scipy.sparse.csgraph import maximum_bipartite_matching

    rowind = np.array([0, 1, 3, 5, 7])
    cols = np.array([0, 1, 2, 0, 2, 3, 4])
    classes = variable_classes([None] * 5, base=[-1, 0, -1, -1, -1])
    assert classes.tolist() == [0, 0, 2, 3, 4]
    apart = maximum_bipartite_matching(
        csr_matrix((np.ones(7), cols, rowind), shape=(4, 5)), perm_type="column")
    assert (apart >= 0).all()
    match = collapsed_matching(rowind, cols, classes)
    assert (match < 0).sum() == 1
    over, under = dulmage_mendelsohn(rowind, cols, classes, match)
    assert over.rows == [0, 1, 2] and over.columns == [0, 2] and len(over.seeds) == 1
    assert under.rows == [3] and under.columns == [3, 4] and len(under.seeds) == 1
