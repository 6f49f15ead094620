"""The remaining hybrid MSL elements against closed forms: a freewheel (OneWayClutch), a
gear with mesh efficiency and bearing friction (LossyGear), a gearbox with backlash, the
rolling resistance of a coasting mass and a vehicle rolling downhill against drag.

Each model is driven so that its motion can be written down by hand: phases of locked and
free-wheeling motion with their switching times, the output torque of a lossy gear, the
breakaway of a stuck gear under a ramp torque, the free flight across a backlash gap, the
constant deceleration ``Cr*g`` of a rolling body, and the tanh approach of a vehicle to
the velocity at which the downhill force balances rolling resistance and drag.
"""

import math

import numpy as np
import pytest

from acausal import Model, connect, simulate
from acausal.errors import ParameterError
from library import rotational as rot
from library import signals
from library import translational as tr

G = 9.80665


def _at(res, name, t):
    """Value of ``name`` at the last output point at time <= t."""
    return res[name][np.searchsorted(res.time, t, side="right") - 1]


def _near(events, t, tol):
    """Whether one of the event times is within tol of t."""
    return bool(np.any(np.abs(np.asarray(events) - t) < tol))


def test_one_way_clutch_locks_driving_and_free_wheels_when_overrun():
    # Torque T on the driver J1 for t < t1, -T until t2, +T after; the freewheel (clutch
    # disengaged) couples the driven inertia J2 only while it would otherwise overrun the
    # driver. Locked: both accelerate at T/(J1+J2) to w1 = T*t1/(J1+J2). Then the driver
    # brakes at -T/J1 while the driven coasts at w1; from t2 the driver catches up and
    # the pair locks again at t_eng = t2 + (w1 - w_a(t2))*J1/T.
    T, J1, J2, t1, t2 = 2.0, 1.0, 3.0, 1.0, 2.0
    m = Model("Freewheel")
    m.driver = rot.Inertia(J=J1, phi=0.0, w=0.0)
    m.driven = rot.Inertia(J=J2, phi=0.0, w=0.0)
    m.clutch = rot.OneWayClutch(fn_max=100)
    m.torque = rot.Torque()
    m.brake = signals.Step(height=-2 * T, offset=T, start_time=t1)
    m.drive = signals.Step(height=2 * T, start_time=t2)
    m.total = signals.Add()
    m.disengaged = signals.Constant(k=0)
    connect(m.brake.y, m.total.u1)
    connect(m.drive.y, m.total.u2)
    connect(m.total.y, m.torque.tau)
    connect(m.torque.flange, m.driver.flange_a)
    connect(m.driver.flange_b, m.clutch.flange_a)
    connect(m.clutch.flange_b, m.driven.flange_a)
    connect(m.disengaged.y, m.clutch.f_normalized)
    res = simulate(m, stop_time=4.0, interval=1e-3, rtol=1e-10, atol=1e-12)
    w1 = T * t1 / (J1 + J2)
    wa2 = w1 - T / J1 * (t2 - t1)
    t_eng = t2 + (w1 - wa2) * J1 / T
    assert t_eng == pytest.approx(3.0)
    # Locked: the driven inertia follows the driver, the clutch carries J2*a.
    assert _at(res, "clutch.locked", 0.5) == 1 and _at(res, "clutch.stuck", 0.5) == 1
    assert _at(res, "driven.w", 0.5) == pytest.approx(0.5 * w1, rel=1e-9)
    assert _at(res, "clutch.tau", 0.5) == pytest.approx(-J2 * T / (J1 + J2), rel=1e-9)
    # Braking the driver releases the clutch at t1 (startForward); the driven coasts.
    assert _near(res.events, t1, 1e-9)
    free = (res.time > t1 + 1e-6) & (res.time < t_eng - 1e-6)
    assert np.all(res["clutch.locked"][free] == 0)
    assert np.max(np.abs(res["clutch.tau"][free])) < 1e-12
    assert res["driven.w"][free] == pytest.approx(w1, rel=1e-8)
    driver = np.where(res.time[free] < t2, w1 - T / J1 * (res.time[free] - t1),
                      wa2 + T / J1 * (res.time[free] - t2))
    assert res["driver.w"][free] == pytest.approx(driver, abs=1e-8)
    # Re-engagement when w_rel returns to 0, then common acceleration again.
    assert _near(res.events, t_eng, 1e-8)
    assert _at(res, "clutch.locked", 3.5) == 1
    w_end = w1 + T / (J1 + J2) * (4.0 - t_eng)
    assert res["driven.w"][-1] == pytest.approx(w_end, rel=1e-8)
    assert res["driver.w"][-1] == pytest.approx(w_end, rel=1e-8)


