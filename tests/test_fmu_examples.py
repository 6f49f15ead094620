"""Every continuous example of library/examples as an FMU: fmpy validation, ME and CS against
simulate(), CS independent of the communication step. FMI 2.0 and 3.0."""

import os
import shutil

import numpy as np
import pytest

fmpy = pytest.importorskip("fmpy")
if shutil.which(os.environ.get("CC", "cc")) is None and shutil.which("gcc") is None:
    pytest.skip("FMU export needs a C compiler", allow_module_level=True)

from fmpy import simulate_fmu  # noqa: E402

from acausal.fmi import export_fmu  # noqa: E402
from fmu_agreement import assert_fmu_matches_native  # noqa: E402
from acausal.fmi.check import compare_signals  # noqa: E402
from acausal.reduced import reduced_model  # noqa: E402
from library.examples import msl_fmus, msl_rotational, msl_translational, textbook  # noqa: E402

#: The examples without state events (time events of sources are carried by the FMU).
EXAMPLES = {f.__name__: f for f in (
    msl_translational.sign_convention, msl_translational.accelerate, msl_translational.damper,
    msl_translational.oscillator, msl_rotational.first, msl_rotational.elastic_bearing,
    msl_fmus.generation_of_fmus, textbook.damped_oscillator, textbook.undamped_oscillator,
    textbook.rotor_in_bearings, textbook.parallel_springs, textbook.series_springs,
    textbook.rolling_cylinder, textbook.torsional_spring,
    textbook.hardening_spring_oscillator, textbook.square_law_coasting)}

# FMU runs at 1e-11, the native reference at 1e-12 (check_fmu's default): the deviation is
# then the FMU's own error, far below the 1e-5 of range the issue asks for. At 1e-9 the
# accelerations of ElasticBearing and GenerationOfFMUs (small differences of large torques)
# miss by up to 9e-5, the native run as much as fmpy's CVode, whose absolute tolerance is
# rtol * nominal.
RTOL = 1e-11
LIMIT = 1e-5


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    out = tmp_path_factory.mktemp("example_fmus")
    cache = {}

    def get(name, version):
        if (name, version) not in cache:
            cache[name, version] = export_fmu(
                EXAMPLES[name](), out / f"{name}{version.replace('.', '')}.fmu",
                fmi_version=version)
        return cache[name, version]
    return get


def test_examples_have_no_state_events():
    for name, make in EXAMPLES.items():
        assert not reduced_model(make()).is_hybrid, name


@pytest.mark.parametrize("version", ["2.0", "3.0"])
@pytest.mark.parametrize("name", sorted(EXAMPLES))
def test_example_fmu_matches_native(exported, name, version):
    assert_fmu_matches_native(exported(name, version), EXAMPLES[name](), RTOL, LIMIT)


@pytest.mark.parametrize("name", sorted(EXAMPLES))
def test_example_cs_independent_of_communication_step(exported, name):
    path = exported(name, "2.0")
    model = EXAMPLES[name]()
    stop = model.experiment.stop_time
    names = reduced_model(model).state_names
    runs = {h: simulate_fmu(path, fmi_type="CoSimulation", stop_time=stop, output_interval=h,
                            relative_tolerance=1e-10, output=names)
            for h in (1e-3, 1e-2, 1e-1)}
    coarse = runs[1e-1]
    for h in (1e-3, 1e-2):
        # Compare at the coarse run's points (multiples of 0.1 s and the stop time), which
        # every run hits.
        k = np.searchsorted(runs[h]["time"], coarse["time"] - 1e-9)
        assert np.allclose(runs[h]["time"][k], coarse["time"], rtol=0, atol=1e-9)
        for n in names:
            err = compare_signals(coarse["time"], runs[h][n][k], coarse["time"], coarse[n])
            assert err < LIMIT, (h, n, err)
