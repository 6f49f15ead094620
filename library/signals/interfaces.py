"""Partial blocks of the signal library (MSL Modelica.Blocks.Interfaces): one output ``y``,
inputs ``u`` or ``u1``, ``u2``; the Boolean variants carry
:class:`~acausal.BooleanInput`/:class:`~acausal.BooleanOutput` connectors, which connect to
Boolean connectors only.
"""

from acausal import BooleanInput, BooleanOutput, Component, Parameter, RealInput, RealOutput
from acausal.errors import ParameterError

__all__ = [
    "SO", "SignalSource", "SISO", "SI2SO",
    "PartialBooleanSource", "PartialBooleanSISO", "PartialBooleanSI2SO",
    "PartialBooleanThresholdComparison", "PartialBooleanComparison",
]


class SO(Component):
    """Block with one output signal ``y``."""

    #: Dimensionless parameters (offset, height, k, ...) take the unit of the signal.
    unit_generic = True

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.y = RealOutput("Connector of Real output signal")

    def _value(self, name):
        """Current numeric value of one of this block's parameters."""
        return self.quantity(name).value

    def _limits(self, lower, upper):
        """MSL's default lower limit ``lower = -upper`` (a binding: it follows the upper
        one) when none is given, and the check ``lower <= upper`` where both are numbers."""
        q = self.quantity(lower)
        if q.value is None and q.binding is None:
            self._apply_arguments({lower: -getattr(self, upper)})
        lo, hi = self._value(lower), self._value(upper)
        if lo is not None and hi is not None and lo > hi:
            raise ParameterError(f"{type(self).__name__}: {lower} = {lo:g} is above {upper} = "
                                 f"{hi:g}")


class SignalSource(SO):
    """Signal source: ``y = offset`` before ``start_time``.

    Parameters
    ----------
    offset : float
        Offset of output signal y.
    start_time : float
        Output y = offset for time < start_time [s].
    """

    offset = Parameter(0.0, description="Offset of output signal y")
    start_time = Parameter(0.0, unit="s", description="Output y = offset for time < start_time")


class SISO(SO):
    """Block with one input ``u`` and one output ``y``."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.u = RealInput("Connector of Real input signal")


class SI2SO(SO):
    """Block with two inputs ``u1``, ``u2`` and one output ``y``."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.u1 = RealInput("Connector of Real input signal 1")
        self.u2 = RealInput("Connector of Real input signal 2")



class PartialBooleanSource(Component):
    """Block with one Boolean output ``y`` (MSL ``partialBooleanSource``); a value 0 is
    false, 1 is true."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.y = BooleanOutput("Connector of Boolean output signal")


class PartialBooleanSISO(PartialBooleanSource):
    """Block with one Boolean input ``u`` and one Boolean output ``y`` (MSL
    ``partialBooleanSISO``)."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.u = BooleanInput("Connector of Boolean input signal")


class PartialBooleanSI2SO(PartialBooleanSource):
    """Block with two Boolean inputs ``u1``, ``u2`` and one Boolean output ``y`` (MSL
    ``partialBooleanSI2SO``)."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.u1 = BooleanInput("Connector of first Boolean input signal")
        self.u2 = BooleanInput("Connector of second Boolean input signal")


class PartialBooleanThresholdComparison(PartialBooleanSource):
    """Real input ``u`` compared with a ``threshold``, Boolean output ``y`` (MSL
    ``partialBooleanThresholdComparison``). The comparison is event-generating: the output
    switches at the located crossing, as a Modelica relation does.

    Parameters
    ----------
    threshold : float
        Comparison with respect to threshold.
    """

    unit_generic = True
    threshold = Parameter(0.0, description="Comparison with respect to threshold")

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.u = RealInput("Connector of Real input signal")


class PartialBooleanComparison(PartialBooleanSource):
    """Two Real inputs ``u1``, ``u2`` compared, Boolean output ``y`` (MSL
    ``partialBooleanComparison``), event-generating as
    :class:`PartialBooleanThresholdComparison`."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.u1 = RealInput("Connector of first Real input signal")
        self.u2 = RealInput("Connector of second Real input signal")
