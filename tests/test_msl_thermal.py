"""The heat-loss examples of library.examples.msl_thermal (MSL 4.0.0), judged by the first
law (their MSL reference results are not used).

Every run adds energy meters to the example (``der(E) = P``, ``Meter`` of
test_msl_drives: work, heat and losses integrated to the solver's tolerance, events
included) and runs it at ``TOL``. Checked at every output point, to ``ENERGY_REL`` of the
largest term:

* heat: heat stored in the capacitors + heat sent to the fixed temperatures = the
  integrated ``lossPower`` of the elements;
* mechanics: work of the sources = change of kinetic and spring energy + integrated
  ``lossPower`` (+ what MSL's elements dissipate outside ``lossPower``: the impacts of
  MassWithStopAndFriction on its stops, the spring energy ElastoBacklash drops while it
  may not pull);

and MSL's documented behaviour of each example.

Rotational.HeatLosses leaves the lock of ``oneWayClutch`` at t = 0.5305 s through MSL's
hysteresis (``pre(startForward) and sa > tau0``), which the event iteration reaches by
updating pre() between its rounds (``test_rotational_heat_losses_runs_to_its_stop_time``).
"""

import numpy as np
import pytest

from library.examples import msl_thermal

from test_msl_drives import Meter

TOL = 1e-8              # relative tolerance of the physics runs (atol = TOL*1e-2)
ENERGY_REL = 1e-6       # balances, relative to the largest term
LOSS_REL = 1e-9         # lossPower >= -LOSS_REL * (its largest value)

TR_LOSSY = ["springDamper", "damper", "elastoGap", "supportFriction", "brake",
            "massWithStopAndFriction", "springDamper1"]
ROT_LOSSY = ["damper", "springDamper", "elastoBacklash", "bearingFriction", "lossyGear",
             "clutch", "oneWayClutch", "brake"]


def _with_meters(model, powers):
    for name, power in powers.items():
        model.add(name, Meter(power))
    return model


def _loss_meters(model, names):
    return {f"{n}Loss": (lambda n=n: getattr(model, n).lossPower) for n in names}


def _balanced(residual, *terms):
    scale = max(np.max(np.abs(t)) for t in terms)
    worst = np.max(np.abs(residual))
    assert worst <= ENERGY_REL * scale, (worst, scale)
    return worst / scale


def _losses_nonnegative(res, names):
    for n in names:
        loss = res[f"{n}.lossPower"]
        assert np.min(loss) >= -LOSS_REL * max(np.max(loss), 1.0), (n, np.min(loss))


@pytest.mark.parametrize("builder", ["translational_heat_losses",
                                     "translational_eddy_current_brake",
                                     "rotational_eddy_current_brake"])
def test_example_runs_its_experiment(builder):
    m = getattr(msl_thermal, builder)()
    res = m.experiment.run(m)
    assert res.time[-1] == pytest.approx(m.experiment.stop_time, abs=1e-12)


def test_rotational_heat_losses_runs_to_its_stop_time():
    # Locked until sa passes tau0_max at 0.5305 s; with pre(startForward) true after the
    # first round of the event iteration, sa > tau0 keeps it sliding forward (MSL's
    # hysteresis between breakaway and sliding torque), w_rel growing from 0.
    m = msl_thermal.rotational_heat_losses()
    res = m.experiment.run(m, interval=1e-3)
    assert res.time[-1] == pytest.approx(m.experiment.stop_time, abs=1e-12)
    t, w_rel = res.time, res["oneWayClutch.w_rel"]
    locked = res["oneWayClutch.locked"]
    unlocks = t[np.nonzero(np.diff(locked) < 0)[0] + 1]
    leaves = unlocks[np.argmin(np.abs(unlocks - 0.5305))]
    assert abs(leaves - 0.5305) < 1e-3, unlocks
    after = (t > leaves + 1e-3) & (t < leaves + 0.02)
    assert np.all(locked[after] == 0) and np.all(w_rel[after] > 0)
    # Locked means no relative motion; the freewheel never turns backward.
    assert np.max(np.abs(w_rel[locked == 1])) <= 1e-10
    assert np.min(w_rel) >= -1e-8


