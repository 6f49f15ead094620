"""Hybrid mechanics: events per second of MSL's friction, clutch, gear and stop examples
(prints a table).

Run: ``python benchmarks/bench_events.py``. For each example (library.examples.msl_drives,
and CoupledClutches of library.examples.msl_hybrid) at its MSL experiment (stop time,
output interval, tolerance 1e-6): the number of events, the wall time of a repeated native
simulate() (the reduced model and its integrators built by a first run), events per second
of that run, and the same model as an FMI 2.0 Co-Simulation FMU run by fmpy with one
communication step per output interval (the FMU's own integrator and event location), its
time relative to native and the largest deviation of the example's first inertia/mass
speed from the native run, relative to its range. The baseline of each row is the native
run of the same model in the same process.
"""

import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from fmpy import simulate_fmu

from acausal import simulate
from acausal.fmi import export_fmu
from library.examples import msl_drives, msl_hybrid

EXAMPLES = [(name, getattr(msl_drives, name)) for name in msl_drives.__all__] + [
    ("coupled_clutches", msl_hybrid.coupled_clutches)]


def _speed(res, names):
    """The first speed variable among the example's bodies."""
    for n in names:
        if n.endswith(".w") or n.endswith(".v"):
            return n
    return names[0]


def best(fn, rounds=3):
    times = []
    for _ in range(rounds):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return min(times), out


def row(name, make, folder):
    model = make()
    exp = model.experiment
    settings = exp.options()
    simulate(model, **settings)   # builds the reduced model and the integrators
    native_s, res = best(lambda: simulate(model, **settings))
    speed = _speed(res, [n for n in res.names if n.count(".") == 1])
    path = export_fmu(model, str(Path(folder) / f"{name}.fmu"), fmi_version="2.0")
    events = len(res.events)
    head = (f"| {name} | {exp.stop_time:g} | {events} | {native_s:.3f} | "
            f"{events / native_s:.0f} |")
    try:
        fmu_s, fmu = best(lambda: simulate_fmu(
            path, fmi_type="CoSimulation", stop_time=exp.stop_time,
            output_interval=exp.interval, relative_tolerance=exp.tolerance,
            output=[speed], logger=lambda *args: None), rounds=2)
    except Exception as exc:   # a known failure is a row of the table, not the end of it
        return f"{head} fails | | {speed} | {str(exc).splitlines()[-1][:60]} |"
    ref = np.interp(fmu["time"], res.time, res[speed])
    span = max(np.ptp(res[speed]), 1e-300)
    dev = float(np.max(np.abs(fmu[speed] - ref)) / span)
    return f"{head} {fmu_s:.3f} | {fmu_s / native_s:.2f} | {speed} | {dev:.1e} |"


def main(argv):
    chosen = argv or [name for name, _ in EXAMPLES]
    print("| example | stop [s] | events | native [s] | events/s | CS FMU [s] | FMU / native "
          "| compared | rel. dev. |")
    print("|---|---|---|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as folder:
        for name, make in EXAMPLES:
            if name in chosen:
                print(row(name, make, folder), flush=True)


if __name__ == "__main__":
    main(sys.argv[1:])
