"""``export_fmu``: a ReducedModel as a standalone FMI 2.0 / 3.0 FMU (ME + CS in one).

Pipeline: :func:`~acausal.fmi.model_description.fmu_layout` fixes the interface; casadi
generates C for the model functions (one file per function, so they compile in parallel and
each gets its own optimisation level); ``acausal_model_data.c`` carries sizes, start values,
names and the matrix orderings of the integrator's and the initialization's banded LU; the
project's own runtime (``templates/``) implements the FMI functions. Everything is built in a
temporary directory and zipped to a temporary file next to the destination, which is renamed
into place only when the build succeeded.
"""

import gc
import os
import shutil
import tempfile
import time
import zipfile
from importlib import resources

import casadi as ca
import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import maximum_bipartite_matching, reverse_cuthill_mckee

from ..atomic import atomic_path
from ..errors import FMUError
from ..events import relation_ties, rounded_relations
from ..experiment import DEFAULT_RTOL
from ..listing import listing
from ..progress import DELAY, progress
from ..reduced import reduced_model
from ..variable import quantity_of
from .build import compile_shared_library, find_compiler, optimization_flag, platform_dirs
from .compact import compact_function
from .implicit import ImplicitModel, StructuralView
from .model_description import build_description_xml, fmu_layout, model_description_xml

__all__ = ["export_fmu"]

_RUNTIME = ["acausal_fmu.h", "acausal_fmu.c"]
_WRAPPER = {"2.0": "fmi2_wrapper.c", "3.0": "fmi3_wrapper.c"}
_CODEGEN_OPTIONS = {"with_header": True, "casadi_real": "double",
                    "casadi_int": "long long int"}


def export_fmu(model, path=None, fmi_version="2.0", timings=None):
    """Export a model as a standalone FMU with Model Exchange and Co-Simulation.

    Parameters
    ----------
    model : Model or ReducedModel
        Possibly hybrid: event conditions become event indicators (Model Exchange) or are
        located inside ``doStep`` (Co-Simulation); discrete variables, ``pre()`` and
        ``when``/``reinit`` are updated by the FMU's event iteration. Implicit algebraic
        variables left by the reduction (nonlinear loops) are solved by Newton's method
        inside the model functions (:mod:`acausal.fmi.implicit`).
    path : str or os.PathLike, optional
        Destination ``.fmu`` (default ``fmu_out/<model name>.fmu``). Folders are created.
    fmi_version : {"2.0", "3.0"}
    timings : dict, optional
        When given, filled with seconds spent in ``"reduce"``, ``"layout"`` (interface and
        dependencies), ``"codegen"`` (including ``"compact"``, the rewrite of large
        functions into shared functions called in loops), ``"compile"``
        (and per file under ``"compile_files"``), ``"package"`` and ``"total"``.

    Returns
    -------
    str
        The path of the written FMU.

    Raises
    ------
    FMUError
        When the model contains an imported FMU (re-export is not supported), no C compiler
        is available or compiling fails (the message carries the compiler's output). No
        file is left behind.
    """
    # A large model's export creates millions of Python objects (graph nodes of the
    # compaction, dependency lists), none in reference cycles; the cyclic collector would
    # rescan them all at each full collection.
    enabled = gc.isenabled()
    gc.disable()
    try:
        return _export(model, path, fmi_version, timings)
    finally:
        if enabled:
            gc.enable()


