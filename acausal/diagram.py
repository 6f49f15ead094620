"""Diagrams of the component network (Graphviz) and HTML views of models for Jupyter.

:func:`to_dot` describes a model in Graphviz's dot language: every elementary component is a
record box labelled with its name, class and changed parameters, with one port per connector;
composite components are clusters; every ``connect()`` is an edge. Edges tell the domains
apart: translational (blue, solid), rotational (red, bold), signal (green, dashed, arrow from
output to input). :func:`diagram` writes the dot text or renders it with the ``dot`` program.
"""

import html
import os
import shutil
import subprocess
import warnings

from .component import Component
from .errors import AcausalError, ModelError

__all__ = ["DOMAIN_STYLES", "connector_domain", "to_dot", "diagram", "render_svg",
           "notebook_svg", "model_html"]

#: Graphviz edge attributes per connection domain.
DOMAIN_STYLES = {
    "translational": {"color": "#1f5fbf", "penwidth": "2", "style": "solid"},
    "rotational": {"color": "#c0282d", "penwidth": "3", "style": "bold"},
    "signal": {"color": "#2c8a3c", "penwidth": "1.5", "style": "dashed"},
    "other": {"color": "#555555", "penwidth": "1.5", "style": "dotted"},
}


def connector_domain(connector):
    """``"translational"``, ``"rotational"``, ``"signal"`` or ``"other"``.

    Taken from the library module that defines the connector class, else from the unit of
    its potential (``m`` or ``rad``), so user-defined flanges are classified too.
    """
    if connector.causality is not None:
        return "signal"
    for klass in type(connector).__mro__:
        module = klass.__module__ or ""
        if ".translational" in module:
            return "translational"
        if ".rotational" in module:
            return "rotational"
    units = {d.unit for d in type(connector).declarations().values() if d.kind == "potential"}
    if units & {"m"}:
        return "translational"
    if units & {"rad"}:
        return "rotational"
    return "other"


def _quote(text):
    # Backslashes stay: in labels they are dot's escapes (``\n``); names are identifiers.
    return '"' + str(text).replace('"', '\\"') + '"'


def _record_escape(text):
    out = str(text)
    for ch in "\\{}|<>\" ":
        out = out.replace(ch, "\\" + ch)
    return out


def _node_id(component):
    return component.path or "__model__"


def _changed_parameters(component, limit=3):
    """``name=value`` for parameters set away from their declared default, ``name=binding``
    for those bound to other parameters (as a Modelica modifier, in the names the composite
    uses)."""
    shown = []
    for q in component.quantities():
        if q.is_parameter and q.binding is not None:
            shown.append(f"{q.name}={q.binding}")
        elif q.is_parameter and q.value is not None and q.value != q.decl.start:
            shown.append(f"{q.name}={q.value:g}")
    if len(shown) > limit:
        shown = shown[:limit] + ["..."]
    return shown


def _right_side(connector):
    """Connectors drawn on the right of a box, as on MSL icons: ``*_b`` flanges, outputs,
    and the ``flange`` of a source driven by an input signal."""
    if connector.name.endswith("_b") or connector.causality == "output":
        return True
    return connector.name == "flange" and any(
        c.causality == "input" for c in connector.owner.connectors())


def _record_label(component):
    title = [component.name or _node_id(component), type(component).__name__]
    title += _changed_parameters(component)
    head = "\\n".join(_record_escape(t) for t in title)
    left = [c for c in component.connectors() if not _right_side(c)]
    right = [c for c in component.connectors() if _right_side(c)]
    # rankdir=LR turns the outer braces horizontal and the inner ones vertical.
    fields = ["{" + "|".join(f"<{c.name}> {_record_escape(c.name)}" for c in side) + "}"
              for side in (left, right)]
    return "{" + "|".join(f for f in (fields[0], head, fields[1]) if f != "{}") + "}"


def _endpoint(connector):
    """Where an edge attaches: a record port (on its outer side), or a composite's port node."""
    owner = connector.owner
    if owner.components():
        return _quote(f"{_node_id(owner)}.{connector.name}")
    side = "e" if _right_side(connector) else "w"
    return f"{_quote(_node_id(owner))}:{_quote(connector.name)}:{side}"


def _emit(component, lines, indent):
    pad = "  " * indent
    if not component.components():
        lines.append(f"{pad}{_quote(_node_id(component))} [shape=record, "
                     f"label={_quote(_record_label(component))}, "
                     f"tooltip={_quote(type(component).__name__)}];")
        return
    is_model = component.parent is None
    label = (getattr(component, "model_name", None) if is_model
             else f"{component.name}: {type(component).__name__}")
    lines.append(f"{pad}subgraph {_quote('cluster_' + _node_id(component))} {{")
    lines.append(f"{pad}  label={_quote(label)}; style=rounded; color=\"#888888\";")
    for c in component.connectors():
        domain = connector_domain(c)
        lines.append(f"{pad}  {_quote(f'{_node_id(component)}.{c.name}')} [shape=box, "
                     f"style=\"rounded,filled\", fillcolor=\"#eeeeee\", "
                     f"color={_quote(DOMAIN_STYLES[domain]['color'])}, "
                     f"label={_quote(c.name)}];")
    for child in component.components():
        _emit(child, lines, indent + 1)
    lines.append(f"{pad}}}")


def _edges(component, lines):
    for comp in component.walk():
        for a, b in comp.connections():
            domain = connector_domain(a)
            style = dict(DOMAIN_STYLES[domain])
            if domain == "signal":
                # Arrow from the connector that drives the set (as flatten() decides it).
                a_drives = (a.causality == "output") != (a.owner is comp)
                if not a_drives:
                    a, b = b, a
                style["dir"] = "forward"
            else:
                style["dir"] = "none"
            attrs = ", ".join(f"{k}={_quote(v)}" for k, v in style.items())
            lines.append(f"  {_endpoint(a)} -> {_endpoint(b)} [{attrs}, "
                         f"class={_quote(domain)}, tooltip={_quote(f'{a.path} -- {b.path}')}];")


