"""How the code is organised: what modules may import from each other, where errors live,
and that a model's Jupyter view does not fail without Graphviz."""

import ast
import pathlib
import warnings

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]


def _sources(*packages):
    for package in packages:
        yield from sorted((ROOT / package).rglob("*.py"))


def _private(name):
    return name.startswith("_") and not name.startswith("__")


def test_no_private_names_imported_across_modules():
    """``from x import _y`` reaches into another module's private names: a helper that two
    modules share gets a public name in the module that owns it."""
    found = []
    for path in _sources("acausal", "library"):
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.ImportFrom):
                found += [f"{path.relative_to(ROOT)}:{node.lineno}: from "
                          f"{'.' * node.level}{node.module or ''} import {a.name}"
                          for a in node.names if _private(a.name)]
    assert not found, "private names imported from other modules:\n" + "\n".join(found)


def test_core_does_not_import_the_library():
    """acausal/ is the language; the component library builds on it, not the reverse (the
    CLI's demo names its model by a string)."""
    found = []
    for path in _sources("acausal"):
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            modules = ([a.name for a in node.names] if isinstance(node, ast.Import)
                       else [node.module or ""] if isinstance(node, ast.ImportFrom)
                       and node.level == 0 else [])
            found += [f"{path.relative_to(ROOT)}:{node.lineno}: {m}" for m in modules
                      if m == "library" or m.startswith("library.")]
    assert not found, "acausal/ imports the library:\n" + "\n".join(found)


def test_errors_live_in_errors_and_are_re_exported():
    import acausal
    from acausal import errors, estimation, events
    for name in ("DataError", "IdentifiabilityError", "OptimizationError"):
        cls = getattr(errors, name)
        assert cls.__module__ == "acausal.errors"
        assert getattr(estimation, name) is cls and getattr(acausal, name) is cls
        assert issubclass(cls, errors.AcausalError)
    assert events.InconsistentModes is errors.InconsistentModes is acausal.InconsistentModes
    assert issubclass(errors.InconsistentModes, errors.SimulationError)


def _oscillator():
    from acausal import Model, connect
    from library import translational as tr
    m = Model("oscillator")
    m.fixed = tr.Fixed()
    m.spring = tr.Spring(c=4.0)
    m.mass = tr.Mass(m=0.1, s=0.1, v=0.0)
    connect(m.fixed.flange, m.spring.flange_a)
    connect(m.spring.flange_b, m.mass.flange_a)
    return m


def test_repr_svg_without_graphviz_returns_none_and_hints_once(monkeypatch, tmp_path):
    """Jupyter calls ``_repr_svg_`` for every displayed model: without ``dot`` on PATH it
    must not raise; None makes Jupyter show the text representation."""
    from acausal import diagram
    monkeypatch.setenv("PATH", str(tmp_path))   # an empty folder: no `dot`
    monkeypatch.setattr(diagram, "_dot_hint_given", False)
    m = _oscillator()
    with pytest.warns(UserWarning, match="Graphviz") as record:
        assert m._repr_svg_() is None
    assert len(record) == 1 and "\n" not in str(record[0].message)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert m._repr_svg_() is None   # the hint is given once
    assert "oscillator" in m._repr_html_()   # the HTML view does without the diagram


def test_no_public_function_shadows_a_module():
    """``import acausal.simulation`` is the module, ``acausal.simulate`` the function: no
    callable of ``acausal.__all__`` has the name of a module of the package."""
    import acausal
    modules = {p.stem for p in (ROOT / "acausal").glob("*.py")} | {
        p.name for p in (ROOT / "acausal").iterdir() if (p / "__init__.py").exists()}
    shadowing = [n for n in acausal.__all__ if callable(getattr(acausal, n)) and n in modules]
    assert not shadowing, shadowing
