"""Random linear mechanical networks against an independent matrix-exponential solution.

Hypothesis draws a network as plain data: translational masses (with length ``L``) and
rotational inertias, fixed points, springs, dampers and spring-dampers between them
(either domain), and ideal gears (inertia to inertia) and ideal rolling wheels (inertia to
mass) that tie bodies together kinematically. The same network is

* built from library components, connected, and simulated (with index reduction through
  the gears and wheels), and
* written here directly as ``M q'' = F(q, q')``: each group of bodies tied by gears/wheels
  (a tree) has one generalized coordinate ``theta``, body coordinates are ``y = T theta +
  c``, and ``T' M T theta'' = T' (-K y - D y' + F0)``; that affine ODE is solved with
  ``scipy.linalg.expm``.

Positions and velocities of every body must agree to 1e-6 of their magnitude.
"""

import numpy as np
import pytest
import scipy.linalg
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from acausal import Model, connect, simulate
from library import conversion
from library import rotational as rot
from library import translational as tr

STOP, INTERVAL = 2.0, 0.02
TOL = 1e-6

reals = st.floats  # shorthand


@st.composite
def networks(draw):
    """A well-posed random network as a dict of lists (see module docstring)."""
    n_t = draw(st.integers(0, 3))
    n_r = draw(st.integers(0 if n_t else 1, 3))
    bodies = []
    for domain, count in (("T", n_t), ("R", n_r)):
        for _ in range(count):
            bodies.append({
                "domain": domain,
                "inertia": draw(reals(0.5, 5.0)),
                "L": draw(reals(0.0, 1.0)) if domain == "T" else 0.0,
                "x0": draw(reals(-1.0, 1.0)),
                "v0": draw(reals(-1.0, 1.0)),
            })
    fixed = []
    for domain in sorted({b["domain"] for b in bodies}):
        for _ in range(draw(st.integers(1, 2))):
            fixed.append({"domain": domain, "pos": draw(reals(-1.0, 1.0))})

    def nodes(domain):
        out = []
        for i, b in enumerate(bodies):
            if b["domain"] == domain:
                out += [("body", i, "a"), ("body", i, "b")]
        out += [("fixed", j, None) for j, f in enumerate(fixed) if f["domain"] == domain]
        return out

    elements = []
    for _ in range(draw(st.integers(1, 6))):
        domain = draw(st.sampled_from(sorted({b["domain"] for b in bodies})))
        candidates = nodes(domain)
        a = draw(st.sampled_from(candidates))
        b = draw(st.sampled_from([n for n in candidates
                                  if n[:2] != a[:2] and not (n[0] == a[0] == "fixed")]))
        kind = draw(st.sampled_from(["spring", "damper", "spring_damper"]))
        elements.append({
            "domain": domain, "kind": kind, "a": a, "b": b,
            "c": draw(reals(1.0, 50.0)), "d": draw(reals(0.1, 3.0)),
            "rel0": draw(reals(-0.5, 0.5)),
        })

    # Kinematic ties: each body may be tied to one earlier body, so the ties form a forest
    # (a cycle would over-constrain the motion).
    ties = []
    for j in range(1, len(bodies)):
        if not draw(st.booleans()):
            continue
        i = draw(st.integers(0, j - 1))
        di, dj = bodies[i]["domain"], bodies[j]["domain"]
        side = draw(st.sampled_from(["a", "b"]))
        if di == dj == "R":
            ratio = draw(st.sampled_from([-1.0, 1.0])) * draw(reals(0.5, 3.0))
            order = (i, j) if draw(st.booleans()) else (j, i)
            ties.append({"kind": "gear", "ratio": ratio, "a": order[0], "b": order[1]})
        elif {di, dj} == {"R", "T"}:
            r_body, t_body = (i, j) if di == "R" else (j, i)
            ties.append({"kind": "wheel", "radius": draw(reals(0.2, 2.0)), "a": r_body,
                         "b": t_body, "side": side})
    return {"bodies": bodies, "fixed": fixed, "elements": elements, "ties": ties}


def _offset(body, side):
    """Flange position relative to the body's centre (translational flange_a/b at -/+ L/2)."""
    return (-0.5 if side == "a" else 0.5) * body["L"]


