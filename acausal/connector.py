"""Connectors: the ports through which components are connected.

An acausal connector declares potential and flow variables::

    class Flange(Connector):
        s = Potential(unit="m", description="Absolute position of flange")
        f = Flow(unit="N", description="Cut force directed into flange")

Causal signal connectors (:class:`RealInput`, :class:`RealOutput`) carry one value and stand
for it in equations: ``force.f`` can be used directly in an expression, as in Modelica.
:class:`BooleanInput` and :class:`BooleanOutput` carry a Boolean as 0 (false) or 1 (true);
they connect to each other only, never to a Real signal (Modelica's connector types).
"""

import casadi as ca

from .errors import ModelError
from .variable import Quantity, Variable, declarations_of

__all__ = ["Connector", "RealInput", "RealOutput", "BooleanInput", "BooleanOutput"]


class Connector:
    """Base class of connectors. Subclasses declare Potential and Flow variables."""

    #: "input"/"output" for causal signal connectors, None for acausal ones.
    causality = None

    def __init__(self, description=""):
        self.description = description
        self._owner = None
        self._name = None
        self._quantities = {}
        for name, decl in declarations_of(type(self)).items():
            q = Quantity(self, name, decl, kind=self._quantity_kind(decl))
            self._quantities[name] = q
            object.__setattr__(self, name, q.sym)

    @classmethod
    def declarations(cls):
        """Declared quantities by name, base classes first."""
        return dict(declarations_of(cls))

    def _quantity_kind(self, decl):
        return decl.kind

    @classmethod
    def signature(cls):
        """What must agree for two connectors to be connectable."""
        return tuple((n, d.kind, d.unit) for n, d in declarations_of(cls).items())

    @property
    def owner(self):
        """The component that has this connector (None before it is added to one)."""
        return self._owner

    @property
    def name(self):
        """The name under which the owner holds it (None before it is added)."""
        return self._name

    def attach(self, owner, name):
        """Record that ``owner`` holds this connector as ``name``
        (:meth:`Component.add <acausal.Component.add>` calls it)."""
        if self._owner is not None:
            raise ModelError(f"{self!r} is already part of {self._owner!r}")
        self._owner, self._name = owner, name

    @property
    def path(self):
        if self._owner is None:
            return self._name or type(self).__name__
        prefix = self._owner.path
        return f"{prefix}.{self._name}" if prefix else self._name

    def quantities(self):
        """The declared variables of this connector, in declaration order."""
        return list(self._quantities.values())

    def variable(self, name):
        """The declared variable ``name`` of this connector (a :class:`Quantity`), or None."""
        return self._quantities.get(name)

    def __repr__(self):
        return f"<{type(self).__name__} {self.path}>"


class _Signal(Connector):
    """A causal connector carrying one real signal; usable as an expression."""

    signal = Variable(description="Signal value")

    def __init__(self, description="", unit="1"):
        super().__init__(description)
        self.unit = unit

    def _quantity_kind(self, decl):
        return "signal"

    @property
    def quantity(self):
        return self._quantities["signal"]

    def __SX__(self):
        return self.quantity.sym

    # Arithmetic delegates to the symbol so that `force.f` reads like a Real in equations.
    def __add__(self, o): return self.__SX__() + o
    def __radd__(self, o): return o + self.__SX__()
    def __sub__(self, o): return self.__SX__() - o
    def __rsub__(self, o): return o - self.__SX__()
    def __mul__(self, o): return self.__SX__() * o
    def __rmul__(self, o): return o * self.__SX__()
    def __truediv__(self, o): return self.__SX__() / o
    def __rtruediv__(self, o): return o / self.__SX__()
    def __pow__(self, o): return self.__SX__() ** o
    def __rpow__(self, o): return o ** self.__SX__()
    def __lt__(self, o): return self.__SX__() < o
    def __le__(self, o): return self.__SX__() <= o
    def __gt__(self, o): return self.__SX__() > o
    def __ge__(self, o): return self.__SX__() >= o
    def __neg__(self): return -self.__SX__()
    def __pos__(self): return self.__SX__()
    def __abs__(self): return ca.fabs(self.__SX__())

    def __eq__(self, o):
        return self.__SX__() == o

    def __hash__(self):
        return id(self)

    @classmethod
    def signature(cls):
        return (("signal", "signal", None),)


class RealInput(_Signal):
    """Causal input of a block (Modelica.Blocks.Interfaces.RealInput)."""

    causality = "input"


class RealOutput(_Signal):
    """Causal output of a block (Modelica.Blocks.Interfaces.RealOutput)."""

    causality = "output"


class _BooleanSignal(_Signal):
    """A causal connector carrying a Boolean: the value 0 (false) or 1 (true)."""

    def __init__(self, description=""):
        super().__init__(description, unit="1")

    @classmethod
    def signature(cls):
        # Differs from a Real signal's, so connect() refuses a Boolean-to-Real connection.
        return (("signal", "boolean", None),)


class BooleanInput(_BooleanSignal):
    """Causal Boolean input of a block (Modelica.Blocks.Interfaces.BooleanInput)."""

    causality = "input"


class BooleanOutput(_BooleanSignal):
    """Causal Boolean output of a block (Modelica.Blocks.Interfaces.BooleanOutput)."""

    causality = "output"
