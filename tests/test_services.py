"""The reduced model's numerical services (acausal.services): one owner, one cache."""

import pickle
import sys
from pathlib import Path

import casadi as ca
import numpy as np

from acausal import export_fmu, fit, simulate
from acausal.reduced import reduced_model
from acausal.services import DynamicsJacobian

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
from models import chain  # noqa: E402


def test_simulate_fit_and_fmu_export_share_one_jacobian_service(tmp_path, monkeypatch):
    """The solver's state order, linear solver and Jacobian expressions come from the
    reduced model's one DynamicsJacobian, whichever consumer asks first; a 40-state chain
    (above SMALL_SYSTEM, so the order is not the identity)."""
    made, used = [], []
    init = DynamicsJacobian.__init__

    def counting(self, rm):
        made.append(self)
        init(self, rm)
    monkeypatch.setattr(DynamicsJacobian, "__init__", counting)
    for name in ("order", "position", "path_blocks"):
        prop = getattr(DynamicsJacobian, name)
        getter = prop.fget if isinstance(prop, property) else prop.func

        def spy(self, getter=getter, name=name):
            used.append((name, id(self)))
            return getter(self)
        monkeypatch.setattr(DynamicsJacobian, name, property(spy))
    ode_x = DynamicsJacobian.ode_x

    def spy_ode_x(self):
        used.append(("ode_x", id(self)))
        return ode_x(self)
    monkeypatch.setattr(DynamicsJacobian, "ode_x", spy_ode_x)

    rm = reduced_model(chain(20))
    res = simulate(rm, stop_time=0.2, interval=1e-2)
    after_simulate = len(used)
    t = res.time[::4]
    fit(rm, {"time": t, "mass19.s": res["mass19.s"][::4]}, ["damper5.d"],
        bounds={"damper5.d": (0.1, 10.0)})
    after_fit = len(used)
    export_fmu(rm, tmp_path / "chain.fmu")
    assert len(made) == 1
    assert 0 < after_simulate < after_fit < len(used)
    assert {who for _, who in used} == {id(made[0])}
    assert ("ode_x", id(made[0])) in used[after_fit:]


def test_services_are_built_once_and_not_pickled():
    rm = reduced_model(chain(3))
    assert rm.services is rm.services
    assert rm.services.jacobian is rm.services.jacobian
    simulate(rm, stop_time=0.1)
    assert rm.services.entries("simulation set-ups")
    with ca.global_pickle_context():
        payload = pickle.dumps(rm)
    with ca.global_unpickle_context():
        copy = pickle.loads(payload)
    assert "services" not in copy.__dict__
    np.testing.assert_array_equal(copy.services.jacobian.order, rm.services.jacobian.order)
