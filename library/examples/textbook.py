"""The systems of the textbook chapter "Mechanical Systems" (../shared/seed), as models.

Each builder returns a :class:`~acausal.Model` with an ``experiment``
(:class:`~library.examples.experiment.Experiment`) long enough to show the behaviour the
chapter derives. Positions are measured from the equilibrium (unstretched springs, fixed
points at 0, masses of length 0), so ``mass.s`` is the chapter's ``x``.

==  ===================================  ===========================================
#   chapter system                       builder
==  ===================================  ===========================================
1   mass-spring-damper (Fig. 3-16)       :func:`damped_oscillator`
2   undamped mass-spring (Fig. 3-11)     :func:`undamped_oscillator`
3   rotor in viscous bearings (3-13)     :func:`rotor_in_bearings`
4   springs in parallel (Fig. 3-9)       :func:`parallel_springs`
5   springs in series (Fig. 3-10)        :func:`series_springs`
6   cylinder rolling (Fig. 3-7)          :func:`rolling_cylinder`
7   torsional spring (Fig. 3-2)          :func:`torsional_spring`
8   energy (Sect. 3.4)                   :func:`stored_energy` on any of the above
9   nonlinear spring, square-law         :func:`hardening_spring_oscillator`,
    friction (Figs. 3-3, 3-5)            :func:`square_law_coasting`
==  ===================================  ===========================================

The rotational builders import :mod:`library.rotational` and :mod:`library.conversion` when
called, so the translational ones work on their own.
"""

import math

import casadi as ca

from acausal import Model, Parameter, Variable, connect
from library import translational as tr
from library.translational.interfaces import PartialCompliant, PartialCompliantWithRelativeStates

from .experiment import with_experiment

__all__ = [
    "damped_oscillator", "undamped_oscillator", "rotor_in_bearings", "parallel_springs",
    "series_springs", "rolling_cylinder", "torsional_spring", "hardening_spring_oscillator",
    "square_law_coasting", "stored_energy", "HardeningSpring", "SquareLawDamper",
]


def damped_oscillator(m=0.1, b=0.4, k=4.0, x0=0.1, v0=0.0):
    """Mass-spring-damper of Fig. 3-16: ``m x'' + b x' + k x = 0``.

    With the chapter's m = 0.1 kg, b = 0.4 N.s/m, k = 4 N/m the poles are -2 ± 6j and
    ``x(t) = x0 e^(-2t) (cos 6t + sin(6t)/3)`` for ``v0 = 0``.

    Parameters
    ----------
    m : float
        Mass [kg].
    b : float
        Viscous friction coefficient of the damper [N.s/m].
    k : float
        Spring constant [N/m].
    x0, v0 : float
        Initial displacement [m] and velocity [m/s].
    """
    model = Model("damped_oscillator")
    model.fixed = tr.Fixed(s0=0.0)
    model.spring = tr.Spring(c=k)
    model.damper = tr.Damper(d=b)
    model.mass = tr.Mass(m=m, s=x0, v=v0)
    connect(model.fixed.flange, model.spring.flange_a)
    connect(model.spring.flange_b, model.mass.flange_a)
    connect(model.fixed.flange, model.damper.flange_a)
    connect(model.damper.flange_b, model.mass.flange_a)
    return with_experiment(model, stop_time=3.0, interval=1e-3)


def undamped_oscillator(m=1.0, k=4.0, x0=0.1, v0=0.2):
    """Undamped mass-spring of Fig. 3-11: ``x = x0 cos(wn t) + v0/wn sin(wn t)``.

    ``wn = sqrt(k/m)`` [rad/s], period ``2 pi sqrt(m/k)`` [s]. The experiment spans five
    periods.

    Parameters
    ----------
    m : float
        Mass [kg].
    k : float
        Spring constant [N/m].
    x0, v0 : float
        Initial displacement [m] and velocity [m/s].
    """
    model = Model("undamped_oscillator")
    model.fixed = tr.Fixed(s0=0.0)
    model.spring = tr.Spring(c=k)
    model.mass = tr.Mass(m=m, s=x0, v=v0)
    connect(model.fixed.flange, model.spring.flange_a)
    connect(model.spring.flange_b, model.mass.flange_a)
    period = 2 * math.pi * math.sqrt(m / k)
    return with_experiment(model, stop_time=5 * period, interval=period / 200)


