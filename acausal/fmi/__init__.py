"""FMI: export models as standalone FMUs (FMI 2.0 and 3.0, ME + CS) and check them."""

from .check import FMUCheck, check_fmu
from .export import export_fmu

__all__ = ["export_fmu", "check_fmu", "FMUCheck"]
