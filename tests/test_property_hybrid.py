"""Random hybrid mechanical networks: they never hang, never crash, and conserve energy.

Hypothesis draws a network as plain data (see :func:`networks`): 2-6 bodies (``rot.Inertia``,
``tr.Mass``, ``tr.MassWithStopAndFriction``), one fixed point per domain, elements between
two bodies or between a body and the fixed point (springs, dampers, spring-dampers,
``rot.Clutch``, ``rot.OneWayClutch``, ``rot.Brake``, ``rot.BearingFriction``,
``rot.ElastoBacklash``, ``tr.SupportFriction``, ``tr.Brake``, ``tr.ElastoGap``; the
support-friction elements are grounded or have their support on a second body), kinematic
ties between inertias (``rot.IdealGear``, ``rot.LossyGear``; a forest, so the motion is not
over-constrained), drives (``signals.Constant``/``Sine``/``Step`` into ``rot.Torque`` /
``tr.Force``) and the normal forces of clutches and brakes (constant, or a step that
engages or releases). Start speeds come from small sets - exactly 0, exactly the speed of
a neighbour across an element, or a random number - so that runs start locked, start
exactly at rest against friction, and reach lock events from every side.

The network is written as Python source (:func:`network_source`) and that source is what
the run executes, so a failure prints a script that rebuilds and simulates the same model.
Each run happens in a forked child with a time limit (:func:`bounded.run_bounded`).
Its outcome must be one of

* **finished**, with
  (a) the energy balance closed:
  ``W_sources = T(t_end) - T(0) + U(t_end) - U(0) + D_loss + D_impact`` to ``1e-5`` of
  the largest of these terms (plus an absolute 1e-9 J for runs at rest), at the end and at
  every output time (there against the largest term up to then). ``W_sources`` integrates
  ``tau*w`` / ``f*v`` of every source, ``T`` is kinetic energy (``J w^2/2``, ``m v^2/2``),
  ``U`` the energy of the springs (linear springs, the contact springs of ElastoBacklash and
  ElastoGap), ``D_loss`` integrates every element's ``lossPower``, and ``D_impact`` is the
  kinetic energy a ``MassWithStopAndFriction`` loses when it hits a stop (its velocity is
  re-initialized to 0: the drop of ``T + U`` across that event instant).
  (b) no friction element (nor damper) generating energy: ``lossPower >= -1e-8`` W at
  every output point, and every impact dissipating (``>= -1e-9`` J each);
* or an :class:`acausal.errors.AcausalError` with a message (e.g. two brakes that hold the
  same body make a singular system): accepted and counted.

A :class:`~bounded.Hang`, a :class:`~bounded.Crash`, any other exception or a
violated balance fails with the script.

**Quadrature and why 1e-5 is enough.** Runs last 1 s with output every h = 2e-4 s. The
output is split at event instants (the result holds the values just before and just
after each event at the same time); on each event-free piece the powers are integrated by
the composite Simpson rule (``scipy.integrate.simpson``, running values by
``cumulative_simpson``), nothing across an event. On smooth pieces Simpson's error is
O(h^4 omega^4), below 1e-9 relative for the drawn frequencies (omega <= ~100 rad/s: c <= 500
on J, m >= 0.1). Within a piece the powers have kinks where the equations switch without
an event (the min/max damper limits of ElastoBacklash and ElastoGap); there the error is
O(h^2) times the jump of dP/dt (<= ~c*w^2 ~ 1e3 W/s): ~1e-6 J per kink against energies
of order 1 J. The integrator is the larger error: a BDF solution does not conserve energy
exactly, its drift is about (steps x rtol). At rtol = 1e-8 (atol = 1e-10) random networks
drifted up to ~1e-5 of the largest term (95 % below 4e-6), too close to the tolerance, so
the runs use rtol = 1e-10, atol = 1e-12: over ~100 correct finished runs the residual
stayed below 5e-7 of the largest term (median 2e-9). Event instants are located to 1e-10
of an interval. So a correct model meets 1e-5 with a margin of ~20, while a missing or
wrong loss term (a lost impact, a friction force acting while "locked", spring energy
that vanishes) is of order 1e-3 or more.

Possible locks are drawn without loops in four networks of five (friction elements and
rigid ties form a forest over the bodies and the ground): two locks of the same motion
leave their forces undetermined, which the simulator reports as an error (accepted, but the
run ends there). The fifth network may contain such loops.

``ACAUSAL_HYBRID_EXAMPLES`` sets the number of examples (default 20, ~35 s); with ``CI``
set the examples are derandomized (the same every run) and not shrunk (a hang costs the
time limit per shrink step); ``ACAUSAL_HYBRID_SHRINK=0`` turns shrinking off locally too
(hypothesis gives up shrinking after 5 minutes). The outcomes of all runs (shrinking
included) are printed at the end (``pytest -s``).
"""

