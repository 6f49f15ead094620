"""Sweep throughput: serial, a process pool and Dask, on one 200-variant sweep.

The model is a chain of 20 masses (benchmarks/models.py ``chain``), swept over a 20 x 10
grid of the first damper and the last spring, 5 s simulated with output every 10 ms. Each
executor's time covers the whole ``sweep()`` call: packing the (already reduced) model,
starting the process pool (the default executor starts one per call), shipping the model,
running and tabulating. The Dask cluster (2 worker processes, 1 thread each) is started
beforehand, as a user's cluster would be, and reused; its start-up is printed separately.
All tables must be identical.

Serial and process-pool sweeps are measured ``--repeat`` times, interleaved, then Dask as
often; the fastest of each is reported (the usual estimate of the undisturbed time on a
machine shared with other work). Next to wall time the table gives the CPU time the runs
used (this process, the pool's reaped workers, or the Dask workers' own clocks) and the
1-minute load average before the measurement: CPU time close to serial's means the
parallel machinery costs little, and a ratio below the worker count then comes from cores
taken by other work. The last column, "idle est.", is the ratio the workers would reach
with their cores to themselves, serial CPU time / (CPU time / workers): an estimate, not a
measurement.

Run: ``python benchmarks/bench_sweep.py [--masses 20] [--workers 2] [--repeat 5]``
"""

import argparse
import os
import platform
import sys
import time

import casadi as ca

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from models import chain  # noqa: E402

from acausal.reduced import reduced_model  # noqa: E402
from acausal.sweeps import sweep  # noqa: E402

__all__ = ["main"]

OPTIONS = dict(stop_time=5.0, interval=0.01, rtol=1e-6, atol=1e-8)


def grid(n):
    return {"damper0.d": [0.5 + 0.1 * k for k in range(20)],
            f"spring{n - 1}.c": [500.0 + 100.0 * k for k in range(10)]}


def _cpu():
    t = os.times()
    return t.user + t.system + t.children_user + t.children_system


def timed(model, parameters, outputs, client=None, **kwargs):
    """Wall time, CPU time, 1-min load average before, and the table of one sweep."""
    load = os.getloadavg()[0]

    def cpu():
        workers = sum(client.run(time.process_time).values()) if client is not None else 0.0
        return _cpu() + workers

    c0, t0 = cpu(), time.perf_counter()
    table = sweep(model, parameters, outputs=outputs, show_progress=False,
                  executor=client if client is not None else kwargs.pop("executor", None),
                  **OPTIONS, **kwargs)
    wall = time.perf_counter() - t0
    return (wall, cpu() - c0, load), table


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--masses", type=int, default=20)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args(argv)
    n, workers = args.masses, args.workers
    model = chain(n)
    reduced_model(model)          # build once, as every executor below reuses it
    parameters = grid(n)
    runs = len(parameters["damper0.d"]) * len(parameters[f"spring{n - 1}.c"])
    outputs = ["mass0.s", f"mass{n - 1}.s", f"mass{n - 1}.v"]

    names = ["serial", f"processes ({workers})", f"Dask ({workers} workers)"]
    best = {}

    def record(name, measured, table, reference):
        assert reference is None or table.equals(reference), f"{name}: table differs from serial"
        if name not in best or measured[0] < best[name][0]:
            best[name] = measured

    try:
        from distributed import Client, LocalCluster
    except ImportError:
        print("dask.distributed not installed: Dask row skipped")
        names.pop()
        LocalCluster = None
    serial = None
    for _ in range(args.repeat):
        measured, table = timed(model, parameters, outputs, executor="serial")
        serial = table if serial is None else serial
        record(names[0], measured, table, serial)
        record(names[1], *timed(model, parameters, outputs, max_workers=workers), serial)
    # Dask last: a client leaves threads in this process, after which the process pool
    # would start through a fork server instead of forking.
    if LocalCluster is not None:
        t0 = time.perf_counter()
        with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                          dashboard_address=None) as cluster, Client(cluster) as client:
            startup = time.perf_counter() - t0
            for _ in range(args.repeat):
                record(names[2], *timed(model, parameters, outputs, client=client), serial)
        print(f"(Dask LocalCluster start-up, not included: {startup:.2f} s)")
    rows = [(name, best[name]) for name in names]

    print(f"sweep of chain{n}: {runs} runs, {OPTIONS['stop_time']} s simulated each; "
          f"{platform.machine()}, {os.cpu_count()} cores, casadi {ca.__version__}")
    print(f"{'executor':<20} {'time [s]':>9} {'runs/s':>8} {'vs serial':>10} "
          f"{'CPU [s]':>8} {'load':>5} {'idle est.':>9}")
    serial_wall, serial_cpu = rows[0][1][:2]
    for k, (name, (wall, cpu, load)) in enumerate(rows):
        estimate = serial_cpu / (cpu / (workers if k else 1))
        print(f"{name:<20} {wall:9.2f} {runs / wall:8.1f} {serial_wall / wall:9.2f}x "
              f"{cpu:8.2f} {load:5.2f} {estimate:8.2f}x")
    return rows


if __name__ == "__main__":
    main()