def _trees(net):
    """Root of each body's tie tree, and y = T theta + c (coefficient, offset) per body."""
    bodies, ties = net["bodies"], net["ties"]
    n = len(bodies)
    adj = {i: [] for i in range(n)}
    for t in ties:
        # pos(a-point) = r * pos(b-point), pos = y + offset
        if t["kind"] == "gear":
            r, oa, ob = t["ratio"], 0.0, 0.0
        else:
            r, oa, ob = 1.0 / t["radius"], 0.0, _offset(bodies[t["b"]], t["side"])
        adj[t["a"]].append((t["b"], r, oa, ob, "a"))
        adj[t["b"]].append((t["a"], r, oa, ob, "b"))
    roots, coef, off, coord = [], np.zeros(n), np.zeros(n), np.full(n, -1)
    for start in range(n):
        if coord[start] >= 0:
            continue
        k = len(roots)
        roots.append(start)
        coord[start], coef[start], off[start] = k, 1.0, 0.0
        stack = [start]
        while stack:
            i = stack.pop()
            for j, r, oa, ob, role in adj[i]:
                if coord[j] >= 0:
                    continue
                if role == "a":   # i is the a-body: y_i + oa = r (y_j + ob)
                    coef[j], off[j] = coef[i] / r, (off[i] + oa) / r - ob
                else:             # i is the b-body: y_j + oa = r (y_i + ob)
                    coef[j], off[j] = r * coef[i], r * (off[i] + ob) - oa
                coord[j] = k
                stack.append(j)
    T = np.zeros((n, len(roots)))
    T[np.arange(n), coord] = coef
    return roots, T, off


def reference_solution(net, times):
    """Body positions and velocities (n_bodies x len(times)) from expm of the affine ODE."""
    bodies, fixed = net["bodies"], net["fixed"]
    n = len(bodies)
    roots, T, c = _trees(net)
    M = np.diag([b["inertia"] for b in bodies])
    K, D, F0 = np.zeros((n, n)), np.zeros((n, n)), np.zeros(n)
    for el in net["elements"]:
        e, const = np.zeros(n), 0.0
        for node, sign in ((el["b"], 1.0), (el["a"], -1.0)):
            kind, idx, side = node
            if kind == "fixed":
                const += sign * fixed[idx]["pos"]
            else:
                e[idx] += sign
                const += sign * _offset(bodies[idx], side)
        c_el = 0.0 if el["kind"] == "damper" else el["c"]
        d_el = 0.0 if el["kind"] == "spring" else el["d"]
        # f = c (e.y + const - rel0) + d e.y'; flange_b takes -f, flange_a +f.
        K += c_el * np.outer(e, e)
        D += d_el * np.outer(e, e)
        F0 -= e * c_el * (const - (el["rel0"] if c_el else 0.0))
    m = len(roots)
    Meff = T.T @ M @ T
    Minv = np.linalg.inv(Meff)
    A = np.zeros((2 * m + 1, 2 * m + 1))
    A[:m, m:2 * m] = np.eye(m)
    A[m:2 * m, :m] = -Minv @ T.T @ K @ T
    A[m:2 * m, m:2 * m] = -Minv @ T.T @ D @ T
    A[m:2 * m, -1] = Minv @ T.T @ (F0 - K @ c)
    x0 = np.concatenate([[bodies[r]["x0"] for r in roots], [bodies[r]["v0"] for r in roots],
                         [1.0]])
    dt = times[1] - times[0]
    step = scipy.linalg.expm(A * dt)
    states = [x0]
    for _ in times[1:]:
        states.append(step @ states[-1])
    X = np.array(states).T
    return T @ X[:m] + c[:, None], T @ X[m:2 * m]


