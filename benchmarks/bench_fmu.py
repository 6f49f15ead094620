"""FMU export and simulation speed for chains of masses (prints a table).

Run: ``python benchmarks/bench_fmu.py [N ...]`` (default 10 100 1000; 10000 takes several
minutes). For each chain of N masses (spring-dampers of 1e4 N/m between 1 kg masses, the
last one displaced) it reports the reduction, layout (interface and dependencies), C
generation (of which compaction: alike elements through one shared function in a loop) and
compile times of an FMI 2.0 export, the size of the generated model C code, and the wall
time of 1 s of simulation natively (cvodes) and through the FMU (Co-Simulation with the
FMU's own integrator, and Model Exchange with fmpy's CVode for N <= 100), with the largest
deviation of the last mass's position from the native run relative to its range.
"""

import os
import sys
import tempfile
import time
import zipfile

from fmpy import simulate_fmu

from acausal import Model, connect, simulate
from acausal.fmi import export_fmu
from acausal.fmi.check import compare_signals
from acausal.reduced import reduced_model
from library import translational as tr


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
    main([int(a) for a in sys.argv[1:]] or [10, 100, 1000])
