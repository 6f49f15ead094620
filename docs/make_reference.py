"""Generate docs/reference.md, the library reference, from the components' declarations and
docstrings.

    python docs/make_reference.py [OUT.md]      (default: docs/reference.md next to this file)

For every public component and connector of library.translational, library.rotational,
library.thermal (and its library.thermal.celsius), library.conversion, library.signals and
library.continuous (grouped by the module that defines it, so the hybrid
elements and the partial models of ``interfaces`` get sections of their own) it writes the
docstring's summary, the keyword-only options, the parameters (unit, default, bounds,
description), the connectors (of an instance created with default arguments) and the
variables. tests/test_docs.py checks that the committed file is what this script writes.
"""

import enum
import importlib
import inspect
import re
import sys
import textwrap
from pathlib import Path

from acausal import Component, Connector
from acausal.variable import StateSelect

PACKAGES = ["library.translational", "library.rotational", "library.thermal",
            "library.thermal.celsius", "library.conversion", "library.signals",
            "library.continuous"]
SECTION = re.compile(r"^(\w[\w ]*)\n-{3,}\n", re.M)
ROLE = re.compile(r":\w+:`(~?)([^`]+)`")


def plain(text):
    """Sphinx roles to code spans: :class:`~acausal.Model` -> `Model`."""
    return ROLE.sub(lambda m: f"`{m.group(2).split('.')[-1] if m.group(1) else m.group(2)}`",
                    text)


def public_classes():
    """(module name, [classes]) in a stable order: interfaces first, then as exported."""
    groups = {}
    for pkg_name in PACKAGES:
        pkg = importlib.import_module(pkg_name)
        names = []
        if hasattr(pkg, "__path__"):
            interfaces = importlib.import_module(pkg_name + ".interfaces")
            names += [(interfaces, n) for n in interfaces.__all__]
        names += [(pkg, n) for n in pkg.__all__]
        for holder, name in names:
            obj = getattr(holder, name)
            if not (isinstance(obj, type) and issubclass(obj, (Component, Connector))):
                continue
            if obj.__name__.startswith("_"):
                continue
            members = groups.setdefault(obj.__module__, [])
            if obj not in members:
                members.append(obj)
    return list(groups.items())


def split_docstring(cls):
    """(summary text, {section title: body}) of a numpy-style docstring."""
    doc = plain(inspect.getdoc(cls) or "")
    parts = SECTION.split(doc)
    summary = parts[0].strip()
    sections = {}
    for title, body in zip(parts[1::2], parts[2::2]):
        sections[title.strip()] = body
    return summary, sections


def numpy_entries(body):
    """Entries ``name : type`` of a Parameters section with their descriptions, and the
    section's other (unindented) text, e.g. a "Variables: ..." paragraph."""
    entries, trailing, current = [], [], None
    for line in body.splitlines():
        if not line.strip():
            continue
        if not line[0].isspace():
            if " : " in line:
                head, _, kind = line.partition(" : ")
                current = ([n.strip() for n in head.split(",")], kind.strip(), [])
                entries.append(current)
            else:
                current = None
                trailing.append(line.strip())
        elif current is not None:
            current[2].append(line.strip())
        else:
            trailing.append(line.strip())
    return [(names, kind, " ".join(desc)) for names, kind, desc in entries], " ".join(trailing)


def fmt(value):
    if value is None:
        return ""
    if isinstance(value, float):
        return f"{value:g}"
    return str(value)


def cell(text):
    return str(text).replace("|", "\\|").replace("\n", " ")


def declarations(cls, kinds):
    return [(n, d) for n, d in cls.declarations().items() if d.kind in kinds]


def instance_connectors(cls):
    try:
        obj = cls()
    except Exception as exc:  # needs arguments (e.g. a table): no connector list
        print(f"make_reference: {cls.__name__}() failed ({exc}); connectors not listed",
              file=sys.stderr)
        return None
    return list(obj._connectors.items())


def connector_type(conn):
    cls = type(conn)
    if cls.__module__.startswith("library."):
        domain = cls.__module__.split(".")[1]
        return f"{domain}.{cls.__name__}"
    unit = getattr(conn, "unit", None)
    return f"{cls.__name__} [{unit}]" if unit not in (None, "1") else cls.__name__


def keyword_options(cls):
    """Keyword-only constructor arguments over the MRO (first definition wins)."""
    found = {}
    for klass in cls.__mro__:
        init = vars(klass).get("__init__")
        if init is None or klass in (Component, Connector, object):
            continue
        for p in inspect.signature(init).parameters.values():
            if p.kind == p.KEYWORD_ONLY and p.name not in found:
                found[p.name] = p.default
    return found