import collections
import os
import traceback

import numpy as np
import pytest
import scipy.integrate
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st

from acausal.errors import AcausalError

from bounded import Crash, Hang, run_bounded

STOP, INTERVAL = 1.0, 2e-4
RTOL, ATOL = 1e-10, 1e-12
TIMEOUT = 30.0
BALANCE_TOL = 1e-5       # relative to the largest term of the balance
ENERGY_FLOOR = 1e-9      # J: absolute part of the balance tolerance (runs at rest)
LOSS_TOL = 1e-8          # W: a friction element's lossPower must stay above -LOSS_TOL
IMPACT_TOL = 1e-9        # J: an impact must not add more than this

EXAMPLES = int(os.environ.get("ACAUSAL_HYBRID_EXAMPLES", "20"))
IN_CI = bool(os.environ.get("CI"))
SHRINK = not IN_CI and os.environ.get("ACAUSAL_HYBRID_SHRINK", "1") != "0"

#: Outcomes of the runs of this session: "finished" or the exception's class name.
OUTCOMES = collections.Counter()

DOMAIN = {"inertia": "R", "mass": "T", "stop_mass": "T"}
R_ELEMENTS = ["spring", "damper", "spring_damper", "clutch", "clutch", "one_way_clutch",
              "brake", "brake", "bearing_friction", "elasto_backlash"]
T_ELEMENTS = ["spring", "damper", "spring_damper", "support_friction", "support_friction",
              "brake", "brake", "elasto_gap"]
#: Elements that act between a body's flange and a support (grounded or another body).
SUPPORTED = {"brake", "bearing_friction", "support_friction"}
#: Elements with a normal-force input f_normalized.
NORMAL_FORCE = {"clutch", "one_way_clutch", "brake"}
#: Coulomb friction elements: their lossPower must never be negative.
FRICTION = {"clutch", "one_way_clutch", "brake", "bearing_friction", "support_friction"}
#: Elements with a lossPower variable.
LOSSY = FRICTION | {"damper", "spring_damper", "elasto_backlash", "elasto_gap"}


# -- drawing ---------------------------------------------------------------------------------

def _reals(lo, hi):
    return st.floats(lo, hi, allow_nan=False, allow_infinity=False, allow_subnormal=False)


def _maybe(value, strategy):
    """``value`` exactly (often) or a draw from ``strategy``."""
    return st.one_of(st.just(value), strategy)


def _signal(draw, scale):
    kind = draw(st.sampled_from(["constant", "sine", "step"]))
    if kind == "constant":
        return {"kind": "constant", "k": draw(_maybe(0.0, _reals(-scale, scale)))}
    if kind == "sine":
        return {"kind": "sine", "amplitude": draw(_reals(0.0, scale)),
                "f": draw(_reals(0.1, 3.0)), "phase": draw(_maybe(0.0, _reals(-3.0, 3.0))),
                "offset": draw(_maybe(0.0, _reals(-scale / 2, scale / 2)))}
    return {"kind": "step", "height": draw(_reals(-scale, scale)),
            "offset": draw(_maybe(0.0, _reals(-scale / 2, scale / 2))),
            "start_time": draw(st.sampled_from([STOP / 4, STOP / 2]) | _reals(0.05, STOP - 0.05))}


def _normal_force(draw):
    """f_normalized of a clutch or brake: constant, or a step engaging or releasing."""
    kind = draw(st.sampled_from(["constant", "engage", "release"]))
    if kind == "constant":
        return {"kind": "constant", "k": draw(st.sampled_from([0.0, 1.0]) | _reals(0.05, 1.0))}
    start = draw(st.sampled_from([STOP / 4, STOP / 2]) | _reals(0.05, STOP - 0.05))
    if kind == "engage":
        return {"kind": "step", "offset": 0.0, "height": 1.0, "start_time": start}
    return {"kind": "step", "offset": 1.0, "height": -1.0, "start_time": start}


