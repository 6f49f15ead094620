"""The FMU's interface: value references, modelDescription.xml (FMI 2.0 and 3.0), units.

:func:`fmu_layout` decides, from a :class:`~acausal.ReducedModel`, what every FMU variable is
(causality, variability, initial, start, unit, ...) and its value reference, and computes the
ModelStructure dependencies from casadi sparsity. :func:`model_description_xml` writes that
layout as FMI 2.0 or FMI 3.0 XML. The C runtime uses the same value-reference layout:

==================  ===================================================================
value references    variables
==================  ===================================================================
``0 .. nv-1``       ``rm.names`` in the order of ``rm.vars`` (states, derivatives, all
                    reported variables; outputs are the top-level RealOutputs)
``nv .. +np``       ``rm.parameter_names`` (causality parameter, variability tunable)
``.. +nu``          ``rm.input_names`` (top-level RealInputs)
``time``            causality independent
``.. +nc``          one event indicator per event condition (``rm.crossings``, moved by
                    1e-10 away from the held condition, see templates/acausal_fmu.c), named
                    ``eventIndicator.<condition>``; FMI 3.0 lists them as EventIndicator
==================  ===================================================================

Each unit is written to UnitDefinitions with its SI BaseUnit (exponents, factor, offset) and
the display units Modelica tools show it in (:data:`DISPLAY_UNITS`: rad in deg, rad/s in
rpm, K in degC, Pa in bar, ...); a variable of such a unit names the first as its
``displayUnit``. The FMU's ``description`` and ``author`` are the model's attributes of
those names where it has them (``m.description = "..."``, ``m.author = "..."``, as
``m.experiment``), ``generationTool`` is ``acausal <version>`` and ``generationDateAndTime``
the UTC time of the export (``SOURCE_DATE_EPOCH`` when set, for reproducible archives).

Discrete variables of a hybrid model (``rm.discrete_names``: friction ``mode``,
``locked``, a gap's ``contact``, ...) are Real (Float64) with variability "discrete": they
change at events only. Parameters bound to expressions of others (``rm.bindings``) are
among ``rm.names`` with causality calculatedParameter, variability tunable.
"""

import math
import os
import re
import uuid
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from datetime import datetime, timezone

import casadi as ca

from ..errors import FMUError

__all__ = ["FmuVariable", "FmuLayout", "fmu_layout", "model_description_xml",
           "build_description_xml", "unit_exponents", "DISPLAY_UNITS"]

#: InitialUnknowns dependency lists longer than this (in total) are omitted, which FMI
#: defines as "depends on all knowns": a chain of 1000 masses has 10^6 of them.
MAX_INITIAL_DEPENDENCIES = 200_000

