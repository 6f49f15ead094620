"""Reading untrusted FMUs: safe extraction, safe XML, a checked model description.

An FMU is a zip archive from someone else. Before anything of it is used:

- every entry is checked to stay inside the extraction folder (no absolute paths, no ``..``,
  no drive letters or backslashes), symlinks, special files, encrypted entries, unknown
  compression methods and duplicate names are refused, and the number of entries and the
  total uncompressed size are bounded (zip bombs); CRCs are verified while extracting, so a
  truncated or corrupt archive is reported with the entry concerned;
- ``modelDescription.xml`` is refused when it has a document type declaration (entities are
  how XML bombs and external-entity reads work; FMI never needs them), then parsed;
- the model identifiers must be C identifiers (they name the binary, which must not be
  looked for outside ``binaries/``);
- the variables are checked: unique names, value references that are unsigned 32-bit
  integers and unique per type (FMI 2.0 aliases excepted, of which at most one may be a
  parameter or input), causality, variability and initial from the FMI tables, finite
  numeric start values within min and max, positive finite nominals, ModelStructure
  indices, outputs and ``derivative`` attributes that point at continuous Real variables
  (one derivative per state), event indicators, and array variables (FMI 3.0
  ``Dimension``) refused.

Every problem raises :class:`~acausal.FMUError` naming the file and the entry or variable.
"""

import math
import os
import re
import stat
import xml.etree.ElementTree as ET
import xml.parsers.expat
import zipfile
import zlib
from dataclasses import dataclass, field

from ..errors import FMUError

__all__ = ["MAX_UNCOMPRESSED", "MAX_ENTRIES", "MAX_EVENT_INDICATORS", "safe_extract", "parse_xml",
           "ScalarVariable", "ModelDescription", "read_model_description"]

#: Refuse archives that would unpack to more than this many bytes.
MAX_UNCOMPRESSED = 2 * 1024**3
#: Refuse archives with more entries than this.
MAX_ENTRIES = 100_000
#: Refuse more event indicators than this (an importer allocates a buffer for them).
MAX_EVENT_INDICATORS = 1_000_000

_COMPRESSION = {zipfile.ZIP_STORED, zipfile.ZIP_DEFLATED, zipfile.ZIP_BZIP2,
                zipfile.ZIP_LZMA}
_C_IDENTIFIER = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")

_REAL_TYPES = {"Real", "Float64", "Float32"}


def _entry_target(root, name, fmu):
    if "\\" in name or name.startswith("/") or (len(name) > 1 and name[1] == ":"):
        raise FMUError(f"{fmu}: zip entry {name!r} has an absolute or non-portable path")
    parts = [p for p in name.split("/") if p not in ("", ".")]
    if any(p == ".." for p in parts):
        raise FMUError(f"{fmu}: zip entry {name!r} escapes the extraction folder")
    target = os.path.realpath(os.path.join(root, *parts)) if parts else root
    if os.path.commonpath([root, target]) != root:
        raise FMUError(f"{fmu}: zip entry {name!r} escapes the extraction folder")
    return target


