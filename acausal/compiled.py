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

__all__ = ["compiled", "cache_folder"]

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


def compiled(fun, cache_dir=None):
    """``fun`` as a compiled casadi function with its Jacobian, from the cache if present.

    Parameters
    ----------
    fun : casadi.Function
        An SX or MX function that casadi can generate C for.
    cache_dir : str, optional
        Folder of the cache (default :func:`cache_folder`).

    Returns
    -------
    casadi.Function
        An external function with the same name, inputs and outputs; its Jacobian is
        compiled too (integrators ask for it).

    Raises
    ------
    SimulationError
        When there is no C compiler or compiling fails (naming the function).
    """
    cc = _compiler()
    folder = cache_dir or cache_folder()
    key = hashlib.sha256(b"\0".join([
        fun.serialize().encode(), ca.__version__.encode(), cc.encode(),
        " ".join(FLAGS).encode()])).hexdigest()[:32]
    library = os.path.join(folder, f"{fun.name()}_{key}.so")
    if not os.path.isfile(library):
        os.makedirs(folder, exist_ok=True)
        _build(fun, cc, folder, library)
    try:
        return ca.external(fun.name(), library)
    except RuntimeError as exc:
        raise SimulationError(f"cannot load the compiled {fun.name()} from {library} "
                              f"({str(exc).splitlines()[-1]}); delete it to rebuild") from None


def _build(fun, cc, folder, library):
    from .fmi.compact import compact_function
    # Alike elements of a large model through one shared function in a loop (map), so
    # that the C code and gcc's time grow linearly with the model.
    parts = [compact_function(f) for f in (fun, fun.jacobian())]
    # gcc -O1 is slow on a large unrolled body, even next to compacted code.
    compact = all(p.is_a("MXFunction") for p in parts)
    with tempfile.TemporaryDirectory(dir=folder) as tmp:
        source = f"{fun.name()}.c"
        cg = ca.CodeGenerator(source, {"with_header": False})
        for part in parts:
            cg.add(part)
        cg.generate(tmp + os.sep)
        path = os.path.join(tmp, source)
        level = "-O1" if compact or os.path.getsize(path) <= O1_LIMIT else "-O0"
        partial = os.path.join(tmp, "lib.so")
        proc = subprocess.run([cc, level, *FLAGS, path, "-o", partial, "-lm"],
                              capture_output=True, text=True)
        if proc.returncode != 0:
            tail = "\n".join(proc.stderr.strip().splitlines()[-10:])
            raise SimulationError(
                f"compiling {fun.name()} failed (exit code {proc.returncode}):\n{tail}")
        # Atomic: another process finds either no library or a complete one.
        os.replace(partial, library)