_BASE_UNITS = ("kg", "m", "s", "A", "K", "mol", "cd", "rad")
# Derived units: SI base-unit exponents and factor to SI.
_DERIVED = {
    "N": ({"kg": 1, "m": 1, "s": -2}, 1.0),
    "J": ({"kg": 1, "m": 2, "s": -2}, 1.0),
    "W": ({"kg": 1, "m": 2, "s": -3}, 1.0),
    "Pa": ({"kg": 1, "m": -1, "s": -2}, 1.0),
    "Hz": ({"s": -1}, 1.0),
    "V": ({"kg": 1, "m": 2, "s": -3, "A": -1}, 1.0),
    "C": ({"s": 1, "A": 1}, 1.0),
    "Ohm": ({"kg": 1, "m": 2, "s": -3, "A": -2}, 1.0),
    "g": ({"kg": 1}, 1e-3),
    "min": ({"s": 1}, 60.0),
    "h": ({"s": 1}, 3600.0),
    "deg": ({"rad": 1}, math.pi / 180.0),
    "rpm": ({"rad": 1, "s": -1}, 2.0 * math.pi / 60.0),
    "rev": ({"rad": 1}, 2.0 * math.pi),
    "bar": ({"kg": 1, "m": -1, "s": -2}, 1e5),
}
#: Units with an offset (FMI's BaseUnit offset: SI value = factor*value + offset), as a
#: whole unit only: a temperature rate is "K/s", not "degC/s".
_AFFINE = {"degC": ({"K": 1}, 1.0, 273.15), "degF": ({"K": 1}, 5 / 9, 273.15 - 32 * 5 / 9)}
#: Display units per SI unit (by its base-unit exponents), the first the variables' default
#: ``displayUnit``: ``(name, factor, offset)`` with display value = factor * value + offset
#: (FMI 2.0 and 3.0 alike). As MSL's types: Angle in deg, Temperature in degC, Pressure in
#: bar; angular velocities in rpm (MSL's NonSI.AngularVelocity_rpm) or deg/s.
DISPLAY_UNITS = {
    (("rad", 1),): [("deg", 180.0 / math.pi, 0.0)],
    (("rad", 1), ("s", -1)): [("rpm", 60.0 / (2.0 * math.pi), 0.0),
                              ("deg/s", 180.0 / math.pi, 0.0)],
    (("rad", 1), ("s", -2)): [("deg/s2", 180.0 / math.pi, 0.0)],
    (("K", 1),): [("degC", 1.0, -273.15)],
    (("kg", 1), ("m", -1), ("s", -2)): [("bar", 1e-5, 0.0)],
}
_PREFIXES = {"G": 1e9, "M": 1e6, "k": 1e3, "d": 1e-1, "c": 1e-2, "m": 1e-3, "u": 1e-6,
             "n": 1e-9}
_FACTOR = re.compile(r"^([A-Za-z]+)(-?\d+)?$")


def _symbol(sym):
    if sym in _BASE_UNITS:
        return {sym: 1}, 1.0
    if sym in _DERIVED:
        return dict(_DERIVED[sym][0]), _DERIVED[sym][1]
    if len(sym) > 1 and sym[0] in _PREFIXES:
        inner = _symbol(sym[1:])
        if inner is not None:
            return inner[0], inner[1] * _PREFIXES[sym[0]]
    return None


def unit_exponents(unit):
    """SI base-unit exponents and factor of a unit in Modelica notation.

    ``"N.m.s/rad"`` -> ``({"kg": 1, "m": 2, "s": -1, "rad": -1}, 1.0)``. Factors are joined
    by ``.``; each ``/`` divides by the factor that follows it; ``"m/s/s"`` is m/s2.

    Returns
    -------
    (dict, float) or None
        None when the unit contains an unknown symbol.
    """
    exps, factor, sign = {}, 1.0, 1
    for k, token in enumerate(re.split(r"([./])", unit)):
        if k % 2:
            sign = -1 if token == "/" else 1
            continue
        if token == "1":
            continue
        m = _FACTOR.match(token)
        found = _symbol(m.group(1)) if m else None
        if found is None:
            return None
        power = sign * (int(m.group(2)) if m.group(2) else 1)
        for base, e in found[0].items():
            exps[base] = exps.get(base, 0) + e * power
        factor *= found[1] ** power
    return {b: e for b, e in exps.items() if e}, factor


@dataclass
class FmuVariable:
    """One FMU variable. ``initial`` is None where the FMI default applies."""

    name: str
    vr: int
    causality: str
    variability: str
    initial: str = None
    start: float = None
    unit: str = None
    description: str = ""
    min: float = None
    max: float = None
    nominal: float = None
    derivative: int = None      # value reference of the state, for state derivatives
    display_unit: str = None    # the unit's first display unit, if it has any