def safe_extract(path, directory):
    """Extract the FMU ``path`` into ``directory`` after checking every entry.

    Nothing is written before all entries have been checked; a CRC error or a truncated
    entry found while writing raises with the entry's name (the caller owns ``directory``
    and removes it).

    Raises
    ------
    FMUError
        Not a zip file, a truncated or corrupt archive, an entry escaping the folder, a
        symlink or special file, or more than :data:`MAX_UNCOMPRESSED` bytes.
    """
    fmu = os.fspath(path)
    root = os.path.realpath(os.fspath(directory))
    try:
        archive = zipfile.ZipFile(fmu)
    except FileNotFoundError:
        raise FMUError(f"{fmu}: no such file") from None
    except (zipfile.BadZipFile, OSError, EOFError) as exc:
        raise FMUError(f"{fmu}: not a readable FMU (zip archive): {exc}") from None
    with archive:
        infos = archive.infolist()
        if len(infos) > MAX_ENTRIES:
            raise FMUError(f"{fmu}: the archive has more than {MAX_ENTRIES} entries")
        plan, total, seen = [], 0, {}
        for info in infos:
            mode = info.external_attr >> 16
            if info.flag_bits & 0x1:
                raise FMUError(f"{fmu}: zip entry {info.filename!r} is encrypted")
            if info.compress_type not in _COMPRESSION:
                raise FMUError(f"{fmu}: zip entry {info.filename!r} uses compression method "
                               f"{info.compress_type}, which is not supported")
            if stat.S_ISLNK(mode):
                raise FMUError(f"{fmu}: zip entry {info.filename!r} is a symbolic link")
            # Archivers that record no file type (zipfile.writestr) leave these bits zero.
            if stat.S_IFMT(mode) not in (0, stat.S_IFREG, stat.S_IFDIR):
                raise FMUError(f"{fmu}: zip entry {info.filename!r} is not a regular file")
            total += info.file_size
            if total > MAX_UNCOMPRESSED:
                raise FMUError(f"{fmu}: the archive unpacks to more than "
                               f"{MAX_UNCOMPRESSED} bytes")
            target = _entry_target(root, info.filename, fmu)
            # Two entries for one file: which one a tool reads would depend on the tool.
            if target in seen and not info.is_dir():
                raise FMUError(f"{fmu}: zip entry {info.filename!r} occurs twice in the "
                               "archive" + ("" if seen[target] == info.filename else
                                            f" (also as {seen[target]!r})"))
            seen[target] = info.filename
            plan.append((info, target))
        for info, target in plan:
            if info.is_dir():
                os.makedirs(target, exist_ok=True)
                continue
            os.makedirs(os.path.dirname(target), exist_ok=True)
            try:
                with archive.open(info) as src, open(target, "wb") as dst:
                    while True:
                        chunk = src.read(1 << 20)
                        if not chunk:
                            break
                        dst.write(chunk)
            except (zipfile.BadZipFile, EOFError, OSError, ValueError, zlib.error,
                    RuntimeError, NotImplementedError) as exc:
                raise FMUError(f"{fmu}: zip entry {info.filename!r} is corrupt or "
                               f"truncated: {exc}") from None
    return root


def parse_xml(data, where):
    """Parse XML bytes with no document type declaration allowed (so no entities).

    Expat reads the encoding declaration itself, so a declaration cannot hide in UTF-16.
    """
    def refuse(*_):
        raise FMUError(f"{where}: XML document type declarations and entities are not "
                       "allowed in an FMU (refused to expand them)")

    probe = xml.parsers.expat.ParserCreate()
    probe.StartDoctypeDeclHandler = refuse
    probe.EntityDeclHandler = refuse
    probe.ExternalEntityRefHandler = refuse
    try:
        probe.Parse(data, True)
        return ET.fromstring(data)
    # An unknown encoding declaration is a LookupError of the codec machinery.
    except (xml.parsers.expat.ExpatError, ET.ParseError, LookupError, ValueError) as exc:
        raise FMUError(f"{where}: not well-formed XML: {exc}") from None


@dataclass
class ScalarVariable:
    """One variable of a model description (FMI 2.0 ScalarVariable / FMI 3.0 element).

    Attributes
    ----------
    name : str
    value_reference : int
    type : str
        ``Real`` (FMI 3.0 ``Float64``/``Float32`` map to it), ``Integer``, ``Boolean``, ...
    causality, variability, initial : str
    start, min, max, nominal : float or None
    unit, description : str
    derivative : int or None
        For a derivative: index (1-based, FMI 2.0) or value reference (FMI 3.0) of its state,
        resolved to the state's name in ``derivative_of``.
    derivative_of : str or None
    """

    name: str
    value_reference: int
    type: str
    causality: str = "local"
    variability: str = "continuous"
    initial: str = None
    start: float = None
    min: float = None
    max: float = None
    nominal: float = None
    unit: str = ""
    description: str = ""
    derivative: int = None
    derivative_of: str = None


