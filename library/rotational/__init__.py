"""Rotational mechanics: flanges with angle ``phi`` [rad] and cut torque ``tau`` [N.m]."""

from .adaptors import *  # noqa: F401,F403
from .adaptors import __all__ as _adaptors
from .components import *  # noqa: F401,F403
from .components import __all__ as _components
from .hybrid import *  # noqa: F401,F403
from .hybrid import __all__ as _hybrid
from .interfaces import Flange, Flange_a, Flange_b, Support
from .sensors import *  # noqa: F401,F403
from .sensors import __all__ as _sensors
from .sources import *  # noqa: F401,F403
from .sources import __all__ as _sources

__all__ = ["Flange", "Flange_a", "Flange_b", "Support", *_components, *_adaptors, *_hybrid,
           *_sources, *_sensors]