def _lossy_gear(table, drive, ratio=2.0, J=2.0, stop_time=2.0):
    m = Model("LossyDrive")
    m.gear = rot.LossyGear(ratio=ratio, loss_table=table)
    m.load = rot.Inertia(J=J, phi=0.0, w=0.0)
    m.torque = rot.Torque()
    m.drive = drive
    connect(m.drive.y, m.torque.tau)
    connect(m.torque.flange, m.gear.flange_a)
    connect(m.gear.flange_b, m.load.flange_a)
    return simulate(m, stop_time=stop_time, interval=1e-3, rtol=1e-10, atol=1e-12)


def test_lossy_gear_delivers_eta_times_ratio_times_input_torque():
    # Constant efficiency eta, no bearing friction, flange_a driving forward with torque
    # tau: the load J sees eta*ratio*tau, so w_b = eta*ratio*tau*t/J; the loss is
    # (1 - eta)*tau.
    eta, ratio, tau, J = 0.9, 2.0, 10.0, 2.0
    res = _lossy_gear([[0, eta, eta, 0, 0]], signals.Constant(k=tau), ratio, J)
    assert res["load.w"] == pytest.approx(eta * ratio * tau * res.time / J, abs=1e-9)
    rolling = res.time > 1e-3
    assert np.all(res["gear.mode"][rolling] == 1)
    assert res["gear.tauLoss"][rolling] == pytest.approx((1 - eta) * tau, rel=1e-12)
    assert res["gear.w_a"][-1] == pytest.approx(ratio * res["load.w"][-1], rel=1e-12)
    assert res["gear.lossPower"][-1] == pytest.approx((1 - eta) * tau * res["gear.w_a"][-1],
                                                      rel=1e-9)
    assert res["gear.eta_mf1"][-1] == eta and res["gear.ideal"][-1] == 0


def test_lossy_gear_driven_from_flange_b_uses_eta_mf2():
    # The torque T drives flange_b, the inertia J sits on flange_a: flange_a.tau < 0
    # (quadrant 2), tauLoss = (1 - 1/eta_mf2)*flange_a.tau and flange_a receives
    # eta_mf2*T/ratio, so w_a = eta_mf2*T*t/(ratio*J); eta_mf1 plays no part.
    eta1, eta2, ratio, T, J = 0.9, 0.6, 2.0, 10.0, 0.5
    m = Model("BackDrive")
    m.gear = rot.LossyGear(ratio=ratio, loss_table=[[0, eta1, eta2, 0, 0]])
    m.rotor = rot.Inertia(J=J, phi=0.0, w=0.0)
    m.torque = rot.Torque()
    m.drive = signals.Constant(k=T)
    connect(m.drive.y, m.torque.tau)
    connect(m.rotor.flange_b, m.gear.flange_a)
    connect(m.gear.flange_b, m.torque.flange)
    res = simulate(m, stop_time=1.0, interval=1e-3, rtol=1e-10, atol=1e-12)
    assert res["rotor.w"] == pytest.approx(eta2 * T * res.time / (ratio * J), abs=1e-9)
    rolling = res.time > 1e-3
    assert np.all(res["gear.mode"][rolling] == 1) and np.all(res["gear.tau_etaPos"][rolling] == 0)
    assert res["gear.flange_a.tau"][-1] == pytest.approx(-eta2 * T / ratio, rel=1e-12)


