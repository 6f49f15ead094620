"""import_fmu on FMUs the project did not generate, and on malformed or hostile FMUs.

``tests/fmus/spring_damper.c`` is a hand-written FMI 2.0 ME + CS FMU (mass, spring, damper,
input force ``F``, output ``y = x``), compiled here with gcc in three variants: with
directional derivatives, with directional derivatives that (wrongly) report zero for the
parameters, and without directional derivatives. Simulation and parameter sensitivities are
checked against the closed-form solution of the damped oscillator.
"""

import os
import shutil
import stat
import subprocess
import zipfile
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from acausal import FMUError, Model, build, connect, fit, import_fmu, simulate
from acausal.fmi.build import platform_dirs
from library import signals

HERE = Path(__file__).parent / "fmus"
GUID = "{b3f3c0de-0000-4000-8000-5d0a2c1e7e57}"

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None, reason="needs gcc")

VARIANTS = {"dd": ["-DWITH_DIRECTIONAL"], "dd_zero_p": ["-DWITH_DIRECTIONAL",
                                                         "-DZERO_PARAMETER_DD"], "no_dd": []}


def build_fmu(directory, variant="dd", guid=GUID, xml_guid=None, platform=None,
              binary=True, extra=None):
    """Compile tests/fmus/spring_damper.c and package it as an FMU; returns its path."""
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    ident = "spring_damper"
    fmi2_platform, _, suffix = platform_dirs()
    lib = directory / f"{variant}{suffix}"
    if binary:
        subprocess.run(["gcc", "-shared", "-fPIC", "-O1", "-fvisibility=hidden",
                        f'-DGUID="{guid}"', *VARIANTS[variant], str(HERE / "spring_damper.c"),
                        "-o", str(lib), "-lm"], check=True, capture_output=True)
    xml = (HERE / "spring_damper.xml").read_text()
    xml = xml.replace("@GUID@", xml_guid or guid).replace("@ID@", ident).replace(
        "@DD@", "true" if variant != "no_dd" else "false")
    path = directory / f"{variant}.fmu"
    with zipfile.ZipFile(path, "w") as zf:
        zf.writestr("modelDescription.xml", xml)
        if binary:
            zf.write(lib, f"binaries/{platform or fmi2_platform}/{ident}{suffix}")
        for name, data in (extra or {}).items():
            zf.writestr(name, data)
    return path


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    root = tmp_path_factory.mktemp("hand_written")
    return {v: build_fmu(root / v, v) for v in VARIANTS}


def closed_form(t, m, c, d, x0=0.1):
    """Free response of m x'' + d x' + c x = 0, x(0) = x0, x'(0) = 0 (underdamped); works on
    floats, numpy arrays and casadi symbols."""
    w0 = (c / m) ** 0.5
    zeta = d / (2 * (c * m) ** 0.5)
    wd = w0 * (1 - zeta ** 2) ** 0.5
    return np.exp(-zeta * w0 * t) * x0 * (np.cos(wd * t) + zeta * w0 / wd * np.sin(wd * t)) \
        if not isinstance(m, ca.SX) else ca.exp(-zeta * w0 * t) * x0 * (
            ca.cos(wd * t) + zeta * w0 / wd * ca.sin(wd * t))


def model_with(path, **parameters):
    m = Model("withFMU")
    m.sd = import_fmu(path, **parameters)
    m.force = signals.Constant(k=0.0)
    connect(m.force.y, m.sd.F)
    return m


def test_component_interface(fmus):
    comp = import_fmu(fmus["dd"])
    assert comp.input_names == {"F": "F"} and comp.output_names == {"y": "y"}
    assert comp.state_names == ["body.x", "body.v"]
    params = {q.name: q for q in comp.quantities() if q.is_parameter}
    assert set(params) == {"m", "c", "d", "x0", "v0"}
    assert params["m"].decl.unit == "kg" and params["m"].decl.min == 0.0
    assert params["c"].value == 4.0
    assert comp.F.unit == "N"


@pytest.mark.parametrize("variant", list(VARIANTS))
def test_simulation_matches_closed_form(fmus, variant):
    res = simulate(model_with(fmus[variant]), stop_time=3.0, interval=0.01, rtol=1e-10,
                   atol=1e-12)
    assert np.max(np.abs(res["sd.y"] - closed_form(res.time, 1.0, 4.0, 0.4))) < 1e-7
    # A parameter change without re-import.
    res = simulate(model_with(fmus[variant]), stop_time=3.0, interval=0.01, rtol=1e-10,
                   atol=1e-12, parameters={"sd.c": 9.0, "sd.m": 2.0})
    assert np.max(np.abs(res["sd.y"] - closed_form(res.time, 2.0, 9.0, 0.4))) < 1e-7