@dataclass
class FmuLayout:
    """Everything modelDescription.xml and the C model data say about the FMU."""

    model_name: str
    model_identifier: str
    token: str
    description: str
    variables: list                         # FmuVariable, in value-reference order
    states: list                            # value references of the states, state order
    derivatives: list                       # value references of der(x), state order
    outputs: list                           # value references of the outputs
    output_dependencies: dict               # vr -> list of known vrs
    derivative_dependencies: dict
    initial_unknowns: list                  # value references, ascending
    initial_dependencies: dict = field(default_factory=dict)   # vr -> list, or None = all
    units: dict = field(default_factory=dict)     # name -> (exponents, factor, offset)
    nominals: list = field(default_factory=list)               # per state
    time_vr: int = 0
    event_indicators: list = field(default_factory=list)       # value references
    experiment: object = None              # the model's acausal.Experiment, or None
    author: str = None                     # the model's author attribute, or None


def model_identifier(name):
    """A C identifier from a model name (the FMU's binary and function-prefix name)."""
    ident = re.sub(r"\W", "_", name, flags=re.ASCII)
    return ident if ident and not ident[0].isdigit() else f"_{ident}"


def _finite(value):
    return value is not None and math.isfinite(value)


def fmu_layout(rm, model=None):
    """Compute the FMU interface of an explicit-ODE (possibly hybrid)
    :class:`~acausal.ReducedModel`; ``model`` (the exported model, optional) gives the
    FMU's ``description`` and ``author`` where it has attributes of those names."""
    if "time" in rm.names or "time" in rm.parameter_names or "time" in rm.input_names:
        raise FMUError(f"{rm.name}: a variable is named 'time', which FMUs reserve for the "
                       "independent variable")
    nv, np_, nu = len(rm.names), len(rm.parameter_names), len(rm.input_names)
    var_index = {n: k for k, n in enumerate(rm.names)}
    start_index = {n: k for k, n in enumerate(rm.start_names)}
    state_index = {n: k for k, n in enumerate(rm.state_names)}
    outputs = set(rm.output_names)
    missing = [n for n in rm.state_names + rm.start_names + rm.output_names
               if n not in var_index]
    if missing:
        raise FMUError(f"{rm.name}: {', '.join(missing[:5])} are not reported variables of "
                       "the reduced model, so the FMU cannot expose them")

    variables, units, nominals = [], {}, []
    der_vr = {}
    discrete = set(rm.discrete_names)
    for k, name in enumerate(rm.names):
        info = rm.info[name]
        causality = "output" if name in outputs else "local"
        variability = "discrete" if name in discrete else "continuous"
        if info.kind == "calculated parameter":   # a parameter bound to others
            causality, variability = "calculatedParameter", "tunable"
        initial = start = None
        if name in start_index:
            initial, start = "exact", float(rm.start_values[start_index[name]])
        elif name in state_index:
            initial, start = "approx", float(rm.x_guess[state_index[name]])
        if name.startswith("der(") and name[4:-1] in state_index:
            der_vr[name[4:-1]] = k
        nominal = info.nominal if _finite(info.nominal) and info.nominal > 0 else None
        variables.append(FmuVariable(
            name, k, causality, variability, initial, start,
            _unit(rm, name, info.unit, units),
            info.description or "", info.min if _finite(info.min) else None,
            info.max if _finite(info.max) else None, nominal))
    for name in rm.state_names:
        if name not in der_vr:
            raise FMUError(f"{rm.name}: der({name}) is missing from the reported variables")
        variables[der_vr[name]].derivative = var_index[name]
        nom = variables[var_index[name]].nominal
        nominals.append(nom if nom else 1.0)
        variables[var_index[name]].nominal = nominals[-1]
    for j, name in enumerate(rm.parameter_names):
        info = rm.info[name]
        variables.append(FmuVariable(
            name, nv + j, "parameter", "tunable", None, float(rm.parameter_values[j]),
            _unit(rm, name, info.unit, units), info.description or "",
            info.min if _finite(info.min) else None, info.max if _finite(info.max) else None))
    for j, name in enumerate(rm.input_names):
        info = rm.info[name]
        variables.append(FmuVariable(
            name, nv + np_ + j, "input", "continuous", None, 0.0,
            _unit(rm, name, info.unit, units), info.description or ""))
    time_vr = nv + np_ + nu
    variables.append(FmuVariable("time", time_vr, "independent", "continuous",
                                 unit=_unit(rm, "time", "s", units),
                                 description="Simulation time"))
    indicators = []
    for j, cond in enumerate(rm.condition_names):
        indicators.append(time_vr + 1 + j)
        variables.append(FmuVariable(
            f"eventIndicator.{cond}", time_vr + 1 + j, "local", "continuous",
            description=f"Zero-crossing function of the event condition {cond} (> 0 "
                        "while its relation holds), moved 1e-10 away from the held value"))

    states = [var_index[n] for n in rm.state_names]
    derivatives = [der_vr[n] for n in rm.state_names]
    out_vrs = [var_index[n] for n in rm.output_names]
    out_deps, der_deps = _runtime_dependencies(rm, states, out_vrs, derivatives, nv + np_)
    state_vrs = set(states)
    initial_unknowns = sorted(
        v.vr for v in variables
        if (v.causality in ("output", "calculatedParameter") or v.vr in state_vrs
            or v.derivative is not None) and v.initial != "exact")
    init_deps = _initial_dependencies(rm, initial_unknowns, var_index, nv, np_)
    token = "{" + str(uuid.uuid5(uuid.NAMESPACE_URL, "acausal:" + rm.name + ":" + ",".join(
        f"{v.name}/{v.causality}/{v.initial}" for v in variables))) + "}"
    for v in variables:
        v.display_unit = _display_unit(v.unit, units)
    return FmuLayout(
        model_name=rm.name, model_identifier=model_identifier(rm.name), token=token,
        description=_text(getattr(model, "description", None)) or (
            f"{rm.name}: {len(states)} states, {nu} inputs, {len(out_vrs)} outputs, "
            f"{np_} parameters (exported by acausal)"),
        author=_text(getattr(model, "author", None)),
        variables=variables, states=states, derivatives=derivatives, outputs=out_vrs,
        output_dependencies=out_deps, derivative_dependencies=der_deps,
        initial_unknowns=initial_unknowns, initial_dependencies=init_deps, units=units,
        nominals=nominals, time_vr=time_vr, event_indicators=indicators,
        experiment=getattr(rm, "experiment", None))