def test_lossy_gear_sticks_under_small_torque_then_rolls():
    # Bearing friction Tf (eta = 1) and a ramp torque k*t: stuck (mode 0, w = 0, the gear
    # holds the whole torque as sa) until k*t = Tf, then rolling forward against Tf:
    # J*w_b = ratio*(k/2*(t^2 - tb^2) - Tf*(t - tb)).
    Tf, k, ratio, J = 3.0, 2.0, 2.0, 2.0
    res = _lossy_gear([[0, 1, 1, Tf, Tf]], signals.Ramp(height=10 * k, duration=10), ratio,
                      J, stop_time=4.0)
    tb = Tf / k
    rolling = (res["gear.mode"] == 1) | (res["gear.startForward"] == 1)
    assert res.time[np.flatnonzero(rolling)[0]] == pytest.approx(tb, abs=1e-9)
    # mode = forward once w_a > 0 beyond rounding (acausal.events.ROUNDING_ABS): w_a grows
    # as (t - tb)^2 from the breakaway.
    first = res.time[np.flatnonzero(res["gear.mode"] == 1)[0]]
    assert tb < first < tb + 1e-6
    stuck = (res.time > 1e-3) & (res.time < tb - 1e-6)
    assert np.all(res["gear.mode"][stuck] == 0) and np.all(res["gear.locked"][stuck] == 1)
    assert np.max(np.abs(res["load.w"][res.time < tb])) < 1e-12
    assert res["gear.tauLoss"][stuck] == pytest.approx(k * res.time[stuck], abs=1e-9)
    t = 4.0
    w = ratio * (k / 2 * (t ** 2 - tb ** 2) - Tf * (t - tb)) / J
    assert res["load.w"][-1] == pytest.approx(w, rel=1e-8)
    assert res["gear.tauLoss"][-1] == pytest.approx(Tf, rel=1e-12)


def test_lossy_gear_table_is_checked():
    with pytest.raises(ParameterError, match="rows"):
        rot.LossyGear(loss_table=[[0, 1, 1]])
    with pytest.raises(ParameterError, match="efficienc"):
        rot.LossyGear(loss_table=[[0, 1.2, 1, 0, 0]])
    with pytest.raises(ParameterError, match="zero"):
        rot.LossyGear(ratio=0)


def test_gearbox_crosses_its_backlash_in_the_free_flight_time():
    # A motor J1 at w0 drives a load J2 at rest through an ideal gearbox (ratio, backlash
    # b, stiff undamped spring c): the gear output turns at w0/ratio and closes the half
    # gap b/2 at t1 = b*ratio/(2*w0). J1*ratio^2 = J2, so the elastic contact (half a
    # period pi*sqrt(Jr/c), Jr = J2/2) swaps the reflected speeds: the load leaves at
    # w0/ratio and crosses the whole gap b in b*ratio/w0.
    J1, J2, w0, ratio, b, c = 1.0, 4.0, 2.0, 2.0, 0.1, 1e4
    m = Model("GearboxGap")
    m.motor = rot.Inertia(J=J1, phi=0.0, w=w0)
    m.gearbox = rot.Gearbox(ratio=ratio, c=c, b=b)
    m.load = rot.Inertia(J=J2, phi=0.0, w=0.0)
    connect(m.motor.flange_b, m.gearbox.flange_a)
    connect(m.gearbox.flange_b, m.load.flange_a)
    res = simulate(m, stop_time=0.3, interval=1e-4, rtol=1e-10, atol=1e-12)
    t1 = b * ratio / (2 * w0)
    t2 = t1 + math.pi * math.sqrt(J2 / 2 / c)
    t3 = t2 + b * ratio / w0
    assert res.events[0] == pytest.approx(t1, abs=1e-10)
    assert _near(res.events, t2, 1e-9) and _near(res.events, t3, 1e-9)
    gap = res.time < t1
    assert np.all(res["gearbox.elastoBacklash.tau"][gap] == 0)
    assert res["gearbox.phi_rel"][gap] == pytest.approx(-w0 / ratio * res.time[gap], abs=1e-10)
    flight = (res.time > t2 + 1e-6) & (res.time < t3 - 1e-6)
    assert res["load.w"][flight] == pytest.approx(w0 / ratio, rel=1e-7)
    assert np.max(np.abs(res["motor.w"][flight])) < 1e-6
    squeeze = np.maximum(np.abs(res["gearbox.phi_rel"]) - b / 2, 0)
    energy = (0.5 * J1 * res["motor.w"] ** 2 + 0.5 * J2 * res["load.w"] ** 2
              + 0.5 * c * squeeze ** 2)
    assert energy == pytest.approx(0.5 * J1 * w0 ** 2, rel=1e-8)


