"""A small context manager around ``fmpy.fmi2.FMU2Slave`` or ``fmpy.fmi3.FMU3Slave``,
independent of the project.

It instantiates with logging on (pythonfmu drops every message otherwise), keeps the
FMU's log messages, resolves variable names to value references and always frees the
instance.  An FMI 3.0 FMU is driven through :class:`Fmi3AsFmi2`, which gives
``FMU3Slave`` the FMI 2.0 names the checks call, so every check runs on both versions.
It imports nothing of the project, so it also serves the clean room.
"""

from __future__ import annotations

from contextlib import contextmanager
from pathlib import Path
import shutil

import fmpy
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, calloc, free)
from fmpy.fmi3 import FMU3Slave

FMI2_STATUS_FATAL = 4

#: The variable types of both versions by what they hold.
REAL_TYPES, INTEGER_TYPES = ("Real", "Float64"), ("Integer", "Int32")


class Fmi3AsFmi2:
    """An ``FMU3Slave`` under FMI 2.0 names: setReal is fmi3SetFloat64, setupExperiment keeps
    the start time for fmi3EnterInitializationMode, doStep raises on Discard as fmpy does."""

    _ALIASES = {"setReal": "setFloat64", "getReal": "getFloat64", "setInteger": "setInt32",
                "getInteger": "getInt32", "getFMUstate": "getFMUState",
                "setFMUstate": "setFMUState", "freeFMUstate": "freeFMUState",
                "serializeFMUstate": "serializeFMUState"}

    def __init__(self, slave: FMU3Slave):
        self._slave = slave
        self._start_time = 0.0

    def __getattr__(self, name):
        return getattr(self._slave, self._ALIASES.get(name, name))

    def setupExperiment(self, startTime=0.0, stopTime=None):
        self._start_time = startTime

    def enterInitializationMode(self):
        self._slave.enterInitializationMode(startTime=self._start_time)

    def doStep(self, currentCommunicationPoint, communicationStepSize):
        self._slave.doStep(currentCommunicationPoint, communicationStepSize)

    def deSerializeFMUstate(self, data):
        return self._slave.deserializeFMUState(data)

_extracted: dict[Path, tuple] = {}


def description_and_folder(fmu: Path):
    """Model description and extraction folder of ``fmu`` (extracted once per process)."""
    fmu = Path(fmu)
    if fmu not in _extracted:
        _extracted[fmu] = (fmpy.read_model_description(str(fmu)), fmpy.extract(str(fmu)))
    return _extracted[fmu]


def remove_extracted() -> None:
    """Remove the folders this process extracted FMUs into (each check is a process of its
    own, a few hundred per suite; the process ends with ``os._exit``, which runs no
    ``atexit``).  Loaded binaries stay mapped: nothing of the process needs the files."""
    while _extracted:
        shutil.rmtree(_extracted.popitem()[1][1], ignore_errors=True)


def input_and_output_names(fmu):
    """The FMU's input and output names, in the order of its model description."""
    description, _ = description_and_folder(fmu)
    inputs = [v.name for v in description.modelVariables if v.causality == "input"]
    outputs = [v.name for v in description.modelVariables if v.causality == "output"]
    return inputs, outputs


class Instance:
    """One instantiated FMU with name-based access and its captured log.

    ``log`` holds ``(status, category, message)`` of every message the FMU sent.
    """

    def __init__(self, fmu: Path, instance_name: str):
        self.description, folder = description_and_folder(fmu)
        self.variables = {v.name: v for v in self.description.modelVariables}
        self.log: list[tuple[int, str, str]] = []
        #: 2 or 3, from the model description.
        self.fmi_version = int(self.description.fmiVersion[0])

        def keep(status, category, message):
            self.log.append((status, (category or b"").decode("utf-8", "replace"),
                             (message or b"").decode("utf-8", "replace")))

        identifier = self.description.coSimulation.modelIdentifier
        if self.fmi_version == 3:
            slave = FMU3Slave(guid=self.description.instantiationToken, unzipDirectory=folder,
                              modelIdentifier=identifier, instanceName=instance_name)
            slave.instantiate(loggingOn=True,
                              logMessage=lambda environment, *entry: keep(*entry))
            self.slave = Fmi3AsFmi2(slave)
            return
        self.slave = FMU2Slave(guid=self.description.guid, unzipDirectory=folder,
                               modelIdentifier=identifier, instanceName=instance_name)
        self._callbacks = fmi2CallbackFunctions()  # owns the C callbacks while the instance lives
        self._callbacks.logger = fmi2CallbackLoggerTYPE(
            lambda environment, instance, *entry: keep(*entry))
        self._callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self._callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        self.slave.instantiate(callbacks=self._callbacks, loggingOn=True)

    def vr(self, names):
        """Value references of ``names``."""
        return [self.variables[n].valueReference for n in names]

    def set(self, values: dict):
        """Set variables by name, each with the setter of its type."""
        for name, value in values.items():
            setter = getattr(self.slave, f"set{self.variables[name].type}")
            setter(self.vr([name]), [value])

    def get(self, names) -> list[float]:
        """Real values of ``names`` in one call."""
        return self.slave.getReal(self.vr(names))

    def initialize(self, start_values: dict | None = None, start_time: float = 0.0):
        """setupExperiment, enter initialisation, set ``start_values``, exit initialisation."""
        self.slave.setupExperiment(startTime=start_time)
        self.slave.enterInitializationMode()
        self.set(start_values or {})
        self.slave.exitInitializationMode()

    def messages(self, minimum_status: int = 1) -> str:
        """The captured messages with status ≥ ``minimum_status``, one per line."""
        return "\n".join(m for status, _, m in self.log if status >= minimum_status)


@contextmanager
def open_instance(fmu: Path, instance_name: str = "instance"):
    """Yield an :class:`Instance`; terminate it (unless it failed fatally) and free it.

    After ``fmi2Fatal`` only ``fmi2FreeInstance`` may be called (FMI 2.0, 4.2.4); a
    pythonfmu FMU crashes the process at a later garbage collection otherwise.
    """
    instance = Instance(fmu, instance_name)
    try:
        yield instance
    finally:
        if not any(status == FMI2_STATUS_FATAL for status, _, _ in instance.log):
            try:
                instance.slave.terminate()
            except FMICallException:  # e.g. an instance still in initialisation mode
                pass
        instance.slave.freeInstance()
