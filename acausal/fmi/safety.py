"""Reading untrusted FMUs: safe extraction, safe XML, a checked model description.

An FMU is a zip archive from someone else. Before anything of it is used:

- every entry is checked to stay inside the extraction folder (no absolute paths, no ``..``,
  no drive letters or backslashes), symlinks and special files are refused, and the total
  uncompressed size is bounded (zip bombs); CRCs are verified while extracting, so a truncated
  or corrupt archive is reported with the entry concerned;
- ``modelDescription.xml`` is refused when it has a document type declaration (entities are
  how XML bombs and external-entity reads work; FMI never needs them), then parsed;
- the variables are checked: unique names, value references that are unsigned 32-bit
  integers and unique per type (aliases of FMI 2.0 excepted), numeric start/min/max/nominal,
  ModelStructure indices and ``derivative`` attributes that point at Real variables,
  array variables (FMI 3.0 ``Dimension``) refused.

Every problem raises :class:`~acausal.FMUError` naming the file and the entry or variable.
"""

import os
import stat
import xml.etree.ElementTree as ET
import xml.parsers.expat
import zipfile
import zlib
from dataclasses import dataclass, field

from ..errors import FMUError

__all__ = ["MAX_UNCOMPRESSED", "safe_extract", "parse_xml", "ScalarVariable",
           "ModelDescription", "read_model_description"]

#: Refuse archives that would unpack to more than this many bytes.
MAX_UNCOMPRESSED = 2 * 1024**3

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
        plan, total = [], 0
        for info in infos:
            mode = info.external_attr >> 16
            if stat.S_ISLNK(mode):
                raise FMUError(f"{fmu}: zip entry {info.filename!r} is a symbolic link")
            # Archivers that record no file type (zipfile.writestr) leave these bits zero.
            if stat.S_IFMT(mode) not in (0, stat.S_IFREG, stat.S_IFDIR):
                raise FMUError(f"{fmu}: zip entry {info.filename!r} is not a regular file")
            total += info.file_size
            if total > MAX_UNCOMPRESSED:
                raise FMUError(f"{fmu}: the archive unpacks to more than "
                               f"{MAX_UNCOMPRESSED} bytes")
            plan.append((info, _entry_target(root, info.filename, fmu)))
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
            except (zipfile.BadZipFile, EOFError, OSError, ValueError, zlib.error) as exc:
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
    except xml.parsers.expat.ExpatError as exc:
        raise FMUError(f"{where}: not well-formed XML: {exc}") from None
    return ET.fromstring(data)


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
        ``get_set_state`` (bools), ``None`` when the FMU lacks the interface.
    variables : list of ScalarVariable
    outputs, derivatives : list of str
        ModelStructure: names of the outputs and of the state derivatives.
    dependencies : dict of str -> list of str or None
        ModelStructure dependencies of outputs and derivatives (``None``: depends on all).
    default_experiment : dict
        ``start_time``, ``stop_time``, ``tolerance``, ``step_size`` when given.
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

    def variable(self, name):
        """The variable called ``name`` (FMUError when there is none)."""
        for v in self.variables:
            if v.name == name:
                return v
        raise FMUError(f"{self.model_name}: no variable {name!r}")

    def by_causality(self, causality):
        return [v for v in self.variables if v.causality == causality]

    @property
    def states(self):
        """Continuous states in the FMU's state-vector order (that of the ModelStructure
        derivatives)."""
        by_name = {v.name: v for v in self.variables}
        if self.derivatives:
            return [by_name[d].derivative_of for d in self.derivatives]
        return [v.derivative_of for v in self.variables if v.derivative_of is not None]


def _float(value, fmu, name, attribute):
    if value is None:
        return None
    try:
        return float(value)
    except ValueError:
        raise FMUError(f"{fmu}: variable {name!r} has {attribute}={value!r}, not a "
                       "number") from None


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


def _variables_v2(root, fmu, units):
    out = []
    mv = root.find("ModelVariables")
    for sv in (mv if mv is not None else []):
        if sv.tag != "ScalarVariable":
            continue
        typed = next((c for c in sv if c.tag in ("Real", "Integer", "Boolean", "String",
                                                  "Enumeration")), None)
        out.append(_variable(sv, typed, typed.tag if typed is not None else None, fmu,
                             units))
    return out


def _variables_v3(root, fmu, units):
    out = []
    mv = root.find("ModelVariables")
    for el in (mv if mv is not None else []):
        if el.find("Dimension") is not None:
            raise FMUError(f"{fmu}: variable {el.get('name')!r} is an array (Dimension); "
                           "array variables are not supported")
        kind = "Real" if el.tag in _REAL_TYPES else el.tag
        out.append(_variable(el, el, kind, fmu, units))
    return out


