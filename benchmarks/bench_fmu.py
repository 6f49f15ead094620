"""FMU export and simulation speed for chains of masses (prints a table).

Run: ``python benchmarks/bench_fmu.py [N ...]`` (default 10 100 1000; 10000 takes several
minutes). For each chain of N masses (spring-dampers of 1e4 N/m between 1 kg masses, the
last one displaced) it reports the reduction, layout (interface and dependencies), C
generation (of which compaction: alike elements through one shared function in a loop) and
compile times of an FMI 2.0 export, the size of the generated model C code, and the wall
time of 1 s of simulation natively (cvodes) and through the FMU (Co-Simulation with the
FMU's own integrator, and Model Exchange with fmpy's CVode for N <= 100), with the largest
deviation of the last mass's position from the native run relative to its range.

A second table (alone: ``--cosim [N ...]``, default 10 1000) measures the FMU's
Co-Simulation solver against native ``simulate()``
in the same process (issue #21's rows): the chain of benchmarks/models.py with m = 1 kg,
k = 100 N/m, d = 1 N.s/m and 1 N on the last mass, 10 s at rtol 1e-6 (atol 1e-8 per unit
nominal on both sides), best of five repeated runs each: ``simulate()`` with its default
500 output intervals, and one 10 s ``doStep`` of an initialized FMI 2.0 Co-Simulation
instance through fmpy. "speed" is native time / CS time (>= 1: the FMU is faster); "dev."
the largest deviation of the masses' positions at 10 s from a native run at rtol 1e-11,
relative to their range, for the FMU and for native ``simulate()``.
"""

import os
import sys
import tempfile
import time
import zipfile

import numpy as np
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi2 import FMU2Slave

from acausal import Model, connect, simulate
from acausal.fmi import export_fmu
from acausal.fmi.check import compare_signals
from acausal.reduced import reduced_model
from library import translational as tr

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from models import chain as shared_chain  # noqa: E402

ROUNDS = 5


def chain(n, c=1e4, d=1.0):
    model = Model(f"chain{n}")
    model.fixed = tr.Fixed()
    previous = model.fixed.flange
    for i in range(1, n + 1):
        spring = model.add(f"spring{i}", tr.SpringDamper(c=c, d=d))
        mass = model.add(f"mass{i}", tr.Mass(m=1.0, s=0.1 * i + (0.05 if i == n else 0.0),
                                             v=0.0))
        connect(previous, spring.flange_a)
        connect(spring.flange_b, mass.flange_a)
        previous = mass.flange_b
    return model


def run(n, directory):
    t0 = time.perf_counter()
    rm = reduced_model(chain(n))
    t_reduce = time.perf_counter() - t0
    timings = {}
    path = export_fmu(rm, os.path.join(directory, f"chain{n}.fmu"), timings=timings)
    timings["reduce"] = t_reduce
    with zipfile.ZipFile(path) as zf:
        c_size = sum(i.file_size for i in zf.infolist()
                     if i.filename.startswith("sources/am_") and i.filename.endswith(".c"))
    name = f"mass{n}.s"
    t0 = time.perf_counter()
    native = simulate(rm, stop_time=1.0, interval=1e-2, rtol=1e-8, atol=1e-10)
    t_native = time.perf_counter() - t0
    row = {"n": n, "states": rm.nx, **timings, "c_size": c_size, "native": t_native}
    for interface in ("CoSimulation", "ModelExchange"):
        if interface == "ModelExchange" and n > 100:
            continue   # fmpy's CVode uses a dense finite-difference Jacobian
        t0 = time.perf_counter()
        res = simulate_fmu(path, fmi_type=interface, stop_time=1.0, output_interval=1e-2,
                           relative_tolerance=1e-8, output=[name])
        row[interface] = time.perf_counter() - t0
        row[interface + "_err"] = compare_signals(res["time"], res[name], native.time,
                                                  native[name])
    return row


def forced_chain(n):
    """Issue #21's chain: benchmarks/models.py's with k = 100, 1 N on the last mass."""
    model = shared_chain(n, c=100.0, d=1.0, m=1.0)
    model.force = tr.ConstantForce(f_constant=1.0)
    connect(model.force.flange, getattr(model, f"mass{n - 1}").flange_b)
    return model


