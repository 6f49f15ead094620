"""Run every benchmark and write benchmarks/README.md (the one command for the table).

Usage: python benchmarks/run_all.py [--quick]

--quick skips the largest cases (10,000-mass chain, 100x100 lattice, 1000- and
10,000-mass FMUs, the 1000-mass chains and 30x30 lattices in simulate).
Each benchmark prints its own table; this script runs them one after the other in
subprocesses and collects their output under a header naming the machine.
"""

import datetime
import os
import platform
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent

INTRO = """# Benchmarks

Regenerate this file with `python benchmarks/run_all.py` (a few minutes). Every ratio is
measured in one process against a baseline run in that same process. Timings depend on the
load of the machine: a 2-core machine shared with other work shows up to 2x noise.

What each table measures:

- **build**: `acausal.build()` of generated models (benchmarks/models.py): a chain of masses,
  each tied to its left neighbour by a spring and a damper, and a 2-D lattice of masses with
  spring-dampers to the right and upper neighbours; "struts" is the chain built from
  composite struts whose spring and damper constants are bound to the strut's parameters
  (the same equations, a level deeper); seconds per compiler phase and the peak resident
  memory of the process that built it. "run set-up": what the first simulate() of the built
  model adds once for all its runs (`acausal.services.ModelServices.prepare`: the solver's
  order of the states, the initial system's functions, the dynamics' Jacobian through the
  lattice's differences of chains); the simulate table's "first run" starts after it.
- **simulate**: `simulate()` of a built chain or lattice against hand-written casadi ODEs
  of the same system, all with cvodes and its sparse LU (`linear_solver="csparse"`;
  casadi's default sparse QR is up to 15x slower on these models, so a baseline left at the
  default flatters any comparison), rtol 1e-6, atol 1e-8, 1000 output points. Two
  baselines: "positions" integrates the masses' positions and velocities; "same states"
  the states simulate() chooses under MSL's `stateSelect = prefer` on the chain's dampers
  and the lattice's SpringDamper links (their elongations and the masses' velocities; on
  the lattice a spanning tree of elongations, the others summed along the tree path between
  their ends, in simulate()'s state order since the natural one fills in). The ratio to
  "positions" includes the price of MSL's state choice (the chain takes 411 steps instead
  of 332: the error test on elongations is stricter); the ratio to "same states" is the
  tool's own cost. ":avoid" cases give the links `stateSelect = avoid`, so that simulate()
  picks the positions. "rel. diff": largest difference of the first mass's position
  between simulate() and that baseline, relative to its range. "first run": both build their
  integrator; "repeated run": both reuse it (simulate() from the reduced model's caches).
  The Result computes its variables on first access; "+ all vars" is the time to compute
  every reported variable at every output point. "compiled": `compile=True` (the dynamics
  as C). A first run's extra cost is mostly casadi building the integrator's machinery:
  with its own symbolic Jacobian, one forward sweep over the dynamics per colour of the
  Jacobian's columns, at least as many as its longest row has nonzeros: 6 for the lattice
  in absolute positions, 73 in MSL's relative states on the 30x30 lattice, where a link
  across a loop of the spanning tree measures a sum of elongations along the tree path.
  simulate() hands cvodes a Jacobian built by the chain rule through those sums instead
  (`acausal.structure.paths.PathJacobian`, 5 + 8 sweeps; the hand-written ODE in the same
  states pays casadi's 73).
- **FMU**: `export_fmu()` phases (C generation, compile) and size, and fmpy's ME/CS runs of
  the FMU against the native simulation; then the Co-Simulation solver alone (issue #21):
  one 10 s `doStep` of the chain of benchmarks/models.py with k = 100 N/m and 1 N on the last
  mass, against native `simulate()` of the same model in the same process ("speed": native
  time / FMU time, >= 1 where the FMU is faster), with both runs' deviations from a tight
  reference.
- **sweep**: runs per second of `sweep()` serial, on 2 processes and on a Dask LocalCluster
  with 2 workers.
- **fit**: `fit()` (IPOPT, Gauss-Newton on exact forward sensitivities integrated as
  states) against scipy.optimize.least_squares with finite differences on the same model
  and data: repeated fits of the oscillator, its first fit in a fresh process after
  `build()`, the 10 stiffnesses of a 10-mass chain; and `optimize()`'s defaults against
  explicit single shooting and the former default (20 multiple-shooting intervals).
  Wall and CPU time; "ratio" is the method's CPU time over fit()'s.
- **events**: the hybrid MSL examples (friction, clutches, gears, stops; library.examples
  msl_drives and CoupledClutches) at their MSL experiments: events, a repeated native run
  and its events per second, and the FMI 2.0 Co-Simulation FMU run by fmpy (one
  communication step per output interval) relative to it, with the largest deviation of a
  speed from the native run relative to its range.
- **linear analysis**: `linearize()` and `modes(k=10)` of chains against `ca.jacobian` of
  the reduced model's dynamics evaluated into a scipy sparse matrix and ARPACK's
  shift-invert `eigs` on it (what a casadi user writes by hand).
- **scale**: script start to first result of large models (chain of 10,000 and 100,000
  masses, 300x300 rotational lattice) stage by stage with the peak memory, each in a fresh
  process, against a hand-written casadi ODE in its own; and the integrator's set-up and
  output cost against the number of output points.
"""

