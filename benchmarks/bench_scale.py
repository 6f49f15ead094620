"""Script start to first result for large models, stage by stage, with the peak memory.

Usage: python benchmarks/bench_scale.py [CASE ...] | --grid [POINTS ...]
CASE is chainN (benchmarks/models.py's chain of N masses with the spring constant 100 N/m,
the damping 1 N.s/m, 1 kg masses and a constant 1 N force on the last mass, simulated for
10 s) or rotlatticeNxM (models.rotational_lattice: N*M inertias of 1 kg.m2 and spring-dampers
of 100 N.m/rad and 1 N.m.s/rad, 10 s); default chain10000 chain100000 rotlattice300x300.

Each case runs in a fresh process, timed from before ``import acausal``: "import", "construct"
(the model's components and connections), "build" (``acausal.build``), "first simulate"
(``simulate()`` with its defaults: 500 output intervals, rtol 1e-6, atol 1e-8, cvodes),
"first result" (reading the last mass's position from the result), "total", the CPU time
of the process (all of it: on a machine shared with other work the wall-clock time is
longer) and its peak resident memory. The baseline is a hand-written casadi ODE of the same system
in the masses' positions and velocities (SX, cvodes with csparse, the same tolerances and
output grid), timed in a process of its own from before ``import casadi``: its "build"
(the expressions and the integrator) and its run; "ratio" is the acausal total over the
baseline total.

``--grid`` times runs of the oscillator (m = 0.1 kg, c = 4 N/m, d = 0.4 N.s/m, released
from 0.1 m; 30 s) with POINTS output points (default 10^4, 10^5, 10^6, 3*10^6) against a
hand-written casadi integrator over the same grid, in one process: "first run" is
``simulate()`` of the built model with its set-ups cleared, "set-up" that minus a repeated
run (which reuses the integrator), "first result" reading the mass's position; the
baseline's "set-up" is ``casadi.integrator`` with the grid, its "run" the call with the
outputs converted to numpy. "ratio": (first run + first result) / (set-up + run).
"""

import json
import resource
import subprocess
import sys
import time

DEFAULT = ["chain10000", "chain100000", "rotlattice300x300"]
C, D, M, F, STOP = 100.0, 1.0, 1.0, 1.0, 10.0
STAGES = ["import", "construct", "build", "first simulate", "first result"]


def _peak_mb():
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def _acausal(spec):
    t = [time.perf_counter()]
    sys.path.insert(0, __file__.rsplit("/", 1)[0])
    from models import chain, rotational_lattice

    from acausal import build, simulate
    t.append(time.perf_counter())
    if spec.startswith("chain"):
        n = int(spec[5:])
        model, probe = chain(n, c=C, d=D, m=M, force=F), f"mass{n - 1}.s"
    else:
        nx, ny = (int(a) for a in spec[len("rotlattice"):].split("x"))
        model, probe = rotational_lattice(nx, ny, c=C, d=D, J=M), f"inertia_{nx - 1}_{ny - 1}.phi"
    t.append(time.perf_counter())
    rm = build(model)
    t.append(time.perf_counter())
    res = simulate(rm, stop_time=STOP)
    t.append(time.perf_counter())
    final = float(res[probe][-1])
    t.append(time.perf_counter())
    return {"stages": [b - a for a, b in zip(t[:-1], t[1:], strict=True)],
            "total": t[-1] - t[0], "cpu": time.process_time(), "final": final,
            "states": rm.nx,
            "equations": rm.statistics["equations"], "phases": rm.statistics["seconds"],
            "peak_mb": _peak_mb()}


def _baseline(spec):
    t0 = time.perf_counter()
    import casadi as ca
    import numpy as np

    if spec.startswith("chain"):
        n = int(spec[5:])
        links = [(k, k - 1) for k in range(n)]     # (end b, end a), -1: the wall
        first, probe = 0, n - 1
    else:   # models.rotational_lattice's links in its order
        nx, ny = (int(a) for a in spec[len("rotlattice"):].split("x"))
        n, links = nx * ny, []
        for i in range(nx):
            for j in range(ny):
                links.append((i * ny + j, (i - 1) * ny + j if i > 0 else -1))
                if j > 0:
                    links.append((i * ny + j, i * ny + j - 1))
        first, probe = 0, n - 1
    rows, cols, vals = [], [], []
    for k, (b, a) in enumerate(links):
        rows.append(b), cols.append(k), vals.append(1.0)
        if a >= 0:
            rows.append(a), cols.append(k), vals.append(-1.0)
    incidence = ca.DM.triplet(rows, cols, ca.DM(vals), n, len(links))
    s, v = ca.SX.sym("s", n), ca.SX.sym("v", n)
    f = C * ca.mtimes(incidence.T, s) + D * ca.mtimes(incidence.T, v)
    load = np.zeros(n)
    if spec.startswith("chain"):
        load[probe] = F
    a = (load - ca.mtimes(incidence, f)) / M
    grid = np.linspace(0.0, STOP, 501)[1:]
    integrator = ca.integrator("baseline", "cvodes", {"x": ca.vertcat(s, v),
                                                      "ode": ca.vertcat(v, a)}, 0.0, grid,
                               {"abstol": 1e-8, "reltol": 1e-6, "linear_solver": "csparse"})
    x0 = np.zeros(2 * n)
    x0[first] = 0.01   # models.py starts the first mass (inertia) displaced
    t1 = time.perf_counter()
    out = integrator(x0=x0)
    final = float(out["xf"][probe, -1])
    t2 = time.perf_counter()
    return {"build": t1 - t0, "run": t2 - t1, "total": t2 - t0, "final": final,
            "peak_mb": _peak_mb()}


