"""The comparison behind check_fmu: event instants side by side, the solver's resolution
(issue #22, points 1 and 2)."""

import numpy as np
import pytest

from acausal.fmi.check import DEFAULT_TOLERANCE, FMUCheck, compare_signals, signal_deviation

# A unit step at t = 0.2 recorded as simulate() records it: left, then right limit.
REF_T = np.array([0.0, 0.1, 0.2, 0.2, 0.3, 0.4])
REF_Y = np.array([0.0, 0.0, 0.0, 1.0, 1.0, 1.0])


@pytest.mark.parametrize("left", [0.0, 1.0])
def test_event_instant_compared_side_by_side(left):
    # An FMU may give the new value already at the instant (a time relation evaluated at
    # t = 0.2 before the event is handled): either side counts for the left limit.
    fmu = np.array([0.0, 0.0, left, 1.0, 1.0, 1.0])
    assert signal_deviation(REF_T, fmu, REF_T, REF_Y) == (0.0, 0.0)


def test_wrong_right_limit_is_found_with_its_time():
    fmu = np.array([0.0, 0.0, 0.0, 0.0, 1.0, 1.0])
    assert signal_deviation(REF_T, fmu, REF_T, REF_Y) == (1.0, 0.2)


def test_wrong_value_between_events_is_found():
    fmu = REF_Y + np.array([0, 0, 0, 0, 0.25, 0])
    assert signal_deviation(REF_T, fmu, REF_T, REF_Y) == (0.25, 0.3)


def test_grid_without_event_rows_never_interpolates_across_the_event():
    # Co-Simulation output: no row at the event; off-grid points between grid points.
    t = np.array([0.0, 0.15, 0.25, 0.4])
    fmu = np.array([0.0, 0.0, 1.0, 1.0])
    assert signal_deviation(t, fmu, REF_T, REF_Y) == (0.0, 0.0)
    # An FMU row at the instant alone may hold either value.
    assert compare_signals([0.2], [1.0], REF_T, REF_Y) == 0.0
    assert compare_signals([0.2], [0.0], REF_T, REF_Y) == 0.0
    assert compare_signals([0.2], [0.5], REF_T, REF_Y) == pytest.approx(0.5, abs=1e-15)


def test_tiny_signal_judged_by_the_solver_resolution():
    # A signal that moves 1e-9 (a far mass of a long chain): a deviation of 1e-12 is 5e-4
    # of its range, but far below what a solver at rtol 1e-9 resolves for it.
    t = np.linspace(0.0, 1.0, 101)
    ref = 1e-9 * np.sin(2 * np.pi * t)
    fmu = ref + 1e-12
    assert compare_signals(t, fmu, t, ref) == pytest.approx(5e-4, rel=1e-6)
    assert compare_signals(t, fmu, t, ref, atol=1e-9 * (1.0 + 1e-9)) == 0.0
    # A real error on it stays visible: 3e-9 off, 2e-9 beyond the resolution.
    off = ref.copy()
    off[70] += 3e-9
    err, at = signal_deviation(t, off, t, ref, atol=1e-9)
    assert err == pytest.approx(1.0, rel=1e-6) and at == pytest.approx(0.7, abs=1e-12)


def test_resolution_only_discounts():
    t = np.linspace(0.0, 1.0, 11)
    ref = 2.0 * t
    assert compare_signals(t, ref + 1e-3, t, ref, atol=1e-9) == pytest.approx(
        (1e-3 - 1e-9) / 2.0, rel=1e-12)


def test_report_names_signal_and_time():
    check = FMUCheck(path="x.fmu", model="x", fmi_version="2.0",
                     runs={"ModelExchange": {"points": 3, "error": None},
                           "CoSimulation": {"points": 3, "error": None}},
                     errors={"ModelExchange": {"a": 1e-7, "b": 3e-4},
                             "CoSimulation": {"a": 0.0, "b": 0.0}},
                     times={"ModelExchange": {"a": 0.1, "b": 0.3137},
                            "CoSimulation": {"a": 0.0, "b": 0.0}})
    assert check.tolerance == DEFAULT_TOLERANCE == 1e-4
    text = str(check)
    assert ("simulate ModelExchange: FAILED (3 points, largest deviation from native "
            "3.00e-04 of range (b at t = 0.3137 s) > 0.0001)") in text
    assert ("simulate CoSimulation: ok (3 points, every signal equal to native within the "
            "solver's resolution)") in text
    assert not check.ok and text.endswith("check FAILED")