def test_gearbox_parameters_are_bound_into_its_parts():
    """gearbox.ratio, c and b set in a run reach the lossy gear and the backlash (MSL's
    final bindings): the same run as the gearbox built with them."""
    def model(**values):
        m = Model("GearboxGap")
        m.motor = rot.Inertia(J=1.0, phi=0.0, w=2.0)
        m.gearbox = rot.Gearbox(**values)
        m.load = rot.Inertia(J=4.0, phi=0.0, w=0.0)
        connect(m.motor.flange_b, m.gearbox.flange_a)
        connect(m.gearbox.flange_b, m.load.flange_a)
        return m
    from acausal import build
    rm = build(model(ratio=2.0, c=1e4, b=0.1))
    assert rm.bindings["gearbox.lossyGear.ratio"] == "gearbox.ratio"
    assert rm.bindings["gearbox.elastoBacklash.b"] == "gearbox.b"
    changed = {"gearbox.ratio": 3.0, "gearbox.c": 2e4, "gearbox.b": 0.05}
    res = simulate(rm, stop_time=0.3, interval=1e-3, rtol=1e-10, atol=1e-12,
                   parameters=changed)
    ref = simulate(model(ratio=3.0, c=2e4, b=0.05), stop_time=0.3, interval=1e-3,
                   rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(res.events, ref.events, rtol=0, atol=1e-12)
    assert np.max(np.abs(res["load.w"] - ref["load.w"])) < 1e-10


@pytest.mark.parametrize("reg", ["Exp", "Linear"])
def test_rolling_resistance_decelerates_a_coasting_mass_at_cr_g(reg):
    # A mass rolling at v_init decelerates at Cr*g (the normal force m*g) while v > v0;
    # with linear regularization it reaches v0 at ta = (v_init - v0)/(Cr*g) and then
    # decays as v0*exp(-Cr*g*(t - ta)/v0), so it comes to rest at
    # s = v_init*ta - Cr*g*ta^2/2 + v0^2/(Cr*g) (in infinite time).
    mass, cr, v_init, v0 = 2.0, 0.05, 3.0, 0.1
    m = Model("Coasting")
    m.mass = tr.Mass(m=mass, s=0.0, v=v_init)
    m.roll = tr.RollingResistance(fWeight=mass * G, CrConstant=cr, v0=v0, reg=reg)
    connect(m.mass.flange_b, m.roll.flange)
    res = simulate(m, stop_time=8.0, interval=1e-3, rtol=1e-10, atol=1e-12)
    ta = (v_init - v0) / (cr * G)
    rolling = res.time < ta - 0.5 * v0 / (cr * G)
    assert res["mass.v"][rolling] == pytest.approx(v_init - cr * G * res.time[rolling],
                                                   abs=1e-12)
    assert res["roll.f"][rolling] == pytest.approx(cr * mass * G, rel=1e-12)
    assert res["roll.f_nominal"][0] == pytest.approx(-cr * mass * G, rel=1e-15)
    if reg == "Linear":
        after = res.time >= ta
        assert res["mass.v"][after] == pytest.approx(
            v0 * np.exp(-cr * G * (res.time[after] - ta) / v0), rel=1e-6, abs=1e-12)
        s_rest = v_init * ta - cr * G * ta ** 2 / 2 + v0 ** 2 / (cr * G)
        # At t_end the mass still has v(t_end)*v0/(Cr*g) to go.
        s_end = s_rest - res["mass.v"][-1] * v0 / (cr * G)
        assert res["mass.s"][-1] == pytest.approx(s_end, abs=1e-9)


def test_rolling_resistance_on_an_inclination_input():
    # The normal force is fWeight*cos(atan(inclination)): a 3-4-5 slope scales it by 0.8.
    m = Model("Slope")
    m.mass = tr.Mass(m=1.0, s=0.0, v=2.0)
    m.roll = tr.RollingResistance(fWeight=G, CrConstant=0.1, use_inclination_input=True,
                                  use_cr_input=True)
    m.slope = signals.Constant(k=0.75)
    m.cr = signals.Constant(k=0.1)
    connect(m.slope.y, m.roll.inclination)
    connect(m.cr.y, m.roll.cr)
    connect(m.mass.flange_b, m.roll.flange)
    res = simulate(m, stop_time=1.0, interval=1e-2, rtol=1e-10, atol=1e-12)
    assert res["mass.v"][-1] == pytest.approx(2.0 - 0.1 * G * 0.8, rel=1e-12)


def test_vehicle_rolls_downhill_to_its_terminal_velocity():
    # On a downhill grade (inclination -tan(alpha)) the net force is
    # F - D*v^2 with F = m*g*sin(alpha) - Cr*m*g*cos(alpha), D = rho*Cd*A/2, and the
    # drive train adds J/R^2 to the mass: v = vt*tanh(atanh(v0/vt) + t*sqrt(F*D)/M),
    # vt = sqrt(F/D), M = m + J/R^2.
    mv, J, R, A, Cd, rho, cr, grade, v0 = 1200.0, 2.0, 0.3, 2.2, 0.3, 1.2, 0.012, 0.08, 5.0
    m = Model("Downhill")
    m.vehicle = tr.Vehicle(m=mv, J=J, R=R, A=A, Cd=Cd, rho=rho, CrConstant=cr,
                           inclinationConstant=-grade, s=0.0, v=v0)
    res = simulate(m, stop_time=300.0, interval=0.1, rtol=1e-10, atol=1e-10)
    alpha = math.atan(grade)
    F = mv * G * math.sin(alpha) - cr * mv * G * math.cos(alpha)
    D = 0.5 * rho * Cd * A
    vt, M = math.sqrt(F / D), mv + J / R ** 2
    v = vt * np.tanh(np.arctanh(v0 / vt) + res.time * math.sqrt(F * D) / M)
    assert res["vehicle.v"] == pytest.approx(v, rel=1e-8)
    assert res["vehicle.v"][-1] == pytest.approx(vt, rel=5e-4)
    # The forces at the end balance: m*g*sin = drag + rolling resistance.
    drag, roll = -res["vehicle.fDrag.f"][-1], res["vehicle.fRoll.f"][-1]
    assert roll == pytest.approx(cr * mv * G * math.cos(alpha), rel=1e-12)
    assert drag == pytest.approx(-D * res["vehicle.v"][-1] ** 2, rel=1e-9)
    assert res["vehicle.inertia.w"][-1] * R == pytest.approx(res["vehicle.v"][-1], rel=1e-12)


def test_vehicle_parameters_are_bound_into_its_parts():
    """As MSL's final bindings: a run that sets vehicle.m (and the resistances) moves the
    mass, the rolling resistance's weight and the grade force; the same as a vehicle built
    with those values."""
    def downhill(**values):
        m = Model("Downhill")
        m.vehicle = tr.Vehicle(A=2.2, Cd=0.3, inclinationConstant=-0.08, s=0.0, v=5.0,
                               **values)
        return m
    from acausal import build
    rm = build(downhill())
    assert rm.bindings["vehicle.mass.m"] == "vehicle.m"
    assert rm.bindings["vehicle.fRoll.fWeight"] == "(vehicle.m*vehicle.g)"
    assert "vehicle.mass.m" not in rm.parameter_names
    changed = {"vehicle.m": 1500.0, "vehicle.CrConstant": 0.02, "vehicle.rho": 1.1}
    res = simulate(rm, stop_time=20.0, interval=0.1, rtol=1e-10, atol=1e-10,
                   parameters=changed)
    ref = simulate(downhill(m=1500.0, CrConstant=0.02, rho=1.1), stop_time=20.0,
                   interval=0.1, rtol=1e-10, atol=1e-10)
    assert np.max(np.abs(res["vehicle.v"] - ref["vehicle.v"])) < 1e-9
    assert res["vehicle.fRoll.fWeight"][0] == pytest.approx(1500.0 * G, rel=1e-15)
