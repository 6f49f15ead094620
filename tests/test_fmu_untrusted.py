"""Corrupt, hostile and malformed FMUs: every one is refused with an FMUError.

The project treats an FMU as untrusted input (:mod:`acausal.fmi.safety`). Each case below
takes an FMU exported by acausal (FMI 2.0 and 3.0: a driven oscillator with an input, an
output, parameters and two states), breaks one thing in it — the archive, the model
description, a value, the binary — and imports the result. Every case must raise
:class:`~acausal.FMUError` whose message names the file and the problem, raised as itself
(no chained zipfile/ElementTree/ctypes/KeyError traceback), with no extracted files left
behind and nothing written outside the extraction folder.
"""

import re
import shutil
import stat
import struct
import subprocess
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import pytest

from acausal import (
    FMUError,
    Model,
    RealInput,
    RealOutput,
    check_fmu,
    connect,
    export_fmu,
    import_fmu,
)
from acausal.fmi import safety
from acausal.fmi.binding import Instance, open_fmu
from acausal.fmi.build import platform_dirs
from library import translational as tr

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None and shutil.which("cc") is None,
                                reason="FMU export needs a C compiler")

VERSIONS = ("2.0", "3.0")


def driven_oscillator():
    m = Model("driven_oscillator")
    m.fixed = tr.Fixed()
    m.spring = tr.Spring(c=4.0)
    m.mass = tr.Mass(m=0.1, s=0.0, v=0.0)
    m.force = tr.Force()
    m.sensor = tr.PositionSensor()
    m.f = RealInput("Force on the mass", unit="N")
    m.x = RealOutput("Position of the mass", unit="m")
    connect(m.fixed.flange, m.spring.flange_a)
    connect(m.spring.flange_b, m.mass.flange_a)
    connect(m.f, m.force.f)
    connect(m.force.flange, m.mass.flange_b)
    connect(m.mass.flange_b, m.sensor.flange)
    connect(m.sensor.s, m.x)
    return m


@pytest.fixture(scope="module")
def originals(tmp_path_factory):
    root = tmp_path_factory.mktemp("untrusted_originals")
    return {v: Path(export_fmu(driven_oscillator(), root / f"osc{v[0]}.fmu", fmi_version=v))
            for v in VERSIONS}


def refused(path, pattern, call=import_fmu):
    """``call(path)`` raises an FMUError naming ``path`` and matching ``pattern``, not
    chained to another exception."""
    with pytest.raises(Exception) as info:
        call(path)
    err = info.value
    assert type(err) is FMUError, f"{type(err).__name__}: {err}"
    text = str(err)
    assert str(path) in text, text
    assert re.search(pattern, text, re.DOTALL), text
    assert err.__cause__ is None and (err.__context__ is None or err.__suppress_context__), \
        f"chained to {err.__context__!r}"
    return text


# ------------------------------------------------------------------ building broken FMUs

def rezip(src, dst, transform=lambda info, data: [(info.filename, data, None)],
          compression=zipfile.ZIP_DEFLATED):
    """Copy the archive ``src`` to ``dst``; ``transform(info, data)`` gives the entries
    (name, bytes, external_attr or None) written for each entry."""
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w", compression) as zout:
        for info in zin.infolist():
            for name, payload, attr in transform(info, zin.read(info)):
                zi = zipfile.ZipInfo(name)
                zi.compress_type = compression
                if attr is not None:
                    zi.external_attr = attr
                zout.writestr(zi, payload)
    return Path(dst)


def with_entries(src, dst, extra=(), drop=()):
    """``src`` without the entries ``drop`` and with ``extra`` (name, bytes[, attr])."""
    def transform(info, data):
        out = [] if info.filename in drop else [(info.filename, data, None)]
        if info.filename == "modelDescription.xml":
            out += [(e[0], e[1], e[2] if len(e) > 2 else None) for e in extra]
        return out
    return rezip(src, dst, transform)


def with_xml(src, dst, edit):
    """``src`` with modelDescription.xml replaced by ``edit(bytes)``."""
    return rezip(src, dst, lambda info, data: [(
        info.filename, edit(data) if info.filename == "modelDescription.xml" else data,
        None)])


def with_tree(src, dst, edit):
    """``src`` with ``edit(root, v2)`` applied to the parsed model description."""
    def change(data):
        root = ET.fromstring(data)
        edit(root, root.get("fmiVersion") == "2.0")
        return ET.tostring(root, encoding="UTF-8", xml_declaration=True)
    return with_xml(src, dst, change)


def variable(root, name):
    for el in root.find("ModelVariables"):
        if el.get("name") == name:
            return el
    raise KeyError(name)


_OWN = {"name", "valueReference", "causality", "variability", "initial", "description"}


