"""MSL's ``useHeatPort`` on the lossy mechanical elements (``use_heat_port=True``).

Each element dissipates into a heat capacitor on its ``heatPort``; the first law must hold
at every output point: kinetic + spring energy + heat stored in the capacitor is constant
(the element's ``heatPort.Q_flow = -lossPower`` is the only way energy leaves the
mechanics). Tolerance: 1e-7 of the initial energy (rtol=1e-10, atol=1e-12), except where a
line says otherwise. Without the port an element has no ``heatPort`` and its mechanics are
those with the port.
"""

import numpy as np
import pytest

from acausal import Model, connect, simulate
from library import rotational as rot
from library import signals
from library import thermal as th
from library import translational as tr
from library.thermal.interfaces import HeatPort

RTOL, ATOL = 1e-10, 1e-12
ENERGY_TOL = 1e-7         # of the initial energy
# The capacitor that takes the losses: small, so that the heat stored, C*(T - T0), is not
# lost in the integrator's relative error of T (~rtol*T0 per step).
C_CAP, T0 = 0.1, 300.0    # J/K, K
ALPHA20_COPPER = 3.92e-3  # 1/K (Modelica.Electrical.Machines.Thermal.Constants.alpha20Copper)


def test_damper_heats_a_capacitor_by_the_kinetic_energy_of_the_mass_it_stops():
    # The done-when case: 3 kg at 4 m/s, stopped by d = 2 N.s/m (time constant
    # m/d = 1.5 s, so after 30 s the remaining kinetic energy is 24*exp(-40) J).
    m = Model("stopped_by_damper")
    m.mass = tr.Mass(m=3.0, s=0.0, v=4.0)
    m.damper = tr.Damper(d=2.0, use_heat_port=True)
    m.fixed = tr.Fixed()
    m.cap = th.HeatCapacitor(C=10.0, T=300.0)
    connect(m.mass.flange_b, m.damper.flange_a)
    connect(m.damper.flange_b, m.fixed.flange)
    connect(m.damper.heatPort, m.cap.port)
    res = simulate(m, stop_time=30.0, rtol=1e-10, atol=1e-12)
    rise = 0.5 * 3 * 4**2 / 10
    assert abs(res["cap.T"][-1] - (300.0 + rise)) <= 1e-6 * rise
    np.testing.assert_allclose(res["damper.heatPort.Q_flow"], -res["damper.lossPower"],
                               rtol=0, atol=1e-12)
    np.testing.assert_allclose(res["damper.heatPort.T"], res["cap.T"], rtol=0, atol=1e-12)
    assert res.unit("damper.heatPort.Q_flow") == "W" and res.unit("damper.heatPort.T") == "K"


def test_damper_without_heat_port_has_none_and_the_same_mechanics():
    assert not hasattr(tr.Damper(d=1.0), "heatPort")
    results = []
    for port in (False, True):
        m = Model("damped")
        m.mass = tr.Mass(m=3.0, s=0.0, v=4.0)
        m.damper = tr.Damper(d=2.0, use_heat_port=port)
        m.fixed = tr.Fixed()
        connect(m.mass.flange_b, m.damper.flange_a)
        connect(m.damper.flange_b, m.fixed.flange)
        if port:
            m.cap = th.HeatCapacitor(C=10.0, T=300.0)
            connect(m.damper.heatPort, m.cap.port)
        results.append(simulate(m, stop_time=5.0, interval=0.01, rtol=RTOL, atol=ATOL))
    np.testing.assert_allclose(results[0]["mass.v"], results[1]["mass.v"], rtol=1e-8)
    np.testing.assert_allclose(results[0]["damper.lossPower"], results[1]["damper.lossPower"],
                               rtol=1e-8)
    assert "damper.heatPort.T" not in results[0].names