def _variable(el, typed, kind, fmu, units):
    name = el.get("name")
    if not name:
        raise FMUError(f"{fmu}: a model variable has no name")
    if kind is None:
        raise FMUError(f"{fmu}: variable {name!r} has no type element")
    vr_text = el.get("valueReference")
    try:
        vr = int(vr_text)
    except (TypeError, ValueError):
        raise FMUError(f"{fmu}: variable {name!r} has valueReference={vr_text!r}, not an "
                       "integer") from None
    if not 0 <= vr < 2**32:
        raise FMUError(f"{fmu}: variable {name!r} has valueReference {vr} outside "
                       "0..2^32-1")
    unit = typed.get("unit") or units.get(typed.get("declaredType"), "") or ""
    der = typed.get("derivative")
    numeric = kind == "Real"
    return ScalarVariable(
        name=name, value_reference=vr, type=kind,
        causality=el.get("causality", "local"),
        variability=el.get("variability", "continuous" if numeric else "discrete"),
        initial=el.get("initial"),
        start=_float(typed.get("start"), fmu, name, "start") if numeric else None,
        min=_float(typed.get("min"), fmu, name, "min") if numeric else None,
        max=_float(typed.get("max"), fmu, name, "max") if numeric else None,
        nominal=_float(typed.get("nominal"), fmu, name, "nominal") if numeric else None,
        unit=unit, description=el.get("description", ""),
        derivative=int(der) if der is not None and der.strip().isdigit() else None)


def _structure(root, variables, fmu, v2):
    """Outputs, derivatives and their dependencies, by name, with every index checked."""
    ms = root.find("ModelStructure")
    by_vr = {}
    for v in variables:
        by_vr.setdefault(v.value_reference, v)

    def resolve(ref, what):
        try:
            k = int(ref)
        except ValueError:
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
    if ms is None:
        return outputs, derivatives, deps
    # FMI 2.0: <Outputs><Unknown index=.../></Outputs>; FMI 3.0: <Output valueReference=.../>.
    for tag, tag3, target in (("Outputs", "Output", outputs),
                              ("Derivatives", "ContinuousStateDerivative", derivatives)):
        if v2:
            group = ms.find(tag)
            children = list(group) if group is not None else []
        else:
            children = ms.findall(tag3)
        for el in children:
            v = resolve(el.get("index" if v2 else "valueReference"), tag[:-1].lower())
            if tag == "Derivatives" and v.derivative_of is None:
                raise FMUError(f"{fmu}: ModelStructure lists {v.name!r} as a derivative, "
                               "but it has no derivative attribute")
            target.append(v.name)
            text = el.get("dependencies")
            deps[v.name] = (None if text is None else
                            [resolve(d, f"dependency of {v.name!r}").name
                             for d in text.split()])
    return outputs, derivatives, deps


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
    units = _units(root)
    variables = _variables_v2(root, fmu, units) if v2 else _variables_v3(root, fmu, units)
    names, refs = set(), {}
    for v in variables:
        if v.name in names:
            raise FMUError(f"{fmu}: variable name {v.name!r} occurs twice")
        names.add(v.name)
        key = (v.type if v2 else "any", v.value_reference)
        # FMI 2.0 aliases share a value reference; FMI 3.0 has no aliases.
        if key in refs and not v2:
            raise FMUError(f"{fmu}: variables {refs[key]!r} and {v.name!r} share the value "
                           f"reference {v.value_reference}")
        refs.setdefault(key, v.name)
    outputs, derivatives, deps = _structure(root, variables, fmu, v2)
    me = _interface(root.find("ModelExchange"), v2)
    cs = _interface(root.find("CoSimulation"), v2)
    for iface in (me, cs):
        if iface is not None and not iface["model_identifier"]:
            raise FMUError(f"{fmu}: an interface element has no modelIdentifier")
    if me is None and cs is None:
        raise FMUError(f"{fmu}: neither ModelExchange nor CoSimulation is provided")
    experiment = {}
    de = root.find("DefaultExperiment")
    if de is not None:
        for attr, key in (("startTime", "start_time"), ("stopTime", "stop_time"),
                          ("tolerance", "tolerance"), ("stepSize", "step_size")):
            if de.get(attr) is not None:
                experiment[key] = _float(de.get(attr), fmu, "DefaultExperiment", attr)
    return ModelDescription(version[:3], root.get("modelName", ""), guid, me, cs, variables,
                            outputs, derivatives, deps, experiment)