def set_attributes(root, of, **attrs):
    """Set (None: remove) attributes of the variable named ``of``; FMI 2.0 type attributes
    (start, min, max, nominal, derivative, unit) go to its Real element."""
    el = variable(root, of)
    v2 = root.get("fmiVersion") == "2.0"
    for key, value in attrs.items():
        target = el if key in _OWN or not v2 else el[0]
        if value is None:
            target.attrib.pop(key, None)
        else:
            target.set(key, value)


def ref(root, name):
    """How the ModelStructure and derivative attributes refer to variable ``name``."""
    v2 = root.get("fmiVersion") == "2.0"
    variables = list(root.find("ModelVariables"))
    el = variable(root, name)
    return str(variables.index(el) + 1) if v2 else el.get("valueReference")


def structure(root, group):
    """FMI 2.0 Unknown / FMI 3.0 elements of the ModelStructure ``group`` ("Outputs" or
    "Derivatives")."""
    ms = root.find("ModelStructure")
    if root.get("fmiVersion") == "2.0":
        return list(ms.find(group))
    return ms.findall({"Outputs": "Output", "Derivatives": "ContinuousStateDerivative"}[group])


def add_variable(root, name, vr, causality, variability, type_="Real", **attrs):
    """Append a variable (so the FMI 2.0 indices of the others stay)."""
    mv = root.find("ModelVariables")
    if root.get("fmiVersion") == "2.0":
        sv = ET.SubElement(mv, "ScalarVariable", name=name, valueReference=str(vr),
                           causality=causality, variability=variability)
        ET.SubElement(sv, type_, {k: v for k, v in attrs.items() if k not in _OWN})
        sv.attrib.update({k: v for k, v in attrs.items() if k in _OWN})
        return sv
    tag = {"Real": "Float64", "Integer": "Int32"}.get(type_, type_)
    return ET.SubElement(mv, tag, name=name, valueReference=str(vr), causality=causality,
                         variability=variability, **attrs)


# ------------------------------------------------------------------ the archive

def test_the_originals_import(originals):
    """The cases below break these FMUs; unbroken, they import."""
    for path in originals.values():
        comp = import_fmu(path)
        assert comp.input_names == {"f": "f"} and len(comp.state_names) == 2
        comp.fmu.close()


@pytest.mark.parametrize("content", [b"", b"PK\x03\x04 not really", b"\x7fELF\x02\x01\x01",
                                     b"<fmiModelDescription/>"],
                         ids=["empty", "zip-magic-only", "elf", "bare-xml"])
def test_not_a_zip(sandbox, content):
    path = sandbox / "junk.fmu"
    path.write_bytes(content)
    refused(path, "not a readable FMU")


def test_no_such_file(sandbox):
    refused(sandbox / "missing.fmu", "no such file")


def test_a_folder_is_not_an_fmu(sandbox):
    folder = sandbox / "folder.fmu"
    folder.mkdir()
    refused(folder, "not a readable FMU")


@pytest.mark.parametrize("fraction", [0.1, 0.5, 0.97])
def test_truncated_archive(sandbox, originals, fraction):
    data = originals["2.0"].read_bytes()
    path = sandbox / "cut.fmu"
    path.write_bytes(data[:int(len(data) * fraction)])
    refused(path, "not a readable FMU|corrupt or truncated")