@pytest.mark.parametrize("variant, sources", [
    ("dd", {"states": "fmu", "inputs": "fmu", "parameters": "fmu"}),
    # Directional derivatives that are zero for the parameters are caught and replaced.
    ("dd_zero_p", {"states": "fmu", "inputs": "fmu", "parameters": "finite differences"}),
    ("no_dd", {"states": "finite differences", "inputs": "finite differences",
               "parameters": "finite differences"}),
])
def test_parameter_sensitivities_match_closed_form(fmus, variant, sources):
    m = model_with(fmus[variant])
    rm = build(m)
    assert m.sd.jacobian_source == sources
    grid = [0.5, 1.0, 2.0, 3.0]
    dae = {"x": rm.x, "p": rm.p, "t": rm.t, "ode": rm.ode}
    F = ca.integrator("F", "cvodes", dae, 0.0, grid, {"abstol": 1e-12, "reltol": 1e-10})
    p = ca.MX.sym("p", rm.p.numel())
    xf = F(x0=[0.1, 0.0], p=p)["xf"]
    k = rm.state_names.index("sd.body.x")
    names = ["sd.m", "sd.c", "sd.d"]
    cols = [rm.parameter_names.index(n) for n in names]
    sens = ca.Function("S", [p], [ca.jacobian(xf[k, :].T, p)])(rm.parameter_values)
    sens = np.array(sens)[:, cols]
    ms, cs, ds = ca.SX.sym("m"), ca.SX.sym("c"), ca.SX.sym("d")
    t = ca.SX.sym("t")
    exact = ca.Function("E", [t, ms, cs, ds], [ca.jacobian(closed_form(t, ms, cs, ds),
                                                           ca.vertcat(ms, cs, ds))])
    expected = np.vstack([np.array(exact(ti, 1.0, 4.0, 0.4)) for ti in grid])
    assert np.max(np.abs(sens - expected)) < 1e-5 * np.max(np.abs(expected))


def test_fit_estimates_a_parameter_of_the_imported_fmu(fmus):
    t = np.linspace(0.0, 3.0, 31)
    y = closed_form(t, 1.0, 6.0, 0.4)
    est = fit(model_with(fmus["dd"]), data={"time": t, "sd.y": y},
              parameters={"sd.c": 4.0})
    assert abs(est.parameters["sd.c"] - 6.0) < 1e-5


def test_cosimulation_of_hand_written_fmu(fmus):
    from acausal.fmi.cosim import cosimulate
    for interface in ("cs", "me"):
        res = cosimulate({"sd": fmus["no_dd"]}, [], stop_time=3.0, step=0.01,
                         interfaces={"sd": interface}, tolerance=1e-10)
        assert np.max(np.abs(res["sd.y"] - closed_form(res.time, 1.0, 4.0, 0.4))) < 1e-7
        assert "sd.body.v" in res.names


def test_reexport_is_refused_up_front(fmus, tmp_path, monkeypatch):
    """An imported FMU cannot be compiled into a new FMU: FMUError naming it, before gcc."""
    from acausal import export_fmu
    from acausal.fmi import build as fmi_build
    from acausal.fmi import export as fmi_export

    def no_compiler(*args, **kwargs):
        raise AssertionError("export_fmu reached the compiler")

    monkeypatch.setattr(fmi_build, "compile_shared_library", no_compiler)
    monkeypatch.setattr(fmi_export, "compile_shared_library", no_compiler)
    model = model_with(fmus["dd"])
    for target in (model, build(model)):
        with pytest.raises(FMUError, match="re-export is not supported") as info:
            export_fmu(target, tmp_path / "again.fmu")
        if target is model:
            assert "sd (imported from" in str(info.value)
    assert not (tmp_path / "again.fmu").exists()


# -- hostile and malformed FMUs (the sandbox fixture: tests/conftest.py) -------------------------