ELEMENTS = {
    "tr.Damper": lambda **k: tr.Damper(d=1.0, **k),
    "tr.SpringDamper": lambda **k: tr.SpringDamper(c=1.0, d=1.0, **k),
    "tr.ElastoGap": lambda **k: tr.ElastoGap(c=1.0, d=1.0, **k),
    "tr.SupportFriction": lambda **k: tr.SupportFriction(**k),
    "tr.Brake": lambda **k: tr.Brake(**k),
    "tr.MassWithStopAndFriction": lambda **k: tr.MassWithStopAndFriction(**k),
    "tr.EddyCurrentForce": lambda **k: tr.EddyCurrentForce(**k),
    "rot.Damper": lambda **k: rot.Damper(d=1.0, **k),
    "rot.SpringDamper": lambda **k: rot.SpringDamper(c=1.0, d=1.0, **k),
    "rot.ElastoBacklash": lambda **k: rot.ElastoBacklash(**k),
    "rot.ElastoBacklash2": lambda **k: rot.ElastoBacklash2(**k),
    "rot.BearingFriction": lambda **k: rot.BearingFriction(**k),
    "rot.Brake": lambda **k: rot.Brake(**k),
    "rot.Clutch": lambda **k: rot.Clutch(**k),
    "rot.OneWayClutch": lambda **k: rot.OneWayClutch(**k),
    "rot.LossyGear": lambda **k: rot.LossyGear(**k),
    "rot.Gearbox": lambda **k: rot.Gearbox(**k),
    "rot.EddyCurrentTorque": lambda **k: rot.EddyCurrentTorque(**k),
}


@pytest.mark.parametrize("name", ELEMENTS)
def test_every_lossy_element_has_the_heat_port_only_when_asked(name):
    off, on = ELEMENTS[name](), ELEMENTS[name](use_heat_port=True)
    assert not hasattr(off, "heatPort") and off.use_heat_port is False
    assert isinstance(on.heatPort, HeatPort) and on.use_heat_port is True
    assert "heatPort" not in off._connectors and "heatPort" in on._connectors


def _capacitor(m, element):
    m.cap = th.HeatCapacitor(C=C_CAP, T=T0)
    connect(element.heatPort, m.cap.port)


def _heat(res):
    return C_CAP * (res["cap.T"] - T0)


def _check_first_law(res, energy):
    """Mechanical energy + stored heat stays at its initial value."""
    total = energy + _heat(res)
    assert np.max(np.abs(total - total[0])) <= ENERGY_TOL * total[0], \
        np.max(np.abs(total - total[0])) / total[0]
    return total


def _mass_braked_by(element, v0=2.0, mass=2.0, support_side=False, **mass_args):
    """A mass at v0 braked by `element` between it and the ground."""
    m = Model("braked_mass")
    m.mass = tr.Mass(m=mass, s=0.0, v=v0, **mass_args)
    m.element = element
    m.fixed = tr.Fixed()
    connect(m.mass.flange_b, m.element.flange_a)
    if not support_side:
        connect(m.element.flange_b, m.fixed.flange)
    _capacitor(m, element)
    return m


def _kinetic_tr(res, name="mass", mass=2.0):
    return 0.5 * mass * res[f"{name}.v"] ** 2


def _kinetic_rot(res, name, J):
    return 0.5 * J * res[f"{name}.w"] ** 2


def test_translational_damper_and_spring_damper():
    res = simulate(_mass_braked_by(tr.Damper(d=3.0, use_heat_port=True)), stop_time=5.0,
                   interval=0.01, rtol=RTOL, atol=ATOL)
    _check_first_law(res, _kinetic_tr(res))
    m = _mass_braked_by(tr.SpringDamper(c=20.0, d=1.0, use_heat_port=True))
    res = simulate(m, stop_time=10.0, interval=0.01, rtol=RTOL, atol=ATOL)
    spring = 0.5 * 20.0 * res["element.s_rel"] ** 2
    _check_first_law(res, _kinetic_tr(res) + spring)
    assert res["cap.T"][-1] > T0 + 0.9 * 4.0 / C_CAP     # most of the 4 J is heat by now