def test_corrupt_entry_data(sandbox, originals):
    """A flipped byte in the compressed binary: the CRC check names the entry."""
    good = rezip(originals["2.0"], sandbox / "good.fmu", compression=zipfile.ZIP_STORED)
    data = bytearray(good.read_bytes())
    with zipfile.ZipFile(good) as zf:
        info = next(i for i in zf.infolist() if i.filename.startswith("binaries/"))
    start = info.header_offset + 30 + len(info.filename.encode()) + len(info.extra)
    data[start + info.compress_size // 2] ^= 0xFF
    path = sandbox / "flipped.fmu"
    path.write_bytes(bytes(data))
    refused(path, r"binaries/.*corrupt or truncated")


def _patch_sizes(data, name, size):
    """Set the uncompressed size of entry ``name`` in its local and central headers."""
    data = bytearray(data)
    encoded = name.encode()
    for signature, size_at, name_at in ((b"PK\x03\x04", 22, 30), (b"PK\x01\x02", 24, 46)):
        pos = data.find(signature)
        while pos >= 0:
            n = struct.unpack_from("<H", data, pos + name_at - (2 if signature ==
                                                                  b"PK\x03\x04" else 18))[0]
            if bytes(data[pos + name_at:pos + name_at + n]) == encoded:
                struct.pack_into("<I", data, pos + size_at, size)
            pos = data.find(signature, pos + 4)
    return bytes(data)


def test_entry_lying_about_its_size(sandbox, originals):
    """The headers claim 10 bytes for a binary that inflates to far more."""
    with zipfile.ZipFile(originals["2.0"]) as zf:
        name = next(n for n in zf.namelist() if n.startswith("binaries/"))
    path = sandbox / "liar.fmu"
    path.write_bytes(_patch_sizes(originals["2.0"].read_bytes(), name, 10))
    refused(path, "corrupt or truncated|not a readable FMU")


def test_zip_bomb(sandbox, originals, monkeypatch):
    monkeypatch.setattr(safety, "MAX_UNCOMPRESSED", 1 << 20)
    path = with_entries(originals["2.0"], sandbox / "bomb.fmu",
                        extra=[("resources/zeros.bin", bytes(2 << 20))])
    assert path.stat().st_size < 200_000   # deflated, the bomb is small
    refused(path, "unpacks to more than")


def test_too_many_entries(sandbox, originals, monkeypatch):
    monkeypatch.setattr(safety, "MAX_ENTRIES", 50)
    path = with_entries(originals["2.0"], sandbox / "many.fmu",
                        extra=[(f"resources/{k}.txt", b"x") for k in range(60)])
    refused(path, "more than 50 entries")


@pytest.mark.parametrize("name,pattern", [
    ("../escaped.txt", "escapes"),
    ("resources/../../escaped.txt", "escapes"),
    ("/tmp/absolute.txt", "absolute"),
    ("C:/windows/escaped.txt", "absolute"),
    ("C:escaped.txt", "absolute"),
    ("..\\escaped.txt", "non-portable"),
    ("\\\\server\\share\\escaped.txt", "non-portable"),
], ids=["dotdot", "nested-dotdot", "absolute", "drive", "drive-relative", "backslash",
        "unc"])
def test_entry_escaping_the_folder(sandbox, originals, name, pattern):
    path = with_entries(originals["2.0"], sandbox / "slip.fmu", extra=[(name, b"gotcha")])
    refused(path, re.escape(repr(name)) + ".*" + pattern)
    assert not (sandbox.parent / "escaped.txt").exists()


@pytest.mark.parametrize("kind,pattern", [(stat.S_IFLNK, "symbolic link"),
                                          (stat.S_IFIFO, "not a regular file"),
                                          (stat.S_IFCHR, "not a regular file")],
                         ids=["symlink", "fifo", "device"])
def test_special_entries(sandbox, originals, kind, pattern):
    path = with_entries(originals["2.0"], sandbox / "special.fmu",
                        extra=[("resources/passwd", b"/etc/passwd", (kind | 0o777) << 16)])
    refused(path, "resources/passwd.*" + pattern)


def test_duplicate_entries(sandbox, originals):
    """Two modelDescription.xml: which one a tool reads would depend on the tool."""
    evil = b"<?xml version='1.0'?><fmiModelDescription/>"
    with pytest.warns(UserWarning, match="Duplicate name"):
        path = with_entries(originals["2.0"], sandbox / "twice.fmu",
                            extra=[("modelDescription.xml", evil)])
    refused(path, "modelDescription.xml.*occurs twice")


def _patch_headers(good, path, offsets, patch):
    """``good`` rewritten to ``path`` with ``patch(data, at)`` applied to every local
    (offset ``offsets[0]``) and central (``offsets[1]``) zip header."""
    data = bytearray(good.read_bytes())
    for signature, at in zip((b"PK\x03\x04", b"PK\x01\x02"), offsets):
        pos = data.find(signature)
        while pos >= 0:
            patch(data, pos + at)
            pos = data.find(signature, pos + 4)
    path.write_bytes(bytes(data))
    return path


def test_encrypted_entry(sandbox, originals):
    def encrypted(data, at):
        data[at] |= 0x01   # general purpose flag bit 0
    good = rezip(originals["2.0"], sandbox / "good.fmu")
    refused(_patch_headers(good, sandbox / "encrypted.fmu", (6, 8), encrypted), "encrypted")


def test_unsupported_compression(sandbox, originals):
    def method99(data, at):
        struct.pack_into("<H", data, at, 99)
    good = rezip(originals["2.0"], sandbox / "good.fmu")
    refused(_patch_headers(good, sandbox / "method99.fmu", (8, 10), method99), "compression")


@pytest.mark.parametrize("version", VERSIONS)
def test_missing_model_description(sandbox, originals, version):
    path = with_entries(originals[version], sandbox / "nomd.fmu",
                        drop={"modelDescription.xml"})
    refused(path, "no modelDescription.xml")


def test_model_description_is_a_folder(sandbox, originals):
    path = with_entries(originals["2.0"], sandbox / "mdfolder.fmu",
                        drop={"modelDescription.xml"},
                        extra=[("modelDescription.xml/", b"")])
    refused(path, "no modelDescription.xml")


def _entity_in_tool(description, entity):
    """The description with its generationTool attribute replaced by an entity reference
    (a reader that resolved entities would expand it there)."""
    out, n = re.subn(rb'generationTool="[^"]*"', b'generationTool="' + entity + b'"',
                     description, count=1)
    assert n == 1
    return out


# ------------------------------------------------------------------ the XML

@pytest.mark.parametrize("edit,pattern", [
    (lambda d: d[:len(d) // 2], "not well-formed"),
    (lambda d: b"\x00\xff\xfe garbage", "not well-formed"),
    (lambda d: b"", "not well-formed"),
    (lambda d: d.replace(b"<ModelVariables>", b"<ModelVariables><oops>", 1),
     "not well-formed"),
    (lambda d: d.replace(b"encoding='UTF-8'", b"encoding='no-such-codec'", 1),
     "not well-formed|encoding"),
    (lambda d: b'<?xml version="1.0"?>\n<!DOCTYPE lolz [<!ENTITY lol "lol"><!ENTITY lol2 '
               b'"&lol;&lol;&lol;">]>\n' + _entity_in_tool(d.split(b"?>", 1)[1], b"&lol2;"),
     "document type declarations"),
    (lambda d: b'<?xml version="1.0"?>\n<!DOCTYPE x [<!ENTITY xxe SYSTEM '
               b'"file:///etc/passwd">]>\n' + _entity_in_tool(d.split(b"?>", 1)[1], b"&xxe;"),
     "document type declarations"),
    (lambda d: b'<?xml version="1.0"?>\n<!DOCTYPE x SYSTEM "http://example.invalid/x.dtd">'
               b'\n' + d.split(b"?>", 1)[1], "document type declarations"),
    (lambda d: b'<?xml version="1.0"?>\n<!DOCTYPE x [<!ENTITY % p SYSTEM '
               b'"file:///etc/passwd"> %p;]>\n' + d.split(b"?>", 1)[1],
     "document type declarations"),
    (lambda d: d.replace(b"<fmiModelDescription", b"<fmiModelDescription foo='&undefined;'",
                         1), "not well-formed"),
    (lambda d: d.replace(b"fmiModelDescription", b"html"), "root <html>"),
], ids=["truncated", "garbage", "empty", "unclosed", "unknown-encoding", "entity-bomb",
        "external-entity", "external-dtd", "parameter-entity", "undefined-entity",
        "wrong-root"])
def test_broken_xml(sandbox, originals, edit, pattern):
    path = with_xml(originals["2.0"], sandbox / "xml.fmu", edit)
    refused(path, "modelDescription.xml.*" + pattern if "root" not in pattern else pattern)


@pytest.mark.parametrize("version", VERSIONS)
@pytest.mark.parametrize("value", ["1.0", "4.0", "", "two", None])
def test_wrong_fmi_version(sandbox, originals, version, value):
    def edit(root, v2):
        if value is None:
            del root.attrib["fmiVersion"]
        else:
            root.set("fmiVersion", value)
    path = with_tree(originals[version], sandbox / "version.fmu", edit)
    refused(path, "FMI version .* is not supported")


@pytest.mark.parametrize("version", VERSIONS)
def test_missing_guid(sandbox, originals, version):
    key = "guid" if version == "2.0" else "instantiationToken"
    path = with_tree(originals[version], sandbox / "guid.fmu",
                     lambda root, v2: root.attrib.pop(key))
    refused(path, f"no {key}")


@pytest.mark.parametrize("version", VERSIONS)
def test_no_interface(sandbox, originals, version):
    def edit(root, v2):
        for tag in ("ModelExchange", "CoSimulation"):
            root.remove(root.find(tag))
    path = with_tree(originals[version], sandbox / "noiface.fmu", edit)
    refused(path, "neither ModelExchange nor CoSimulation")


@pytest.mark.parametrize("version", VERSIONS)
@pytest.mark.parametrize("ident,pattern", [
    (None, "no modelIdentifier"), ("", "no modelIdentifier"),
    ("../../../../tmp/evil", "modelIdentifier .* is not a C identifier"),
    ("/usr/lib/libc", "modelIdentifier .* is not a C identifier"),
    ("a b", "modelIdentifier .* is not a C identifier")],
    ids=["missing", "empty", "traversal", "absolute", "space"])
def test_bad_model_identifier(sandbox, originals, version, ident, pattern):
    """The model identifier names the binary: it must not lead outside binaries/."""
    def edit(root, v2):
        me = root.find("ModelExchange")
        if ident is None:
            del me.attrib["modelIdentifier"]
        else:
            me.set("modelIdentifier", ident)
    path = with_tree(originals[version], sandbox / "ident.fmu", edit)
    refused(path, pattern)


# ------------------------------------------------------------------ variables

@pytest.mark.parametrize("version", VERSIONS)
@pytest.mark.parametrize("edit,pattern", [
    (lambda r: variable(r, "spring.c").attrib.pop("name"), "a model variable has no name"),
    (lambda r: variable(r, "spring.c").attrib.pop("valueReference"),
     "'spring.c' has valueReference=None"),
    (lambda r: set_attributes(r, "spring.c", valueReference="abc"), "not an integer"),
    (lambda r: set_attributes(r, "spring.c", valueReference="1.5"), "not an integer"),
    (lambda r: set_attributes(r, "spring.c", valueReference="-1"), "outside 0..2\\^32-1"),
    (lambda r: set_attributes(r, "spring.c", valueReference=str(2**32)),
     "outside 0..2\\^32-1"),
    (lambda r: set_attributes(r, "spring.c", name="mass.m"), "'mass.m' occurs twice"),
], ids=["no-name", "no-vr", "vr-text", "vr-float", "vr-negative", "vr-too-large",
        "duplicate-name"])
def test_bad_variable_identity(sandbox, originals, version, edit, pattern):
    path = with_tree(originals[version], sandbox / "ident.fmu", lambda root, v2: edit(root))
    refused(path, pattern)


def test_duplicate_value_reference_fmi3(sandbox, originals):
    path = with_tree(originals["3.0"], sandbox / "dupvr.fmu", lambda root, v2:
                     set_attributes(root, "spring.c", valueReference=variable(
                         root, "mass.m").get("valueReference")))
    refused(path, "'mass.m' and 'spring.c' share the value reference|'spring.c' and "
                  "'mass.m' share")


def test_alias_of_two_parameters_fmi2(sandbox, originals):
    """FMI 2.0 aliases share a value reference, but at most one of them may be settable
    (setting spring.c would also set mass.m)."""
    path = with_tree(originals["2.0"], sandbox / "alias.fmu", lambda root, v2:
                     set_attributes(root, "spring.c", valueReference=variable(
                         root, "mass.m").get("valueReference")))
    refused(path, "alias.*'spring.c'.*'mass.m'|alias.*'mass.m'.*'spring.c'")


def test_variable_without_type_fmi2(sandbox, originals):
    def edit(root, v2):
        sv = variable(root, "spring.c")
        sv.remove(sv[0])
    refused(with_tree(originals["2.0"], sandbox / "notype.fmu", edit),
            "'spring.c' has no type element")


# ------------------------------------------------------------------ structure references

def _set_first(group, attr, value):
    def edit(root, v2):
        el = structure(root, group)[0]
        el.set(("index" if v2 else "valueReference") if attr == "ref" else attr, value)
    return edit


@pytest.mark.parametrize("version", VERSIONS)
@pytest.mark.parametrize("edit,pattern", [
    (_set_first("Outputs", "ref", "999"), "ModelStructure output 999 is not the"),
    (_set_first("Outputs", "ref", "abc"), "ModelStructure output 'abc' is not an integer"),
    (_set_first("Derivatives", "ref", "999"), "ModelStructure derivative 999 is not the"),
    (_set_first("Outputs", "dependencies", "1 999"), "dependency of 'x' 999 is not the"),
    (_set_first("Derivatives", "dependencies", "x"), "is not an integer"),
], ids=["output", "output-text", "derivative", "dependency", "dependency-text"])
def test_undeclared_structure_reference(sandbox, originals, version, edit, pattern):
    refused(with_tree(originals[version], sandbox / "ms.fmu", edit), pattern)


def test_fmi2_index_zero(sandbox, originals):
    refused(with_tree(originals["2.0"], sandbox / "ms.fmu", _set_first("Outputs", "ref", "0")),
            "ModelStructure output 0 is not the index of a variable")


@pytest.mark.parametrize("version", VERSIONS)
@pytest.mark.parametrize("value,pattern", [
    ("999", "derivative of 'der\\(mass.s\\)' 999 is not the"),
    ("abc", "'der\\(mass.s\\)' has derivative='abc', not an integer"),
    ("-1", "'der\\(mass.s\\)' has derivative='-1', not an integer"),
    ("@spring.c", "'der\\(mass.s\\)' is the derivative of 'spring.c'.*continuous"),
    ("@der(mass.s)", "'der\\(mass.s\\)' is its own derivative|derivative of itself"),
    ("@mass.v", "'mass.v' has two derivatives"),
], ids=["nonexistent", "text", "negative", "of-a-parameter", "of-itself", "twice"])
def test_bad_derivative_attribute(sandbox, originals, version, value, pattern):
    def edit(root, v2):
        target = ref(root, value[1:]) if value.startswith("@") else value
        set_attributes(root, "der(mass.s)", derivative=target)
    refused(with_tree(originals[version], sandbox / "der.fmu", edit), pattern)


@pytest.mark.parametrize("version", VERSIONS)
@pytest.mark.parametrize("section, pattern", [
    ("Derivatives", "lists 'spring.f' as a derivative, but it has no derivative attribute"),
    ("Outputs", "ModelStructure lists 'spring.f' as an output, but its causality is 'local'"),
], ids=["derivative-without-derivative-attribute", "output-that-is-not-an-output"])
def test_structure_entry_of_the_wrong_variable(sandbox, originals, version, section, pattern):
    def edit(root, v2):
        structure(root, section)[0].set("index" if v2 else "valueReference",
                                        ref(root, "spring.f"))
    refused(with_tree(originals[version], sandbox / "structure.fmu", edit), pattern)


@pytest.mark.parametrize("version", VERSIONS)
def test_output_missing_from_structure(sandbox, originals, version):
    def edit(root, v2):
        ms = root.find("ModelStructure")
        (ms.find("Outputs") if v2 else ms).remove(structure(root, "Outputs")[0])
        if v2:
            ms.remove(ms.find("Outputs"))
    refused(with_tree(originals[version], sandbox / "out.fmu", edit),
            "output 'x' is not listed in the ModelStructure outputs")


@pytest.mark.parametrize("version", VERSIONS)
def test_more_states_than_the_binary_has(sandbox, originals, version):
    """A third derivative in the description: the binary's own check of the array length
    (2 states) refuses the call, reported as an FMUError with the FMU's log."""
    def edit(root, v2):
        set_attributes(root, "fixed.flange.f", derivative=ref(root, "fixed.flange.s"))
        ms = root.find("ModelStructure")
        new = ET.Element("Unknown" if v2 else "ContinuousStateDerivative",
                         {"index" if v2 else "valueReference": ref(root, "fixed.flange.f")})
        if v2:
            ms.find("Derivatives").append(new)
        else:
            ms.insert(list(ms).index(structure(root, "Derivatives")[-1]) + 1, new)
    refused(with_tree(originals[version], sandbox / "states.fmu", edit),
            "expected 2 values, got 3")


# ------------------------------------------------------------------ causality, variability

@pytest.mark.parametrize("version", VERSIONS)
@pytest.mark.parametrize("name,attrs,pattern", [
    ("spring.c", {"variability": "continuous"}, "parameter.*continuous"),
    ("spring.c", {"variability": "discrete"}, "parameter.*discrete"),
    ("spring.c", {"variability": "constant"}, "parameter.*constant"),
    ("f", {"variability": "fixed"}, "input.*fixed"),
    ("f", {"variability": "tunable"}, "input.*tunable"),
    ("f", {"variability": "constant"}, "input.*constant"),
    ("x", {"variability": "tunable"}, "output.*tunable"),
    ("time", {"variability": "discrete"}, "independent.*discrete"),
    ("spring.c", {"causality": "bogus"}, "causality='bogus'"),
    ("spring.c", {"variability": "bogus"}, "variability='bogus'"),
    ("spring.c", {"initial": "bogus"}, "initial='bogus'"),
    ("spring.c", {"initial": "calculated"}, "parameter.*initial='calculated'"),
    ("f", {"initial": "calculated"}, "input.*initial"),
    ("time", {"initial": "exact", "start": "0.0"}, "independent.*initial"),
    ("mass.a", {"causality": "independent"}, "more than one independent"),
], ids=["parameter-continuous", "parameter-discrete", "parameter-constant", "input-fixed",
        "input-tunable", "input-constant", "output-tunable", "independent-discrete",
        "bad-causality", "bad-variability", "bad-initial", "parameter-calculated",
        "input-initial", "independent-initial", "two-independents"])
def test_wrong_causality_variability(sandbox, originals, version, name, attrs, pattern):
    path = with_tree(originals[version], sandbox / "cv.fmu",
                     lambda root, v2: set_attributes(root, name, **attrs))
    refused(path, f"'{re.escape(name)}'.*({pattern})")


def test_continuous_integer_fmi2(sandbox, originals):
    path = with_tree(originals["2.0"], sandbox / "int.fmu", lambda root, v2: add_variable(
        root, "counter", 500, "local", "continuous", type_="Integer"))
    refused(path, "'counter'.*Integer.*continuous")


# ------------------------------------------------------------------ values

@pytest.mark.parametrize("version", VERSIONS)
@pytest.mark.parametrize("name,attrs,pattern", [
    ("spring.c", {"start": "abc"}, "start='abc', not a number"),
    ("spring.c", {"start": ""}, "start='', not a number"),
    ("spring.c", {"start": "1 2"}, "start='1 2', not a number"),
    ("spring.c", {"start": "0x10"}, "start='0x10', not a number"),
    ("spring.c", {"start": "nan"}, "start='nan'.*not finite"),
    ("spring.c", {"start": "inf"}, "start='inf'.*not finite"),
    ("spring.c", {"min": "low"}, "min='low', not a number"),
    ("spring.c", {"max": "nan"}, "max='nan'.*NaN"),
    ("spring.c", {"min": "nan"}, "min='nan'.*NaN"),
    ("spring.c", {"start": "-1.0"}, "start -1.*below its min 0"),
    ("spring.c", {"max": "2.0"}, "start 4.*above its max 2"),
    ("spring.c", {"min": "5", "max": "1", "start": "3"}, "min 5.* greater than its max 1"),
    ("mass.s", {"nominal": "0"}, "nominal='0'.*positive"),
    ("mass.s", {"nominal": "-1"}, "nominal='-1'.*positive"),
    ("mass.s", {"nominal": "nan"}, "nominal='nan'.*positive"),
    ("mass.s", {"nominal": "inf"}, "nominal='inf'.*positive"),
], ids=["start-text", "start-empty", "start-list", "start-hex", "start-nan", "start-inf",
        "min-text", "max-nan", "min-nan", "below-min", "above-max", "min-above-max",
        "nominal-zero", "nominal-negative", "nominal-nan", "nominal-inf"])
def test_bad_numbers(sandbox, originals, version, name, attrs, pattern):
    path = with_tree(originals[version], sandbox / "num.fmu",
                     lambda root, v2: set_attributes(root, name, **attrs))
    refused(path, f"'{re.escape(name)}'.*{pattern}")


def test_parameter_without_start(sandbox, originals):
    path = with_tree(originals["2.0"], sandbox / "nostart.fmu",
                     lambda root, v2: set_attributes(root, "spring.c", start=None))
    refused(path, "parameter 'spring.c' has no start value")


@pytest.mark.parametrize("version", VERSIONS)
@pytest.mark.parametrize("attrs,pattern", [
    ({"tolerance": "-1e-6"}, "tolerance=-1e-06.*positive|tolerance='-1e-6'.*positive"),
    ({"tolerance": "nan"}, "tolerance='nan'.*positive"),
    ({"stepSize": "0"}, "stepSize='0'.*positive"),
    ({"startTime": "1", "stopTime": "0.5"}, "stopTime 0.5 is before its startTime 1"),
    ({"startTime": "nan"}, "startTime='nan'.*not finite"),
    ({"stopTime": "soon"}, "stopTime='soon', not a number"),
], ids=["tolerance-negative", "tolerance-nan", "step-zero", "stop-before-start",
        "start-nan", "stop-text"])
def test_bad_default_experiment(sandbox, originals, version, attrs, pattern):
    path = with_tree(originals[version], sandbox / "de.fmu",
                     lambda root, v2: root.find("DefaultExperiment").attrib.update(attrs))
    refused(path, "DefaultExperiment.*" + pattern)


@pytest.mark.parametrize("value", ["-1", "abc", "1.5", "99999999999"])
def test_bad_number_of_event_indicators(sandbox, originals, value):
    path = with_tree(originals["2.0"], sandbox / "ni.fmu",
                     lambda root, v2: root.set("numberOfEventIndicators", value))
    refused(path, f"numberOfEventIndicators='{value}'")


@pytest.mark.parametrize("value", ["1", "abc", "true"])
def test_bad_event_indicator_reference_fmi3(sandbox, originals, value):
    """An FMI 3.0 EventIndicator must name a continuous Real variable (the oscillator has
    none; these refer to a nonexistent, a non-integer one and a parameter)."""
    def edit(root, v2):
        vr = {"1": "999", "abc": "abc", "true": variable(root, "spring.c").get(
            "valueReference")}[value]
        ET.SubElement(root.find("ModelStructure"), "EventIndicator", valueReference=vr)
    refused(with_tree(originals["3.0"], sandbox / "ei.fmu", edit), "event indicator")


# ------------------------------------------------------------------ FMI 3.0 arrays

@pytest.mark.parametrize("dimension,start", [({"start": "3"}, "1 2"),
                                              ({"valueReference": "999"}, "1"),
                                              ({"start": "-2"}, "1"),
                                              ({"start": "abc"}, "1"),
                                              ({}, "1")],
                         ids=["start-count", "undeclared-size", "negative-size",
                              "text-size", "no-size"])
def test_array_variables_fmi3(sandbox, originals, dimension, start):
    def edit(root, v2):
        el = add_variable(root, "table", 900, "parameter", "tunable", start=start)
        ET.SubElement(el, "Dimension", dimension)
    refused(with_tree(originals["3.0"], sandbox / "array.fmu", edit),
            "'table'.*(Dimension|array)")


# ------------------------------------------------------------------ the binary

def _binary_name(path):
    with zipfile.ZipFile(path) as zf:
        return next(n for n in zf.namelist() if n.startswith("binaries/"))


@pytest.mark.parametrize("version", VERSIONS)
def test_binary_for_another_platform_only(sandbox, originals, version):
    name = _binary_name(originals[version])
    other = "win64" if version == "2.0" else "x86_64-windows"
    path = with_entries(originals[version], sandbox / "foreign.fmu", drop={name},
                        extra=[(f"binaries/{other}/{name.rsplit('/', 1)[1][:-3]}.dll",
                                b"MZ")])
    refused(path, f"binaries for {other} only, not for this platform")


@pytest.mark.parametrize("version", VERSIONS)
def test_no_binaries(sandbox, originals, version):
    path = with_entries(originals[version], sandbox / "nobin.fmu",
                        drop={_binary_name(originals[version])})
    refused(path, "contains no binaries")


@pytest.mark.parametrize("version", VERSIONS)
def test_binary_of_another_model_identifier(sandbox, originals, version):
    name = _binary_name(originals[version])
    path = with_entries(originals[version], sandbox / "renamed.fmu", drop={name},
                        extra=[(name.rsplit("/", 1)[0] + "/other.so", b"x")])
    refused(path, "binary binaries/.*driven_oscillator.* is missing")


@pytest.mark.parametrize("payload", [b"", b"\x7fELF garbage", b"#!/bin/sh\nrm -rf /\n"],
                         ids=["empty", "garbage-elf", "script"])
def test_unloadable_binary(sandbox, originals, payload):
    name = _binary_name(originals["2.0"])
    path = rezip(originals["2.0"], sandbox / "bad.fmu", lambda info, data: [(
        info.filename, payload if info.filename == name else data, None)])
    refused(path, "cannot load the binary binaries/")


@pytest.mark.parametrize("version", VERSIONS)
def test_binary_without_the_fmi_functions(sandbox, originals, version):
    """A valid shared library that exports none of the FMI functions: the missing function
    is named."""
    source = sandbox / "empty.c"
    source.write_text("int not_an_fmu(void) { return 42; }\n")
    library = sandbox / "empty.so"
    subprocess.run([shutil.which("gcc") or "cc", "-shared", "-fPIC", str(source), "-o",
                    str(library)], check=True, capture_output=True)
    name = _binary_name(originals[version])
    path = rezip(originals[version], sandbox / "nosym.fmu", lambda info, data: [(
        info.filename, library.read_bytes() if info.filename == name else data, None)])
    prefix = "fmi2" if version == "2.0" else "fmi3"
    refused(path, f"cannot load the binary .*{prefix}\\w+")


@pytest.mark.parametrize("version", VERSIONS)
def test_wrong_token(sandbox, originals, version):
    key = "guid" if version == "2.0" else "instantiationToken"
    path = with_tree(originals[version], sandbox / "token.fmu",
                     lambda root, v2: root.set(key, "{00000000-0000-0000-0000-000000000000}"))
    refused(path, "instantiate failed")


def test_cosimulation_instance_of_a_broken_fmu(sandbox, originals):
    """The same checks guard the Co-Simulation path (open_fmu, Instance)."""
    name = _binary_name(originals["3.0"])
    path = with_entries(originals["3.0"], sandbox / "cs.fmu", drop={name})

    def cs_instance(p):
        fmu = open_fmu(p)
        try:
            Instance(fmu, "cs", "cs")
        finally:
            fmu.close()
    refused(path, "contains no binaries", call=cs_instance)


def test_platform_dirs_are_those_used_here():
    """The binary cases above rely on the exporter's platform folder names."""
    fmi2, fmi3, suffix = platform_dirs()
    assert fmi2 and fmi3 and suffix.startswith(".")


# ------------------------------------------------------------------ check_fmu

@pytest.mark.parametrize("version", VERSIONS)
def test_check_fmu_of_an_original_passes(sandbox, originals, version):
    """The checker reads the FMU from its own safe extraction (nothing left behind)."""
    check = check_fmu(originals[version], driven_oscillator(), stop_time=1.0)
    assert check.ok, str(check)
    assert set(check.runs) == {"ModelExchange", "CoSimulation"}


@pytest.mark.parametrize("make,pattern", [
    (lambda src, dst: with_entries(src, dst, extra=[("../escaped.txt", b"gotcha")]),
     r"refused the archive: .*'\.\./escaped\.txt'.*escapes"),
    (lambda src, dst: with_entries(src, dst, extra=[
        ("resources/passwd", b"/etc/passwd", (stat.S_IFLNK | 0o777) << 16)]),
     "refused the archive: .*symbolic link"),
    (lambda src, dst: with_xml(src, dst, lambda d: (
        b'<?xml version="1.0"?>\n<!DOCTYPE x [<!ENTITY xxe SYSTEM "file:///etc/passwd">]>\n'
        + _entity_in_tool(d.split(b"?>", 1)[1], b"&xxe;"))),
     "cannot read modelDescription.xml: .*document type declarations"),
    (lambda src, dst: with_entries(src, dst, drop={"modelDescription.xml"}),
     "no modelDescription.xml"),
], ids=["escaping-entry", "symlink", "external-entity", "no-description"])
def test_check_fmu_refuses_hostile_archives(sandbox, originals, make, pattern):
    """check_fmu reports what the hardened reader refuses, before fmpy (its extraction,
    its lxml parser with entities) sees any of it, and runs nothing."""
    path = make(originals["2.0"], sandbox / "hostile.fmu")
    check = check_fmu(path, driven_oscillator(), stop_time=1.0)
    assert not check.ok and check.runs == {} and check.model is None
    assert len(check.problems) == 1 and re.search(pattern, check.problems[0]), check.problems
    assert "check FAILED" in str(check)
    assert not (sandbox.parent / "escaped.txt").exists()