def _rezip(src, dst, transform):
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w") as zout:
        for info in zin.infolist():
            data = zin.read(info)
            for name, payload, attr in transform(info.filename, data):
                zi = zipfile.ZipInfo(name)
                if attr is not None:
                    zi.external_attr = attr
                zout.writestr(zi, payload)
    return dst


def test_zip_slip_entry_is_refused(sandbox):
    path = build_fmu(sandbox, extra={"../../escaped.txt": "gotcha"})
    with pytest.raises(FMUError, match=r"\.\./\.\./escaped\.txt.*escapes"):
        import_fmu(path)
    # The extraction folder would have been <tmp_path>/scratch/<name>: two levels up.
    assert not (sandbox.parent.parent / "escaped.txt").exists()


def test_absolute_entry_is_refused(sandbox):
    path = build_fmu(sandbox, extra={"/tmp/absolute.txt": "gotcha"})
    with pytest.raises(FMUError, match="absolute"):
        import_fmu(path)


def test_symlink_entry_is_refused(sandbox):
    good = build_fmu(sandbox)
    link_attr = (stat.S_IFLNK | 0o777) << 16
    path = _rezip(good, sandbox / "link.fmu", lambda n, d: [(n, d, None)] + (
        [("resources/passwd", b"/etc/passwd", link_attr)] if n == "modelDescription.xml"
        else []))
    with pytest.raises(FMUError, match="resources/passwd.*symbolic link"):
        import_fmu(path)


def test_xml_with_entities_is_refused(sandbox):
    good = build_fmu(sandbox)
    bomb = (b'<?xml version="1.0"?>\n<!DOCTYPE lolz [<!ENTITY lol "lol">'
            b'<!ENTITY lol2 "&lol;&lol;&lol;&lol;">]>\n')

    def transform(name, data):
        if name == "modelDescription.xml":
            data = bomb + data.split(b"?>", 1)[1]
        return [(name, data, None)]
    path = _rezip(good, sandbox / "bomb.fmu", transform)
    with pytest.raises(FMUError, match="modelDescription.xml.*document type declarations"):
        import_fmu(path)


def test_missing_binary_is_reported(sandbox):
    path = build_fmu(sandbox, binary=False)
    with pytest.raises(FMUError, match="no binaries"):
        import_fmu(path)


def test_binary_for_another_platform_is_refused(sandbox):
    path = build_fmu(sandbox, platform="win64")
    with pytest.raises(FMUError, match=r"binaries for win64 only, not for this platform"):
        import_fmu(path)


def test_corrupt_binary_is_reported(sandbox):
    good = build_fmu(sandbox)
    path = _rezip(good, sandbox / "corrupt.fmu", lambda n, d: [
        (n, b"\x7fELF garbage" if n.startswith("binaries/") else d, None)])
    with pytest.raises(FMUError, match="cannot load the binary binaries/"):
        import_fmu(path)


def test_wrong_guid_is_reported_with_the_fmu_log(sandbox):
    path = build_fmu(sandbox, xml_guid="{not-the-compiled-guid}")
    with pytest.raises(FMUError) as err:
        import_fmu(path)
    text = str(err.value)
    assert "instantiate" in text and "does not match the compiled-in" in text
    assert str(path) in text


def test_fmi_error_status_carries_the_log_lines(sandbox):
    path = build_fmu(sandbox)
    with pytest.raises(FMUError, match="(?s)exitInitializationMode.*mass m must be positive"):
        import_fmu(path, m=0.0)


def test_truncated_zip_is_reported(sandbox):
    good = build_fmu(sandbox)
    data = good.read_bytes()
    cut = sandbox / "cut.fmu"
    cut.write_bytes(data[: len(data) // 2])
    with pytest.raises(FMUError, match="cut.fmu"):
        import_fmu(cut)


def test_bad_value_reference_in_model_structure(sandbox):
    good = build_fmu(sandbox)

    def transform(name, data):
        if name == "modelDescription.xml":
            data = data.replace(b'<Unknown index="6" dependencies="1"',
                                b'<Unknown index="42" dependencies="1"')
        return [(name, data, None)]
    path = _rezip(good, sandbox / "badref.fmu", transform)
    with pytest.raises(FMUError, match="ModelStructure output 42 is not the index"):
        import_fmu(path)


def test_extraction_folder_is_removed(fmus):
    comp = import_fmu(fmus["dd"])
    folder = comp.fmu.directory
    assert os.path.isdir(folder)
    comp.fmu.close()
    assert not os.path.exists(folder)
