"""An exported FMU's state-space matrices, taken through its directional derivatives, are
linearize()'s (FMI 2.0 and 3.0 Model Exchange)."""

import numpy as np
import pytest

from acausal import export_fmu, linearize
from acausal.fmi.safety import safe_extract

fmpy = pytest.importorskip("fmpy")
from fmpy import read_model_description  # noqa: E402
from fmpy.fmi2 import FMU2Model  # noqa: E402
from fmpy.fmi3 import FMU3Model  # noqa: E402

from test_linear import driven_oscillator  # noqa: E402


def _fmu_matrices(path, tmp_path, version, state_names):
    md = read_model_description(path)
    ref = {v.name: v.valueReference for v in md.modelVariables}
    unzipped = str(tmp_path / f"x{version}")
    safe_extract(path, unzipped)
    cls = FMU2Model if version == "2.0" else FMU3Model
    fmu = cls(guid=md.guid if version == "2.0" else md.instantiationToken,
              unzipDirectory=unzipped, modelIdentifier=md.modelExchange.modelIdentifier,
              instanceName="lin")
    if version == "2.0":
        fmu.instantiate()
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        fmu.newDiscreteStates()
        derivative = fmu.getDirectionalDerivative
    else:
        fmu.instantiate()
        fmu.enterInitializationMode(startTime=0.0)
        fmu.exitInitializationMode()
        fmu.updateDiscreteStates()
        derivative = fmu.getDirectionalDerivative
    fmu.enterContinuousTimeMode()
    states = [ref[n] for n in state_names]
    ders = [ref[f"der({n})"] for n in state_names]
    knowns, unknowns = states + [ref["f"]], ders + [ref["x"]]
    columns = []
    for j in range(len(knowns)):
        seed = [0.0] * len(knowns)
        seed[j] = 1.0
        columns.append(np.array(derivative(unknowns, knowns, seed)))
    fmu.terminate()
    fmu.freeInstance()
    full = np.column_stack(columns)
    n = len(states)
    return full[:n, :n], full[:n, n:], full[n:, :n], full[n:, n:]


@pytest.mark.parametrize("version", ["2.0", "3.0"])
def test_fmu_state_space_equals_linearize(version, tmp_path):
    lin = linearize(driven_oscillator(), inputs=["f"], outputs=["x"])
    path = export_fmu(driven_oscillator(), tmp_path / f"driven{version[0]}.fmu",
                      fmi_version=version)
    matrices = _fmu_matrices(path, tmp_path, version, lin.state_names)
    for ours, theirs in zip((lin.A, lin.B, lin.C, lin.D), matrices):
        np.testing.assert_allclose(theirs, ours, rtol=1e-12, atol=1e-12)