def _text(value):
    """A model attribute as an XML attribute value: a non-empty string, else None."""
    return (value.strip() or None) if isinstance(value, str) else None


def _display_units(unit, units):
    """The display units of ``unit`` (an entry of ``units``): [(name, factor, offset)]."""
    exps, factor, offset = units[unit]
    if factor != 1.0 or offset:
        return []
    return DISPLAY_UNITS.get(tuple(sorted(exps.items())), [])


def _display_unit(unit, units):
    shown = _display_units(unit, units) if unit else []
    return shown[0][0] if shown else None


def _unit(rm, name, unit, units):
    unit = unit or "1"
    if unit not in units and unit in _AFFINE:
        units[unit] = _AFFINE[unit]
    elif unit not in units:
        found = unit_exponents(unit)
        if found is None:
            raise FMUError(f"{rm.name}: unit {unit!r} of {name} is not an SI unit that "
                           "acausal knows (kg, m, s, A, K, mol, cd, rad and N, J, W, Pa, Hz, "
                           "V, C, Ohm, g, min, h, deg, rpm, rev, bar with prefixes; degC, "
                           "degF)")
        units[unit] = (*found, 0.0)
    return unit


def _dependency_lists(sp, rows, columns_to_vr):
    """Known value references per row of a sparsity pattern (rows: list of unknown vrs)."""
    rowind, col = sp.get_crs()
    return {vr: sorted(columns_to_vr[c] for c in col[rowind[i]:rowind[i + 1]])
            for i, vr in enumerate(rows)}