@dataclass
class ModelDescription:
    """What acausal needs from ``modelDescription.xml``, checked.

    Attributes
    ----------
    fmi_version : str
        ``"2.0"`` or ``"3.0"``.
    model_name, guid : str
        ``guid`` is FMI 2.0's GUID or FMI 3.0's instantiationToken.
    model_exchange, co_simulation : dict or None
        Per interface: ``model_identifier``, ``directional_derivatives``,
        ``get_set_state``, ``needs_execution_tool`` (bools), and for Model Exchange
        ``needs_completed_integrator_step``; ``None`` when the FMU lacks the interface.
    variables : list of ScalarVariable
    outputs, derivatives : list of str
        ModelStructure: names of the outputs and of the state derivatives.
    dependencies : dict of str -> list of str or None
        ModelStructure dependencies of outputs and derivatives (``None``: depends on all).
    default_experiment : dict
        ``start_time``, ``stop_time``, ``tolerance``, ``step_size`` when given.
    event_indicators : int
        Number of event indicators (Model Exchange).
    """

    fmi_version: str
    model_name: str
    guid: str
    model_exchange: dict
    co_simulation: dict
    variables: list
    outputs: list = field(default_factory=list)
    derivatives: list = field(default_factory=list)
    dependencies: dict = field(default_factory=dict)
    default_experiment: dict = field(default_factory=dict)
    event_indicators: int = 0

    def variable(self, name):
        """The variable called ``name`` (FMUError when there is none)."""
        for v in self.variables:
            if v.name == name:
                return v
        raise FMUError(f"{self.model_name}: no variable {name!r}")

    def by_causality(self, causality):
        return [v for v in self.variables if v.causality == causality]

    @property
    def model_exchange_events(self):
        """``(number of event indicators, completedIntegratorStep needed)`` of the Model
        Exchange interface."""
        return self.event_indicators, self.model_exchange["needs_completed_integrator_step"]

    @property
    def states(self):
        """Continuous states in the FMU's state-vector order (that of the ModelStructure
        derivatives)."""
        by_name = {v.name: v for v in self.variables}
        if self.derivatives:
            return [by_name[d].derivative_of for d in self.derivatives]
        return [v.derivative_of for v in self.variables if v.derivative_of is not None]


# xs:double, and the spellings of infinity and NaN that tools write.
_NUMBER = re.compile(r"\s*[+-]?((\d+(\.\d*)?|\.\d+)([eE][+-]?\d+)?|inf(inity)?|nan)\s*\Z",
                     re.IGNORECASE)


def _number(value, what):
    """``value`` (attribute text or None) as a float; ``what`` starts the message."""
    if value is None:
        return None
    if not _NUMBER.match(value):
        raise FMUError(f"{what}={value!r}, not a number")
    return float(value)


def _float(value, fmu, name, attribute):
    return _number(value, f"{fmu}: variable {name!r} has {attribute}")


def _bool(element, attribute):
    return (element.get(attribute) or "false").strip().lower() == "true"


def _interface(element, v2):
    if element is None:
        return None
    ident = element.get("modelIdentifier")
    return {
        "model_identifier": ident,
        "directional_derivatives": _bool(element, "providesDirectionalDerivative" if v2
                                         else "providesDirectionalDerivatives"),
        "get_set_state": _bool(element, "canGetAndSetFMUstate" if v2
                               else "canGetAndSetFMUState"),
        "needs_execution_tool": _bool(element, "needsExecutionTool"),
    }


def _units(root):
    units = {}
    for typ in root.iter("SimpleType"):
        inner = typ.find("Real")
        if inner is not None and inner.get("unit"):
            units[typ.get("name")] = inner.get("unit")
    for typ in root.iter("Float64Type"):
        if typ.get("unit"):
            units[typ.get("name")] = typ.get("unit")
    return units


