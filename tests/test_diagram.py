"""Diagrams: the dot text and the rendered SVG show every component and connection."""

import re
import shutil
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from acausal import Model, connect
from acausal.diagram import connector_domain, diagram, to_dot
from library import translational as tr

needs_dot = pytest.mark.skipif(shutil.which("dot") is None, reason="Graphviz not installed")


def _first():
    rotational = pytest.importorskip("library.examples.msl_rotational")
    return rotational.first()


def _leaves(component):
    out, stack = [], [component]
    while stack:
        c = stack.pop()
        kids = c.components()
        if not kids and c is not component:
            out.append(c)
        stack.extend(kids)
    return out


def _connections(component):
    out, stack = [], [component]
    while stack:
        c = stack.pop()
        out.extend(c._connections)
        stack.extend(c.components())
    return out


def _dot_edges(text):
    pattern = r'"([^"]+)":"([^"]+)"(?::\w+)? -> "([^"]+)":"([^"]+)"(?::\w+)? \[([^\]]*)\]'
    return [(f"{a}.{pa}", f"{b}.{pb}", attrs) for a, pa, b, pb, attrs in
            re.findall(pattern, text)]


def test_dot_of_rotational_first_has_every_component_and_connection():
    model = _first()
    text = to_dot(model)
    for comp in _leaves(model):
        label = re.search(rf'^\s*"{comp.path}" \[shape=record, label="([^\n]*)", ', text,
                          re.M)
        assert label, comp.path
        for conn in comp.connectors():
            assert f"<{conn._name}>" in label.group(1)
    edges = _dot_edges(text)
    expected = {frozenset((a.path, b.path)) for a, b in _connections(model)}
    assert {frozenset((a, b)) for a, b, _ in edges} == expected
    assert len(edges) == len(_connections(model))


def test_domains_are_told_apart():
    text = to_dot(_first())
    edges = {frozenset((a, b)): attrs for a, b, attrs in _dot_edges(text)}
    signal = edges[frozenset(("sine.y", "torque.tau"))]
    assert 'class="signal"' in signal and 'style="dashed"' in signal
    assert 'dir="forward"' in signal
    # The arrow points from the output to the input.
    assert re.search(r'"sine":"y":e -> "torque":"tau":w', text)
    rot = edges[frozenset(("inertia2.flange_b", "spring.flange_a"))]
    assert 'class="rotational"' in rot
    model = Model("m")
    model.fixed = tr.Fixed()
    model.mass = tr.Mass()
    connect(model.fixed.flange, model.mass.flange_a)
    assert connector_domain(model.mass.flange_a) == "translational"
    assert 'class="translational"' in to_dot(model)


class Suspension(Model):
    """A composite: spring and damper between its own two flanges."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.flange_a = tr.Flange()
        self.flange_b = tr.Flange()
        self.spring = tr.Spring(c=10.0)
        self.damper = tr.Damper(d=1.0)
        connect(self.flange_a, self.spring.flange_a)
        connect(self.flange_a, self.damper.flange_a)
        connect(self.spring.flange_b, self.flange_b)
        connect(self.damper.flange_b, self.flange_b)


def _quarter_car():
    m = Model("quarter_car")
    m.ground = tr.Fixed()
    m.susp = Suspension()
    m.body = tr.Mass(m=250.0, s=0.1, v=0.0)
    connect(m.ground.flange, m.susp.flange_a)
    connect(m.susp.flange_b, m.body.flange_a)
    return m


def test_composites_are_clusters_with_port_nodes():
    text = to_dot(_quarter_car())
    assert 'subgraph "cluster_susp" {' in text
    assert '"susp.flange_a" [shape=box' in text
    assert '"ground":"flange":w -> "susp.flange_a"' in text
    assert '"susp.flange_a" -> "susp.spring":"flange_a":w' in text
    assert text.count(" -> ") == 6


@needs_dot
def test_svg_of_rotational_first(tmp_path):
    model = _first()
    path = model.diagram(tmp_path / "first.svg")
    root = ET.parse(path).getroot()
    ns = {"svg": "http://www.w3.org/2000/svg"}
    groups, domains = {}, []
    for g in root.iter(f"{{{ns['svg']}}}g"):
        kind, *extra = (g.get("class") or "").split() or [""]
        title = g.find("svg:title", ns)
        groups.setdefault(kind, []).append(title.text if title is not None else "")
        if kind == "edge":
            domains.extend(extra)
    assert {c.path for c in _leaves(model)} <= set(groups["node"])
    assert len(groups["edge"]) == len(_connections(model))
    assert sorted(set(domains)) == ["rotational", "signal"]
    for a, b in _connections(model):
        owner_a, owner_b = a.owner.path, b.owner.path
        assert any(owner_a in t and owner_b in t for t in groups["edge"]), (a.path, b.path)


def test_dot_file_needs_no_graphviz(tmp_path, monkeypatch):
    monkeypatch.setattr(shutil, "which", lambda name: None)
    out = diagram(_quarter_car(), tmp_path / "car.dot")
    assert open(out).read().startswith('digraph "quarter_car"')
    from acausal import AcausalError
    with pytest.raises(AcausalError, match="Graphviz"):
        diagram(_quarter_car(), tmp_path / "car.svg")


def test_unknown_extension(tmp_path):
    from acausal import ModelError
    with pytest.raises(ModelError, match=".svg"):
        diagram(_quarter_car(), tmp_path / "car.jpg")


def test_bound_parameters_show_their_binding():
    """A spring bound to its strut's stiffness is labelled with the modifier c=c."""
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
    from models import Strut

    m = Model("bound")
    m.ground = tr.Fixed()
    m.strut = Strut(c=3.0)
    connect(m.ground.flange, m.strut.flange_a)
    assert "Spring\\nc=c" in to_dot(m)
