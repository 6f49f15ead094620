"""The FMU-vs-native check the FMU test modules share: check_fmu over the model's
experiment, both interfaces run, each signal within ``limit`` of its range."""

from acausal.fmi import check_fmu


def assert_fmu_matches_native(path, model, rtol, limit):
    """Run ``check_fmu`` on ``path`` against ``model`` over its experiment and assert both
    interfaces ran without error and agree to ``limit`` (relative to each signal's
    range)."""
    exp = model.experiment
    check = check_fmu(path, model, stop_time=exp.stop_time, interval=exp.interval, rtol=rtol,
                      tolerance=limit)
    assert check.problems == []
    assert set(check.runs) == {"ModelExchange", "CoSimulation"}
    for interface in check.runs:
        assert check.runs[interface]["error"] is None, (interface, check.runs[interface])
        worst, err = check.worst(interface)
        assert err < limit, (interface, worst, err)