def build_model(net):
    """The network from library components; bodies are body0, body1, ..."""
    model = Model("network")
    roots = set(_trees(net)[0])
    flanges = []
    for i, b in enumerate(net["bodies"]):
        fixed_start = i in roots
        if b["domain"] == "T":
            kw = {"s": b["x0"], "v": b["v0"]} if fixed_start else {}
            body = model.add(f"body{i}", tr.Mass(m=b["inertia"], L=b["L"], **kw))
        else:
            kw = {"phi": b["x0"], "w": b["v0"]} if fixed_start else {}
            body = model.add(f"body{i}", rot.Inertia(J=b["inertia"], **kw))
        flanges.append({"a": body.flange_a, "b": body.flange_b})
    fixed = []
    for j, f in enumerate(net["fixed"]):
        comp = (tr.Fixed(s0=f["pos"]) if f["domain"] == "T" else rot.Fixed(phi0=f["pos"]))
        fixed.append(model.add(f"fixed{j}", comp).flange)

    def flange(node):
        kind, idx, side = node
        return fixed[idx] if kind == "fixed" else flanges[idx][side]

    for k, el in enumerate(net["elements"]):
        lib = tr if el["domain"] == "T" else rot
        rel0 = "s_rel0" if el["domain"] == "T" else "phi_rel0"
        if el["kind"] == "spring":
            comp = lib.Spring(c=el["c"], **{rel0: el["rel0"]})
        elif el["kind"] == "damper":
            comp = lib.Damper(d=el["d"])
        else:
            comp = lib.SpringDamper(c=el["c"], d=el["d"], **{rel0: el["rel0"]})
        comp = model.add(f"element{k}", comp)
        connect(flange(el["a"]), comp.flange_a)
        connect(comp.flange_b, flange(el["b"]))
    for k, t in enumerate(net["ties"]):
        if t["kind"] == "gear":
            gear = model.add(f"tie{k}", rot.IdealGear(ratio=t["ratio"]))
            connect(flanges[t["a"]]["b"], gear.flange_a)
            connect(gear.flange_b, flanges[t["b"]]["a"])
        else:
            wheel = model.add(f"tie{k}", conversion.IdealRollingWheel(radius=t["radius"]))
            connect(flanges[t["a"]]["b"], wheel.flangeR)
            connect(wheel.flangeT, flanges[t["b"]][t["side"]])
    return model


def _check(net):
    times = np.linspace(0.0, STOP, int(round(STOP / INTERVAL)) + 1)
    pos, vel = reference_solution(net, times)
    res = simulate(build_model(net), stop_time=STOP, interval=INTERVAL, rtol=1e-10,
                   atol=1e-12)
    assert np.allclose(res.time, times, rtol=0, atol=1e-12)
    scale = max(1.0, float(np.max(np.abs(pos))), float(np.max(np.abs(vel))))
    for i, b in enumerate(net["bodies"]):
        p, v = ("s", "v") if b["domain"] == "T" else ("phi", "w")
        err_p = np.max(np.abs(res[f"body{i}.{p}"] - pos[i]))
        err_v = np.max(np.abs(res[f"body{i}.{v}"] - vel[i]))
        assert err_p <= TOL * scale, f"body{i}.{p}: error {err_p:.3g} (scale {scale:.3g})"
        assert err_v <= TOL * scale, f"body{i}.{v}: error {err_v:.3g} (scale {scale:.3g})"


@settings(max_examples=60, derandomize=True, deadline=None, database=None,
          suppress_health_check=[HealthCheck.too_slow])
@given(networks())
def test_random_network_matches_matrix_exponential(net):
    _check(net)


@pytest.mark.parametrize("ties", [
    [{"kind": "gear", "ratio": -2.5, "a": 0, "b": 1}],
    [{"kind": "wheel", "radius": 0.4, "a": 1, "b": 0, "side": "b"}],
])
def test_tied_bodies(ties):
    """Fixed cases: a gear pair and a wheel on a mass, each with springs to ground."""
    domains = ["R", "R"] if ties[0]["kind"] == "gear" else ["T", "R"]
    bodies = [{"domain": d, "inertia": 1.0 + i, "L": 0.3 * (d == "T"), "x0": 0.2 * (1 - i),
               "v0": 0.1} for i, d in enumerate(domains)]
    ground = sorted(set(domains))
    fixed = [{"domain": d, "pos": 0.1} for d in ground]
    elements = [
        {"domain": domains[0], "kind": "spring_damper", "a": ("fixed", ground.index(domains[0]), None),
         "b": ("body", 0, "a"), "c": 20.0, "d": 0.5, "rel0": 0.05},
        {"domain": domains[1], "kind": "spring", "a": ("body", 1, "b"),
         "b": ("fixed", ground.index(domains[1]), None), "c": 7.0, "d": 0.0, "rel0": -0.1},
    ]
    _check({"bodies": bodies, "fixed": fixed, "elements": elements, "ties": ties})
