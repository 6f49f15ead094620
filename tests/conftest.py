"""Fixtures shared by the test modules."""

import tempfile
from pathlib import Path

import pytest


def _listing(path):
    return sorted(str(p) for p in Path(path).rglob("*"))


@pytest.fixture
def sandbox(tmp_path, monkeypatch):
    """A folder for an untrusted FMU, the temporary folder redirected next to it, and the
    checks that nothing was written outside the FMU's folder and that no extraction folder
    is left behind (a refused FMU's included)."""
    inner = tmp_path / "a" / "b"
    inner.mkdir(parents=True)
    scratch = tmp_path / "scratch"
    scratch.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(scratch))
    before = _listing(tmp_path)
    yield inner
    after = _listing(tmp_path)
    assert [p for p in after if p not in before and not p.startswith(str(inner))] == []
    assert list(scratch.iterdir()) == []


#: Modules whose tests compile FMUs, run the MSL examples or draw many random models: the
#: part of the suite that ``pytest -m "not slow"`` leaves out (the quick subset; CI runs
#: everything).
SLOW_MODULES = {
    "test_fmu_hybrid_modes", "test_fmu_import_events", "test_msl_reference", "test_fmu_import",
    "test_docs", "test_fmu_implicit", "test_fmu_hybrid", "test_fmu_compact", "test_fmu_export",
    "test_fmu_untrusted", "test_fmu_examples", "test_fmu_thermal", "test_fmu_import_locals",
    "test_property_hybrid", "test_property_networks", "test_cosim", "test_msl_drives",
    "test_msl_thermal", "test_linear_fmu", "test_compiled", "test_scale", "test_fmu_cs_solver",
}


def pytest_collection_modifyitems(items):
    for item in items:
        if item.module.__name__.rsplit(".", 1)[-1] in SLOW_MODULES:
            item.add_marker(pytest.mark.slow)