def test_translational_elasto_gap_bounce():
    # The mass flies into a gap 0.1 m away, bounces off the damped contact and leaves.
    m = Model("gap_bounce")
    m.fixed = tr.Fixed()
    m.element = tr.ElastoGap(c=400.0, d=8.0, s_rel0=0.1, use_heat_port=True)
    m.mass = tr.Mass(m=1.0, s=0.5, v=-1.0)
    connect(m.fixed.flange, m.element.flange_a)
    connect(m.element.flange_b, m.mass.flange_a)
    _capacitor(m, m.element)
    res = simulate(m, stop_time=2.0, interval=1e-3, rtol=RTOL, atol=ATOL)
    compression = np.minimum(res["element.s_rel"] - 0.1, 0.0)
    _check_first_law(res, _kinetic_tr(res, mass=1.0) + 0.5 * 400.0 * compression**2)
    assert len(res.events) >= 2 and res["mass.v"][-1] > 0     # contact began and ended
    assert 0 < _heat(res)[-1] < 0.5


@pytest.mark.parametrize("make", [
    lambda: tr.SupportFriction(f_pos=[[0, 1.5], [1, 2.5]], use_heat_port=True),
    lambda: tr.MassWithStopAndFriction(m=2.0, s=0.0, v=2.0, F_prop=0.5, F_Coulomb=1.0,
                                       F_Stribeck=2.0, fexp=2.0, use_heat_port=True),
], ids=["SupportFriction", "MassWithStopAndFriction"])
def test_translational_friction_stops_the_mass_and_heats_the_capacitor(make):
    element = make()
    if isinstance(element, tr.MassWithStopAndFriction):   # it is the mass itself
        m = Model("sliding")
        m.mass = element
        _capacitor(m, element)
    else:
        m = _mass_braked_by(element, support_side=True)
    res = simulate(m, stop_time=4.0, interval=1e-3, rtol=RTOL, atol=ATOL)
    assert abs(res["mass.v"][-1]) < 1e-9 and res["mass.v"][0] == 2.0   # stopped, then stuck
    total = _check_first_law(res, _kinetic_tr(res))
    assert _heat(res)[-1] == pytest.approx(total[0], rel=ENERGY_TOL)


def test_translational_brake():
    m = _mass_braked_by(tr.Brake(mu_pos=[[0, 0.5]], fn_max=4.0, use_heat_port=True),
                        support_side=True)
    m.engage = signals.Constant(k=1.0)
    connect(m.engage.y, m.element.f_normalized)
    res = simulate(m, stop_time=3.0, interval=1e-3, rtol=RTOL, atol=ATOL)
    # Friction force mu*fn = 2 N on 2 kg from 2 m/s: stopped at t = 2 s.
    assert np.min(np.abs(np.asarray(res.events) - 2.0)) < 1e-8
    _check_first_law(res, _kinetic_tr(res))
    assert _heat(res)[-1] == pytest.approx(4.0, rel=ENERGY_TOL)


def _eddy_brake(T_port=None, alpha20=ALPHA20_COPPER, TRef=293.15, v0=20.0):
    """MSL's EddyCurrentBrake: 1 kg at v0 braked by f_nominal = 100 N at v_nominal =
    10 m/s, into a capacitor (T_port None) or a fixed temperature T_port."""
    m = Model("eddy")
    m.element = tr.EddyCurrentForce(f_nominal=100.0, v_nominal=10.0, TRef=TRef,
                                    alpha20=alpha20, use_heat_port=True)
    m.mass = tr.Mass(m=1.0, s=0.0, v=v0)
    connect(m.element.flange, m.mass.flange_a)
    if T_port is None:
        m.cap = th.HeatCapacitor(C=C_CAP, T=T0)
        connect(m.element.heatPort, m.cap.port)
    else:
        m.ambient = th.FixedTemperature(T=T_port)
        connect(m.element.heatPort, m.ambient.port)
    return m