def _runtime_dependencies(rm, states, outputs, derivatives, input_vr0):
    """Outputs and derivatives as functions of states and inputs (casadi sparsity)."""
    knowns = ca.vertcat(rm.x, rm.u)
    rows = list(outputs) + list(derivatives)
    if not rows or knowns.numel() == 0:
        return {vr: [] for vr in outputs}, {vr: [] for vr in derivatives}
    sp = ca.jacobian_sparsity(rm.vars[rows], knowns)
    col_vr = list(states) + [input_vr0 + j for j in range(rm.u.numel())]
    deps = _dependency_lists(sp, rows, col_vr)
    return {vr: deps[vr] for vr in outputs}, {vr: deps[vr] for vr in derivatives}


def _initial_dependencies(rm, unknowns, var_index, nv, np_):
    """InitialUnknowns as functions of inputs, parameters and fixed start values.

    The states solve the sparse initial system ``r(t, x, w, u, p, d, s) = 0`` in ``y = (x,
    w)``. Structurally, the unknowns of one block of its block-triangular form depend on the
    knowns in the block's rows and on everything the blocks it refers to depend on; an
    initial unknown ``v(t, x, u, p, d)`` on its own knowns and those of the states it
    reads. The held event values d are not knowns: every branch of a mode-dependent
    expression counts (structural sparsity is the union over all modes). The propagation
    stops once the lists grow past :data:`MAX_INITIAL_DEPENDENCIES` in total.
    """
    if not unknowns:
        return {}
    nu = rm.u.numel()
    knowns = ca.vertcat(rm.u, rm.p, rm.s)
    col_vr = ([nv + np_ + j for j in range(nu)] + [nv + j for j in range(rm.p.numel())]
              + [var_index[n] for n in rm.start_names])
    if knowns.numel() == 0:
        return {vr: [] for vr in unknowns}
    budget = [MAX_INITIAL_DEPENDENCIES]

    def spend(deps):
        budget[0] -= len(deps)
        return budget[0] >= 0

    state_deps = []
    if rm.nx:
        y = ca.vertcat(rm.x, rm.w)
        ny = y.numel()
        jy = ca.jacobian_sparsity(rm.init_system, y)
        row_known = _rows(ca.jacobian_sparsity(rm.init_system, knowns))
        row_y = _rows(jy)
        nb, rowperm, colperm, rowblock, colblock, _, _ = jy.btf()
        block_of = [0] * ny
        for b in range(nb):
            for c in colperm[colblock[b]:colblock[b + 1]]:
                block_of[c] = b
        blocks = [None] * nb

        def block_deps(b):
            # Blocks refer to each other acyclically; resolve with an explicit stack.
            stack = [b]
            while stack:
                top = stack[-1]
                rows = rowperm[rowblock[top]:rowblock[top + 1]]
                pending = [block_of[c] for r in rows for c in row_y[r]
                           if block_of[c] != top and blocks[block_of[c]] is None]
                if pending:
                    stack.extend(pending)
                    continue
                stack.pop()
                if blocks[top] is not None:
                    continue
                deps = set()
                for r in rows:
                    deps.update(row_known[r])
                    for c in row_y[r]:
                        if block_of[c] != top:
                            deps |= blocks[block_of[c]]
                blocks[top] = deps
                if not spend(deps):
                    return None
            return blocks[b]

        for i in range(rm.nx):
            deps = block_deps(block_of[i])
            if deps is None:
                return {vr: None for vr in unknowns}
            state_deps.append(deps)
    rows = rm.vars[unknowns]
    direct = _rows(ca.jacobian_sparsity(rows, ca.vertcat(rm.u, rm.p)))
    through = _rows(ca.jacobian_sparsity(rows, rm.x)) if rm.nx else [[]] * len(unknowns)
    budget[0] = MAX_INITIAL_DEPENDENCIES
    result = {}
    for k, vr in enumerate(unknowns):
        deps = set(direct[k])
        for i in through[k]:
            deps |= state_deps[i]
        if not spend(deps):
            return {vr: None for vr in unknowns}
        result[vr] = sorted(col_vr[c] for c in deps)
    return result


