"""Bad input gets a project-level error that names what is wrong, never a raw traceback.

Every error must derive from :class:`acausal.AcausalError` and from the builtin that fits
(``ValueError`` for bad values and structure, ``TypeError`` for wrong types), and its message
must name the component, connector, variable or parameter concerned.
"""

import re
import sys

import pytest

from acausal import (AcausalError, Component, ConnectError, InitializationError, Model,
                     ModelError, ParameterError, ParameterTypeError, SimulationError,
                     StructureError, connect, simulate)
from library import rotational as rot
from library import signals
from library import translational as tr


def expect(error, builtin, *names):
    """pytest.raises for an AcausalError subclass that is also `builtin` and names `names`."""

    class Check:
        def __enter__(self):
            self.ctx = pytest.raises(error)
            self.info = self.ctx.__enter__()
            return self.info

        def __exit__(self, *exc):
            suppressed = self.ctx.__exit__(*exc)
            err = self.info.value
            assert isinstance(err, AcausalError) and isinstance(err, builtin), repr(err)
            message = str(err)
            print(f"{type(err).__name__}: {message}")   # shown with pytest -s
            for name in names:
                assert name in message, f"{name!r} not in: {message}"
            assert "casadi" not in message.lower(), message
            return suppressed

    return Check()


def oscillator(**mass):
    m = Model("oscillator")
    m.fixed = tr.Fixed()
    m.spring = tr.Spring(c=4.0)
    m.mass = tr.Mass(m=1.0, **mass)
    connect(m.fixed.flange, m.spring.flange_a)
    connect(m.spring.flange_b, m.mass.flange_a)
    return m


# -- under-determined: unconnected flanges -----------------------------------------------------

def test_unconnected_sensor_flange_leaves_its_position_undetermined():
    m = oscillator(s=0.1, v=0.0)
    m.sensor = tr.PositionSensor()   # forgot: connect(m.mass.flange_b, m.sensor.flange)
    with expect(StructureError, ValueError, "sensor.flange"):
        simulate(m)


def test_spring_connected_to_nothing_has_undetermined_flange_positions():
    m = Model("loose")
    m.spring = tr.Spring(c=1.0)
    with expect(StructureError, ValueError, "spring.flange_"):
        simulate(m)


def test_massless_node_without_initial_condition_is_named():
    """A damper's free end is an unconnected flange whose position needs a start value."""
    m = Model("dangling")
    m.fixed = tr.Fixed()
    m.spring = tr.Spring(c=1.0)
    m.damper = tr.Damper(d=1.0)
    connect(m.fixed.flange, m.spring.flange_a)
    connect(m.spring.flange_b, m.damper.flange_a)
    with expect(InitializationError, ValueError, "damper.s_rel"):
        simulate(m)


def test_unconnected_signal_input_is_named():
    m = oscillator(s=0.1, v=0.0)
    m.force = tr.Force()
    connect(m.force.flange, m.mass.flange_b)
    with expect(ConnectError, TypeError, "force.f"):
        simulate(m)


# -- wrong connections ---------------------------------------------------------------------------

def test_translational_to_rotational_flange_is_rejected():
    m = Model("mixed")
    m.mass = tr.Mass()
    m.inertia = rot.Inertia()
    with expect(ConnectError, TypeError, "mass.flange_b", "inertia.flange_a", "translational",
                "rotational"):
        connect(m.mass.flange_b, m.inertia.flange_a)


def test_signal_to_flange_is_rejected():
    m = Model("mixed")
    m.mass = tr.Mass()
    m.const = signals.Constant(k=1.0)
    with expect(ConnectError, TypeError, "const.y", "mass.flange_a"):
        connect(m.const.y, m.mass.flange_a)


def test_two_outputs_in_one_connection_set_are_rejected():
    m = Model("outputs")
    m.c1 = signals.Constant(k=1.0)
    m.c2 = signals.Constant(k=2.0)
    m.force = tr.Force()
    m.mass = tr.Mass(s=0.0, v=0.0)
    connect(m.force.flange, m.mass.flange_a)
    connect(m.c1.y, m.force.f)
    with expect(ConnectError, TypeError, "c1.y", "c2.y"):
        connect(m.c1.y, m.c2.y)
        simulate(m)


def test_connecting_components_of_different_models_is_rejected():
    m = Model("one")
    m.fixed = tr.Fixed()
    loose = tr.Spring()
    with expect(ConnectError, TypeError, "fixed.flange"):
        connect(m.fixed.flange, loose.flange_a)