def _impact_losses(res, name, mass):
    """Kinetic energy lost in the inelastic stops (reinit of v to 0) of a
    MassWithStopAndFriction, accumulated over the output points: at an event the result
    holds both limits at equal times."""
    v = res[f"{name}.v"]
    jump = np.zeros_like(v)
    for i in np.nonzero(np.diff(res.time) == 0)[0]:
        jump[i + 1:] += 0.5 * mass * (v[i] ** 2 - v[i + 1] ** 2)
    return jump


def test_translational_heat_losses_first_law():
    m = msl_thermal.translational_heat_losses()
    _with_meters(m, {**_loss_meters(m, TR_LOSSY),
                     "heatToAmbient": lambda: m.TAmbient.port.Q_flow,
                     "forceWork": lambda: m.force.f * m.mass1.v})
    res = m.experiment.run(m, tolerance=TOL)
    losses = sum(res[f"{n}Loss.E"] for n in TR_LOSSY)
    heat = res["heatToAmbient.E"]
    relative = _balanced(heat - losses, heat, losses)
    # MSL: the total heat flow of the train is the convection's fluid side.
    loss_power = sum(res[f"{n}.lossPower"] for n in TR_LOSSY)
    np.testing.assert_allclose(-res["convection.fluid.Q_flow"], loss_power, rtol=0,
                               atol=1e-12 * np.max(np.abs(loss_power)))
    np.testing.assert_allclose(res["convection.Q_flow"], 20.0 * res["convection.dT"],
                               rtol=1e-12)
    _losses_nonnegative(res, TR_LOSSY)
    # The mechanics: the force's work is stored in the masses and springs, dissipated by
    # the elements (lossPower) and lost in the stops of massWithStopAndFriction.
    kinetic = 0.5 * sum(res[f"{n}.v"] ** 2 for n in ("mass1", "mass2", "mass3",
                                                      "massWithStopAndFriction"))
    springs = (0.5 * 100 * res["springDamper.s_rel"] ** 2 + 0.5 * 100 * res["spring.s_rel"] ** 2
               + 0.5 * 1e4 * res["springDamper1.s_rel"] ** 2
               + 0.5 * 100 * np.maximum(-0.02 - res["elastoGap.s_rel"], 0.0) ** 2)
    stored = kinetic + springs
    impacts = _impact_losses(res, "massWithStopAndFriction", 1.0)
    work = res["forceWork.E"]
    mechanical = _balanced(work - (stored - stored[0]) - losses - impacts, work, stored,
                           losses)
    # The mass with stops reaches its right stop (s + L/2 = smax) twice, losing its
    # kinetic energy there, and never passes a stop.
    s = res["massWithStopAndFriction.s"]
    assert np.all(s <= 0.4 - 0.05 + 1e-12) and np.all(s >= 0 + 0.05 - 1e-12)
    assert impacts[-1] > 0.5 and np.max(res["massWithStopAndFriction.stopped"]) == 1
    assert heat[-1] > 18.0          # J: most of the force's 20.7 J of work is heat
    print(f"Translational.HeatLosses: heat {heat[-1]:.6f} J, losses {losses[-1]:.6f} J, "
          f"relative residual {relative:.2e}; mechanical residual {mechanical:.2e}, "
          f"impacts {impacts[-1]:.6f} J")