def rotor_in_bearings(J=2.0, b=0.5, w0=10.0):
    """Rotor of inertia J in viscous bearings (Fig. 3-13): ``w = w0 e^(-t b/J)``.

    The time constant is ``tau = J/b``; the experiment spans ``5 tau`` with output at
    multiples of ``tau/100`` so that ``w(tau) = 0.368 w0`` and ``w(4 tau) = 0.018 w0`` can be
    read off the grid.

    Parameters
    ----------
    J : float
        Moment of inertia of the rotor [kg.m2].
    b : float
        Viscous friction coefficient of the bearings [N.m.s/rad].
    w0 : float
        Initial angular velocity [rad/s].
    """
    from library import rotational as rot

    model = Model("rotor_in_bearings")
    model.fixed = rot.Fixed(phi0=0.0)
    model.bearing = rot.Damper(d=b)
    model.rotor = rot.Inertia(J=J, phi=0.0, w=w0)
    connect(model.fixed.flange, model.bearing.flange_a)
    connect(model.bearing.flange_b, model.rotor.flange_a)
    tau = J / b
    return with_experiment(model, stop_time=5 * tau, interval=tau / 100)


def parallel_springs(ks=(3.0, 5.0), m=1.0, x0=0.1):
    """Springs side by side on one mass (Fig. 3-9): ``k_eq = sum(ks)``.

    The mass oscillates as ``x0 cos(sqrt(k_eq/m) t)``.

    Parameters
    ----------
    ks : sequence of float
        Spring constants [N/m]; the springs are named ``spring1``, ``spring2``, ...
    m : float
        Mass [kg].
    x0 : float
        Initial displacement [m] (initial velocity 0).
    """
    model = Model("parallel_springs")
    model.fixed = tr.Fixed(s0=0.0)
    model.mass = tr.Mass(m=m, s=x0, v=0.0)
    for i, k in enumerate(ks, start=1):
        spring = model.add(f"spring{i}", tr.Spring(c=k))
        connect(model.fixed.flange, spring.flange_a)
        connect(spring.flange_b, model.mass.flange_a)
    period = 2 * math.pi * math.sqrt(m / sum(ks))
    return with_experiment(model, stop_time=5 * period, interval=period / 200)


def series_springs(ks=(3.0, 6.0), m=1.0, x0=0.1):
    """Springs end to end (Fig. 3-10): ``1/k_eq = sum(1/ks)``.

    The nodes between the springs carry no mass: their positions are algebraic unknowns
    (force equality in each node) that the compiler must solve. The mass oscillates as
    ``x0 cos(sqrt(k_eq/m) t)``.

    Parameters
    ----------
    ks : sequence of float
        Spring constants [N/m], from the fixed point to the mass; named ``spring1``, ...
    m : float
        Mass [kg].
    x0 : float
        Initial displacement [m] (initial velocity 0).
    """
    model = Model("series_springs")
    model.fixed = tr.Fixed(s0=0.0)
    model.mass = tr.Mass(m=m, s=x0, v=0.0)
    previous = model.fixed.flange
    for i, k in enumerate(ks, start=1):
        spring = model.add(f"spring{i}", tr.Spring(c=k))
        connect(previous, spring.flange_a)
        previous = spring.flange_b
    connect(previous, model.mass.flange_a)
    k_eq = 1.0 / sum(1.0 / k for k in ks)
    period = 2 * math.pi * math.sqrt(m / k_eq)
    return with_experiment(model, stop_time=5 * period, interval=period / 200)


