"""An imported Model Exchange FMU reports every continuous variable it has, not only its
states: ``res["plant.spring.f"]`` is the FMU's local, computed by the FMU at the output
points (issue #22 point 12)."""

import numpy as np

from acausal import Model, connect, export_fmu, import_fmu, simulate
from library import signals

from test_linear import driven_oscillator


def test_locals_and_outputs_of_an_imported_fmu_are_reported(tmp_path):
    path = export_fmu(driven_oscillator(), tmp_path / "driven.fmu")
    plant = import_fmu(path)
    assert "spring.f" in plant.local_names and "damper.lossPower" in plant.local_names
    m = Model("pushed")
    m.plant = plant
    m.push = signals.Constant(k=1.0)
    connect(m.push.y, m.plant.f)
    res = simulate(m, stop_time=2.0, interval=1e-2, rtol=1e-10, atol=1e-12)
    native = simulate(driven_oscillator(), stop_time=2.0, interval=1e-2, rtol=1e-10,
                      atol=1e-12, inputs={"f": 1.0})
    for name in ("spring.f", "damper.lossPower", "mass.a", "mass.s"):
        np.testing.assert_allclose(res[f"plant.{name}"], native[name], rtol=0, atol=1e-8,
                                   err_msg=name)
