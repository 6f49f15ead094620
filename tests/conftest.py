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
