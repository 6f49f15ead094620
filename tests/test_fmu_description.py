"""modelDescription.xml's header and units (issue #22, point 15): description, author,
generationTool with the version, generationDateAndTime, and the units with their display
units (rad in deg, rad/s in rpm, K in degC), as fmpy reads and validates them. Written from
the layout, without compiling (the exported FMUs are checked in tests/test_fmu_export.py)."""

import math
import re

import pytest

import acausal
from acausal import Model, connect
from acausal.fmi.model_description import (
    DISPLAY_UNITS,
    fmu_layout,
    model_description_xml,
    unit_exponents,
)
from acausal.reduced import reduced_model
from library import thermal as th
from library.examples import msl_rotational, textbook

fmpy = pytest.importorskip("fmpy")
from fmpy import read_model_description  # noqa: E402
from fmpy.validation import validate_model_description  # noqa: E402


def described(model, version, tmp_path):
    """fmpy's reading of the model's modelDescription.xml, schema-validated."""
    xml = model_description_xml(fmu_layout(reduced_model(model), model), version)
    path = tmp_path / f"md{version}.xml"
    path.write_bytes(xml)
    md = read_model_description(str(path), validate=True, validate_variable_names=True,
                                validate_model_structure=True)
    assert validate_model_description(md, validate_variable_names=True,
                                      validate_model_structure=True) == []
    return md


@pytest.mark.parametrize("version", ["2.0", "3.0"])
def test_header(version, tmp_path, monkeypatch):
    model = msl_rotational.first()
    model.description = "MSL Rotational.Examples.First: motor, gear, elastic load"
    model.author = "Jane Doe, Example Ltd."
    monkeypatch.setenv("SOURCE_DATE_EPOCH", "1767225600")       # 2026-01-01 00:00:00 UTC
    md = described(model, version, tmp_path)
    assert md.description == "MSL Rotational.Examples.First: motor, gear, elastic load"
    assert md.author == "Jane Doe, Example Ltd."
    assert md.generationTool == f"acausal {acausal.__version__}"
    assert re.fullmatch(r"\d+\.\d+.*", acausal.__version__)
    assert md.generationDateAndTime == "2026-01-01T00:00:00Z"


@pytest.mark.parametrize("version", ["2.0", "3.0"])
def test_defaults_without_model_attributes(version, tmp_path, monkeypatch):
    monkeypatch.delenv("SOURCE_DATE_EPOCH", raising=False)
    md = described(textbook.damped_oscillator(), version, tmp_path)
    assert md.description == ("damped_oscillator: 2 states, 0 inputs, 0 outputs, "
                              "6 parameters (exported by acausal)")
    assert md.author is None                     # no author is made up
    assert re.fullmatch(r"\d{4}-\d\d-\d\dT\d\d:\d\d:\d\dZ", md.generationDateAndTime)


def cooling():
    """A body at 350 K cooling through a conductor to surroundings held at 20 degC."""
    m = Model("cooling")
    m.body = th.HeatCapacitor(C=100.0, T=350.0)
    m.wall = th.ThermalConductor(G=2.0)
    m.ambient = th.celsius.FixedTemperature(T=20.0)
    connect(m.body.port, m.wall.port_a)
    connect(m.wall.port_b, m.ambient.port)
    return m


def display(md):
    return {u.name: {d.name: (d.factor, d.offset) for d in u.displayUnits}
            for u in md.unitDefinitions}


@pytest.mark.parametrize("version", ["2.0", "3.0"])
def test_rotational_units_and_display_units(version, tmp_path):
    md = described(msl_rotational.first(), version, tmp_path)
    units = display(md)
    variables = {v.name: v for v in md.modelVariables}
    # Every variable has a unit defined in UnitDefinitions (fmpy validates that too).
    assert all(v.unit in units for v in md.modelVariables
               if v.type in ("Real", "Float64") and not v.name.startswith("eventIndicator"))
    assert variables["inertia1.phi"].unit == "rad"
    assert variables["inertia1.phi"].displayUnit == "deg"
    assert variables["inertia1.w"].unit == "rad/s"
    assert variables["inertia1.w"].displayUnit == "rpm"
    assert variables["inertia1.a"].displayUnit == "deg/s2"
    assert variables["inertia1.tau" if "inertia1.tau" in variables
                     else "inertia1.flange_a.tau"].displayUnit is None      # N.m as it is
    # display = factor * value + offset: pi rad = 180 deg, 2 pi rad/s = 60 rpm.
    deg, offset = units["rad"]["deg"]
    assert deg * math.pi + offset == pytest.approx(180.0, rel=1e-15)
    rpm, offset = units["rad/s"]["rpm"]
    assert rpm * 2 * math.pi + offset == pytest.approx(60.0, rel=1e-15)
    assert units["rad/s"]["deg/s"][0] == pytest.approx(180 / math.pi, rel=1e-15)
    base = next(u.baseUnit for u in md.unitDefinitions if u.name == "rad/s")
    assert (base.rad, base.s, base.kg, base.factor) == (1, -1, 0, 1.0)


@pytest.mark.parametrize("version", ["2.0", "3.0"])
def test_temperature_in_degC(version, tmp_path):
    md = described(cooling(), version, tmp_path)
    units = display(md)
    variables = {v.name: v for v in md.modelVariables}
    kelvin = [v for v in md.modelVariables if v.unit == "K"]
    assert "body.T" in {v.name for v in kelvin}
    assert all(v.displayUnit == "degC" for v in kelvin)
    factor, offset = units["K"]["degC"]
    assert factor * 293.15 + offset == pytest.approx(20.0, abs=1e-12)
    # Rates and conductances stay as they are (no offset for them); a parameter given in
    # degC has that unit, defined with its offset to K.
    assert units["K/s"] == {} and units["W/K"] == {} and units["J/K"] == {}
    assert variables["body.der_T"].displayUnit is None
    assert variables["ambient.T"].unit == "degC" and variables["ambient.T"].displayUnit is None
    celsius = next(u.baseUnit for u in md.unitDefinitions if u.name == "degC")
    assert (celsius.K, celsius.factor, celsius.offset) == (1, 1.0, 273.15)


def test_display_units_cover_their_dimension():
    # Each table entry converts by the factor to SI: a display unit's factor is the
    # inverse of that unit's own factor to SI (deg: pi/180, rpm: 2 pi/60, bar: 1e5).
    for exps, shown in DISPLAY_UNITS.items():
        for name, factor, offset in shown:
            if name == "degC":
                assert (factor, offset) == (1.0, -273.15)
                continue
            si, to_si = unit_exponents(name)
            assert tuple(sorted(si.items())) == exps, name
            assert factor * to_si == pytest.approx(1.0, rel=1e-15), name
            assert offset == 0.0