def _export(model, path, fmi_version, timings):
    fmi_version = str(fmi_version)
    if fmi_version not in _WRAPPER:
        raise FMUError(f"fmi_version must be '2.0' or '3.0', got {fmi_version!r}")
    t_start = time.perf_counter()
    _refuse_imported_fmus(model)
    rm = reduced_model(model)
    _refuse_calls(rm)
    t_reduced = time.perf_counter()
    implicit = ImplicitModel(rm) if rm.nz else None
    # Layout and patterns see z eliminated structurally; the functions solve for it.
    view = StructuralView(rm, implicit) if implicit else rm
    path = os.fspath(path) if path is not None else os.path.join("fmu_out", f"{rm.name}.fmu")
    find_compiler()   # fail before any work when there is none
    destination = os.path.abspath(path)
    os.makedirs(os.path.dirname(destination), exist_ok=True)
    fmi2_platform, fmi3_platform, suffix = platform_dirs()
    layout = fmu_layout(view, model)
    t_layout = time.perf_counter()

    phase = f"export {rm.name}: "
    with tempfile.TemporaryDirectory(prefix="acausal_fmu_") as work, progress(
            total=3, desc=phase + "code generation", unit="phase", delay=DELAY) as bar:
        src = os.path.join(work, "sources")
        os.makedirs(src)
        t0 = time.perf_counter()
        phases = {}
        generated = _generate_model_code(rm, src, phases, implicit)
        _write_model_data(view, layout, os.path.join(src, "acausal_model_data.c"),
                          implicit)
        for name in _RUNTIME + [_WRAPPER[fmi_version]]:
            with resources.files("acausal.fmi").joinpath("templates", name).open("rb") as f:
                with open(os.path.join(src, name), "wb") as out:
                    shutil.copyfileobj(f, out)
        c_files = sorted(n for n in os.listdir(src) if n.endswith(".c"))
        t_codegen = time.perf_counter()
        bar.update()
        bar.set_description(phase + "compile")

        binary_dir = os.path.join(work, "binaries",
                                  fmi2_platform if fmi_version == "2.0" else fmi3_platform)
        os.makedirs(binary_dir)
        library = os.path.join(binary_dir, layout.model_identifier + suffix)
        objects_dir = os.path.join(work, "objects")
        os.makedirs(objects_dir)
        sources = []
        for name in c_files:
            # Compile copies so that the objects stay out of the FMU's sources/.
            shutil.copy(os.path.join(src, name), os.path.join(objects_dir, name))
            size = os.path.getsize(os.path.join(src, name))
            sources.append((os.path.join(objects_dir, name),
                            optimization_flag(name, size, name in generated,
                                              generated.get(name, False))))
        file_times = compile_shared_library(sources, library, include_dir=src)
        t_compiled = time.perf_counter()
        bar.update()
        bar.set_description(phase + "package")

        with open(os.path.join(work, "modelDescription.xml"), "wb") as f:
            f.write(model_description_xml(layout, fmi_version, sources=c_files))
        if fmi_version == "3.0":
            with open(os.path.join(src, "buildDescription.xml"), "wb") as f:
                f.write(build_description_xml(layout.model_identifier, c_files))
        _write_license(work, layout.model_identifier)
        _zip_atomically(work, ["modelDescription.xml", "binaries", "sources", "documentation"],
                        destination)
        bar.update()
    t_end = time.perf_counter()
    if timings is not None:
        timings.update(reduce=t_reduced - t_start, layout=t_layout - t_reduced,
                       compact=phases.get("compact", 0.0), codegen=t_codegen - t0,
                       compile=t_compiled - t_codegen, compile_files=file_times,
                       package=t_end - t_compiled, total=t_end - t_start)
    return path


def _refuse_imported_fmus(model):
    """An imported FMU is a call into a binary loaded in this process, which generated C code
    cannot contain: refuse before reducing and compiling, naming the components."""
    from ..component import Component
    from .import_ import FMUComponent
    if not isinstance(model, Component):
        return
    found = [f"{c.path or type(c).__name__} (imported from {c.fmu.path})"
             for c in model.walk() if isinstance(c, FMUComponent)]
    if found:
        name = getattr(model, "model_name", None) or type(model).__name__
        raise FMUError(f"re-export is not supported: {name} contains the imported "
                       f"FMU{'s' if len(found) > 1 else ''} {', '.join(sorted(found))}; "
                       "export the native parts and couple the FMUs with "
                       "acausal.fmi.cosim.cosimulate")


def _refuse_calls(rm):
    """The same for a ReducedModel given directly, whose components are no longer known."""
    if rm.external_calls:
        raise FMUError(f"re-export is not supported: {rm.name} calls external functions "
                       "(an imported FMU); export the native parts and couple the FMUs with "
                       "acausal.fmi.cosim.cosimulate")