def rolling_cylinder(m=2.0, R=0.25, F=3.0):
    """Homogeneous cylinder rolling without slip, pulled at its axle (Fig. 3-7).

    The cylinder is a translating ``mass`` (m) and a rotating ``inertia``
    (``J_c = m R^2 / 2``) tied by an ideal rolling ``wheel``; a constant force F acts at the
    axle. The chapter's result: ``a = F / (m + J_c/R^2) = 2F/(3m)``, the inertia about the
    contact line being ``3/2 m R^2``.

    Parameters
    ----------
    m : float
        Mass of the cylinder [kg].
    R : float
        Radius [m].
    F : float
        Force at the axle [N].
    """
    from library import conversion, rotational as rot

    model = Model("rolling_cylinder")
    model.inertia = rot.Inertia(J=m * R ** 2 / 2, phi=0.0, w=0.0)
    model.wheel = conversion.IdealRollingWheel(radius=R)
    model.mass = tr.Mass(m=m)
    model.force = tr.ConstantForce(f_constant=F)
    connect(model.inertia.flange_b, model.wheel.flangeR)
    connect(model.wheel.flangeT, model.mass.flange_a)
    connect(model.force.flange, model.mass.flange_b)
    return with_experiment(model, stop_time=2.0, interval=1e-2)


def torsional_spring(k=50.0, J1=1.0, J2=3.0, theta1=0.0, theta2=0.1):
    """Torsional spring between two free shafts (Fig. 3-2 b): ``T = k (theta2 - theta1)``.

    Shaft ``inertia1`` is at ``flange_a`` of the ``spring``, ``inertia2`` at its
    ``flange_b``; released from rest, the twist ``theta2 - theta1`` oscillates as
    ``(theta2 - theta1)(0) cos(w t)`` with ``w = sqrt(k (J1 + J2) / (J1 J2))``.

    Parameters
    ----------
    k : float
        Torsional spring constant [N.m/rad].
    J1, J2 : float
        Moments of inertia of the shafts [kg.m2].
    theta1, theta2 : float
        Initial angles [rad] (initial velocities 0).
    """
    from library import rotational as rot

    model = Model("torsional_spring")
    model.inertia1 = rot.Inertia(J=J1, phi=theta1, w=0.0)
    model.spring = rot.Spring(c=k)
    model.inertia2 = rot.Inertia(J=J2, phi=theta2, w=0.0)
    connect(model.inertia1.flange_b, model.spring.flange_a)
    connect(model.spring.flange_b, model.inertia2.flange_a)
    w = math.sqrt(k * (J1 + J2) / (J1 * J2))
    period = 2 * math.pi / w
    return with_experiment(model, stop_time=5 * period, interval=period / 200)


class HardeningSpring(PartialCompliant):
    """Nonlinear spring with a hardening characteristic (Fig. 3-3): ``f = c x + c3 x^3``.

    Parameters
    ----------
    c : float
        Linear spring constant [N/m], >= 0.
    c3 : float
        Cubic coefficient [N/m3], >= 0.

    ``U`` [J] is the stored energy ``c x^2/2 + c3 x^4/4`` with ``x = s_rel``.
    """

    c = Parameter(1.0, unit="N/m", min=0.0, description="Linear spring constant")
    c3 = Parameter(0.0, unit="N/m3", min=0.0, description="Cubic spring coefficient")
    U = Variable(unit="J", description="Potential energy stored in the spring")

    def equations(self):
        x = self.s_rel
        return super().equations() + [
            self.f == self.c * x + self.c3 * x ** 3,
            self.U == self.c * x ** 2 / 2 + self.c3 * x ** 4 / 4,
        ]