# -- over-determined -----------------------------------------------------------------------------

def test_two_fixed_points_with_different_positions_connected():
    m = Model("clash")
    m.left = tr.Fixed(s0=0.0)
    m.right = tr.Fixed(s0=1.0)
    connect(m.left.flange, m.right.flange)
    with expect(StructureError, ValueError, "over-determined", "right.flange"):
        simulate(m)


def test_mass_held_by_two_fixed_points():
    m = Model("clamped")
    m.left = tr.Fixed(s0=0.0)
    m.right = tr.Fixed(s0=1.0)
    m.mass = tr.Mass(L=0.5)
    connect(m.left.flange, m.mass.flange_a)
    connect(m.right.flange, m.mass.flange_b)
    with expect(StructureError, ValueError, "over-determined", "mass.flange_b"):
        simulate(m)


def test_mass_position_prescribed_twice():
    m = Model("prescribed")
    m.mass = tr.Mass()
    m.position1 = tr.Position(exact=True)
    m.position2 = tr.Position(exact=True)
    m.ref1 = signals.Constant(k=1.0)
    m.ref2 = signals.Constant(k=2.0)
    connect(m.ref1.y, m.position1.s_ref)
    connect(m.ref2.y, m.position2.s_ref)
    connect(m.position1.flange, m.mass.flange_a)
    connect(m.position2.flange, m.mass.flange_b)
    with expect(StructureError, ValueError, "position"):
        simulate(m)


# -- structurally singular -----------------------------------------------------------------------

def test_statically_indeterminate_rods_are_structurally_singular():
    """Two rigid rods side by side: positions repeat each other, the rod forces are free."""
    m = Model("rods")
    m.fixed = tr.Fixed()
    m.rod1 = tr.Rod()
    m.rod2 = tr.Rod()
    m.mass = tr.Mass(s=0.0, v=0.0)
    connect(m.fixed.flange, m.rod1.flange_a)
    connect(m.fixed.flange, m.rod2.flange_a)
    connect(m.rod1.flange_b, m.mass.flange_a)
    connect(m.rod2.flange_b, m.mass.flange_a)
    with expect(StructureError, ValueError, "rod"):
        simulate(m)


class _ForcelessLink(Component):
    """A two-flange element that fixes the distance twice and says nothing about forces."""

    def __init__(self):
        super().__init__()
        self.flange_a = tr.Flange()
        self.flange_b = tr.Flange()

    def equations(self):
        return [self.flange_b.s == self.flange_a.s, 2 * self.flange_b.s == 2 * self.flange_a.s]


def test_balanced_but_structurally_singular_component():
    m = Model("singular")
    m.fixed = tr.Fixed()
    m.link = _ForcelessLink()
    m.mass = tr.Mass(s=0.0, v=0.0)
    connect(m.fixed.flange, m.link.flange_a)
    connect(m.link.flange_b, m.mass.flange_a)
    with expect(StructureError, ValueError, "link"):
        simulate(m)


# -- bad parameters and arguments ----------------------------------------------------------------

def test_negative_mass_names_parameter_value_and_bound():
    with expect(ParameterError, ValueError, "Mass", "m", "-1", "minimum"):
        tr.Mass(m=-1.0)


def test_negative_mass_in_a_run_names_the_instance():
    m = oscillator(s=0.1, v=0.0)
    with expect(ParameterError, ValueError, "mass.m", "-2"):
        simulate(m, parameters={"mass.m": -2.0})


def test_non_numeric_parameter():
    with expect(ParameterTypeError, TypeError, "Spring", "c", "stiff"):
        tr.Spring(c="stiff")


def test_non_numeric_parameter_in_a_run():
    m = oscillator(s=0.1, v=0.0)
    with expect(AcausalError, (TypeError, ValueError), "mass.m", "heavy"):
        simulate(m, parameters={"mass.m": "heavy"})


def test_unknown_constructor_argument_lists_the_known_ones():
    with expect(ModelError, ValueError, "Spring", "'k'", "c", "s_rel0"):
        tr.Spring(k=3.0)


def test_unknown_parameter_name_in_simulate():
    m = oscillator(s=0.1, v=0.0)
    with expect(ParameterError, ValueError, "spring.k", "spring.c"):
        simulate(m, parameters={"spring.k": 3.0})


def test_assigning_a_declared_quantity_is_rejected():
    m = oscillator(s=0.1, v=0.0)
    with expect(ModelError, ValueError, "mass.m"):
        m.mass.m = 2.0


