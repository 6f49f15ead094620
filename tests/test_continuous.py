"""Continuous-time blocks (library.continuous) against their closed-form responses.

Runs with rtol 1e-10, atol 1e-12; responses must match within 1e-7 (cvodes's global error
is some ten times its local tolerance over these horizons).
"""

import numpy as np
import pytest
from scipy.linalg import expm

from acausal import InitializationError, Model, ParameterError, ParameterTypeError, connect, simulate
from library import continuous, signals
from library import rotational as rot
from library.continuous import Init


def driven(block, source, stop_time=2.0):
    """Simulate ``block`` fed by the signal ``source``."""
    m = Model("driven")
    m.src = source
    m.block = block
    connect(m.src.y, m.block.u)
    return simulate(m, stop_time=stop_time, interval=0.01, rtol=1e-10, atol=1e-12)


def close(actual, expected, tol=1e-7):
    np.testing.assert_allclose(actual, expected, rtol=0, atol=tol)


def _speed_loop(controller, w_ref=10.0, J=0.5):
    """An inertia whose speed ``controller`` drives to ``w_ref`` by a torque: a LimPID
    takes set point and measurement, a SISO controller their difference."""
    m = Model("speed_loop")
    m.reference = signals.Constant(k=w_ref)
    m.controller = controller
    m.torque = rot.Torque()
    m.inertia = rot.Inertia(J=J, phi=0.0, w=0.0)
    m.speed = rot.SpeedSensor()
    if isinstance(controller, continuous.LimPID):
        connect(m.reference.y, m.controller.u_s)
        connect(m.speed.w, m.controller.u_m)
    else:
        m.error = signals.Feedback()
        connect(m.reference.y, m.error.u1)
        connect(m.speed.w, m.error.u2)
        connect(m.error.y, m.controller.u)
    connect(m.controller.y, m.torque.tau)
    connect(m.torque.flange, m.inertia.flange_a)
    connect(m.inertia.flange_b, m.speed.flange)
    return m


def test_integrator_of_a_sine():
    res = driven(continuous.Integrator(k=2.0, y_start=0.5), signals.Sine(amplitude=1.5, f=1.0))
    w = 2 * np.pi
    close(res["block.y"], 0.5 + 2.0 * 1.5 * (1 - np.cos(w * res.time)) / w)


@pytest.mark.parametrize("init, y0", [(Init.InitialState, 0.3), (Init.SteadyState, 2.0 * 1.5),
                                      (Init.InitialOutput, 0.3)])
def test_first_order_step_response_and_initialization(init, y0):
    """y = k u + (y0 - k u) exp(-t/T) for a constant u = 1.5; the steady state starts at
    k u and stays."""
    res = driven(continuous.FirstOrder(k=2.0, T=0.4, y_start=0.3, init_type=init),
                 signals.Constant(k=1.5))
    close(res["block.y"], 3.0 + (y0 - 3.0) * np.exp(-res.time / 0.4))


def test_second_order_step_response():
    """Underdamped (D = 0.2) step response from rest: k (1 - exp(-D w t) (cos wd t +
    D w / wd sin wd t)), wd = w sqrt(1 - D^2)."""
    k, w, d = 1.5, 10.0, 0.2
    res = driven(continuous.SecondOrder(k=k, w=w, D=d), signals.Constant(k=1.0))
    t, wd = res.time, w * np.sqrt(1 - d**2)
    close(res["block.y"],
          k * (1 - np.exp(-d * w * t) * (np.cos(wd * t) + d * w / wd * np.sin(wd * t))))
    close(res["block.yd"], k * w**2 / wd * np.exp(-d * w * t) * np.sin(wd * t))


def test_second_order_initial_output_starts_at_rest():
    res = driven(continuous.SecondOrder(k=1.0, w=5.0, D=1.0, y_start=0.7,
                                        init_type=Init.InitialOutput), signals.Constant(k=1.0))
    t = res.time   # critically damped from y = 0.7 at rest towards 1
    close(res["block.y"], 1 - 0.3 * (1 + 5.0 * t) * np.exp(-5.0 * t))


def test_derivative_of_a_ramp():
    """u = 3 t: x follows with lag T, y = k/T (u - x) = 3 k (1 - exp(-t/T))."""
    res = driven(continuous.Derivative(k=2.0, T=0.05), signals.Ramp(height=6.0, duration=2.0))
    close(res["block.y"], 6.0 * (1 - np.exp(-res.time / 0.05)))


