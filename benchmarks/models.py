"""Scalable test models shared by the benchmarks: chains and 2-D lattices of masses."""

from acausal import Component, Model, Parameter, StateSelect, connect
from library import rotational as rot, translational as tr
from library.translational.interfaces import Flange

__all__ = ["chain", "lattice", "rotational_lattice", "strut_chain"]


def chain(n, c=1e3, d=1.0, m=1.0, state_select=StateSelect.prefer, force=None):
    """n masses in a row, each linked to its left neighbour (the first to a wall) by a
    spring and a damper in parallel; the first mass starts displaced.

    ``state_select`` is the dampers' MSL ``stateSelect``: ``prefer`` (MSL's default) keeps
    their elongations as states, ``avoid`` the masses' positions. ``force`` [N], if given,
    pulls the last mass (a ``ConstantForce``, named ``force``)."""
    model = Model(f"chain{n}")
    model.fixed = tr.Fixed()
    left = model.fixed.flange
    for i in range(n):
        mass = model.add(f"mass{i}", tr.Mass(m=m, s=0.01 if i == 0 else 0.0, v=0.0))
        spring = model.add(f"spring{i}", tr.Spring(c=c))
        damper = model.add(f"damper{i}", tr.Damper(d=d, state_select=state_select))
        connect(left, spring.flange_a)
        connect(left, damper.flange_a)
        connect(spring.flange_b, mass.flange_a)
        connect(damper.flange_b, mass.flange_a)
        left = mass.flange_b
    if force is not None:
        model.force = tr.ConstantForce(f_constant=force)
        connect(model.force.flange, left)
    return model


def lattice(nx, ny, c=1e3, d=1.0, m=1.0, state_select=StateSelect.prefer):
    """nx*ny masses on a grid; each linked to its right and upper neighbour by a
    spring-damper, the left column to a wall (1-D motion, 2-D topology).

    ``state_select`` is the links' MSL ``stateSelect``: ``prefer`` (MSL's default) keeps a
    spanning tree of relative positions as states, ``avoid`` the masses' positions."""
    model = Model(f"lattice{nx}x{ny}")
    model.fixed = tr.Fixed()
    masses = {}
    for i in range(nx):
        for j in range(ny):
            masses[i, j] = model.add(f"mass_{i}_{j}", tr.Mass(
                m=m, s=0.01 if (i, j) == (0, 0) else 0.0, v=0.0))
    k = 0
    for (i, j), mass in masses.items():
        neighbours = [masses[i - 1, j].flange_b if i > 0 else model.fixed.flange]
        if j > 0:
            neighbours.append(masses[i, j - 1].flange_b)
        for flange in neighbours:
            link = model.add(f"link{k}", tr.SpringDamper(c=c, d=d, state_select=state_select))
            k += 1
            connect(flange, link.flange_a)
            connect(link.flange_b, mass.flange_a)
    return model


def rotational_lattice(nx, ny, c=1e3, d=1.0, J=1.0):
    """:func:`lattice` in the rotational domain: nx*ny inertias on a grid, each linked to
    its right and upper neighbour by a rotational spring-damper, the left column to the
    housing; the inertia (0, 0) starts turned by 0.01 rad."""
    model = Model(f"rotational_lattice{nx}x{ny}")
    model.fixed = rot.Fixed()
    inertias = {}
    for i in range(nx):
        for j in range(ny):
            inertias[i, j] = model.add(f"inertia_{i}_{j}", rot.Inertia(
                J=J, phi=0.01 if (i, j) == (0, 0) else 0.0, w=0.0))
    k = 0
    for (i, j), inertia in inertias.items():
        neighbours = [inertias[i - 1, j].flange_b if i > 0 else model.fixed.flange]
        if j > 0:
            neighbours.append(inertias[i, j - 1].flange_b)
        for flange in neighbours:
            link = model.add(f"link{k}", rot.SpringDamper(c=c, d=d))
            k += 1
            connect(flange, link.flange_a)
            connect(link.flange_b, inertia.flange_a)
    return model


class Strut(Component):
    """A spring and a damper in parallel whose constants are bound to the strut's own
    parameters (Modelica's ``Spring spring(c=c)``)."""

    c = Parameter(1e3, unit="N/m", min=0.0, description="Stiffness of the strut")
    d = Parameter(1.0, unit="N.s/m", min=0.0, description="Damping of the strut")

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.flange_a = Flange("Left side")
        self.flange_b = Flange("Right side")
        self.spring = tr.Spring(c=self.c)
        self.damper = tr.Damper(d=self.d)
        for element in (self.spring, self.damper):
            connect(self.flange_a, element.flange_a)
            connect(element.flange_b, self.flange_b)


def strut_chain(n, c=1e3, d=1.0, m=1.0):
    """The chain of :func:`chain` built from n composite struts with bound parameters: the
    same equations, one level deeper, with each strut's c and d the runs' parameters."""
    model = Model(f"struts{n}")
    model.fixed = tr.Fixed()
    left = model.fixed.flange
    for i in range(n):
        mass = model.add(f"mass{i}", tr.Mass(m=m, s=0.01 if i == 0 else 0.0, v=0.0))
        strut = model.add(f"strut{i}", Strut(c=c, d=d))
        connect(left, strut.flange_a)
        connect(strut.flange_b, mass.flange_a)
        left = mass.flange_b
    return model
