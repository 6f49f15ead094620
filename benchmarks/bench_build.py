"""Build time (flatten, alias elimination, index reduction, BLT + expressions) of large models.

Usage: python benchmarks/bench_build.py [N ...]   (default 100 1000 10000)
Prints one row per model: seconds per phase, total, peak memory (RSS) and the reduced size.
"""

import resource
import sys
import time

from acausal.flatten import flatten
from acausal.reduced import build
from acausal.structure.aliases import eliminate_aliases

sys.path.insert(0, __file__.rsplit("/", 1)[0])
from models import chain, lattice  # noqa: E402


def measure(make, label):
    t0 = time.perf_counter()
    model = make()
    t1 = time.perf_counter()
    flat = flatten(model)
    t2 = time.perf_counter()
    eliminate_aliases(flat)
    t3 = time.perf_counter()
    rm = build(model)
    t4 = time.perf_counter()
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"{label:>16} construct {t1 - t0:6.2f}s flatten {t2 - t1:6.2f}s aliases {t3 - t2:6.2f}s "
          f"build(total) {t4 - t3:6.2f}s peak {peak:7.0f} MB  states {rm.nx} "
          f"variables {len(rm.names)}", flush=True)
    return t4 - t3


def main(argv):
    sizes = [int(a) for a in argv] or [100, 1000, 10000]
    for n in sizes:
        measure(lambda: chain(n), f"chain {n}")


if __name__ == "__main__":
    main(sys.argv[1:])
