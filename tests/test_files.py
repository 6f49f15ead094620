"""Written files: atomic, with the mode of a plain open() (issue: 0600 from mkstemp), and
the FMU's description of its generator."""

import os
import stat
import zipfile
import xml.etree.ElementTree as ET

import numpy as np
import pytest

import acausal
from acausal import export_fmu, simulate
from library.examples import textbook


@pytest.fixture
def umask_022():
    old = os.umask(0o022)
    yield
    os.umask(old)


def test_result_csv_and_fmu_get_0644_under_umask_022(tmp_path, umask_022):
    res = simulate(textbook.damped_oscillator(), stop_time=0.1)
    csv = res.to_csv(tmp_path / "out.csv")
    fmu = export_fmu(textbook.damped_oscillator(), tmp_path / "osc.fmu")
    for path in (csv, fmu):
        assert stat.S_IMODE(os.stat(path).st_mode) == 0o644, path
    assert sorted(os.listdir(tmp_path)) == ["osc.fmu", "out.csv"]   # no temporary left


def test_a_failed_write_leaves_nothing_and_keeps_the_old_file(tmp_path, monkeypatch):
    res = simulate(textbook.damped_oscillator(), stop_time=0.1)
    target = tmp_path / "out.csv"
    target.write_text("old")

    def disk_full(fh, *args, **kwargs):
        fh.write("time,mass.s\n0,")
        raise OSError(28, "No space left on device")
    monkeypatch.setattr("acausal.result.np.savetxt", disk_full)
    with pytest.raises(OSError, match="No space"):
        res.to_csv(target)
    assert os.listdir(tmp_path) == ["out.csv"] and target.read_text() == "old"


def test_version_and_generation_tool(tmp_path):
    assert acausal.__version__ and acausal.__version__[0].isdigit()
    path = export_fmu(textbook.damped_oscillator(), tmp_path / "osc3.fmu", fmi_version="3.0")
    with zipfile.ZipFile(path) as zf:
        md = ET.fromstring(zf.read("modelDescription.xml"))
        build = ET.fromstring(zf.read("sources/buildDescription.xml"))
    assert md.get("generationTool") == f"acausal {acausal.__version__}"
    assert md.get("generationDateAndTime") and md.get("description")
    # Rebuilt from its sources by an importer, the FMU exports only the fmi3* functions.
    assert build.find(".//SourceFileSet").get("compilerOptions") == "-fvisibility=hidden"


def test_the_models_experiment_sets_simulate_and_the_fmu(tmp_path):
    """simulate(model) runs the model's experiment where the call gives no settings, and
    the FMU's DefaultExperiment carries it (issue #22 point 7)."""
    from fmpy import read_model_description

    model = textbook.damped_oscillator()
    exp = model.experiment
    res = simulate(model)
    assert res.time[-1] == exp.stop_time and res.time[0] == exp.start_time
    assert np.allclose(np.diff(res.time), exp.interval)
    assert simulate(model, stop_time=0.5).time[-1] == 0.5      # the call wins
    default = read_model_description(export_fmu(model, tmp_path / "osc.fmu")).defaultExperiment
    assert (float(default.startTime), float(default.stopTime), float(default.tolerance),
            float(default.stepSize)) == (exp.start_time, exp.stop_time, exp.tolerance,
                                         exp.interval)