def test_pi_step_response():
    """u = 1 from t = 0: y = k (1 + t/T) (x from 0)."""
    res = driven(continuous.PI(k=0.8, T=0.25), signals.Constant(k=1.0))
    close(res["block.y"], 0.8 * (1 + res.time / 0.25))


def test_pid_on_a_ramp():
    """u = t: y = k (t + t^2/(2 Ti) + Td (1 - exp(-t/Tf))), Tf = Td/Nd."""
    k, ti, td, nd = 2.0, 0.5, 0.1, 10.0
    res = driven(continuous.PID(k=k, Ti=ti, Td=td, Nd=nd), signals.Ramp(height=2.0, duration=2.0))
    t, tf = res.time, td / nd
    close(res["block.y"], k * (t + t**2 / (2 * ti) + td * (1 - np.exp(-t / tf))))


def test_pid_initial_output():
    """y(0) = y_start with the derivative block at steady state (x_d = u)."""
    res = driven(continuous.PID(k=2.0, Ti=0.5, Td=0.1, y_start=1.0,
                                init_type=Init.InitialOutput), signals.Constant(k=0.25))
    assert res["block.y"][0] == pytest.approx(1.0, abs=1e-12)
    assert res["block.x_d"][0] == pytest.approx(0.25, abs=1e-12)
    close(res["block.y"], 1.0 + 2.0 * 0.25 * res.time / 0.5)


def test_pi_speed_control_of_an_inertia():
    """A PI controller drives an inertia's speed to a reference through a torque: with
    e = w_ref - w, J w' = k (e + x), x' = e/T, a linear system solved by its matrix
    exponential."""
    J, k, T, w_ref = 0.5, 4.0, 0.2, 10.0
    res = simulate(_speed_loop(continuous.PI(k=k, T=T), w_ref, J), stop_time=4.0,
                   interval=0.01, rtol=1e-10, atol=1e-12)
    # States (w, x): w' = k (w_ref - w + x)/J, x' = (w_ref - w)/T; affine, so augment by 1.
    a = np.array([[-k / J, k / J, k * w_ref / J], [-1 / T, 0.0, w_ref / T], [0, 0, 0]])
    expected = np.array([expm(a * t) @ [0.0, 0.0, 1.0] for t in res.time])
    close(res["inertia.w"], expected[:, 0])
    close(res["controller.x"], expected[:, 1])
    assert abs(res["inertia.w"][-1] - w_ref) < 1e-5   # integral action: no lasting error


def test_no_init_needs_the_model_to_fix_the_state():
    with pytest.raises(InitializationError, match="block.y"):
        driven(continuous.FirstOrder(init_type=Init.NoInit), signals.Constant(k=1.0))


def test_bad_arguments_are_refused():
    with pytest.raises(ParameterTypeError, match="FirstOrder: init_type must be a "
                                                 "library.continuous.Init"):
        continuous.FirstOrder(init_type="steady")
    with pytest.raises(ParameterError, match="T"):
        continuous.FirstOrder(T=0.0)


def test_lim_pid_unlimited_is_the_pid():
    """With wide limits and both set-point weights 1, LimPID's output is PID's of the error
    (two set points and measurements that differ)."""
    m = Model("pids")
    m.u_s = signals.Sine(amplitude=2.0, f=0.7)
    m.u_m = signals.Ramp(height=1.5, duration=2.0)
    m.error = signals.Feedback()
    m.pid = continuous.PID(k=2.0, Ti=0.4, Td=0.05, Nd=8.0)
    m.lim = continuous.LimPID(k=2.0, Ti=0.4, Td=0.05, Nd=8.0, wd=1.0, yMax=1e6)
    for a, b in ((m.u_s.y, m.error.u1), (m.u_m.y, m.error.u2), (m.error.y, m.pid.u),
                 (m.u_s.y, m.lim.u_s), (m.u_m.y, m.lim.u_m)):
        connect(a, b)
    res = simulate(m, stop_time=2.0, interval=0.01, rtol=1e-10, atol=1e-12)
    close(res["lim.y"], res["pid.y"], 1e-9)
    close(res["lim.controlError"], res["error.y"], 1e-12)


