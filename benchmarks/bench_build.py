"""Build time and peak memory of large models, phase by phase.

Usage: python benchmarks/bench_build.py [MODEL ...]
MODEL is chainN, strutsN (the chain of composite struts with bound parameters) or latticeNxM
(default: chain100 chain1000 chain10000 struts1000 struts10000 lattice10x10 lattice30x30
lattice100x100). Each model is built in its own process so that the peak resident memory is
that model's. "run set-up" is what the first simulate() of a built model adds once for all
its runs (acausal.services.ModelServices.prepare: the solver's order of the states, the initial system's
functions, the dynamics' Jacobian through its differences of chains); bench_simulate's "first
run" starts from there. The peak memory includes it.
"""

import json
import resource
import subprocess
import sys
import time

DEFAULT = ["chain100", "chain1000", "chain10000", "struts1000", "struts10000", "lattice10x10",
           "lattice30x30", "lattice100x100"]
PHASES = ["flatten", "units", "aliases", "index reduction", "blt", "paths", "substitution",
          "initialization and metadata"]


def _one(spec):
    sys.path.insert(0, __file__.rsplit("/", 1)[0])
    from models import chain, lattice, strut_chain
    from acausal import build

    t0 = time.perf_counter()
    if spec.startswith("chain"):
        model = chain(int(spec[5:]))
    elif spec.startswith("struts"):
        model = strut_chain(int(spec[6:]))
    else:
        nx, ny = (int(a) for a in spec[7:].split("x"))
        model = lattice(nx, ny)
    t1 = time.perf_counter()
    rm = build(model)
    t2 = time.perf_counter()
    rm.services.prepare()
    t3 = time.perf_counter()
    print(json.dumps({
        "model": spec, "construct": t1 - t0, "build": t2 - t1, "prepare": t3 - t2,
        "phases": rm.statistics["seconds"], "states": rm.nx, "variables": len(rm.names),
        "equations": rm.statistics["equations"],
        "peak_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}))


def main(argv):
    specs = argv or DEFAULT
    print("| model | equations | states | construct [s] | build [s] | "
          + " | ".join(PHASES) + " | run set-up [s] | peak RSS [MB] |")
    print("|" + "---|" * (7 + len(PHASES)))
    for spec in specs:
        proc = subprocess.run([sys.executable, __file__, "--one", spec], capture_output=True,
                              text=True)
        if proc.returncode:
            error = proc.stderr.strip().splitlines()[-1][:160]
            print(f"| {spec} | failed: {error} |", flush=True)
            continue
        r = json.loads(proc.stdout.strip().splitlines()[-1])
        phases = " | ".join(f"{r['phases'].get(p, 0.0):.2f}" for p in PHASES)
        print(f"| {r['model']} | {r['equations']} | {r['states']} | {r['construct']:.2f} | "
              f"{r['build']:.2f} | {phases} | {r['prepare']:.2f} | {r['peak_mb']:.0f} |",
              flush=True)


if __name__ == "__main__":
    if sys.argv[1:2] == ["--one"]:
        _one(sys.argv[2])
    else:
        main(sys.argv[1:])