def _rows(sp):
    """Column indices per row of a sparsity pattern."""
    rowind, col = sp.get_crs()
    return [col[rowind[i]:rowind[i + 1]] for i in range(sp.size1())]


# ------------------------------------------------------------------------------ XML

def _fmt(value):
    return repr(float(value))


def _unit_definitions(parent, units):
    defs = ET.SubElement(parent, "UnitDefinitions")
    for name in sorted(units):
        exps, factor, offset = units[name]
        unit = ET.SubElement(defs, "Unit", name=name)
        base = ET.SubElement(unit, "BaseUnit")
        for b in _BASE_UNITS:
            if exps.get(b):
                base.set(b, str(exps[b]))
        if factor != 1.0:
            base.set("factor", _fmt(factor))
        if offset:
            base.set("offset", _fmt(offset))
        for shown, d_factor, d_offset in _display_units(name, units):
            display = ET.SubElement(unit, "DisplayUnit", name=shown, factor=_fmt(d_factor))
            if d_offset:
                display.set("offset", _fmt(d_offset))


def _log_categories(parent):
    cats = ET.SubElement(parent, "LogCategories")
    for name, text in (("logStatusError", "Errors: illegal calls, failed initialization "
                        "or integration"),
                       ("logStatusWarning", "Warnings"),
                       ("logAll", "Everything else (when debug logging is on)")):
        ET.SubElement(cats, "Category", name=name, description=text)


def _deps_attr(element, deps, to_ref):
    if deps is not None:
        element.set("dependencies", " ".join(str(to_ref(d)) for d in deps))


def model_description_xml(layout, fmi_version, sources=()):
    """modelDescription.xml of a layout, as UTF-8 bytes.

    Parameters
    ----------
    layout : FmuLayout
    fmi_version : {"2.0", "3.0"}
    sources : sequence of str
        C files of the FMU's ``sources/`` directory (listed in FMI 2.0 SourceFiles).
    """
    v2 = fmi_version == "2.0"
    now = _generation_time()
    root = ET.Element("fmiModelDescription", fmiVersion=fmi_version,
                      modelName=layout.model_name)
    root.set("guid" if v2 else "instantiationToken", layout.token)
    root.set("description", layout.description)
    if layout.author:
        root.set("author", layout.author)
    root.set("generationTool", f"acausal {_tool_version()}")
    root.set("generationDateAndTime", now)
    root.set("variableNamingConvention", "structured")
    if v2:
        root.set("numberOfEventIndicators", str(len(layout.event_indicators)))
    common = {
        "modelIdentifier": layout.model_identifier,
        "canGetAndSetFMUstate" if v2 else "canGetAndSetFMUState": "true",
        "canSerializeFMUstate" if v2 else "canSerializeFMUState": "true",
        "providesDirectionalDerivative" if v2 else "providesDirectionalDerivatives": "true",
    }
    me = ET.SubElement(root, "ModelExchange", common)
    if v2:
        me.set("completedIntegratorStepNotNeeded", "true")
    else:
        me.set("needsCompletedIntegratorStep", "false")
    cs = ET.SubElement(root, "CoSimulation", common)
    cs.set("canHandleVariableCommunicationStepSize", "true")
    if not v2:
        cs.set("hasEventMode", "false")
    if v2 and sources:
        for element in (me, cs):
            files = ET.SubElement(element, "SourceFiles")
            for name in sources:
                ET.SubElement(files, "File", name=name)
    _unit_definitions(root, layout.units)
    _log_categories(root)
    ET.SubElement(root, "DefaultExperiment", _default_experiment(layout.experiment))
    variables = ET.SubElement(root, "ModelVariables")
    for v in layout.variables:
        _variable(variables, v, v2)
    _model_structure(root, layout, v2)
    ET.indent(root, space="  ")
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True) + b"\n"