def to_dot(model):
    """Graphviz dot text of a model's component network.

    Parameters
    ----------
    model : Model or Component
        The top-level model (or any component: its subtree is drawn).

    Returns
    -------
    str
    """
    if not isinstance(model, Component):
        raise ModelError(f"diagram of {model!r}: expected a Model or Component")
    name = getattr(model, "model_name", None) or type(model).__name__
    lines = [f"digraph {_quote(name)} {{",
             "  graph [rankdir=LR, fontname=\"Helvetica\", nodesep=0.4, ranksep=0.6];",
             "  node [fontname=\"Helvetica\", fontsize=11];",
             "  edge [arrowsize=0.7];"]
    _emit(model, lines, 1)
    _edges(model, lines)
    lines.append("}")
    return "\n".join(lines) + "\n"


def _dot_program():
    exe = shutil.which("dot")
    if exe is None:
        raise AcausalError(
            "Graphviz's `dot` program is not installed (needed to render diagrams); install "
            "it (e.g. `apt-get install graphviz`, `brew install graphviz`, `conda install "
            "graphviz`) or write the .dot file instead")
    return exe


def render_svg(model):
    """The diagram as SVG text (requires Graphviz's ``dot``)."""
    return _render(to_dot(model), "svg").decode("utf-8")


_DOT_HINT = ("model diagrams need Graphviz's `dot` program on PATH (e.g. `apt-get install "
             "graphviz`, `brew install graphviz`); showing the text representation instead")
_dot_hint_given = False


def notebook_svg(model):
    """The diagram as SVG text for Jupyter (``Model._repr_svg_``), or None where it cannot
    be drawn, so that Jupyter shows another representation: without Graphviz's ``dot``
    (the first time a one-line warning says how to get diagrams) or when ``dot`` fails (a
    warning with its message)."""
    global _dot_hint_given
    if shutil.which("dot") is None:
        if not _dot_hint_given:
            _dot_hint_given = True
            warnings.warn(_DOT_HINT, stacklevel=3)
        return None
    try:
        return render_svg(model)
    except AcausalError as exc:
        warnings.warn(f"the model diagram could not be drawn: {exc}", stacklevel=3)
        return None


def _render(dot_text, fmt):
    proc = subprocess.run([_dot_program(), f"-T{fmt}"], input=dot_text.encode("utf-8"),
                          capture_output=True, check=False)
    if proc.returncode != 0:
        raise AcausalError(f"Graphviz dot failed: {proc.stderr.decode(errors='replace')}")
    return proc.stdout


def diagram(model, path):
    """Write a diagram of the model to ``path``.

    Parameters
    ----------
    model : Model or Component
    path : str or os.PathLike
        ``.dot``/``.gv`` writes the dot text (no Graphviz needed); ``.svg``, ``.png``,
        ``.pdf`` render it with Graphviz's ``dot``.

    Returns
    -------
    str
        The path written.
    """
    path = os.fspath(path)
    ext = os.path.splitext(path)[1].lower().lstrip(".")
    text = to_dot(model)
    if ext in ("dot", "gv"):
        data = text.encode("utf-8")
    elif ext in ("svg", "png", "pdf"):
        data = _render(text, ext)
    else:
        raise ModelError(f"diagram {path!r}: use a .svg, .png, .pdf or .dot file name")
    with open(path, "wb") as fh:
        fh.write(data)
    return path


def _tree_html(component, depth=0, limit=200):
    rows = []
    stack = [(component, 0)]
    while stack and len(rows) < limit:
        c, d = stack.pop()
        if c is not component:
            params = ", ".join(_changed_parameters(c))
            conns = ", ".join(k.name for k in c.connectors())
            rows.append(
                f"<tr><td style='text-align:left;padding-left:{0.4 + 1.2 * (d - 1):.1f}em'>"
                f"<code>{html.escape(c.name)}</code></td><td style='text-align:left'>"
                f"{html.escape(type(c).__name__)}</td><td style='text-align:left'>"
                f"{html.escape(params)}</td><td style='text-align:left'>"
                f"{html.escape(conns)}</td></tr>")
        stack.extend((k, d + 1) for k in reversed(c.components()))
    more = "<tr><td colspan='4'>...</td></tr>" if stack else ""
    return ("<table><tr><th>component</th><th>class</th><th>parameters set</th>"
            "<th>connectors</th></tr>" + "".join(rows) + more + "</table>")


def model_html(model):
    """HTML summary of a model: counts, the component tree and (with Graphviz) its diagram."""
    from .flattening import flatten
    name = getattr(model, "model_name", None) or type(model).__name__
    n_comp = n_conn = 0
    for c in model.walk():
        n_comp += c is not model
        n_conn += len(c.connections())
    try:
        flat = flatten(model)
        counts = (f"{len(flat.variables)} variables, {len(flat.equations)} equations, "
                  f"{len(flat.parameters)} parameters")
    except AcausalError as exc:
        counts = f"<span style='color:#c0282d'>not complete: {html.escape(str(exc))}</span>"
    svg = ""
    if n_comp <= 200 and shutil.which("dot"):
        try:
            text = render_svg(model)
            svg = f"<div>{text[text.find('<svg'):]}</div>"
        except AcausalError:
            svg = ""
    return (f"<div><b>Model {html.escape(name)}</b>: {n_comp} components, {n_conn} "
            f"connections; {counts}{svg}{_tree_html(model)}</div>")