# Causality -> the variabilities FMI allows with it (FMI 2.0 section 2.2.7, FMI 3.0 section
# 2.4.7.4), and the values of ``initial`` (None: the attribute is absent).
_VARIABILITIES = {
    "parameter": {"fixed", "tunable"},
    "calculatedParameter": {"fixed", "tunable"},
    "structuralParameter": {"fixed", "tunable"},
    "input": {"discrete", "continuous"},
    "output": {"constant", "discrete", "continuous"},
    "local": {"constant", "fixed", "tunable", "discrete", "continuous"},
    "independent": {"continuous"},
}
_ANY_INITIAL = {None, "exact", "approx", "calculated"}
_INITIALS = {
    "parameter": {None, "exact"},
    "structuralParameter": {None, "exact"},
    "calculatedParameter": {None, "approx", "calculated"},
    "input": {None, "exact"},
    "independent": {None},
    "output": _ANY_INITIAL,
    "local": _ANY_INITIAL,
}
#: Causalities whose start value is used as given (so it must respect min and max).
_SET_FROM_START = {"parameter", "structuralParameter", "input"}


def _variables_v2(root, fmu, units):
    out = []
    mv = root.find("ModelVariables")
    for sv in (mv if mv is not None else []):
        if sv.tag != "ScalarVariable":
            continue
        typed = next((c for c in sv if c.tag in ("Real", "Integer", "Boolean", "String",
                                                  "Enumeration")), None)
        out.append(_variable(sv, typed, typed.tag if typed is not None else None, fmu,
                             units, True))
    return out


def _variables_v3(root, fmu, units):
    out = []
    mv = root.find("ModelVariables")
    for el in (mv if mv is not None else []):
        if el.find("Dimension") is not None:
            raise FMUError(f"{fmu}: variable {el.get('name')!r} is an array (Dimension); "
                           "array variables are not supported")
        kind = "Real" if el.tag in _REAL_TYPES else el.tag
        out.append(_variable(el, el, kind, fmu, units, False))
    return out


def _variable(el, typed, kind, fmu, units, v2):
    name = el.get("name")
    if not name:
        raise FMUError(f"{fmu}: a model variable has no name")
    if kind is None:
        raise FMUError(f"{fmu}: variable {name!r} has no type element")
    what = f"{fmu}: variable {name!r}"
    vr_text = el.get("valueReference")
    try:
        vr = int(vr_text)
    except (TypeError, ValueError):
        raise FMUError(f"{what} has valueReference={vr_text!r}, not an integer") from None
    if not 0 <= vr < 2**32:
        raise FMUError(f"{what} has valueReference {vr} outside 0..2^32-1")
    numeric = kind == "Real"
    causality = el.get("causality", "local")
    variability = el.get("variability", "continuous" if numeric else "discrete")
    initial = el.get("initial")
    _check_kind(what, kind, causality, variability, initial, v2)
    if causality == "independent" and typed.get("start") is not None:
        raise FMUError(f"{what} is the independent variable and must not have a start value")
    der = typed.get("derivative")
    if der is not None and not der.strip().isdigit():
        raise FMUError(f"{what} has derivative={der!r}, not an integer")
    values = {}
    if numeric:
        values = {a: _float(typed.get(a), fmu, name, a)
                  for a in ("start", "min", "max", "nominal")}
        _check_values(what, typed, values, causality in _SET_FROM_START or initial == "exact")
    unit = typed.get("unit") or units.get(typed.get("declaredType"), "") or ""
    return ScalarVariable(
        name=name, value_reference=vr, type=kind, causality=causality,
        variability=variability, initial=initial, unit=unit,
        description=el.get("description", ""),
        derivative=int(der) if der is not None else None, **values)