def test_lim_pid_saturates_and_winds_back():
    """PI speed control with the torque limited to 8 N.m: the inertia first accelerates at
    the limit (w = 16 t exactly), and the whole run, anti-windup included, follows the
    loop written out by hand and integrated by scipy (1e-7)."""
    from scipy.integrate import solve_ivp

    J, k, ti, ni, y_max, w_ref = 0.5, 4.0, 0.2, 0.9, 8.0, 10.0
    ctrl = continuous.LimPID(controller_type=continuous.SimpleController.PI, k=k, Ti=ti,
                             Ni=ni, yMax=y_max)
    res = simulate(_speed_loop(ctrl, w_ref, J), stop_time=4.0, interval=0.01, rtol=1e-10,
                   atol=1e-12)

    def rates(t, x):
        w, xi = x
        e = w_ref - w
        v = k * (e + xi)
        y = min(max(v, -y_max), y_max)
        return [y / J, (e + (y - v) / (k * ni)) / ti]

    ref = solve_ivp(rates, (0.0, 4.0), [0.0, 0.0], t_eval=res.time, method="DOP853",
                    rtol=1e-12, atol=1e-12)
    close(res["inertia.w"], ref.y[0])
    close(res["controller.x_i"], ref.y[1])
    assert res["controller.y"].max() == pytest.approx(y_max, abs=1e-12)
    saturated = res.time < 0.3
    close(res["inertia.w"][saturated], 16.0 * res.time[saturated], 1e-9)
    assert abs(res["inertia.w"][-1] - w_ref) < 1e-5   # integral action: no lasting error


def test_lim_pid_proportional_only_and_initial_output():
    ctrl = continuous.LimPID(controller_type=continuous.SimpleController.P, k=0.5, yMax=100.0)
    res = simulate(_speed_loop(ctrl), stop_time=1.0, interval=0.01, rtol=1e-10, atol=1e-12)
    # w' = k (w_ref - w)/J: w = w_ref (1 - exp(-k t / J)); no integral or derivative state.
    close(res["inertia.w"], 10.0 * (1 - np.exp(-res.time)))
    assert np.all(res["controller.x_i"] == 0) and np.all(res["controller.x_d"] == 0)
    ctrl = continuous.LimPID(k=4.0, Ti=0.2, yMax=8.0, y_start=3.0, init_type=Init.InitialOutput)
    res = simulate(_speed_loop(ctrl), stop_time=0.1, interval=0.01)
    assert res["controller.y"][0] == pytest.approx(3.0, abs=1e-10)


def test_lim_pid_refuses_bad_settings():
    with pytest.raises(ParameterError, match="controller gain k must be non-zero"):
        continuous.LimPID(k=0.0)
    with pytest.raises(ParameterError, match="yMin = 2 is above yMax = 1"):
        continuous.LimPID(yMax=1.0, yMin=2.0)
    with pytest.raises(ParameterTypeError, match="controller_type must be a library."
                                                 "continuous.SimpleController"):
        continuous.LimPID(controller_type="PI")


def test_msl_pid_controller_example():
    """Blocks.Examples.PID_Controller: the drive rests in steady state until the reference
    starts (0.5 s): the controller holds the 10 N.m load (y = -10, spring twisted by 10/c);
    the speed follows the reference while the torque is free, the deceleration needs 13 N.m
    (3 kg.m2 at 1 rad/s2 against the load) and the torque saturates at -12, so the drive
    overshoots the reference angle; it ends at rest, holding the load again."""
    from library.examples.msl_blocks import pid_controller

    res = simulate(pid_controller(), stop_time=4.0, interval=0.002, rtol=1e-10, atol=1e-12)
    t = res.time
    rest = t < 0.5
    for name in ("inertia1.phi", "inertia1.w", "PI.x_i", "PI.y", "spring.phi_rel",
                 "integrator.y"):
        assert np.ptp(res[name][rest]) < 1e-12, name
    assert res["PI.y"][0] == pytest.approx(-10.0, abs=1e-12)
    assert res["spring.phi_rel"][0] == pytest.approx(10.0 / 1e4, abs=1e-15)
    assert res["PI.y"].min() == pytest.approx(-12.0, abs=1e-12)
    assert res["PI.y"].max() < 12.0
    # Until the deceleration starts (2.07 s) the speed follows the reference closely.
    tracking = (t > 0.5) & (t < 2.07)
    assert np.max(np.abs(res["inertia1.w"] - res["integrator.y"])[tracking]) < 0.03
    assert res["inertia1.phi"][-1] > np.pi / 2 + 0.2            # the overshoot
    assert abs(res["inertia1.w"][-1]) < 1e-3 and abs(res["PI.y"][-1] + 10.0) < 1e-3