def _grid(points):
    import casadi as ca
    import numpy as np

    from acausal import Model, build, connect, simulate
    from library import translational as tr

    model = Model("oscillator")
    model.fixed = tr.Fixed()
    model.spring, model.damper = tr.Spring(c=4.0), tr.Damper(d=0.4)
    model.mass = tr.Mass(m=0.1, s=0.1, v=0.0)
    for element in (model.spring, model.damper):
        connect(model.fixed.flange, element.flange_a)
        connect(element.flange_b, model.mass.flange_a)
    rm = build(model)
    print(f"{'points':>8} {'first run':>10} {'set-up':>8} {'first result':>13} | "
          f"{'baseline set-up':>16} {'baseline run':>13} | {'ratio':>6} {'max diff':>9}")
    for n in points:
        rm.services.forget("simulation set-ups")
        t0 = time.perf_counter()
        res = simulate(rm, stop_time=30.0, interval=30.0 / n)
        t1 = time.perf_counter()
        s = res["mass.s"]
        t2 = time.perf_counter()
        simulate(rm, stop_time=30.0, interval=30.0 / n)
        t3 = time.perf_counter()
        x = ca.SX.sym("x", 2)
        grid = np.linspace(0.0, 30.0, n + 1)[1:]
        b0 = time.perf_counter()
        F = ca.integrator("baseline", "cvodes", {"x": x, "ode": ca.vertcat(
            x[1], (-4.0 * x[0] - 0.4 * x[1]) / 0.1)}, 0.0, grid,
            {"abstol": 1e-8, "reltol": 1e-6})
        b1 = time.perf_counter()
        xf = np.array(F(x0=[0.1, 0.0])["xf"])
        b2 = time.perf_counter()
        first, repeated = t1 - t0, t3 - t2
        print(f"{n:8d} {first:10.3f} {first - repeated:8.3f} {t2 - t1:13.3f} | "
              f"{b1 - b0:16.3f} {b2 - b1:13.3f} | {(t2 - t0) / (b2 - b0):6.2f} "
              f"{np.max(np.abs(s[1:] - xf[0])):9.1e}", flush=True)


def _run(kind, spec):
    proc = subprocess.run([sys.executable, __file__, kind, spec], capture_output=True,
                          text=True)
    if proc.returncode:
        return {"error": (proc.stderr.strip().splitlines() or ["?"])[-1][:160]}
    return json.loads(proc.stdout.strip().splitlines()[-1])


def main(argv):
    specs = argv or DEFAULT
    print("| case | equations | states | " + " | ".join(f"{s} [s]" for s in STAGES)
          + " | total [s] | CPU [s] | peak RSS [MB] | baseline build [s] | baseline run [s] | "
          "baseline total [s] | baseline RSS [MB] | ratio | final value rel. diff |")
    print("|" + "---|" * (len(STAGES) + 12))
    for spec in specs:
        r, b = _run("--acausal", spec), _run("--baseline", spec)
        if "error" in r:
            print(f"| {spec} | failed: {r['error']} |", flush=True)
            continue
        stages = " | ".join(f"{s:.2f}" for s in r["stages"])
        base = (f"{b['build']:.2f} | {b['run']:.2f} | {b['total']:.2f} | {b['peak_mb']:.0f} | "
                f"{r['total'] / b['total']:.1f} | "
                f"{abs(r['final'] - b['final']) / abs(b['final']):.1e}" if "error" not in b
                else f"failed: {b['error']} | | | | |")
        print(f"| {spec} | {r['equations']} | {r['states']} | {stages} | {r['total']:.2f} | "
              f"{r['cpu']:.2f} | {r['peak_mb']:.0f} | {base} |", flush=True)


if __name__ == "__main__":
    if sys.argv[1:2] == ["--acausal"]:
        print(json.dumps(_acausal(sys.argv[2])))
    elif sys.argv[1:2] == ["--baseline"]:
        print(json.dumps(_baseline(sys.argv[2])))
    elif sys.argv[1:2] == ["--grid"]:
        _grid([int(float(a)) for a in sys.argv[2:]] or [10**4, 10**5, 10**6, 3 * 10**6])
    else:
        main(sys.argv[1:])