@pytest.mark.parametrize("T_port, TRef", [(293.15, 293.15), (393.15, 293.15), (393.15, 350.0)])
def test_eddy_current_force_at_a_fixed_port_temperature_follows_its_closed_form(T_port, TRef):
    # m V dvn/dt = -2 f_n vn/(1 + vn^2), V = v_nominal*(1 + alpha*(T - TRef)) with MSL's
    # alpha = alpha20/(1 + alpha20*(TRef - 293.15)): ln(vn) + vn^2/2 falls as 2 f_n t/(m V).
    res = simulate(_eddy_brake(T_port, TRef=TRef), stop_time=1.0, interval=1e-3, rtol=RTOL,
                   atol=ATOL)
    alpha = ALPHA20_COPPER / (1 + ALPHA20_COPPER * (TRef - 293.15))
    V = 10.0 * (1 + alpha * (T_port - TRef))
    vn = res["mass.v"] / V
    G = np.log(vn) + vn**2 / 2
    # The error of G as a speed error: dv = dG*V*vn/(1 + vn^2) [m/s].
    speed_error = (G - (G[0] - 2 * 100.0 * res.time / (1.0 * V))) * V * vn / (1 + vn**2)
    assert np.max(np.abs(speed_error)) < 1e-7       # of v0 = 20 m/s
    np.testing.assert_allclose(res["element.TheatPort"], T_port, rtol=0, atol=1e-12)
    np.testing.assert_allclose(res["element.lossPower"], res["element.f"] * res["mass.v"],
                               rtol=1e-12)
    np.testing.assert_allclose(res["ambient.port.Q_flow"], res["element.lossPower"], rtol=1e-12)


def test_eddy_current_force_without_port_uses_its_parameter_T():
    m = Model("eddy_no_port")
    m.element = tr.EddyCurrentForce(f_nominal=100.0, v_nominal=10.0, alpha20=ALPHA20_COPPER,
                                    T=393.15)
    m.mass = tr.Mass(m=1.0, s=0.0, v=20.0)
    connect(m.element.flange, m.mass.flange_a)
    without = simulate(m, stop_time=1.0, interval=1e-3, rtol=RTOL, atol=ATOL)
    with_port = simulate(_eddy_brake(393.15), stop_time=1.0, interval=1e-3, rtol=RTOL,
                         atol=ATOL)
    np.testing.assert_allclose(without["mass.v"], with_port["mass.v"], rtol=0, atol=1e-9)
    np.testing.assert_allclose(without["element.TheatPort"], 393.15, rtol=0, atol=1e-12)
    assert not hasattr(m.element, "heatPort")


def test_eddy_current_force_heats_its_capacitor_and_weakens_as_it_heats():
    hot = simulate(_eddy_brake(), stop_time=1.0, interval=1e-3, rtol=RTOL, atol=ATOL)
    _check_first_law(hot, _kinetic_tr(hot, mass=1.0))
    assert np.all(np.diff(hot["cap.T"]) >= 0) and np.all(np.diff(hot["mass.v"]) < 0)
    assert hot["element.TheatPort"][-1] == pytest.approx(hot["cap.T"][-1], abs=1e-12)
    # Copper's resistance rises with temperature: the nominal speed grows and, below it,
    # the braking force falls, so the heated brake is slower than an isothermal one at T0.
    cold = simulate(_eddy_brake(T0, alpha20=ALPHA20_COPPER, TRef=293.15), stop_time=1.0,
                    interval=1e-3, rtol=RTOL, atol=ATOL)
    assert hot["mass.v"][-1] > cold["mass.v"][-1] + 1e-3


def _inertia_braked_by(element, w0=5.0, J=2.0, two_flanges=True):
    m = Model("braked_inertia")
    m.inertia = rot.Inertia(J=J, phi=0.0, w=w0)
    m.element = element
    m.fixed = rot.Fixed()
    connect(m.inertia.flange_b, m.element.flange_a)
    if two_flanges:
        connect(m.element.flange_b, m.fixed.flange)
    _capacitor(m, element)
    return m


def test_rotational_damper_spring_damper_and_rigid_backlash():
    res = simulate(_inertia_braked_by(rot.Damper(d=3.0, use_heat_port=True)), stop_time=5.0,
                   interval=0.01, rtol=RTOL, atol=ATOL)
    _check_first_law(res, _kinetic_rot(res, "inertia", 2.0))
    for element in (rot.SpringDamper(c=50.0, d=1.0, use_heat_port=True),
                    rot.ElastoBacklash(c=50.0, d=1.0, b=0.0, use_heat_port=True),
                    rot.ElastoBacklash2(c=50.0, d=1.0, b=0.0, use_heat_port=True)):
        res = simulate(_inertia_braked_by(element), stop_time=10.0, interval=0.01, rtol=RTOL,
                       atol=ATOL)
        spring = 0.5 * 50.0 * res["element.phi_rel"] ** 2
        _check_first_law(res, _kinetic_rot(res, "inertia", 2.0) + spring)