class SquareLawDamper(PartialCompliantWithRelativeStates):
    """Square-law friction of a body moving in a fluid (Fig. 3-5): ``f = d v_rel |v_rel|``.

    Parameters
    ----------
    d : float
        Square-law coefficient [N.s2/m2], >= 0.

    ``lossPower`` [W] is the dissipated power ``f v_rel``.
    """

    d = Parameter(1.0, unit="N.s2/m2", min=0.0, description="Square-law friction coefficient")
    lossPower = Variable(unit="W", description="Dissipated power")

    def equations(self):
        return super().equations() + [
            self.f == self.d * self.v_rel * ca.fabs(self.v_rel),
            self.lossPower == self.f * self.v_rel,
        ]


def hardening_spring_oscillator(m=1.0, c=4.0, c3=400.0, x0=0.1):
    """Mass on a :class:`HardeningSpring`; conservative, so ``T + U`` stays constant.

    The stiffer the spring grows with amplitude, the shorter the period: it is below the
    linear ``2 pi sqrt(m/c)`` and falls as ``x0`` grows.

    Parameters
    ----------
    m : float
        Mass [kg].
    c, c3 : float
        Linear [N/m] and cubic [N/m3] spring coefficients.
    x0 : float
        Initial displacement [m] (initial velocity 0).
    """
    model = Model("hardening_spring_oscillator")
    model.fixed = tr.Fixed(s0=0.0)
    model.spring = HardeningSpring(c=c, c3=c3)
    model.mass = tr.Mass(m=m, s=x0, v=0.0)
    connect(model.fixed.flange, model.spring.flange_a)
    connect(model.spring.flange_b, model.mass.flange_a)
    period = 2 * math.pi * math.sqrt(m / c)
    return with_experiment(model, stop_time=3 * period, interval=period / 200)


def square_law_coasting(m=2.0, d=0.5, v0=3.0):
    """A body coasting through a fluid with square-law friction (Fig. 3-5).

    ``m v' = -d v |v|`` gives ``v(t) = v0 / (1 + d v0 t / m)`` and
    ``s(t) = (m/d) ln(1 + d v0 t / m)`` for ``v0 > 0``.

    Parameters
    ----------
    m : float
        Mass [kg].
    d : float
        Square-law coefficient [N.s2/m2].
    v0 : float
        Initial velocity [m/s] (initial position 0).
    """
    model = Model("square_law_coasting")
    model.fixed = tr.Fixed(s0=0.0)
    model.fluid = SquareLawDamper(d=d)
    model.mass = tr.Mass(m=m, s=0.0, v=v0)
    connect(model.fixed.flange, model.fluid.flange_a)
    connect(model.fluid.flange_b, model.mass.flange_a)
    return with_experiment(model, stop_time=10.0, interval=1e-2)


def stored_energy(result, masses=(), springs=(), inertias=()):
    """Kinetic plus potential energy [J] along a result (Sect. 3.4).

    ``T = sum m v^2/2 + sum J w^2/2`` and ``U = sum c (x - x0)^2/2`` over the named linear
    springs, translational (``x = s_rel``, ``x0 = s_rel0``) or rotational (``x = phi_rel``,
    ``x0 = phi_rel0``). Parameters are read from the result, so runs with changed
    parameters are accounted for.

    Parameters
    ----------
    result : acausal.Result
    masses, springs, inertias : sequence of str
        Component names in the model.

    Returns
    -------
    numpy.ndarray
        Energy at every time of ``result``.
    """
    energy = 0.0 * result.time
    for name in masses:
        energy = energy + result[f"{name}.m"] * result[f"{name}.v"] ** 2 / 2
    for name in inertias:
        energy = energy + result[f"{name}.J"] * result[f"{name}.w"] ** 2 / 2
    for name in springs:
        rel = "s_rel" if f"{name}.s_rel" in result else "phi_rel"
        x = result[f"{name}.{rel}"] - result[f"{name}.{rel}0"]
        energy = energy + result[f"{name}.c"] * x ** 2 / 2
    return energy
