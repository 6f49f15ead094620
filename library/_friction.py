"""Shared machinery of the Coulomb friction elements of both mechanical domains.

MSL writes the same mode machine twice (``Translational.Interfaces.PartialFriction`` and
``Rotational.Interfaces.PartialFriction``), differing only in names (``v_relfric`` /
``w_relfric``, ``f0`` / ``tau0``). The domain partials declare the variables under MSL's
names and build their equations with :func:`mode_machine`; the sliding characteristics are
tables interpolated with :func:`interpolate`.

The mode machine keeps the structure of the equations fixed across modes (the "path
parameter" ``sa`` formulation of Otter, Elmqvist and Mattsson, 1999): in every mode the
unknowns ``a_relfric``, ``sa`` and the friction force form one linear block whose
coefficients depend on the held mode variables.
"""

import casadi as ca
import numpy as np

from acausal import initial, pre
from acausal.errors import ParameterError

__all__ = ["UNKNOWN", "FREE", "FORWARD", "STUCK", "BACKWARD", "friction_table",
           "interpolate", "mode_machine", "sliding_value"]

#: Values of ``mode`` (MSL's constants of PartialFriction).
UNKNOWN, FREE, FORWARD, STUCK, BACKWARD = 3, 2, 1, 0, -1


def friction_table(table, what):
    """Check and return a characteristic ``[[x, y], ...]`` as an (n, 2) float array.

    Parameters
    ----------
    table : array_like
        Rows ``[velocity, value]``, velocities strictly increasing (MSL ``[:, 2]`` tables).
    what : str
        Name used in error messages, e.g. ``"Brake.mu_pos"``.
    """
    arr = np.atleast_2d(np.asarray(table, dtype=float))
    if arr.ndim != 2 or arr.shape[1] != 2 or arr.shape[0] < 1:
        raise ParameterError(f"{what} must be a table of rows [x, y], got shape "
                             f"{np.shape(table)}")
    if not np.all(np.isfinite(arr)):
        raise ParameterError(f"{what} must be finite")
    if np.any(np.diff(arr[:, 0]) <= 0):
        raise ParameterError(f"{what}: the first column must be strictly increasing, got "
                             f"{arr[:, 0].tolist()}")
    return arr


def interpolate(table, x):
    """Linear interpolation in ``table`` (from :func:`friction_table`) at ``x``.

    Outside the table the first or last segment is extrapolated (MSL
    ``Vectors.interpolate`` and ``Extrapolation.LastTwoPoints``); a one-row table is
    constant. A float ``x`` gives a float.
    """
    if table.shape[0] == 1:
        return float(table[0, 1])
    if isinstance(x, (int, float)):
        return float(np.interp(x, table[:, 0], table[:, 1])
                     if table[0, 0] <= x <= table[-1, 0]
                     else _extrapolate(table, x))
    return ca.pw_lin(x, ca.DM(table[:, 0]), ca.DM(table[:, 1]))


def _extrapolate(table, x):
    (x0, y0), (x1, y1) = (table[:2] if x < table[0, 0] else table[-2:])
    return y0 + (y1 - y0) * (x - x0) / (x1 - x0)


def sliding_value(comp, table, v):
    """Sliding characteristic ``table`` continued point-symmetrically to negative velocity.

    MSL's choice of branch: the positive one while starting or sliding forward, the
    negative one otherwise, so the value does not switch with the sign of a velocity that
    is still ~0 at the start of sliding.
    """
    forward = ca.logic_or(comp.startForward, ca.logic_and(
        ca.logic_not(comp.startBackward), pre(comp.mode) == FORWARD))
    return ca.if_else(forward, interpolate(table, v), -interpolate(table, -v))


def mode_machine(comp, v, a, f0, f0_max, small, unit_f, unit_a, forward_ok=None,
                 backward_ok=None):
    """The equations of MSL's PartialFriction for the component ``comp``.

    ``comp`` declares the Discrete variables ``mode``, ``startForward``, ``startBackward``,
    ``locked``, ``free`` and the path parameter ``sa``; the other arguments are its
    expressions for the relative velocity and acceleration, the friction force (torque) at
    zero velocity when sliding (``f0``) and locked (``f0_max``), the velocity above which a
    reversed element restarts sliding (``small``: MSL ``v_small``/``w_small``), and the
    unit constants that make ``sa`` dimensionless. ``forward_ok``/``backward_ok`` are held
    conditions that must hold for sliding in that direction (the hard stops of
    MassWithStopAndFriction); by default always true.

    Returns
    -------
    list
        Five equations: startForward, startBackward, locked, a (the path-parameter law)
        and mode.
    """
    forward_ok = ca.SX(1) if forward_ok is None else forward_ok
    backward_ok = ca.SX(1) if backward_ok is None else backward_ok
    and_, or_, not_ = ca.logic_and, ca.logic_or, ca.logic_not
    sa, pm = comp.sa, pre(comp.mode)
    was_stuck, was_forward, was_backward = pm == STUCK, pm == FORWARD, pm == BACKWARD
    moving_forward = comp.event(v > 0)
    moving_backward = comp.event(v < 0)
    start_forward = or_(or_(
        and_(was_stuck, and_(forward_ok, or_(
            comp.event(sa > f0_max / unit_f),
            and_(pre(comp.startForward), comp.event(sa > f0 / unit_f))))),
        and_(was_backward, comp.event(v > small))),
        and_(initial, moving_forward))
    start_backward = or_(or_(
        and_(was_stuck, and_(backward_ok, or_(
            comp.event(sa < -f0_max / unit_f),
            and_(pre(comp.startBackward), comp.event(sa < -f0 / unit_f))))),
        and_(was_forward, comp.event(v < -small))),
        and_(initial, moving_backward))
    sliding = or_(or_(was_forward, comp.startForward), or_(was_backward, comp.startBackward))
    push = f0_max / unit_f
    law = ca.if_else(comp.locked, 0, ca.if_else(
        comp.free, sa, ca.if_else(
            comp.startForward, sa - push, ca.if_else(
                comp.startBackward, sa + push, ca.if_else(was_forward, sa - push, sa + push)))))
    was_free = pm == FREE
    mode = ca.if_else(
        comp.free, FREE, ca.if_else(
            and_(and_(or_(or_(was_forward, was_free), comp.startForward), moving_forward),
                 forward_ok), FORWARD, ca.if_else(
                and_(and_(or_(or_(was_backward, was_free), comp.startBackward),
                          moving_backward), backward_ok), BACKWARD, STUCK)))
    return [
        comp.startForward == start_forward,
        comp.startBackward == start_backward,
        comp.locked == and_(not_(comp.free), not_(sliding)),
        a / unit_a == law,
        comp.mode == mode,
    ]