def test_rotational_heat_losses_first_law():
    m = msl_thermal.rotational_heat_losses()
    eb = m.elastoBacklash
    _with_meters(m, {**_loss_meters(m, ROT_LOSSY),
                     "heatToAmbient": lambda: m.TAmbient.port.Q_flow,
                     "torqueWork": lambda: m.torque.tau * m.inertia1.w,
                     # What ElastoBacklash lets go without lossPower: its power in,
                     # tau*w_rel, less the rate of its spring energy, tau_c*w_rel, less
                     # lossPower; nonzero only while it may not pull (MSL: tau = 0 and
                     # lossPower = 0 while the compressed spring relaxes).
                     "backlashRelease": lambda: (eb.tau - eb.tau_c) * eb.w_rel - eb.lossPower})
    # Output every 1 ms (the example's 0.1 ms adds nothing here: the meters integrate).
    res = m.experiment.run(m, tolerance=TOL, interval=1e-3)
    losses = sum(res[f"{n}Loss.E"] for n in ROT_LOSSY)
    heat = res["heatToAmbient.E"]
    relative = _balanced(heat - losses, heat, losses)
    loss_power = sum(res[f"{n}.lossPower"] for n in ROT_LOSSY)
    np.testing.assert_allclose(-res["convection.fluid.Q_flow"], loss_power, rtol=0,
                               atol=1e-12 * np.max(np.abs(loss_power)))
    _losses_nonnegative(res, ROT_LOSSY)
    kinetic = sum(0.5 * 2.0 * res[f"inertia{i}.w"] ** 2 for i in range(1, 7))
    phi_diff = np.abs(res["elastoBacklash.phi_rel"])
    springs = (0.5 * 1e4 * res["springDamper.phi_rel"] ** 2
               + 0.5 * 1e4 * res["spring3.phi_rel"] ** 2
               + 0.5 * 1e5 * np.maximum(phi_diff - 0.001 / 2, 0.0) ** 2)
    stored = kinetic + springs
    work, release = res["torqueWork.E"], res["backlashRelease.E"]
    mechanical = _balanced(work - (stored - stored[0]) - losses - release, work, stored,
                           losses)
    # Released energy is lost, never gained (to the balance's tolerance).
    assert np.all(np.diff(release) >= -ENERGY_REL * release[-1]) and release[-1] > 0
    print(f"Rotational.HeatLosses: heat {heat[-1]:.6f} J, losses "
          f"{losses[-1]:.6f} J, relative residual {relative:.2e}; mechanical residual "
          f"{mechanical:.2e}, backlash release {release[-1]:.3e} J")


@pytest.mark.parametrize("domain", ["translational", "rotational"])
@pytest.mark.parametrize("excitation_ramp", [False, True], ids=["MSL4.0", "MSL4.1ramp"])
def test_eddy_current_brake_first_law(domain, excitation_ramp):
    m = getattr(msl_thermal, f"{domain}_eddy_current_brake")(excitation_ramp=excitation_ramp)
    if domain == "translational":
        brake, body, speed, inertia = m.eddyCurrentForce, "mass", "v", 1.0
    else:
        brake, body, speed, inertia = m.eddyCurrentTorque, "inertia", "w", 1.0
    _with_meters(m, {"brakeLoss": lambda: brake.lossPower})
    res = m.experiment.run(m, tolerance=TOL)
    name = brake.name
    stored_heat = 1.0 * (res["heatCapacitor.T"] - 293.15)
    losses = res["brakeLoss.E"]
    relative = _balanced(stored_heat - losses, stored_heat, losses)
    # MSL: the kinetic energy is converted to heat in the (adiabatic) capacitor.
    kinetic = 0.5 * inertia * res[f"{body}.{speed}"] ** 2
    mechanical = _balanced(kinetic[0] - kinetic - stored_heat, kinetic, stored_heat)
    v = res[f"{body}.{speed}"]
    assert np.all(np.diff(v) <= 1e-12) and np.all(v > 0)          # braked, never reversed
    assert np.all(np.diff(res["heatCapacitor.T"]) >= -1e-12)       # heated
    assert v[-1] < 0.05 * v[0] and stored_heat[-1] > 0.99 * kinetic[0]
    # The temperature dependence: the port's temperature raises the nominal speed
    # (copper, MSL's linearTemperatureDependency at TRef = 20 degC).
    np.testing.assert_allclose(res[f"{name}.TheatPort"], res["heatCapacitor.T"], rtol=0,
                               atol=1e-12)
    nominal = 10.0 * (1 + msl_thermal.ALPHA20_COPPER * (res["heatCapacitor.T"] - 293.15))
    normalized = res[f"{name}.{speed}_normalized"]
    np.testing.assert_allclose(normalized, v / nominal, rtol=1e-10)
    if excitation_ramp:
        # No braking before the ramp starts at 0.1 s; the ramp's corners are events.
        before = res.time < 0.1
        np.testing.assert_allclose(v[before], 20.0, rtol=0, atol=1e-12)
        assert np.min(np.abs(np.subtract.outer(res.events, [0.1, 0.2])), axis=0).max() < 1e-12
    print(f"EddyCurrentBrake {domain} ramp={excitation_ramp}: heat {stored_heat[-1]:.6f} J, "
          f"losses {losses[-1]:.6f} J, relative residual {relative:.2e}; mechanical "
          f"residual {mechanical:.2e}")