def _model_functions(rm, implicit=None):
    """The casadi Functions the runtime calls (see templates/acausal_fmu.c).

    Every function takes ``d`` (held event conditions, pre() values, initial(); empty for a
    continuous model) after ``p``: the runtime keeps it constant between events and updates
    it in the event iteration with ``am_rel`` and ``am_disc``. With ``implicit`` (an
    :class:`~acausal.fmi.implicit.ImplicitModel`) the functions of (t, x, u, p, d) are MX
    with the implicit variables solved inside; the initial system, over all unknowns, is
    the same either way.
    """
    if implicit is None:
        t, x, u, p, d, s = rm.t, rm.x, rm.u, rm.p, rm.d, rm.s
        lift = _same
    else:
        t, x, u, p, d, s = (implicit.t, implicit.x, implicit.u, implicit.p, implicit.d,
                            implicit.s)
        lift = implicit.lift
    ode, variables = lift(rm.ode), lift(rm.vars)
    if implicit is None:
        # The Jacobian the native integrators use (through the chains' differences where
        # the paths pass rewrote them): z is empty here.
        jac_x = rm.services.jacobian.ode_x()
    else:
        jac_x = ca.jacobian(ode, x)
        # In the pattern of the model data (z eliminated structurally, a superset).
        jac_x = ca.project(jac_x, ca.jacobian_sparsity(implicit.structural(rm.ode), rm.x))
    # The initial system is solved in y = (x, w), w the non-state unknowns: its equations
    # stay local (the conditions substituted into x alone can be dense, e.g. the absolute
    # positions along a chain written in relative states).
    y = ca.vertcat(rm.x, rm.w)
    sym = ca.SX if implicit is None else ca.MX
    dx, du, dp = (sym.sym(n, e.numel()) for n, e in (("dx", x), ("du", u), ("dp", p)))
    # The initial system is SX over all unknowns, with or without implicit variables.
    dy, idu, idp, ids = (ca.SX.sym(n, e.numel()) for n, e in
                         (("dy", y), ("du", rm.u), ("dp", rm.p), ("ds", rm.s)))
    txupd = [t, x, u, p, d]
    names = ["t", "x", "u", "p", "d"]
    tyupds = [rm.t, y, rm.u, rm.p, rm.d, rm.s]
    init_names = ["t", "y", "u", "p", "d", "s"]
    # Only the redundant start conditions are checked (after initialization); the others
    # are solved for, and written in x they can be long sums (positions along a chain).
    starts = ca.SX.zeros(rm.s.numel(), 1)
    if rm.start_residuals is not None and rm.redundant_starts:
        starts[rm.redundant_starts] = rm.start_residuals[rm.redundant_starts]
    # After them, the residuals of the initial equations left over by the matching.
    starts = ca.vertcat(starts, rm.redundant_initial_residuals)
    reinit = [value for group in rm.reinits for _, value in group]
    discretes = rm.vars[list(rm.pre_sources)] if rm.pre_sources else ca.SX(0, 1)
    # The runtime's diagnosis when a function refused an unconverged Newton solution.
    loop = implicit.loop if implicit is not None else ca.Function(
        "am_loop", txupd, [ca.SX(0, 1)] * 3, names, ["r", "bound", "z"])
    return [
        ca.Function("am_ode", txupd, [ca.densify(ode)], names, ["xdot"]),
        ca.Function("am_vars", txupd, [ca.densify(variables)], names, ["v"]),
        ca.Function("am_jac", txupd, [jac_x, ca.densify(ca.jacobian(ode, t))],
                    names, ["J", "ft"]),
        ca.Function("am_init", tyupds, [ca.densify(rm.init_system)], init_names, ["r"]),
        ca.Function("am_init_jac", tyupds, [ca.jacobian(rm.init_system, y)], init_names,
                    ["J"]),
        ca.Function("am_vars_fwd", txupd + [dx, du, dp],
                    [ca.densify(ca.jtimes(variables, ca.vertcat(x, u, p),
                                          ca.vertcat(dx, du, dp)))],
                    names + ["dx", "du", "dp"], ["dv"]),
        # Forward derivative of the initial residual: with dy = 0 the right-hand side of
        # the sensitivities of the initial state to inputs, parameters and start values.
        ca.Function("am_init_fwd", tyupds + [dy, idu, idp, ids],
                    [ca.densify(ca.jtimes(rm.init_system, ca.vertcat(y, rm.u, rm.p, rm.s),
                                          ca.vertcat(dy, idu, idp, ids)))],
                    init_names + ["dy", "du", "dp", "ds"], ["dr"]),
        ca.Function("am_starts", txupd + [s], [lift(starts)], names + ["s"],
                    ["r"]),
        # Hybrid part: the current truth (0/1) of each event relation, whether it is at a
        # tie (equal sides up to rounding), its zero-crossing
        # function (> 0 where a '<' relation holds: the event indicators), and for the
        # event iteration the discrete variables whose pre() is held in d, the
        # when-conditions and the reinit values (in the order of rm.reinits).
        ca.Function("am_rel", txupd, [ca.densify(lift(rounded_relations(rm.relations)))],
                    names, ["c"]),
        # 1 where a relation's sides are equal up to rounding: not a flip when it differs
        # from its held condition, and accepted as consistent by the search (last resort).
        ca.Function("am_ties", txupd, [ca.densify(lift(relation_ties(rm.relations)))],
                    names, ["tie"]),
        ca.Function("am_cross", txupd, [ca.densify(lift(rm.crossings))], names, ["g"]),
        ca.Function("am_disc", txupd,
                    [ca.densify(lift(discretes)), ca.densify(lift(rm.when_conditions)),
                     ca.densify(lift(ca.vertcat(*reinit) if reinit else ca.SX(0, 1)))],
                    names, ["q", "w", "r"]),
        loop,
        # The time events at the instance's parameter values (the runtime sorts them).
        ca.Function("am_events", [rm.p], [_time_events(rm)], ["p"], ["t"]),
    ]