def _table(draw, lo, hi):
    """A friction characteristic [[0, y0]] or [[0, y0], [x1, y1]] with y1 >= y0 (an
    increasing table never extrapolates to a negative friction coefficient)."""
    y0 = draw(_reals(lo, hi))
    if draw(st.booleans()):
        return [[0.0, y0]]
    return [[0.0, y0], [draw(_reals(0.2, 2.0)), y0 + draw(_reals(0.0, hi))]]


def _flange_offset(body, side):
    """Position of a body's flange relative to its centre (translational L/2)."""
    return (-0.5 if side == "a" else 0.5) * body.get("L", 0.0)


@st.composite
def networks(draw):
    """A random hybrid network as a dict of lists (see the module docstring)."""
    n = draw(st.integers(2, 6))
    bodies = []
    for _ in range(n):
        kind = draw(st.sampled_from(["inertia", "inertia", "mass", "stop_mass"]))
        body = {"kind": kind}
        if kind == "inertia":
            body["J"] = draw(_reals(0.1, 5.0))
        else:
            body["m"] = draw(_reals(0.1, 5.0))
            body["L"] = draw(_maybe(0.0, _reals(0.0, 0.5)))
        bodies.append(body)
    domains = sorted({DOMAIN[b["kind"]] for b in bodies})
    fixed = {d: draw(_maybe(0.0, _reals(-1.0, 1.0))) for d in domains}

    def in_domain(d):
        return [i for i, b in enumerate(bodies) if DOMAIN[b["kind"]] == d]

    # Possible locks must not form a loop through the bodies and the ground (unless the
    # network is drawn to have loops): friction elements that can both hold the same motion
    # leave their forces undetermined, a singular system that the simulator reports (an
    # accepted outcome, but one that ends the run). Edges: ideal and lossy gears (rigid),
    # a lossy gear with losses also to the ground (it sticks), a mass with stops to the
    # ground, and every Coulomb friction element between its two sides.
    loops = draw(st.integers(0, 4)) == 4
    union = {}

    def root(node):
        while union.get(node, node) != node:
            node = union[node]
        return node

    def tie_up(u, v):
        """Join u and v; False (and nothing joined) if they are joined already."""
        ru, rv = root(u), root(v)
        if ru == rv:
            return False
        union[ru] = rv
        return True

    def node_of(node):
        return ("ground", node[1]) if node[0] == "fixed" else ("body", node[1])

    for i, b in enumerate(bodies):
        if b["kind"] == "stop_mass":
            tie_up(("body", i), ("ground", "T"))

    # Kinematic ties between inertias: each may be tied to one earlier inertia (a forest).
    ties, parent = [], {}
    inertias = in_domain("R")
    for pos, j in enumerate(inertias[1:], start=1):
        if not draw(st.integers(0, 3)) == 0:
            continue
        i = draw(st.sampled_from(inertias[:pos]))
        ratio = (draw(st.sampled_from([-1.0, 1.0]))
                 * draw(st.sampled_from([1.0]) | _reals(0.5, 3.0)))
        a, b = (i, j) if draw(st.booleans()) else (j, i)
        tie = {"kind": draw(st.sampled_from(["gear", "lossy_gear"])), "a": a, "b": b,
               "ratio": ratio}
        tie_up(("body", a), ("body", b))
        if tie["kind"] == "lossy_gear":
            eta1 = draw(_maybe(1.0, _reals(0.5, 1.0)))
            eta2 = draw(_maybe(1.0, _reals(0.5, 1.0)))
            bf1 = draw(_maybe(0.0, _reals(0.0, 0.5)))
            bf2 = draw(_maybe(0.0, _reals(0.0, 0.5)))
            table = [[0.0, eta1, eta2, bf1, bf2]]
            lossless = table == [[0.0, 1.0, 1.0, 0.0, 0.0]]
            if not lossless and not tie_up(("body", a), ("ground", "R")) and not loops:
                table = [[0.0, 1.0, 1.0, 0.0, 0.0]]    # the ideal table never sticks
            tie["loss_table"] = table
        parent[j] = len(ties)
        ties.append(tie)

    elements = []
    for _ in range(draw(st.integers(1, 7))):
        d = draw(st.sampled_from(domains))
        kind = draw(st.sampled_from(R_ELEMENTS if d == "R" else T_ELEMENTS))
        i = draw(st.sampled_from(in_domain(d)))
        a = ("body", i, draw(st.sampled_from(["a", "b"])))
        others = [j for j in in_domain(d) if j != i]
        if others and draw(st.booleans()):
            b = ("body", draw(st.sampled_from(others)), draw(st.sampled_from(["a", "b"])))
        else:
            b = ("fixed", d, None)
        if draw(st.booleans()) and kind not in SUPPORTED:
            a, b = b, a
        if kind in FRICTION and not tie_up(node_of(a), node_of(b)) and not loops:
            continue
        el = {"kind": kind, "domain": d, "a": a, "b": b}
        if kind in ("spring", "spring_damper"):
            el["c"] = draw(_reals(1.0, 100.0))
            el["rel0"] = draw(_maybe(0.0, _reals(-0.5, 0.5)))
        if kind in ("damper", "spring_damper"):
            el["d"] = draw(_reals(0.05, 5.0))
        if kind in ("elasto_backlash", "elasto_gap"):
            el["c"] = draw(_reals(10.0, 500.0))
            el["d"] = draw(_maybe(0.0, _reals(0.05, 5.0)))
            el["delta"] = draw(_maybe(0.0, _reals(-0.3, 0.3)))   # start off its rest angle
            if kind == "elasto_backlash":
                el["gap"] = draw(_maybe(0.0, _reals(0.01, 0.4)))
            else:
                el["n"] = draw(st.sampled_from([1.0, 1.5]))
        if kind in NORMAL_FORCE:
            el["mu_pos"] = _table(draw, 0.1, 1.0)
            el["fn_max"] = draw(_reals(0.5, 10.0))
            el["fn"] = _normal_force(draw)
        if kind == "bearing_friction":
            el["table"] = _table(draw, 0.05, 3.0)
        if kind == "support_friction":
            el["table"] = _table(draw, 0.05, 5.0)
        if kind in FRICTION:
            el["peak"] = draw(st.sampled_from([1.0, 1.5]) | _reals(1.0, 2.0))
        elements.append(el)

    # Start values, body by body: a root body gets fixed position and speed; a body tied to
    # an earlier one follows it (no start values of its own).
    x0, v0 = [0.0] * n, [0.0] * n
    neighbours = collections.defaultdict(set)
    for el in elements:
        if el["a"][0] == el["b"][0] == "body":
            neighbours[el["a"][1]].add(el["b"][1])
            neighbours[el["b"][1]].add(el["a"][1])
    for j, body in enumerate(bodies):
        if j in parent:
            tie = ties[parent[j]]
            i = tie["b"] if tie["a"] == j else tie["a"]
            f = tie["ratio"] if tie["a"] == j else 1.0 / tie["ratio"]   # phi_a = ratio*phi_b
            x0[j], v0[j] = f * x0[i], f * v0[i]
            continue
        x0[j] = draw(_maybe(0.0, _reals(-1.0, 1.0)))
        earlier = sorted(k for k in neighbours[j] if k < j)
        how = draw(st.sampled_from(["zero", "neighbour", "neighbour", "random"]))
        if how == "neighbour" and earlier:
            v0[j] = v0[draw(st.sampled_from(earlier))]
        elif how == "random":
            v0[j] = draw(_reals(-3.0, 3.0))
        body["x0"], body["v0"] = x0[j], v0[j]
        if body["kind"] == "stop_mass":
            half = body["L"] / 2
            # Never starting at a stop: the impact is MSL's `when stopped <> 0`, which does
            # not fire at the start, so a mass at a stop that is pushed into it passes
            # through it (an open defect of the element, in MSL's formulation too; see
            # the session note of issue 17).
            body["smin"] = x0[j] - half - draw(_reals(0.01, 0.5))
            body["smax"] = x0[j] + half + draw(_reals(0.01, 0.5))
            body["F_prop"] = draw(_maybe(0.0, _reals(0.0, 2.0)))
            body["F_Coulomb"] = draw(_reals(0.1, 5.0))
            body["F_Stribeck"] = draw(_maybe(0.0, _reals(0.0, 3.0)))
            body["fexp"] = draw(_reals(0.5, 5.0))

    def position(node):
        kind, idx, side = node
        if kind == "fixed":
            return fixed[idx]
        return x0[idx] + _flange_offset(bodies[idx], side)

    def speed(node):
        return 0.0 if node[0] == "fixed" else v0[node[1]]

    for el in elements:
        if "delta" in el:   # rest angle/length relative to the start, so contact is near
            el["rel0"] = position(el["b"]) - position(el["a"]) - el.pop("delta")
        if el["kind"] == "one_way_clutch" and speed(el["b"]) < speed(el["a"]):
            # A freewheel cannot start turning backward (w_rel < 0 is refused).
            el["a"], el["b"] = el["b"], el["a"]

    drives = []
    for _ in range(draw(st.integers(0, 3))):
        j = draw(st.integers(0, n - 1))
        drives.append({"body": j, "side": draw(st.sampled_from(["a", "b"])),
                       "signal": _signal(draw, draw(st.sampled_from([1.0, 5.0])))})
    return {"bodies": bodies, "fixed": fixed, "elements": elements, "ties": ties,
            "drives": drives}


