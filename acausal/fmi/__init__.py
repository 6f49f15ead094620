"""FMI: export models as standalone FMUs (FMI 2.0 and 3.0, ME + CS), check them, import FMUs
as components and co-simulate them (:mod:`acausal.fmi.cosim`)."""

from .check import FMUCheck, check_fmu
from .export import export_fmu
from .import_ import FMUComponent, import_fmu

__all__ = ["export_fmu", "check_fmu", "FMUCheck", "import_fmu", "FMUComponent"]