@pytest.mark.parametrize("cls", [rot.ElastoBacklash, rot.ElastoBacklash2])
def test_rotational_backlash_in_contact(cls):
    # A constant torque of 100 N.m holds the inertia in contact (c = 1e4 N.m/rad, total
    # backlash b = 1 mrad): it oscillates about phi_rel = 0.0105 rad with 5 mrad amplitude,
    # never lifting off, while the damper turns its energy into heat.
    c, b, tau = 1e4, 1e-3, 100.0
    m = Model("backlash_contact")
    m.fixed = rot.Fixed()
    m.element = cls(c=c, d=10.0, b=b, phi_rel=0.0155, use_heat_port=True)
    m.inertia = rot.Inertia(J=1.0, w=0.0)
    m.push = rot.ConstantTorque(tau_constant=tau)
    connect(m.fixed.flange, m.element.flange_a)
    connect(m.element.flange_b, m.inertia.flange_a)
    connect(m.push.flange, m.inertia.flange_b)
    _capacitor(m, m.element)
    res = simulate(m, stop_time=1.0, interval=1e-4, rtol=RTOL, atol=ATOL)
    spring = 0.5 * c * (res["element.phi_rel"] - b / 2) ** 2
    work = tau * (res["inertia.phi"] - res["inertia.phi"][0])
    _check_first_law(res, _kinetic_rot(res, "inertia", 1.0) + spring - work)
    assert np.all(res["element.phi_rel"] > b / 2)


def test_rotational_bearing_friction_and_brake():
    res = simulate(_inertia_braked_by(rot.BearingFriction(tau_pos=[[0, 2.0]],
                                                          use_heat_port=True),
                                      two_flanges=False),
                   stop_time=8.0, interval=1e-3, rtol=RTOL, atol=ATOL)
    assert res.events[0] == pytest.approx(5.0, abs=1e-8)       # 2 kg.m2 * 5 rad/s / 2 N.m
    _check_first_law(res, _kinetic_rot(res, "inertia", 2.0))
    m = _inertia_braked_by(rot.Brake(mu_pos=[[0, 0.4]], cgeo=0.05, fn_max=100,
                                     use_heat_port=True), two_flanges=False)
    m.engage = signals.Constant(k=1.0)
    connect(m.engage.y, m.element.f_normalized)
    res = simulate(m, stop_time=8.0, interval=1e-3, rtol=RTOL, atol=ATOL)
    _check_first_law(res, _kinetic_rot(res, "inertia", 2.0))
    assert _heat(res)[-1] == pytest.approx(25.0, rel=ENERGY_TOL)


def _two_inertias(element, w_a, w_b, J_a=1.0, J_b=3.0):
    m = Model("coupled")
    m.a = rot.Inertia(J=J_a, phi=0.0, w=w_a)
    m.element = element
    m.b = rot.Inertia(J=J_b, w=w_b)
    connect(m.a.flange_b, m.element.flange_a)
    connect(m.element.flange_b, m.b.flange_a)
    _capacitor(m, element)
    return m