# -- the network as Python source -----------------------------------------------------------

def _kw(**kwargs):
    return ", ".join(f"{k}={v!r}" for k, v in kwargs.items())


def _signal_source(sig):
    if sig["kind"] == "constant":
        return f"signals.Constant({_kw(k=sig['k'])})"
    if sig["kind"] == "sine":
        kw = _kw(amplitude=sig["amplitude"], f=sig["f"], phase=sig["phase"],
                 offset=sig["offset"])
        return f"signals.Sine({kw})"
    kw = _kw(height=sig["height"], offset=sig["offset"], start_time=sig["start_time"])
    return f"signals.Step({kw})"


def network_source(net):
    """Python source of a script that builds the network (``build()``) and simulates it."""
    lines = ["import numpy as np",
             "from acausal import Model, connect, simulate",
             "from library import rotational as rot, signals, translational as tr",
             "", "", "def build():", '    m = Model("hybrid_network")']
    add = lines.append
    for d, pos in net["fixed"].items():
        add(f"    m.fixed_{d} = " + (f"rot.Fixed({_kw(phi0=pos)})" if d == "R"
                                    else f"tr.Fixed({_kw(s0=pos)})"))
    for i, b in enumerate(net["bodies"]):
        start = "x0" in b
        if b["kind"] == "inertia":
            kw = _kw(J=b["J"], **({"phi": b["x0"], "w": b["v0"]} if start else {}))
            add(f"    m.body{i} = rot.Inertia({kw})")
        elif b["kind"] == "mass":
            add(f"    m.body{i} = tr.Mass({_kw(m=b['m'], L=b['L'], s=b['x0'], v=b['v0'])})")
        else:
            kw = _kw(m=b["m"], L=b["L"], smin=b["smin"], smax=b["smax"], F_prop=b["F_prop"],
                     F_Coulomb=b["F_Coulomb"], F_Stribeck=b["F_Stribeck"], fexp=b["fexp"],
                     s=b["x0"], v=b["v0"])
            add(f"    m.body{i} = tr.MassWithStopAndFriction({kw})")

    def flange(node):
        kind, idx, side = node
        return f"m.fixed_{idx}.flange" if kind == "fixed" else f"m.body{idx}.flange_{side}"

    for k, el in enumerate(net["elements"]):
        lib, kind = ("rot" if el["domain"] == "R" else "tr"), el["kind"]
        rel0 = "phi_rel0" if el["domain"] == "R" else "s_rel0"
        name = f"m.element{k}"
        if kind == "spring":
            comp = f"{lib}.Spring({_kw(c=el['c'], **{rel0: el['rel0']})})"
        elif kind == "damper":
            comp = f"{lib}.Damper({_kw(d=el['d'])})"
        elif kind == "spring_damper":
            comp = f"{lib}.SpringDamper({_kw(c=el['c'], d=el['d'], **{rel0: el['rel0']})})"
        elif kind == "elasto_backlash":
            kw = _kw(c=el["c"], d=el["d"], b=el["gap"], phi_rel0=el["rel0"])
            comp = f"rot.ElastoBacklash({kw})"
        elif kind == "elasto_gap":
            comp = f"tr.ElastoGap({_kw(c=el['c'], d=el['d'], s_rel0=el['rel0'], n=el['n'])})"
        elif kind in ("clutch", "one_way_clutch"):
            cls = "Clutch" if kind == "clutch" else "OneWayClutch"
            comp = f"rot.{cls}({_kw(mu_pos=el['mu_pos'], peak=el['peak'], fn_max=el['fn_max'])})"
        else:
            grounded = el["b"][0] == "fixed"
            if kind == "brake":
                kw = _kw(mu_pos=el["mu_pos"], peak=el["peak"], fn_max=el["fn_max"],
                         use_support=not grounded)
                comp = f"{lib}.Brake({kw})"
            elif kind == "bearing_friction":
                kw = _kw(tau_pos=el["table"], peak=el["peak"], use_support=not grounded)
                comp = f"rot.BearingFriction({kw})"
            else:
                kw = _kw(f_pos=el["table"], peak=el["peak"], use_support=not grounded)
                comp = f"tr.SupportFriction({kw})"
        add(f"    {name} = {comp}")
        if kind in SUPPORTED:
            add(f"    connect({flange(el['a'])}, {name}.flange_a)")
            if el["b"][0] != "fixed":
                add(f"    connect({name}.support, {flange(el['b'])})")
        else:
            add(f"    connect({flange(el['a'])}, {name}.flange_a)")
            add(f"    connect({name}.flange_b, {flange(el['b'])})")
        if kind in NORMAL_FORCE:
            add(f"    m.element{k}_fn = {_signal_source(el['fn'])}")
            add(f"    connect(m.element{k}_fn.y, {name}.f_normalized)")
    for k, t in enumerate(net["ties"]):
        if t["kind"] == "gear":
            add(f"    m.tie{k} = rot.IdealGear({_kw(ratio=t['ratio'])})")
        else:
            kw = _kw(ratio=t["ratio"], loss_table=t["loss_table"])
            add(f"    m.tie{k} = rot.LossyGear({kw})")
        add(f"    connect(m.body{t['a']}.flange_b, m.tie{k}.flange_a)")
        add(f"    connect(m.tie{k}.flange_b, m.body{t['b']}.flange_a)")
    for k, dr in enumerate(net["drives"]):
        body = net["bodies"][dr["body"]]
        src = "rot.Torque()" if DOMAIN[body["kind"]] == "R" else "tr.Force()"
        port = "tau" if DOMAIN[body["kind"]] == "R" else "f"
        add(f"    m.drive{k} = {src}")
        add(f"    m.drive{k}_signal = {_signal_source(dr['signal'])}")
        add(f"    connect(m.drive{k}_signal.y, m.drive{k}.{port})")
        add(f"    connect(m.drive{k}.flange, m.body{dr['body']}.flange_{dr['side']})")
    lines += ["    return m", "", "",
              f"NET = {net!r}", "",
              'if __name__ == "__main__":',
              f"    res = simulate(build(), stop_time={STOP!r}, interval={INTERVAL!r}, "
              f"rtol={RTOL!r}, atol={ATOL!r})",
              '    print("events:", len(res.events))']
    return "\n".join(lines) + "\n"