def bounds(decl):
    lo, hi = decl.min, decl.max
    if lo is None and hi is None:
        return ""
    if hi is None:
        return f">= {fmt(lo)}"
    if lo is None:
        return f"<= {fmt(hi)}"
    return f"[{fmt(lo)}, {fmt(hi)}]"


def document(cls, out):
    summary, sections = split_docstring(cls)
    params, after = numpy_entries(sections.get("Parameters", ""))
    bases = [b.__name__ for b in cls.__bases__ if not b.__name__.startswith("_")]
    if not bases:   # only private mixins: name the nearest public ancestor
        bases = [b.__name__ for b in cls.__mro__[1:] if not b.__name__.startswith("_")][:1]
    out.append(f"### {cls.__name__}\n")
    if bases and bases != ["Component"]:
        out.append(f"*extends* {', '.join(f'`{b}`' for b in bases)}\n")
    if summary:
        out.append(summary + "\n")
    if after:
        out.append(after + "\n")
    for title, body in sections.items():
        if title != "Parameters":
            out.append(f"**{title}.** " + " ".join(body.split()) + "\n")

    if issubclass(cls, Connector):
        rows = [(n, d) for n, d in cls.declarations().items()]
        if rows:
            out.append("| variable | kind | unit | description |\n|---|---|---|---|")
            out += [f"| `{n}` | {d.kind} | {cell(d.unit)} | {cell(d.description)} |"
                    for n, d in rows]
            out.append("")
        return

    documented = {n: (kind, desc) for names, kind, desc in params for n in names}
    options = keyword_options(cls)
    if options:
        out.append("| option (keyword-only) | default | description |\n|---|---|---|")
        for name, default in options.items():
            desc = documented.get(name, ("", ""))[1]
            shown = ("" if default is inspect.Parameter.empty else
                     f"{type(default).__name__}.{default.name}"
                     if isinstance(default, enum.Enum) else repr(default))
            out.append(f"| `{name}` | `{cell(shown)}` | {cell(desc)} |")
        out.append("")

    pars = declarations(cls, {"parameter"})
    if pars:
        out.append("| parameter | unit | default | bounds | description |\n|---|---|---|---|---|")
        for name, d in pars:
            out.append(f"| `{name}` | {cell(d.unit)} | {fmt(d.start)} | {bounds(d)} | "
                       f"{cell(d.description)} |")
        out.append("")

    conns = instance_connectors(cls)
    if conns:
        out.append("| connector | type | description |\n|---|---|---|")
        for name, conn in conns:
            out.append(f"| `{name}` | {connector_type(conn)} | {cell(conn.description)} |")
        out.append("")

    variables = declarations(cls, {"variable", "discrete", "potential", "flow"})
    if variables:
        out.append("| variable | unit | start | description |\n|---|---|---|---|")
        for name, d in variables:
            notes = []
            if d.kind == "discrete":
                notes.append("discrete")
            if d.state_select != StateSelect.default:
                notes.append(f"StateSelect.{d.state_select.name}")
            if d.fixed:
                notes.append("fixed")
            note = f" ({', '.join(notes)})" if notes else ""
            out.append(f"| `{name}` | {cell(d.unit)} | {fmt(d.start)} | "
                       f"{cell(d.description)}{note} |")
        out.append("")


def generate():
    groups = public_classes()
    out = [
        "# Library reference",
        "",
        "Generated by `docs/make_reference.py` from the declarations and docstrings of the",
        "library; do not edit by hand (`python docs/make_reference.py` rewrites it, and",
        "`tests/test_docs.py` fails when it is out of date).",
        "",
        "Parameters are keyword arguments of the constructor (`tr.Spring(c=4.0)`); so are",
        "start values of variables (a number: fixed start, `start(x)`: a guess). Options are",
        "keyword-only constructor arguments that change the structure (e.g. `use_support`).",
        "Connectors are listed as created with default options. Units follow Modelica",
        "notation (`N.m`, `kg.m2`, `m/s2`); `1` is dimensionless.",
        "",
        "## Contents",
        "",
    ]
    for module, classes in groups:
        anchor = module.replace(".", "")
        names = ", ".join(f"`{c.__name__}`" for c in classes)
        out.append(f"- [{module}](#{anchor}): {names}")
    out.append("")
    for module, classes in groups:
        mod = importlib.import_module(module)
        out.append(f"## {module}\n")
        doc = inspect.getdoc(mod)
        if doc:
            out.append(plain(textwrap.dedent(doc).split("\n\n")[0].strip()) + "\n")
        for cls in classes:
            document(cls, out)
    return "\n".join(out).rstrip() + "\n"


def main(argv=None):
    argv = sys.argv[1:] if argv is None else argv
    target = Path(argv[0]) if argv else Path(__file__).resolve().parent / "reference.md"
    target.write_text(generate())
    print(f"wrote {target}")


if __name__ == "__main__":
    main()
