"""The thin FMI layer shared by every FMU of this project (bundled identically in each).

:mod:`.logic` holds what does not depend on the FMI version (variables, the state machine,
the checks of every call, the core's life cycle, the FMU state); :mod:`.fmi2` wraps it in
pythonfmu's ``Fmi2Slave`` and :mod:`.fmi3` in pythonfmu3's ``Fmi3Slave`` (:mod:`.calls`
maps the calls both name alike).  Only the wrapper of an FMU's own FMI version is bundled
into it.
"""

from .logic import ParameterError, SlaveLogic

__all__ = ["ParameterError", "SlaveLogic"]