def _time_events(rm):
    """Column of every time event: the fixed instants, then those given by parameters."""
    return ca.densify(ca.vertcat(ca.SX(ca.DM(rm.fixed_time_events)), rm.timed_events))


def _same(expr):
    return expr


def _generate_model_code(rm, directory, timings, implicit=None):
    """Write one C file (with header) per model function.

    Large functions are first rewritten by :func:`~acausal.fmi.compact.compact_function`
    (alike elements through one shared function in a loop). Returns a dict: file name ->
    True when the function was compacted; adds the seconds spent rewriting to
    ``timings["compact"]``.
    """
    files = {}
    for fun in _model_functions(rm, implicit):
        t0 = time.perf_counter()
        compact = compact_function(fun)
        timings["compact"] = timings.get("compact", 0.0) + time.perf_counter() - t0
        # Without comments: casadi would repeat every index array of a compact function in
        # one.
        options = dict(_CODEGEN_OPTIONS, verbose=compact is fun)
        cg = ca.CodeGenerator(f"{fun.name()}.c", options)
        cg.add(compact)
        cg.generate(directory + os.sep)
        files[f"{fun.name()}.c"] = compact is not fun
    return files


# ------------------------------------------------------------------ matrix orderings

def _pattern(sp):
    rowind, col = sp.get_crs()
    return csr_matrix((np.ones(len(col)), col, rowind), shape=sp.shape)


def _bandwidths(rows, cols, rowpos, colpos):
    offset = rowpos[rows] - colpos[cols]
    return int(max(offset.max(initial=0), 0)), int(max((-offset).max(initial=0), 0))


def _ordering(A, match_rows):
    """Row and column positions giving a small band: optional matching, then RCM."""
    n = A.shape[0]
    if n == 0:
        return np.zeros(0, int), np.zeros(0, int), np.zeros(0, int), 0, 0
    row_slot = np.arange(n)
    if match_rows:
        match = np.asarray(maximum_bipartite_matching(A.tocsr(), perm_type="column"))
        if np.all(match >= 0):
            row_slot = match      # row r goes to the slot of the state it determines
    B = csr_matrix((A.data, A.indices, A.indptr), shape=A.shape)
    B = csr_matrix(B[np.argsort(row_slot)])   # row k of B is the row placed in slot k
    sym = B + B.T + csr_matrix((np.ones(n), (np.arange(n), np.arange(n))), shape=(n, n))
    order = np.asarray(reverse_cuthill_mckee(csr_matrix(sym), symmetric_mode=True))
    qpos = np.empty(n, dtype=int)
    qpos[order] = np.arange(n)
    rowpos = qpos[row_slot]
    colpos = qpos
    coo = A.tocoo()
    kl, ku = _bandwidths(coo.row, coo.col, rowpos, colpos)
    return rowpos, colpos, order, kl, ku