def build_model(source):
    """Execute the script's definitions and return its model."""
    namespace = {"__name__": "hybrid_network_script"}
    exec(compile(source, "<hybrid network>", "exec"), namespace)
    return namespace["build"]()


# -- energy bookkeeping ---------------------------------------------------------------------

def _pieces(t):
    """Index ranges of the event-free pieces of an output (split where t repeats)."""
    cuts = np.flatnonzero(np.diff(t) <= 0) + 1
    edges = np.concatenate([[0], cuts, [len(t)]])
    return [(lo, hi) for lo, hi in zip(edges[:-1], edges[1:])]


def cumulative_integral(t, y):
    """Running integral of y over the output, composite Simpson on each event-free piece
    (nothing across the zero-length steps at events)."""
    out = np.zeros_like(y, dtype=float)
    total = 0.0
    for lo, hi in _pieces(t):
        out[lo] = total
        if hi - lo >= 3:
            part = scipy.integrate.cumulative_simpson(y[lo:hi], x=t[lo:hi], initial=0.0)
        elif hi - lo == 2:
            part = np.array([0.0, 0.5 * (y[lo] + y[lo + 1]) * (t[lo + 1] - t[lo])])
        else:
            part = np.zeros(1)
        out[lo:hi] = total + part
        total = out[hi - 1]
    return out


