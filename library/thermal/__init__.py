"""Thermal networks: heat ports with temperature ``T`` [K] and heat flow ``Q_flow`` [W]
(MSL Modelica.Thermal.HeatTransfer).

``from library import thermal as th``: ``th.HeatCapacitor``, ``th.ThermalConductor``, ...;
the Celsius variants are in ``th.celsius`` (``th.celsius.FixedTemperature(T=25)``), as in
MSL's ``HeatTransfer.Celsius``.
"""

from . import celsius  # noqa: F401
from .components import *  # noqa: F401,F403
from .components import __all__ as _components
from .interfaces import HeatPort, HeatPort_a, HeatPort_b
from .sensors import *  # noqa: F401,F403
from .sensors import __all__ as _sensors
from .sources import *  # noqa: F401,F403
from .sources import __all__ as _sources

__all__ = ["HeatPort", "HeatPort_a", "HeatPort_b", *_components, *_sources, *_sensors]