# ------------------------------------------------------------------ model data

def _c_string(text):
    out = []
    for byte in text.encode("utf-8"):
        ch = chr(byte)
        if ch in '"\\':
            out.append("\\" + ch)
        elif 32 <= byte < 127:
            out.append(ch)
        else:
            out.append(f"\\{byte:03o}")
    return '"' + "".join(out) + '"'


def _real(value):
    return repr(float(value))   # numpy scalars would print as np.float64(...)


def _int(value):
    return str(int(value))


def _c_array(ctype, name, values, fmt):
    values = list(values)
    body = ", ".join(fmt(v) for v in values) if values else "0"
    return f"const {ctype} {name}[{max(len(values), 1)}] = {{{body}}};\n"


def _write_model_data(rm, layout, filename, implicit=None):
    nv, nx = len(rm.names), rm.nx
    var_index = {n: k for k, n in enumerate(rm.names)}
    state_index = {n: k for k, n in enumerate(rm.state_names)}
    start_index = {n: k for k, n in enumerate(rm.start_names)}
    var_state = [state_index.get(n, -1) for n in rm.names]
    var_start = [start_index.get(n, -1) for n in rm.names]

    jac = _pattern(ca.jacobian_sparsity(rm.ode, rm.x)) if nx else csr_matrix((0, 0))
    jpos, _, _, jkl, jku = _ordering(jac, match_rows=False)
    y = ca.vertcat(rm.x, rm.w)
    ny = y.numel() if nx else 0
    ini = _pattern(ca.jacobian_sparsity(rm.init_system, y)) if nx else csr_matrix((0, 0))
    irow, icol, icol_old, ikl, iku = _ordering(ini, match_rows=True)

    rows = []
    unknowns = list(rm.state_names) + _unknown_names(rm)
    if nx:
        rowind, col = ca.jacobian_sparsity(rm.init_system, rm.s).get_crs() \
            if rm.s.numel() else ([0] * (ny + 1), [])
        for i in range(ny):
            deps = col[rowind[i]:rowind[i + 1]]
            if len(deps) == 1:
                rows.append(f"initial condition on {rm.start_names[deps[0]]}")
                continue
            among = [unknowns[c] for c in ini.indices[ini.indptr[i]:ini.indptr[i + 1]]]
            rows.append(f"equation {i + 1} of the initial system (in {listing(among, 3)})")
    names = [v.name for v in layout.variables]
    reinit_state = [i for group in rm.reinits for i, _ in group]
    reinit_when = [w for w, group in enumerate(rm.reinits) for _ in group]
    exact_state, exact_start = rm.exact_starts()
    with open(filename, "w", encoding="ascii") as f:
        f.write(f"/* Model data of {rm.name}, generated by acausal. */\n")
        f.write('#include "acausal_fmu.h"\n\n')
        f.write(f"const char am_token[] = {_c_string(layout.token)};\n")
        for name, value in (("nx", nx), ("ny", ny), ("nu", rm.u.numel()), ("np", rm.p.numel()),
                            ("ns", rm.s.numel()), ("nv", nv),
                            ("nred", len(rm.redundant_starts)),
                            ("nredinit", len(rm.redundant_initial)),
                            ("nev", _time_events(rm).numel()), ("jkl", jkl), ("jku", jku),
                            ("ikl", ikl), ("iku", iku), ("nd", rm.d.numel()),
                            ("nc", len(rm.condition_names)), ("npre", len(rm.pre_sources)),
                            ("nwhen", rm.when_conditions.numel()),
                            ("nreinit", len(reinit_state)), ("nz", rm.nz),
                            ("nexact", len(exact_state))):
            f.write(f"const int am_{name} = {value};\n")
        # Co-Simulation's tolerance where the importer defines none: the experiment's.
        rtol = layout.experiment.tolerance if layout.experiment is not None else DEFAULT_RTOL
        f.write(f"const double am_rtol0 = {_real(rtol)};\n")
        f.write(_c_array("double", "am_p0", rm.parameter_values, _real))
        f.write(_c_array("double", "am_s0", rm.start_values, _real))
        f.write(_c_array("double", "am_xguess", rm.x_guess, _real))
        f.write(_c_array("double", "am_xnominal", layout.nominals, _real))
        f.write(_c_array("double", "am_wguess", rm.w_guess if nx else [], _real))
        f.write(_c_array("double", "am_d0", rm.d_start, _real))
        f.write(_c_array("int", "am_reinit_state", reinit_state, _int))
        f.write(_c_array("int", "am_reinit_when", reinit_when, _int))
        # For the messages of the event iteration: what each entry of d names.
        f.write(_c_array("int", "am_pre_var", rm.pre_sources, _int))
        f.write(_c_array("char *const", "am_cond_names", rm.condition_names, _c_string))
        f.write(_c_array("int", "am_exact_state", exact_state, _int))
        f.write(_c_array("int", "am_exact_start", exact_start, _int))
        f.write(_c_array("int", "am_var_state", var_state, _int))
        f.write(_c_array("int", "am_var_start", var_start, _int))
        f.write(_c_array("int", "am_red", rm.redundant_starts, _int))
        f.write(_c_array("int", "am_state_var", [var_index[n] for n in rm.state_names], _int))
        f.write(_c_array("int", "am_start_var", [var_index[n] for n in rm.start_names], _int))
        f.write(_c_array("int", "am_jpos", jpos, _int))
        f.write(_c_array("int", "am_irow", irow, _int))
        f.write(_c_array("int", "am_icol", icol, _int))
        f.write(_c_array("int", "am_icol_old", icol_old, _int))
        f.write(_c_array("char *const", "am_names", names, _c_string))
        f.write(_c_array("char *const", "am_init_rows", rows, _c_string))
        f.write(_c_array("char *const", "am_red_init", rm.redundant_initial, _c_string))
        f.write(_c_array("char *const", "am_init_cols", unknowns if nx else [], _c_string))
        f.write(_c_array("char *const", "am_loop_rows",
                         implicit.row_unknowns if implicit else [], _c_string))
        f.write(_c_array("char *const", "am_loop_cols", rm.algebraic_names, _c_string))