def _check_kind(what, kind, causality, variability, initial, v2):
    """causality, variability and initial: known values in a combination FMI allows."""
    if causality not in _VARIABILITIES or (v2 and causality == "structuralParameter"):
        raise FMUError(f"{what} has causality={causality!r}, which FMI "
                       f"{'2.0' if v2 else '3.0'} does not define")
    if variability not in _VARIABILITIES["local"]:
        raise FMUError(f"{what} has variability={variability!r}, which FMI does not define")
    if initial not in _ANY_INITIAL:
        raise FMUError(f"{what} has initial={initial!r}, which FMI does not define")
    if variability not in _VARIABILITIES[causality]:
        raise FMUError(f"{what} has causality={causality!r} and variability="
                       f"{variability!r}, a combination FMI does not allow (a {causality} "
                       f"is {' or '.join(sorted(_VARIABILITIES[causality]))})")
    if initial not in _INITIALS[causality] or (variability == "constant"
                                               and initial not in (None, "exact")):
        raise FMUError(f"{what} has causality={causality!r}, variability={variability!r} "
                       f"and initial={initial!r}, a combination FMI does not allow")
    if variability == "continuous" and kind != "Real":
        raise FMUError(f"{what} is of type {kind}, which cannot be continuous (only Real "
                       "variables are)")


def _check_values(what, typed, values, exact):
    """Finite start, min <= max, nominal > 0, and an ``exact`` start within [min, max]."""
    start, lo, hi, nominal = (values[a] for a in ("start", "min", "max", "nominal"))
    if start is not None and not math.isfinite(start):
        raise FMUError(f"{what} has start={typed.get('start')!r}, which is not finite")
    for attr, value in (("min", lo), ("max", hi)):
        if value is not None and math.isnan(value):
            raise FMUError(f"{what} has {attr}={typed.get(attr)!r}, which is NaN")
    if nominal is not None and not (math.isfinite(nominal) and nominal > 0):
        raise FMUError(f"{what} has nominal={typed.get('nominal')!r}, which is not positive "
                       "and finite")
    if lo is not None and hi is not None and lo > hi:
        raise FMUError(f"{what} has min {lo:g} greater than its max {hi:g}")
    if exact and start is not None:
        if lo is not None and start < lo:
            raise FMUError(f"{what} has start {start:g} below its min {lo:g}")
        if hi is not None and start > hi:
            raise FMUError(f"{what} has start {start:g} above its max {hi:g}")


def _structure(root, variables, fmu, v2):
    """Outputs, derivatives, their dependencies (by name) and the number of event
    indicators, with every index checked."""
    ms = root.find("ModelStructure")
    by_vr = {}
    for v in variables:
        by_vr.setdefault(v.value_reference, v)

    def resolve(ref, what):
        try:
            k = int(ref)
        except (TypeError, ValueError):
            raise FMUError(f"{fmu}: ModelStructure {what} {ref!r} is not an integer") from None
        if v2:
            if not 1 <= k <= len(variables):
                raise FMUError(f"{fmu}: ModelStructure {what} {k} is not the index of a "
                               f"variable (1..{len(variables)})")
            return variables[k - 1]
        if k not in by_vr:
            raise FMUError(f"{fmu}: ModelStructure {what} {k} is not the value reference "
                           "of any variable")
        return by_vr[k]

    for v in variables:
        if v.derivative is not None:
            state = resolve(v.derivative, f"derivative of {v.name!r}")
            if state.type != "Real" or v.type != "Real":
                raise FMUError(f"{fmu}: {v.name!r} is the derivative of {state.name!r}, "
                               "but both must be Real")
            v.derivative_of = state.name
    outputs, derivatives, deps = [], [], {}
    children = {"Outputs": [], "Derivatives": []}
    if ms is not None:
        # FMI 2.0: <Outputs><Unknown index=.../></Outputs>; FMI 3.0: <Output .../>.
        for tag, tag3 in (("Outputs", "Output"), ("Derivatives", "ContinuousStateDerivative")):
            group = ms.find(tag) if v2 else None
            children[tag] = (list(group) if group is not None else []) if v2 else \
                ms.findall(tag3)
    for tag, target in (("Outputs", outputs), ("Derivatives", derivatives)):
        for el in children[tag]:
            v = resolve(el.get("index" if v2 else "valueReference"), tag[:-1].lower())
            if v.name in target:
                raise FMUError(f"{fmu}: ModelStructure lists {v.name!r} twice as "
                               f"{'an output' if tag == 'Outputs' else 'a derivative'}")
            if tag == "Outputs" and v.causality != "output":
                raise FMUError(f"{fmu}: ModelStructure lists {v.name!r} as an output, but "
                               f"its causality is {v.causality!r}")
            if tag == "Derivatives" and v.derivative_of is None:
                raise FMUError(f"{fmu}: ModelStructure lists {v.name!r} as a derivative, "
                               "but it has no derivative attribute")
            target.append(v.name)
            text = el.get("dependencies")
            deps[v.name] = (None if text is None else
                            [resolve(d, f"dependency of {v.name!r}").name
                             for d in text.split()])
    listed = {(v.type, v.value_reference) for v in variables if v.name in outputs}
    for v in variables:
        # An FMI 2.0 alias of a listed output counts as listed.
        if v.causality == "output" and (v.type, v.value_reference) not in listed:
            raise FMUError(f"{fmu}: output {v.name!r} is not listed in the ModelStructure "
                           "outputs")
    _check_states(variables, derivatives, fmu)
    return outputs, derivatives, deps, _event_indicators(root, ms, resolve, fmu, v2)