RUNS = [
    ("Build", ["bench_build.py"], ["bench_build.py", "chain100", "chain1000", "struts1000",
                                   "lattice10x10", "lattice30x30"]),
    ("Simulate", ["bench_simulate.py"], ["bench_simulate.py", "10", "100"]),
    ("FMU export and simulation", ["bench_fmu.py", "10", "100", "1000", "10000"],
     ["bench_fmu.py", "10", "100"]),
    ("Sweep", ["bench_sweep.py"], ["bench_sweep.py"]),
    ("Fit", ["bench_fit.py"], ["bench_fit.py"]),
    ("Events", ["bench_events.py"], ["bench_events.py"]),
    ("Linear analysis", ["bench_linear.py"], ["bench_linear.py", "100", "1000"]),
    ("Scale", ["bench_scale.py", "chain10000", "chain100000", "rotlattice300x300"],
     ["bench_scale.py", "chain1000"]),
    ("Output grid", ["bench_scale.py", "--grid"], ["bench_scale.py", "--grid", "10000", "100000"]),
]


def machine():
    cpu = "unknown CPU"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    import casadi
    import fmpy
    import numpy
    return (f"{platform.machine()}, {cpu}, {os.cpu_count()} cores, "
            f"Python {platform.python_version()}, casadi {casadi.__version__}, "
            f"fmpy {fmpy.__version__}, numpy {numpy.__version__}")


def main(argv):
    quick = "--quick" in argv
    parts = [INTRO, f"Machine: {machine()}. Run on {datetime.date.today().isoformat()}.\n"]
    for title, full, short in RUNS:
        args = short if quick else full
        print(f"running {' '.join(args)} ...", flush=True)
        proc = subprocess.run([sys.executable, str(HERE / args[0]), *args[1:]],
                              capture_output=True, text=True, cwd=HERE.parent)
        out = proc.stdout.strip("\n").rstrip()
        if proc.returncode:
            out += f"\n(exit status {proc.returncode}: {proc.stderr.strip().splitlines()[-1]})"
        block = out if out.lstrip().startswith("|") else f"```\n{out}\n```"
        parts.append(f"## {title}\n\n`python benchmarks/{' '.join(args)}`\n\n{block}\n")
    (HERE / "README.md").write_text("\n".join(parts))
    print("wrote", HERE / "README.md")


if __name__ == "__main__":
    main(sys.argv[1:])