def best(run, rounds=ROUNDS):
    """The shortest of ``rounds`` wall times of ``run()`` and its last result."""
    times = []
    for _ in range(rounds):
        t0 = time.perf_counter()
        out = run()
        times.append(time.perf_counter() - t0)
    return min(times), out


def cosim_speed(n, directory):
    """One row of the Co-Simulation speed table for the forced chain of n masses."""
    rm = reduced_model(forced_chain(n))
    path = export_fmu(rm, os.path.join(directory, f"forced{n}.fmu"))
    names = [f"mass{i}.s" for i in range(n)]
    simulate(rm, stop_time=10.0)   # the integrator's set-up, once for all runs
    t_native, native = best(lambda: simulate(rm, stop_time=10.0))
    ref = simulate(rm, stop_time=10.0, interval=10.0, rtol=1e-11, atol=1e-13)
    md = read_model_description(path)
    unzipped = extract(path, unzipdir=os.path.join(directory, f"forced{n}"))
    vrs = {v.name: v.valueReference for v in md.modelVariables}
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipped,
                    modelIdentifier=md.coSimulation.modelIdentifier, instanceName="cs")
    fmu.instantiate()
    times, final = [], None
    for _ in range(ROUNDS):
        fmu.reset()
        fmu.setupExperiment(tolerance=1e-6, startTime=0.0)
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        t0 = time.perf_counter()
        fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=10.0)
        times.append(time.perf_counter() - t0)
        final = np.array(fmu.getReal([vrs[name] for name in names]))
    fmu.terminate()
    fmu.freeInstance()
    exact = np.array([ref[name][-1] for name in names])
    span = np.ptp(np.array([native[name] for name in names]))
    return {"n": n, "states": rm.nx, "native": t_native, "cs": min(times),
            "cs_dev": np.max(np.abs(final - exact)) / span,
            "native_dev": np.max(np.abs(np.array([native[name][-1] for name in names]) -
                                        exact)) / span}


def main_cosim(sizes):
    header = (f"{'N':>5} {'states':>6} | {'native [s]':>10} {'FMU CS [s]':>10} {'speed':>6} | "
              f"{'CS dev.':>8} {'native dev.':>11}")
    print(header)
    print("-" * len(header))
    with tempfile.TemporaryDirectory() as directory:
        for n in sizes:
            r = cosim_speed(n, directory)
            print(f"{r['n']:5d} {r['states']:6d} | {r['native']:10.4f} {r['cs']:10.4f} "
                  f"{r['native'] / r['cs']:6.2f} | {r['cs_dev']:8.1e} {r['native_dev']:11.1e}",
                  flush=True)
    print("speed: native simulate() time / one 10 s doStep of the FMU (>= 1: the FMU is "
          "faster), best of 5 each, in this process")


def main(sizes):
    header = (f"{'N':>5} {'states':>6} {'reduce':>7} {'layout':>7} {'codegen':>7} {'compact':>7} "
              f"{'C [MB]':>6} {'compile':>7} {'export':>7} | {'native':>7} {'FMU CS':>7} "
              f"{'CS err':>8} {'FMU ME':>7} {'ME err':>8}")
    print(header)
    print("-" * len(header))
    with tempfile.TemporaryDirectory() as directory:
        for n in sizes:
            r = run(n, directory)
            me = (f"{r['ModelExchange']:7.2f} {r['ModelExchange_err']:8.1e}"
                  if "ModelExchange" in r else f"{'-':>7} {'-':>8}")
            print(f"{r['n']:5d} {r['states']:6d} {r['reduce']:7.2f} {r['layout']:7.2f} "
                  f"{r['codegen']:7.2f} {r['compact']:7.2f} {r['c_size'] / 1e6:6.2f} "
                  f"{r['compile']:7.2f} {r['total'] + r['reduce']:7.2f} | "
                  f"{r['native']:7.2f} "
                  f"{r['CoSimulation']:7.2f} {r['CoSimulation_err']:8.1e} {me}", flush=True)
    print("times in seconds; export = reduce + layout + codegen + compile + packaging (compact "
          "is part of codegen); C: generated model code (sources/am_*.c); errors: "
          "max |FMU - native| / range of the last mass's position")


if __name__ == "__main__":
    args = sys.argv[1:]
    if args[:1] == ["--cosim"]:
        main_cosim([int(a) for a in args[1:]] or [10, 1000])
    else:
        main([int(a) for a in args] or [10, 100, 1000])
        print()
        main_cosim([10, 1000])
