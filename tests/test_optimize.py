"""optimize(): design optimization of parameters against objectives in model variables."""

import math

import numpy as np
import pytest

from acausal import ModelError, ParameterError
from acausal.estimation import OptimizationError, integral, optimize, path, terminal

from test_fit import oscillator

D_OPT = math.sqrt(4.0 * 0.1)   # damping ratio 1/2 minimizes the integral of x^2


@pytest.mark.parametrize("options", [{}, {"hessian": "exact"},
                                     {"intervals": 20, "hessian": "exact"}])
def test_integral_of_squared_position_gives_damping_ratio_one_half(options):
    opt = optimize(oscillator(), integral("mass.s**2"), {"damper.d": 0.2},
                   bounds={"damper.d": (0.01, 5.0)}, stop_time=30.0, **options)
    assert opt.parameters["damper.d"] == pytest.approx(D_OPT, rel=1e-3)
    # Closed form of the minimum: x0^2 / (4 zeta w) * (1 + 4 zeta^2) at zeta = 1/2.
    w = math.sqrt(4.0 / 0.1)
    assert opt.objective == pytest.approx(0.1**2 / (2 * w) * 2, rel=1e-5)
    assert opt.success and opt.iterations < 30
    assert opt.result.parameters["damper.d"] == pytest.approx(opt.parameters["damper.d"])


def closed_form_cost(d, c=4.0, m=0.1, x0=0.1):
    """Integral of x^2 over [0, inf) of the free oscillator released at rest from x0."""
    w = math.sqrt(c / m)
    zeta = d / (2 * math.sqrt(c * m))
    return x0**2 * (1 + 4 * zeta**2) / (4 * zeta * w)


def test_closed_form_of_the_integral_of_squared_position():
    from scipy.linalg import solve_continuous_lyapunov

    # Independent check: J = x0^T P x0 with A^T P + P A = -diag(1, 0).
    for d in (0.05, 0.4, D_OPT, 2.0):
        A = np.array([[0.0, 1.0], [-4.0 / 0.1, -d / 0.1]])
        P = solve_continuous_lyapunov(A.T, -np.diag([1.0, 0.0]))
        assert closed_form_cost(d) == pytest.approx(P[0, 0] * 0.1**2, rel=1e-12)
    # Its minimum is at zeta = 1/2, d = sqrt(c m), where it equals x0^2 / w.
    h = 1e-6
    slope = (closed_form_cost(D_OPT + h) - closed_form_cost(D_OPT - h)) / (2 * h)
    assert abs(slope) < 1e-8
    assert closed_form_cost(D_OPT) == pytest.approx(0.1**2 / math.sqrt(40.0), rel=1e-12)


def test_defaults_converge_from_light_damping():
    # From the model's own d = 0.1 (damping ratio 0.08) with every option at its default:
    # multiple shooting with the limited-memory Hessian did not converge here in 200
    # iterations; the default is single shooting without path constraints.
    opt = optimize(oscillator(d=0.1), integral("mass.s**2"), ["damper.d"], stop_time=30.0,
                   bounds={"damper.d": (0.01, 5.0)})
    assert opt.success
    assert abs(opt.parameters["damper.d"] - D_OPT) < 1e-5
    # The horizon's tail beyond 30 s is exp(-2 * 95) of the whole.
    assert opt.objective == pytest.approx(closed_form_cost(D_OPT), rel=1e-6)


def test_callable_expressions_and_weighted_sums():
    opt = optimize(oscillator(), 2.0 * integral(lambda v: v["mass.s"] ** 2), ["damper.d"],
                   stop_time=30.0, intervals=1)
    assert opt.parameters["damper.d"] == pytest.approx(D_OPT, rel=1e-3)
    assert opt.objective == pytest.approx(2 * 0.1**2 / math.sqrt(40.0), rel=1e-5)
    # Penalizing the velocity too (its integral falls with damping) asks for more damping;
    # closed form: minimize (1 + 4 z^2)/z + k/z over z gives z = sqrt(1 + k*w^2)/2.
    k = 0.01
    opt2 = optimize(oscillator(), integral("mass.s**2") + k * integral("mass.v**2"),
                    ["damper.d"], stop_time=30.0, intervals=1)
    zeta = math.sqrt(1 + k * 40.0) / 2
    assert opt2.parameters["damper.d"] == pytest.approx(2 * zeta * math.sqrt(4.0 * 0.1),
                                                         rel=1e-4)


def test_active_path_constraint_limits_the_undershoot():
    # At zeta = 1/2 the first undershoot is 0.1*exp(-pi/sqrt(3)) = 0.0163 m; forbid > 0.01.
    opt = optimize(oscillator(), integral("mass.s**2"), ["damper.d"],
                   constraints=[path("mass.s", lower=-0.01)], stop_time=30.0,
                   intervals=30, path_points=20)
    assert opt.parameters["damper.d"] > D_OPT * 1.05
    assert opt.constraints[0].min() == pytest.approx(-0.01, abs=1e-6)
    assert opt.result["mass.s"].min() > -0.0101


def test_terminal_constraint_and_start_value_as_design_variable():
    # Choose the release position so that the mass is at 0.02 m after 0.5 s.
    opt = optimize(oscillator(), integral("mass.v**2"), {"mass.s": 0.1},
                   constraints=[terminal("mass.s", lower=0.02, upper=0.02)], stop_time=0.5,
                   intervals=1)
    assert opt.constraints[0][0] == pytest.approx(0.02, abs=1e-8)
    assert opt.result["mass.s"][-1] == pytest.approx(0.02, abs=1e-6)


def test_expression_errors_name_the_problem():
    with pytest.raises(ModelError, match=r"mass\.x"):
        optimize(oscillator(), integral("mass.x**2"), ["damper.d"], stop_time=1.0)
    with pytest.raises(ModelError, match=r"'mass\.q' is not a variable.*did you mean"):
        optimize(oscillator(), integral(lambda v: v["mass.q"]), ["damper.d"], stop_time=1.0)
    with pytest.raises(ModelError, match=r"not a valid expression"):
        optimize(oscillator(), integral("mass.s**"), ["damper.d"], stop_time=1.0)
    with pytest.raises(ParameterError, match=r"is a constraint"):
        optimize(oscillator(), path("mass.s", upper=1.0), ["damper.d"], stop_time=1.0)
    with pytest.raises(ParameterError, match=r"no lower or upper bound"):
        optimize(oscillator(), integral("mass.s**2"), ["damper.d"],
                 constraints=[terminal("mass.s")], stop_time=1.0)
    with pytest.raises(ParameterError, match=r"'damper\.dd'"):
        optimize(oscillator(), integral("mass.s**2"), ["damper.dd"], stop_time=1.0)


def test_infeasible_problem_reports_ipopt_status():
    with pytest.raises(OptimizationError, match=r"IPOPT status") as info:
        optimize(oscillator(), integral("mass.s**2"), ["damper.d"],
                 constraints=[terminal("mass.s", lower=0.5)], stop_time=1.0, intervals=1,
                 max_iter=50)
    assert info.value.status != "Solve_Succeeded"
    assert np.isfinite(len(str(info.value)))