@pytest.mark.parametrize("make", [
    lambda: rot.Clutch(mu_pos=[[0, 0.5]], cgeo=0.1, fn_max=20.0, phi_rel=0.0,
                       use_heat_port=True),
    lambda: rot.OneWayClutch(mu_pos=[[0, 0.5]], cgeo=0.1, fn_max=20.0, phi_rel=0.0,
                             use_heat_port=True),
], ids=["Clutch", "OneWayClutch"])
def test_rotational_clutches_lock_two_inertias_and_heat_the_capacitor(make):
    # The engaged clutch (1 N.m) brings 1 kg.m2 at rest and 3 kg.m2 at 4 rad/s to the
    # common speed 3 rad/s; the relative kinetic energy 0.5*(1*3/4)*4^2 = 6 J becomes heat.
    m = _two_inertias(make(), 0.0, 4.0)
    m.engage = signals.Constant(k=1.0)
    connect(m.engage.y, m.element.f_normalized)
    res = simulate(m, stop_time=5.0, interval=1e-3, rtol=RTOL, atol=ATOL)
    _check_first_law(res, _kinetic_rot(res, "a", 1.0) + _kinetic_rot(res, "b", 3.0))
    assert res["b.w"][-1] == pytest.approx(3.0, rel=1e-9)
    assert _heat(res)[-1] == pytest.approx(6.0, rel=ENERGY_TOL)


def test_rotational_lossy_gear():
    # Bearing friction (4 N.m on flange_a) stops both inertias through a 2:1 gear.
    gear = rot.LossyGear(ratio=2.0, loss_table=[[0, 0.9, 0.9, 4.0, 4.0]], use_heat_port=True)
    m = _two_inertias(gear, 10.0, 5.0, J_a=1.0, J_b=4.0)
    res = simulate(m, stop_time=8.0, interval=1e-3, rtol=RTOL, atol=ATOL)
    total = _check_first_law(res, _kinetic_rot(res, "a", 1.0) + _kinetic_rot(res, "b", 4.0))
    assert abs(res["a.w"][-1]) < 1e-9 and _heat(res)[-1] == pytest.approx(total[0],
                                                                          rel=ENERGY_TOL)


@pytest.mark.parametrize("use_heat_port", [True, False])
def test_gearbox_sends_the_losses_of_gear_and_backlash_to_one_port(use_heat_port):
    box = rot.Gearbox(ratio=2.0, loss_table=[[0, 0.9, 0.9, 0.5, 0.5]], c=1e3, d=5.0,
                      use_heat_port=use_heat_port)
    m = Model("gearbox")
    m.a = rot.Inertia(J=1.0, phi=0.0, w=10.0)
    m.box = box
    m.b = rot.Inertia(J=4.0, phi=0.0, w=5.0)
    connect(m.a.flange_b, m.box.flange_a)
    connect(m.box.flange_b, m.b.flange_a)
    if use_heat_port:
        _capacitor(m, box)
    res = simulate(m, stop_time=3.0, interval=1e-3, rtol=RTOL, atol=ATOL)
    losses = res["box.lossyGear.lossPower"] + res["box.elastoBacklash.lossPower"]
    # Flows are positive into a component: out of the gearbox, into the fixed temperature.
    into = -res["box.heatPort.Q_flow"] if use_heat_port else \
        res["box.fixedTemperature.port.Q_flow"]
    np.testing.assert_allclose(into, losses, rtol=0, atol=1e-12 * np.max(np.abs(losses)))
    if use_heat_port:
        spring = 0.5 * 1e3 * res["box.elastoBacklash.phi_rel"] ** 2
        _check_first_law(res, _kinetic_rot(res, "a", 1.0) + _kinetic_rot(res, "b", 4.0)
                         + spring)
    else:
        assert not hasattr(box, "heatPort")
        assert res["box.fixedTemperature.port.T"][0] == 293.15


def test_eddy_current_torque_heats_its_capacitor():
    m = Model("eddy_torque")
    m.element = rot.EddyCurrentTorque(tau_nominal=100.0, w_nominal=10.0,
                                      alpha20=ALPHA20_COPPER, use_heat_port=True)
    m.inertia = rot.Inertia(J=1.0, phi=0.0, w=20.0)
    connect(m.element.flange, m.inertia.flange_a)
    _capacitor(m, m.element)
    res = simulate(m, stop_time=1.0, interval=1e-3, rtol=RTOL, atol=ATOL)
    _check_first_law(res, _kinetic_rot(res, "inertia", 1.0))
    alpha = ALPHA20_COPPER
    vn = res["inertia.w"] / (10.0 * (1 + alpha * (res["cap.T"] - 293.15)))
    np.testing.assert_allclose(res["element.tau"], 200.0 * vn / (1 + vn**2), rtol=1e-10)