_LICENSE = """\
The FMU {name}, exported by acausal (BSD-3-Clause).

The FMU is standalone: its shared library links against libc and libm only.

- sources/acausal_fmu.c, acausal_fmu.h, fmi2_wrapper.c / fmi3_wrapper.c: the acausal FMU
  runtime, part of acausal and under its licence (BSD-3-Clause). It contains its own
  integrators, written for acausal: Co-Simulation of a continuous model with a
  variable-order BDF/NDF (after scipy.integrate.BDF, BSD-3-Clause, and the Newton
  iteration and Jacobian reuse of SUNDIALS CVODE, BSD-3-Clause; no code of either is
  included), of a hybrid model with the Rosenbrock method Rodas3, and a banded LU, Newton
  and least-squares solvers. No third-party library is compiled in.
- sources/am_*.c: the model's functions, generated by CasADi's code generator from the
  model; CasADi's licence (LGPL-3.0) does not extend to the code it generates.
- sources/acausal_model_data.c: the model's data, generated by acausal.
"""


def _write_license(work, name):
    """documentation/licenses/license.txt (FMI 3.0's place for it; FMI 2.0 reads the
    documentation folder as free-form)."""
    folder = os.path.join(work, "documentation", "licenses")
    os.makedirs(folder)
    with open(os.path.join(folder, "license.txt"), "w", encoding="ascii") as f:
        f.write(_LICENSE.format(name=name))


def _unknown_names(rm):
    """Hierarchical names of the non-state unknowns w of the initial system (the symbols
    carry only the local name, e.g. ``f``); the local name when the owning quantity is gone
    (a ReducedModel exported without its model)."""
    names = []
    for i in range(rm.w.numel()):
        q = quantity_of(rm.w[i])
        names.append(q.path if q is not None else rm.w[i].name())
    return names


def _zip_atomically(root, entries, destination):
    """Zip ``entries`` of ``root`` to a temporary file beside ``destination``, then rename."""
    with atomic_path(destination, suffix=".fmu.part") as tmp, \
            zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as zf:
        for entry in entries:
            full = os.path.join(root, entry)
            if os.path.isfile(full):
                zf.write(full, entry)
                continue
            for dirpath, _, files in os.walk(full):
                for name in sorted(files):
                    p = os.path.join(dirpath, name)
                    zf.write(p, os.path.relpath(p, root).replace(os.sep, "/"))
