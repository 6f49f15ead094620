"""casadi functions compiled to C, with a cache on disk keyed by their structure.

``simulate(..., compile=True)`` evaluates the model's right-hand side (and the Jacobian the
integrator asks for) as machine code instead of casadi's virtual machine: worth it for long
runs of large models, where evaluating the right-hand side dominates. The C compiler runs
once per model structure: the shared library is cached under a key made of the function's
serialized expression graph, the casadi version, the compiler and its flags, so a second
run, a second process or a parameter change finds it.

The cache folder is ``$ACAUSAL_CACHE`` if set, else ``~/.cache/acausal``.
"""

import hashlib
import os
import subprocess
import tempfile

import casadi as ca

from .errors import FMUError, SimulationError

__all__ = ["compiled_dae", "cache_folder"]

FLAGS = ("-fPIC", "-shared", "-std=c99")
#: Straight-line C above this size is compiled at -O0: gcc's time at -O1 grows much faster
#: than the code (see acausal.fmi.build); compacted code stays at -O1.
O1_LIMIT = 250_000


def cache_folder():
    """The folder of compiled functions (created on first use)."""
    folder = os.environ.get("ACAUSAL_CACHE") or os.path.join(
        os.path.expanduser("~"), ".cache", "acausal")
    return os.path.join(folder, "compiled")


def _compiler():
    from .fmi.build import find_compiler
    try:
        return find_compiler()
    except FMUError as exc:
        raise SimulationError(f"compile=True needs a C compiler: {exc}") from None


def compiled_dae(dae, jacobian=None, cache_dir=None):
    """A DAE function in casadi's integrator scheme compiled with the two functions
    casadi's cvodes and idas ask it for, ``daeF`` (rates and residuals) and ``jacF`` (their
    Jacobian blocks), from the cache if present.

    casadi's external function answers those requests from its library, so the integrator
    calls compiled code directly (through a generic external function it would wrap each
    call in an MX function: 25 % slower than the virtual machine on a 1000-mass chain).

    Parameters
    ----------
    dae : casadi.Function
        SX function ``(t, x, z, p, u) -> (ode, alg, quad, zero)``.
    jacobian : list of casadi.SX, optional
        ``[d ode/dx, d alg/dx, d ode/dz, d alg/dz]`` over the inputs of ``dae`` (default:
        casadi's symbolic Jacobian).
    cache_dir : str, optional
        Folder of the cache (default :func:`cache_folder`).

    Returns
    -------
    casadi.Function
        The external ``dae``.

    Raises
    ------
    SimulationError
        When there is no C compiler or compiling fails (naming the function).
    """
    from .integrator_oracle import JACOBIAN_OUTPUTS
    inputs = dae.sx_in()
    x, z = inputs[1], inputs[2]
    ode, alg = dae.call(inputs)[:2]
    if jacobian is None:
        jacobian = [ca.jacobian(e, v) for v in (x, z) for e in (ode, alg)]
    names = dae.name_in()
    rates = ca.Function("daeF", inputs, [ode, alg], names, ["ode", "alg"])
    jac = ca.Function("jacF", inputs, jacobian, names,
                      [n.replace(":", "_") for n in JACOBIAN_OUTPUTS])
    return _compiled([dae, rates, jac], cache_dir)


def _compiled(funs, cache_dir):
    """The first of ``funs`` as an external function of a library of them all."""
    fun = funs[0]
    cc = _compiler()
    folder = cache_dir or cache_folder()
    key = hashlib.sha256(b"\0".join(
        [f.serialize().encode() for f in funs]
        + [ca.__version__.encode(), cc.encode(), " ".join(FLAGS).encode()])).hexdigest()[:32]
    library = os.path.join(folder, f"{fun.name()}_{key}.so")
    if not os.path.isfile(library):
        os.makedirs(folder, exist_ok=True)
        _build(funs, cc, folder, library)
    try:
        return ca.external(fun.name(), library)
    except RuntimeError as exc:
        raise SimulationError(f"cannot load the compiled {fun.name()} from {library} "
                              f"({str(exc).splitlines()[-1]}); delete it to rebuild") from None


def _build(funs, cc, folder, library):
    from .fmi.compact import compact_function
    name = funs[0].name()
    with tempfile.TemporaryDirectory(dir=folder) as tmp:
        objects = []
        for k, fun in enumerate(funs):
            # Alike elements of a large model through one shared function in a loop (map),
            # so that the C code and gcc's time grow linearly with the model.
            part = compact_function(fun)
            source = f"part{k}.c"
            cg = ca.CodeGenerator(source, {"with_header": False})
            cg.add(part)
            cg.generate(tmp + os.sep)
            path = os.path.join(tmp, source)
            # gcc -O1 is slow on a large unrolled body (a Jacobian that did not compact:
            # 14 s for a 1000-mass chain's, 0.7 s at -O0); each function is a translation
            # unit of its own, so that the rates, called every step, keep -O1.
            level = ("-O1" if part.is_a("MXFunction") or os.path.getsize(path) <= O1_LIMIT
                     else "-O0")
            objects.append(os.path.join(tmp, f"part{k}.o"))
            _run_compiler([cc, level, *FLAGS, "-c", path, "-o", objects[-1]], name)
        partial = os.path.join(tmp, "lib.so")
        _run_compiler([cc, *FLAGS, *objects, "-o", partial, "-lm"], name)
        # Atomic: another process finds either no library or a complete one.
        os.replace(partial, library)


def _run_compiler(command, name):
    proc = subprocess.run(command, capture_output=True, text=True)
    if proc.returncode != 0:
        tail = "\n".join(proc.stderr.strip().splitlines()[-10:])
        raise SimulationError(
            f"compiling {name} failed (exit code {proc.returncode}):\n{tail}")