def _kinetic(net, res):
    T = np.zeros_like(res.time)
    for i, b in enumerate(net["bodies"]):
        if b["kind"] == "inertia":
            T = T + 0.5 * b["J"] * res[f"body{i}.w"] ** 2
        else:
            T = T + 0.5 * b["m"] * res[f"body{i}.v"] ** 2
    return T


def _potential(net, res):
    U = np.zeros_like(res.time)
    for k, el in enumerate(net["elements"]):
        kind, name = el["kind"], f"element{k}"
        if kind not in ("spring", "spring_damper", "elasto_backlash", "elasto_gap"):
            continue
        rel = res[f"{name}.phi_rel" if el["domain"] == "R" else f"{name}.s_rel"]
        if kind in ("spring", "spring_damper"):
            U = U + 0.5 * el["c"] * (rel - el["rel0"]) ** 2
        elif kind == "elasto_backlash":
            x, b_max = rel - el["rel0"], el["gap"] / 2
            if el["gap"] <= 1e-10:          # rot.hybrid.B_EPS: a plain spring-damper
                contact = x
            else:
                contact = np.where(x > b_max, x - b_max, np.where(x < -b_max, x + b_max, 0.0))
            U = U + 0.5 * el["c"] * contact ** 2
        elif kind == "elasto_gap":
            x = np.minimum(rel - el["rel0"], 0.0)   # s_ref = 1: f_c = -c |x|^n
            U = U + el["c"] * np.abs(x) ** (el["n"] + 1) / (el["n"] + 1)
    return U


