"""Native simulation with casadi's SUNDIALS integrators."""

import casadi as ca
import numpy as np

from .component import Component
from .errors import ModelError, ParameterError, SimulationError
from .reduced import ReducedModel, build
from .result import Result

__all__ = ["simulate", "reduced_model"]


def _fingerprint(model):
    comps = conns = 0
    stack = [model]
    while stack:
        c = stack.pop()
        comps += 1
        conns += len(c._connections)
        stack.extend(c.components())
    return comps, conns


def reduced_model(model):
    """The ReducedModel of a model, built once and cached while the model is unchanged."""
    if isinstance(model, ReducedModel):
        return model
    if not isinstance(model, Component):
        raise ModelError(f"expected a Model or ReducedModel, got {model!r}")
    key = _fingerprint(model)
    cached = getattr(model, "_reduced_cache", None)
    if cached is not None and cached[0] == key:
        return cached[1]
    reduced = build(model)
    object.__setattr__(model, "_reduced_cache", (key, reduced))
    return reduced


def _input_expressions(rm, inputs):
    """Each input as an expression of time: a constant or a piecewise-linear table."""
    inputs = dict(inputs or {})
    unknown = set(inputs) - set(rm.input_names)
    if unknown:
        raise ParameterError(f"{sorted(unknown)} are not inputs of {rm.name}; inputs: "
                             f"{', '.join(rm.input_names) or 'none'}")
    exprs = []
    for name in rm.input_names:
        spec = inputs.get(name, 0.0)
        if np.isscalar(spec):
            exprs.append(ca.SX(float(spec)))
        else:
            tt, vv = (np.asarray(a, dtype=float).ravel() for a in spec)
            if len(tt) != len(vv) or len(tt) < 2 or np.any(np.diff(tt) < 0):
                raise ParameterError(f"input {name!r}: give (times, values) of equal length "
                                     ">= 2 with non-decreasing times")
            exprs.append(ca.pw_lin(rm.t, ca.DM(tt), ca.DM(vv)))
    return ca.vertcat(*exprs) if exprs else ca.SX(0, 1)


def simulate(model, stop_time=1.0, interval=None, rtol=1e-6, atol=1e-8, parameters=None,
             start_time=0.0, inputs=None, integrator=None, max_steps=100000):
    """Simulate a model and return a :class:`~acausal.Result`.

    Parameters
    ----------
    model : Model or ReducedModel
    stop_time, start_time : float
        Time horizon [s].
    interval : float, optional
        Output interval [s] (default: 500 intervals over the horizon).
    rtol, atol : float
        Relative and absolute tolerances of the integrator.
    parameters : dict, optional
        Parameter values and fixed start values by hierarchical name, e.g.
        ``{"mass.m": 0.2, "mass.s": 0.1}``. The model is not rebuilt.
    inputs : dict, optional
        Top-level inputs: a constant, or ``(times, values)`` interpolated linearly.
    integrator : str, optional
        casadi integrator plugin (default ``"cvodes"`` for an ODE, ``"idas"`` for a DAE).
    """
    rm = reduced_model(model)
    if not stop_time > start_time:
        raise ParameterError(f"stop_time ({stop_time}) must be greater than start_time "
                             f"({start_time})")
    if interval is None:
        interval = (stop_time - start_time) / 500
    if not interval > 0:
        raise ParameterError(f"interval must be positive, got {interval}")
    p, s = rm.parameter_vector(parameters)
    u_expr = _input_expressions(rm, inputs)
    n = int(round((stop_time - start_time) / interval))
    grid = start_time + interval * np.arange(n + 1)
    if grid[-1] < stop_time - 1e-12 * max(1.0, abs(stop_time)):
        grid = np.append(grid, stop_time)
    grid[-1] = stop_time
    events = [e for e in rm.time_events if start_time < e < stop_time]

    u_fun = ca.Function("u", [rm.t], [u_expr])
    x0, z0 = rm.initial_state(p, s, np.array(u_fun(start_time)).ravel(), start_time)

    ode = ca.substitute(rm.ode, rm.u, u_expr)
    alg = ca.substitute(rm.alg, rm.u, u_expr)
    plugin = integrator or ("cvodes" if rm.is_ode else "idas")
    dae = {"x": rm.x, "p": rm.p, "t": rm.t, "ode": ode}
    if rm.nz:
        dae.update(z=rm.z, alg=alg)
    opts = {"abstol": atol, "reltol": rtol}
    if plugin in ("cvodes", "idas"):
        opts["max_num_steps"] = max_steps

    times, xs, zs = [grid[:1]], [x0[:, None]], [z0[:, None]]
    bounds = [start_time] + events + [stop_time]
    x, z = x0, z0
    for ta, tb in zip(bounds[:-1], bounds[1:]):
        out = grid[(grid > ta + 1e-14) & (grid < tb - 1e-14)]
        out = np.append(out, tb)
        if rm.nx == 0:
            xs.append(np.zeros((0, len(out))))
            zs.append(np.zeros((rm.nz, len(out))))
            times.append(out)
            continue
        try:
            F = ca.integrator("F", plugin, dae, float(ta), out.tolist(), opts)
            sol = F(x0=x, z0=z, p=p)
        except RuntimeError as exc:
            raise SimulationError(
                f"integration of {rm.name} failed between t={ta:g} and t={tb:g} "
                f"({plugin}): {str(exc).splitlines()[-1]}") from None
        X = np.array(sol["xf"]).reshape(rm.nx, len(out))
        Z = np.array(sol["zf"]).reshape(rm.nz, len(out)) if rm.nz else np.zeros((0, len(out)))
        times.append(out)
        xs.append(X)
        zs.append(Z)
        x, z = X[:, -1], Z[:, -1] if rm.nz else z0
    t = np.concatenate(times)
    X = np.concatenate(xs, axis=1)
    Z = np.concatenate(zs, axis=1)
    if not np.all(np.isfinite(X)):
        raise SimulationError(f"{rm.name}: the solution became non-finite")
    vars_fun = ca.Function("vars", [rm.t, rm.x, rm.z, rm.p],
                           [ca.substitute(rm.vars, rm.u, u_expr)])
    values = np.array(vars_fun.map(len(t))(t[None, :], X, Z, np.tile(p[:, None], len(t))))
    params = dict(zip(rm.parameter_names, p))
    return Result(t, rm.names, values.T, info=rm.info, parameters=params, events=events,
                  statistics=rm.statistics)
