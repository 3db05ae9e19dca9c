"""The thin FMI layer shared by every FMU of this project (bundled identically in each).

It completes what pythonfmu 0.7 leaves out of ``modelDescription.xml`` (units,
``InitialUnknowns``, output dependencies) and maps a pythonfmu-free numerical core onto
FMI variables, so each FMU's slave only declares its variables and names its core.
"""

from .slave import CoreSlave, ParameterError

__all__ = ["CoreSlave", "ParameterError"]