def _check_states(variables, derivatives, fmu):
    """The states (of the listed derivatives, else of every derivative attribute) are
    continuous local or output variables, each with one derivative."""
    by_name = {v.name: v for v in variables}
    ders = [by_name[d] for d in derivatives] if derivatives else [
        v for v in variables if v.derivative_of is not None]
    owner = {}
    for d in ders:
        state = by_name[d.derivative_of]
        if state is d:
            raise FMUError(f"{fmu}: {d.name!r} is its own derivative")
        if state.variability != "continuous" or state.causality not in ("local", "output"):
            raise FMUError(f"{fmu}: {d.name!r} is the derivative of {state.name!r}, which is "
                           f"a {state.variability} {state.causality}, not a continuous local "
                           "or output variable (a state)")
        first = owner.setdefault(state.name, d)
        if first is not d and first.value_reference != d.value_reference:
            raise FMUError(f"{fmu}: {state.name!r} has two derivatives, {first.name!r} and "
                           f"{d.name!r}")


def _event_indicators(root, ms, resolve, fmu, v2):
    """Number of event indicators: FMI 2.0 numberOfEventIndicators, FMI 3.0 EventIndicator
    elements (each a continuous Real variable)."""
    if v2:
        text = root.get("numberOfEventIndicators") or "0"
        if not (text.strip().isdigit() and int(text) <= MAX_EVENT_INDICATORS):
            raise FMUError(f"{fmu}: numberOfEventIndicators={text!r} is not an integer in "
                           f"0..{MAX_EVENT_INDICATORS}")
        return int(text)
    elements = ms.findall("EventIndicator") if ms is not None else []
    if len(elements) > MAX_EVENT_INDICATORS:
        raise FMUError(f"{fmu}: more than {MAX_EVENT_INDICATORS} event indicators")
    for el in elements:
        v = resolve(el.get("valueReference"), "event indicator")
        if v.type != "Real" or v.variability != "continuous":
            raise FMUError(f"{fmu}: ModelStructure event indicator {v.name!r} is a "
                           f"{v.variability} {v.type} {v.causality}, not a continuous Real "
                           "variable")
    return len(elements)


def _experiment(de, fmu):
    """DefaultExperiment: finite times in order, positive tolerance and step size."""
    experiment = {}
    if de is None:
        return experiment
    for attr, key in (("startTime", "start_time"), ("stopTime", "stop_time"),
                      ("tolerance", "tolerance"), ("stepSize", "step_size")):
        text = de.get(attr)
        value = _number(text, f"{fmu}: DefaultExperiment has {attr}")
        if value is None:
            continue
        if key in ("tolerance", "step_size") and not (value > 0 and math.isfinite(value)):
            raise FMUError(f"{fmu}: DefaultExperiment has {attr}={text!r}, which is not "
                           "positive and finite")
        if not math.isfinite(value):
            raise FMUError(f"{fmu}: DefaultExperiment has {attr}={text!r}, which is not "
                           "finite")
        experiment[key] = value
    if experiment.get("stop_time", math.inf) < experiment.get("start_time", 0.0):
        raise FMUError(f"{fmu}: DefaultExperiment: stopTime {experiment['stop_time']:g} is "
                       f"before its startTime {experiment.get('start_time', 0.0):g}")
    return experiment


