"""Compiling an FMU's C sources into its shared library with the system C compiler."""

import os
import platform
import shutil
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor

from ..errors import FMUError

__all__ = ["find_compiler", "platform_dirs", "optimization_flag", "compile_shared_library",
           "binary_problems"]

# gcc's time at -O1 grows much faster than linearly with the size of one casadi-generated
# function (measured: a 205 kB explicit initial Jacobian, chain of 100 masses, 10 s at -O1 and
# 0.9 s at -O0; the 353 kB ODE of 1000 masses 6.3 s at -O1, 1.8 s at -O0; its 1.4 MB vars
# 38 s at -O1, 7.9 s at -O0), so generated files above a size limit are compiled at -O0. The
# functions the integrator calls at every step (HOT) keep -O1 up to a larger size than those
# evaluated at output points or once at initialization.
HOT_O1_LIMIT = 250_000
COLD_O1_LIMIT = 60_000
HOT_FUNCTIONS = ("am_ode.c", "am_jac.c")

_COMMON_FLAGS = ["-std=c99", "-fPIC", "-fvisibility=hidden", "-DCASADI_SYMBOL_EXPORT="]


def find_compiler():
    """The C compiler to use: ``$CC``, else ``cc``, ``gcc`` or ``clang`` on the PATH.

    Raises
    ------
    FMUError
        When there is none, saying what to install.
    """
    candidates = [os.environ["CC"]] if os.environ.get("CC") else ["cc", "gcc", "clang"]
    for name in candidates:
        path = shutil.which(name)
        if path:
            return path
    raise FMUError(
        "no C compiler found (looked for " + ", ".join(candidates) + " on the PATH): FMU "
        "export compiles C code. Install one, e.g. `apt-get install gcc` (Debian/Ubuntu), "
        "`dnf install gcc` (Fedora) or Xcode's command line tools (macOS), or set CC")


def platform_dirs():
    """(FMI 2.0 platform folder, FMI 3.0 platform tuple, shared library suffix)."""
    system = platform.system()
    machine = platform.machine().lower()
    arch = {"amd64": "x86_64", "x86_64": "x86_64", "arm64": "aarch64",
            "aarch64": "aarch64", "i686": "x86", "i386": "x86"}.get(machine, machine)
    bits = "64" if sys.maxsize > 2**32 else "32"
    if system == "Linux":
        return f"linux{bits}", f"{arch}-linux", ".so"
    if system == "Darwin":
        return f"darwin{bits}", f"{arch}-darwin", ".dylib"
    raise FMUError(f"FMU export on {system} is not supported yet (Linux and macOS are)")


def optimization_flag(name, size, generated, compact=False):
    """The -O flag for one C file of ``size`` bytes (``generated``: by casadi; ``compact``:
    rewritten by :func:`~acausal.fmi.compact.compact_function`).

    A compact file is mostly index arrays and small functions, so -O1 stays fast for the
    functions the integrator calls at every step at any size (chain of 10,000 masses: the
    ODE 1.5 s). Cold compact files can hold many functions of unrolled recurrences, each
    called once, which gcc -O1 inlines into one body again (the start conditions of 10,000
    masses: 110 s at -O1, 6.5 s at -O0); above the cold limit they are compiled at -O0.
    """
    if not generated:
        return "-O2"
    if compact and name in HOT_FUNCTIONS:
        return "-O1"
    return "-O1" if size <= (HOT_O1_LIMIT if name in HOT_FUNCTIONS else COLD_O1_LIMIT) else "-O0"


def _run(cmd, what):
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        tail = "\n".join((proc.stderr or proc.stdout).strip().splitlines()[-15:])
        raise FMUError(f"compiling the FMU failed while {what} (exit code "
                       f"{proc.returncode}):\n{' '.join(cmd)}\n{tail}")


def compile_shared_library(sources, output, include_dir, jobs=None):
    """Compile C files to objects in parallel and link them into a shared library.

    Parameters
    ----------
    sources : list of (str, str)
        Paths of C files and the optimisation flag for each (e.g. ``"-O1"``).
    output : str
        Path of the shared library to write.
    include_dir : str
        Directory with the headers.
    jobs : int, optional
        Parallel compiler processes (default: the number of CPUs).

    Returns
    -------
    dict
        Seconds per source file name, and ``"link"``.
    """
    cc = find_compiler()
    objects, times = [], {}

    def compile_one(item):
        src, opt = item
        obj = os.path.splitext(src)[0] + ".o"
        t0 = time.perf_counter()
        _run([cc, "-c", opt, *_COMMON_FLAGS, "-I", include_dir, src, "-o", obj],
             f"compiling {os.path.basename(src)}")
        return obj, time.perf_counter() - t0

    with ThreadPoolExecutor(max_workers=jobs or os.cpu_count() or 1) as pool:
        for (src, _), (obj, dt) in zip(sources, pool.map(compile_one, sources), strict=True):
            objects.append(obj)
            times[os.path.basename(src)] = dt
    t0 = time.perf_counter()
    # -Bsymbolic: the FMU's own calls to its fmi2*/fmi3* functions bind inside the library,
    # so an importer that loads several FMUs with RTLD_GLOBAL cannot interpose another
    # FMU's functions (seen as a crash when two FMUs shared a model identifier).
    link = [cc, "-shared", "-fvisibility=hidden", "-Wl,-Bsymbolic", "-o", output, *objects,
            "-lm"]
    if platform.system() == "Linux":
        link.insert(2, "-Wl,-z,defs")   # undefined symbols are a link error, not a load error
    _run(link, "linking")
    times["link"] = time.perf_counter() - t0
    return times


def binary_problems(library, prefix):
    """Problems of a built shared library: undefined symbols, foreign exports.

    ``ldd -r`` must resolve every symbol against libc/libm only, and ``nm -D`` may show no
    exported symbol other than ``prefix``* (``fmi2`` or ``fmi3``). Returns a list of
    messages (empty when fine, or when the tools are not installed).
    """
    problems = []
    if shutil.which("ldd") and platform.system() == "Linux":
        proc = subprocess.run(["ldd", "-r", library], capture_output=True, text=True)
        out = proc.stdout + proc.stderr
        for line in out.splitlines():
            if "undefined symbol" in line:
                problems.append(line.strip())
            elif "=>" in line:
                lib = line.split("=>")[0].strip()
                if not lib.startswith(("libc.so", "libm.so", "linux-vdso", "ld-linux")):
                    problems.append(f"links against {lib}")
    if shutil.which("nm"):
        proc = subprocess.run(["nm", "-D", "--defined-only", library], capture_output=True,
                              text=True)
        for line in proc.stdout.splitlines():
            parts = line.split()
            if len(parts) == 3 and parts[1] in "TDBRVW" and not parts[2].startswith(prefix):
                problems.append(f"exports the non-FMI symbol {parts[2]}")
    return problems