def _source_power(net, res):
    P = np.zeros_like(res.time)
    for k, dr in enumerate(net["drives"]):
        body = net["bodies"][dr["body"]]
        if DOMAIN[body["kind"]] == "R":
            P = P + res[f"drive{k}.tau"] * res[f"body{dr['body']}.w"]
        else:
            P = P + res[f"drive{k}.f"] * res[f"body{dr['body']}.v"]
    return P


def _loss_names(net):
    """(name, is friction) of every lossPower variable of the network."""
    names = [(f"element{k}.lossPower", el["kind"] in FRICTION)
             for k, el in enumerate(net["elements"]) if el["kind"] in LOSSY]
    names += [(f"body{i}.lossPower", True) for i, b in enumerate(net["bodies"])
              if b["kind"] == "stop_mass"]
    names += [(f"tie{k}.lossPower", True) for k, t in enumerate(net["ties"])
              if t["kind"] == "lossy_gear"]
    return names


def energy_report(net, res):
    """The terms of the energy balance along a result, and the friction checks' data."""
    t = res.time
    T, U = _kinetic(net, res), _potential(net, res)
    E = T + U
    W = cumulative_integral(t, _source_power(net, res))
    D = np.zeros_like(t)
    min_loss = {}
    for name, friction in _loss_names(net):
        D = D + cumulative_integral(t, res[name])
        k = int(np.argmin(res[name]))
        min_loss[name] = (float(res[name][k]), friction, float(t[k]))
    # Impacts: the drop of T + U across an event instant at which the velocity of a mass
    # with stops was re-initialized.
    stop_masses = [i for i, b in enumerate(net["bodies"]) if b["kind"] == "stop_mass"]
    jumps = np.zeros_like(t)
    impacts = []
    for k in np.flatnonzero(np.diff(t) == 0):
        if any(res[f"body{i}.v"][k + 1] != res[f"body{i}.v"][k] for i in stop_masses):
            jumps[k + 1] = E[k] - E[k + 1]
            impacts.append((float(t[k]), float(E[k] - E[k + 1])))
    D_impact = np.cumsum(jumps)
    residual = W - (E - E[0]) - D - D_impact
    # The terms of W(t) = T(t) - T(0) + U(t) - U(0) + D(t) + D_impact(t).
    terms = np.vstack([np.abs(W), np.full_like(t, T[0]), T, np.full_like(t, U[0]), U,
                       np.abs(D), np.abs(D_impact)])
    end_scale = float(terms[:, -1].max())
    running_scale = np.maximum.accumulate(terms.max(axis=0))
    worst = int(np.argmax(np.abs(residual) / (BALANCE_TOL * running_scale + ENERGY_FLOOR)))
    return {
        "W": float(W[-1]), "T0": float(T[0]), "T_end": float(T[-1]), "U0": float(U[0]),
        "U_end": float(U[-1]), "D_loss": float(D[-1]), "D_impact": float(D_impact[-1]),
        "residual": float(residual[-1]), "scale": end_scale,
        "worst_time": float(t[worst]), "worst_residual": float(residual[worst]),
        "worst_scale": float(running_scale[worst]),
        "min_loss": min_loss, "impacts": impacts, "events": len(res.events),
        "points": len(t),
    }