def read_model_description(directory, fmu):
    """Read and check ``modelDescription.xml`` of an extracted FMU.

    Parameters
    ----------
    directory : str
        The extraction folder.
    fmu : str
        The FMU's file name, for messages.
    """
    path = os.path.join(directory, "modelDescription.xml")
    if not os.path.isfile(path):
        raise FMUError(f"{fmu}: no modelDescription.xml in the archive")
    with open(path, "rb") as fh:
        root = parse_xml(fh.read(), f"{fmu}: modelDescription.xml")
    if root.tag != "fmiModelDescription":
        raise FMUError(f"{fmu}: modelDescription.xml has root <{root.tag}>, not "
                       "<fmiModelDescription>")
    version = root.get("fmiVersion", "")
    v2 = version.startswith("2.")
    if not (v2 or version.startswith("3.")):
        raise FMUError(f"{fmu}: FMI version {version!r} is not supported (2.0 and 3.0 are)")
    guid = root.get("guid" if v2 else "instantiationToken")
    if not guid:
        raise FMUError(f"{fmu}: modelDescription.xml has no "
                       f"{'guid' if v2 else 'instantiationToken'}")
    me = _interface(root.find("ModelExchange"), v2)
    cs = _interface(root.find("CoSimulation"), v2)
    for iface in (me, cs):
        if iface is None:
            continue
        ident = iface["model_identifier"]
        if not ident:
            raise FMUError(f"{fmu}: an interface element has no modelIdentifier")
        # It names the binary: binaries/<platform>/<modelIdentifier>.so, nowhere else.
        if not _C_IDENTIFIER.match(ident):
            raise FMUError(f"{fmu}: modelIdentifier {ident!r} is not a C identifier")
    if me is None and cs is None:
        raise FMUError(f"{fmu}: neither ModelExchange nor CoSimulation is provided")
    units = _units(root)
    variables = _variables_v2(root, fmu, units) if v2 else _variables_v3(root, fmu, units)
    names, refs, independent = set(), {}, None
    for v in variables:
        if v.name in names:
            raise FMUError(f"{fmu}: variable name {v.name!r} occurs twice")
        names.add(v.name)
        if v.causality == "independent":
            if independent is not None:
                raise FMUError(f"{fmu}: variables {independent!r} and {v.name!r} are both "
                               "independent (more than one independent variable)")
            independent = v.name
        key = (v.type if v2 else "any", v.value_reference)
        # FMI 2.0 aliases share a value reference; FMI 3.0 has no aliases.
        if key in refs and not v2:
            raise FMUError(f"{fmu}: variables {refs[key][0]!r} and {v.name!r} share the "
                           f"value reference {v.value_reference}")
        refs.setdefault(key, []).append(v.name)
    by_name = {v.name: v for v in variables}
    for (kind, vr), members in refs.items():
        # Setting one variable of an alias set sets them all.
        settable = [n for n in members if by_name[n].causality in _SET_FROM_START]
        if len(settable) > 1:
            raise FMUError(f"{fmu}: the alias set of {kind} value reference {vr} has more "
                           f"than one parameter or input: {', '.join(map(repr, settable))}")
    outputs, derivatives, deps, indicators = _structure(root, variables, fmu, v2)
    if me is not None:
        element = root.find("ModelExchange")
        me["needs_completed_integrator_step"] = (
            not _bool(element, "completedIntegratorStepNotNeeded") if v2
            else _bool(element, "needsCompletedIntegratorStep"))
    return ModelDescription(version[:3], root.get("modelName", ""), guid, me, cs, variables,
                            outputs, derivatives, deps,
                            _experiment(root.find("DefaultExperiment"), fmu), indicators)