def test_equation_that_is_not_an_equation():
    class Broken(Component):
        def equations(self):
            return [1.0]

    m = Model("broken")
    m.part = Broken()
    with expect(ModelError, ValueError, "part"):
        simulate(m)


# -- initial conditions --------------------------------------------------------------------------

def test_missing_initial_conditions_name_the_states():
    with expect(InitializationError, ValueError, "mass.s", "mass.v"):
        simulate(oscillator())


def test_missing_initial_condition_for_one_state():
    with expect(InitializationError, ValueError, "mass.s"):
        simulate(oscillator(v=0.0))


def test_conflicting_initial_conditions_name_both_variables():
    m = oscillator(s=1.0, v=0.0)
    m2 = Model("conflict")
    m2.fixed = tr.Fixed()
    m2.spring = tr.Spring(c=4.0, s_rel=0.5)
    m2.mass = tr.Mass(s=1.0, v=0.0)
    connect(m2.fixed.flange, m2.spring.flange_a)
    connect(m2.spring.flange_b, m2.mass.flange_a)
    simulate(m)   # the consistent one runs
    with expect(InitializationError, ValueError, "conflicting", "mass.s", "spring.s_rel"):
        simulate(m2)


def test_fixed_start_on_a_rigidly_held_mass_is_checked():
    """mass.s = 1 cannot hold when a rod ties the mass to a fixed point at 0."""
    m = Model("held")
    m.fixed = tr.Fixed(s0=0.0)
    m.rod = tr.Rod()
    m.mass = tr.Mass(s=1.0)
    connect(m.fixed.flange, m.rod.flange_a)
    connect(m.rod.flange_b, m.mass.flange_a)
    with expect(InitializationError, ValueError, "mass.s"):
        simulate(m)


def test_conflicting_initial_conditions_through_a_gear():
    m = Model("geared")
    m.inertia1 = rot.Inertia(J=1.0, phi=0.0, w=1.0)
    m.gear = rot.IdealGear(ratio=2.0)
    m.inertia2 = rot.Inertia(J=1.0, w=1.0)   # must be 0.5 given inertia1.w
    connect(m.inertia1.flange_b, m.gear.flange_a)
    connect(m.gear.flange_b, m.inertia2.flange_a)
    with expect(InitializationError, ValueError, "inertia2.w"):
        simulate(m)


def test_non_finite_rates_at_the_start_name_the_parameter():
    """A zero mass on a spring: the state derivative is infinite before casadi integrates."""
    m = oscillator(s=0.1, v=0.0)
    with expect(InitializationError, ValueError, "der(mass.v)", "mass.m = 0"):
        simulate(m, parameters={"mass.m": 0.0})


def test_failed_integration_names_the_algebraic_loop():
    """A massless node held by a saturating spring (f = f_max tanh(s/s_sat)) and pushed by
    twice an oscillator's position: the loop has no solution once |2 s(t)| > f_max = 1
    (t = asin(1/2)), and the integrator's failure names the loop's equation and unknown."""
    from loops import SaturatingSpring, pushed_node

    m = pushed_node("saturating", SaturatingSpring(f_max=1.0), tr.Force(),
                    tr.Mass(m=1.0, s=0.0, v=1.0), k=2.0)
    with pytest.raises(SimulationError, match=r"failed at t=0\.523\d*, integrating from t=0 to "
                                              r"t=3 \(idas\): IDASolve returned .* nonlinear "
                                              r"algebraic loop .* no solution there: "
                                              r"element: 0 = .*tanh.* for push\.s"):
        simulate(m, stop_time=3.0)


def test_failed_integration_names_the_instant(capsys):
    """Too few steps allowed (SUNDIALS counts them per output point: one here): the error
    gives the instant the solver stopped at (from its message, which is still printed) and
    the solver's reason."""
    stream = sys.stderr
    with pytest.raises(SimulationError) as info:
        simulate(oscillator(s=0.1, v=0.0), stop_time=10.0, interval=10.0, max_steps=20)
    assert sys.stderr is stream   # given back
    text = str(info.value)
    found = re.search(r"failed at t=(\S+), integrating from t=0 to t=10 \(cvodes\): CVode "
                      r"returned \"CV_TOO_MUCH_WORK\"\. .*\(At t = (\S+), mxstep steps taken "
                      r"before reaching tout\.\)", text)
    assert found, text
    assert 0 < float(found.group(1)) < 10 and found.group(2).startswith(found.group(1))
    assert "mxstep steps taken" in capsys.readouterr().err