def _generation_time():
    """generationDateAndTime: now (UTC), or ``SOURCE_DATE_EPOCH`` for reproducible builds."""
    epoch = os.environ.get("SOURCE_DATE_EPOCH", "").strip()
    when = (datetime.fromtimestamp(int(epoch), timezone.utc) if epoch.isdigit()
            else datetime.now(timezone.utc))
    return when.strftime("%Y-%m-%dT%H:%M:%SZ")


def _default_experiment(experiment):
    """DefaultExperiment attributes: the model's experiment, else start 0 and rtol 1e-6."""
    if experiment is None:
        return {"startTime": "0.0", "tolerance": "1e-06"}
    return {"startTime": _fmt(experiment.start_time), "stopTime": _fmt(experiment.stop_time),
            "tolerance": _fmt(experiment.tolerance), "stepSize": _fmt(experiment.interval)}


def _variable(parent, v, v2):
    attrs = {"name": v.name, "valueReference": str(v.vr)}
    if v.description:
        attrs["description"] = v.description
    attrs["causality"] = v.causality
    attrs["variability"] = v.variability
    if v.initial:
        attrs["initial"] = v.initial
    values = {}
    if v.unit:
        values["unit"] = v.unit
    if v.display_unit:
        values["displayUnit"] = v.display_unit
    if v.min is not None:
        values["min"] = _fmt(v.min)
    if v.max is not None:
        values["max"] = _fmt(v.max)
    if v.nominal is not None:
        values["nominal"] = _fmt(v.nominal)
    if v.start is not None:
        values["start"] = _fmt(v.start)
    if v.derivative is not None:
        # FMI 2.0 refers to the state by its 1-based position in ModelVariables (equal to
        # vr + 1 because variables are written in value-reference order), FMI 3.0 by vr.
        values["derivative"] = str(v.derivative + 1 if v2 else v.derivative)
    if v2:
        sv = ET.SubElement(parent, "ScalarVariable", attrs)
        ET.SubElement(sv, "Real", values)
    else:
        ET.SubElement(parent, "Float64", {**attrs, **values})


def _model_structure(root, layout, v2):
    ms = ET.SubElement(root, "ModelStructure")
    ref = (lambda vr: vr + 1) if v2 else (lambda vr: vr)
    key = "index" if v2 else "valueReference"
    groups = [("Outputs", "Output", layout.outputs, layout.output_dependencies),
              ("Derivatives", "ContinuousStateDerivative", layout.derivatives,
               layout.derivative_dependencies),
              ("InitialUnknowns", "InitialUnknown", layout.initial_unknowns,
               layout.initial_dependencies)]
    for group, tag3, vrs, deps in groups:
        if not vrs:
            continue
        parent = ET.SubElement(ms, group) if v2 else ms
        for vr in vrs:
            unknown = ET.SubElement(parent, "Unknown" if v2 else tag3, {key: str(ref(vr))})
            _deps_attr(unknown, deps.get(vr), ref)
    if not v2:
        # FMI 2.0 only counts them (numberOfEventIndicators); FMI 3.0 names them.
        for vr in layout.event_indicators:
            ET.SubElement(ms, "EventIndicator", valueReference=str(vr))


def _tool_version():
    from .. import __version__
    return __version__


def build_description_xml(model_identifier, sources):
    """sources/buildDescription.xml of an FMI 3.0 FMU, as UTF-8 bytes."""
    root = ET.Element("fmiBuildDescription", fmiVersion="3.0")
    config = ET.SubElement(root, "BuildConfiguration", modelIdentifier=model_identifier)
    # Only the fmi3* functions are exported, as in the binary the exporter builds.
    files = ET.SubElement(config, "SourceFileSet", language="C99",
                          compilerOptions="-fvisibility=hidden")
    for name in sources:
        ET.SubElement(files, "SourceFile", name=name)
    ET.SubElement(files, "PreprocessorDefinition", name="CASADI_SYMBOL_EXPORT", value="")
    ET.SubElement(config, "Library", name="m")
    ET.indent(root, space="  ")
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True) + b"\n"