def run_network(source, net):
    """Build and simulate the script's model; the energy report (runs in the child)."""
    from acausal import simulate
    res = simulate(build_model(source), stop_time=STOP, interval=INTERVAL, rtol=RTOL,
                   atol=ATOL)
    return energy_report(net, res)


# -- the property ---------------------------------------------------------------------------

def _fail(what, source, detail=""):
    pytest.fail(f"{what}\n{detail}\n--- reproduction script ---\n{source}", pytrace=False)


def check_network(net):
    source = network_source(net)
    try:
        report = run_bounded(run_network, source, net, timeout=TIMEOUT)
    except Hang:
        OUTCOMES["Hang"] += 1
        _fail(f"HANG: no result within {TIMEOUT:g} s", source)
    except Crash as exc:
        OUTCOMES["Crash"] += 1
        _fail(f"CRASH: {exc}", source)
    except AcausalError as exc:
        OUTCOMES[type(exc).__name__] += 1
        if not str(exc).strip():
            _fail(f"{type(exc).__name__} without a message", source)
        return
    except Exception as exc:   # anything else is a bug
        OUTCOMES[f"unexpected {type(exc).__name__}"] += 1
        text = "".join(traceback.format_exception(exc))
        _fail(f"UNEXPECTED {type(exc).__name__}: {exc}", source, text)
    OUTCOMES["finished"] += 1
    problems = judge(report)
    if problems:
        terms = ", ".join(f"{k} = {report[k]:.9g}" for k in
                          ("W", "T0", "T_end", "U0", "U_end", "D_loss", "D_impact", "residual"))
        _fail("ENERGY: " + "; ".join(problems), source,
              f"residual = W - (T_end - T0) - (U_end - U0) - D_loss - D_impact; {terms} J "
              f"({report['events']} events)")


def judge(report):
    """What is wrong with a finished run (a list of messages; empty when it is right)."""
    problems = []
    for name, (lowest, friction, when) in report["min_loss"].items():
        if lowest < -LOSS_TOL:
            what = "friction element" if friction else "dissipative element"
            problems.append(f"{name} = {lowest:.3e} W at t = {when:.9g} s < 0: the {what} "
                            "generates energy")
    for when, lost in report["impacts"]:
        if lost < -IMPACT_TOL:
            problems.append(f"the impact at t = {when:.9g} s adds {-lost:.3e} J")
    tol_end = BALANCE_TOL * report["scale"] + ENERGY_FLOOR
    if not abs(report["residual"]) <= tol_end:
        problems.append(f"energy balance at t_end: residual {report['residual']:.3e} J > "
                        f"{tol_end:.3e} J (1e-5 of the largest term {report['scale']:.4g} J)")
    tol_run = BALANCE_TOL * report["worst_scale"] + ENERGY_FLOOR
    if not abs(report["worst_residual"]) <= tol_run:
        problems.append(f"energy balance at t = {report['worst_time']:.9g} s: residual "
                        f"{report['worst_residual']:.3e} J > {tol_run:.3e} J (1e-5 of the "
                        f"largest term so far {report['worst_scale']:.4g} J)")
    return problems


@settings(max_examples=EXAMPLES, deadline=None, derandomize=IN_CI, database=None,
          print_blob=True,
          phases=[p for p in Phase if p is not Phase.shrink or SHRINK],
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(networks())
def _property(net):
    check_network(net)


def test_random_hybrid_networks_finish_and_conserve_energy():
    OUTCOMES.clear()
    try:
        _property()
    finally:
        print("\nhybrid network runs by outcome (shrinking included):", dict(OUTCOMES))


@settings(max_examples=10, deadline=None, derandomize=True, database=None)
@given(networks())
def test_network_source_rebuilds_the_network(net):
    """The printed script is the model that runs: its NET literal is the drawn network."""
    source = network_source(net)
    namespace = {"__name__": "check"}
    exec(compile(source, "<hybrid network>", "exec"), namespace)
    assert namespace["NET"] == net
