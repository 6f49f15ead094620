"""Readable reprs for Jupyter: models and results."""

import shutil

from acausal import Model, connect, simulate
from library import translational as tr


def _oscillator():
    m = Model("oscillator")
    m.fixed = tr.Fixed(s0=0.0)
    m.spring = tr.Spring(c=4.0)
    m.damper = tr.Damper(d=0.4)
    m.mass = tr.Mass(m=0.1, s=0.1, v=0.0)
    connect(m.fixed.flange, m.spring.flange_a)
    connect(m.spring.flange_b, m.mass.flange_a)
    connect(m.fixed.flange, m.damper.flange_a)
    connect(m.damper.flange_b, m.mass.flange_a)
    return m


def test_model_html_has_tree_counts_and_diagram():
    html = _oscillator()._repr_html_()
    assert "<b>Model oscillator</b>: 4 components, 4 connections" in html
    assert "23 variables, 23 equations" in html
    for name, cls in [("fixed", "Fixed"), ("spring", "Spring"), ("mass", "Mass")]:
        assert f"<code>{name}</code></td><td style='text-align:left'>{cls}" in html
    assert "c=4" in html and "m=0.1" in html
    if shutil.which("dot"):
        assert "<svg" in html and "<?xml" not in html


def test_incomplete_model_html_says_why():
    m = Model("broken")
    m.force = tr.Mass()
    m.force2 = tr.Spring()
    m.bad = __import__("library.signals", fromlist=["Gain"]).Gain(k=2.0)
    html = m._repr_html_()
    assert "not complete" in html and "bad.u" in html


def test_model_svg_repr():
    if shutil.which("dot"):
        assert _oscillator()._repr_svg_().lstrip().startswith("<?xml")


def test_result_html_table():
    res = simulate(_oscillator(), stop_time=0.5)
    html = res._repr_html_(limit=5)
    assert html.count("<tr><td style") == 5
    assert f"... {len(res.names) - 5} more" in html
    first = res.names[0]
    assert f"<code>{first}</code>" in html
    assert "<th>unit</th>" in html and "<td>m</td>" in html
