"""A small context manager around ``fmpy.fmi2.FMU2Slave``, independent of the project.

It instantiates with logging on (pythonfmu drops every message otherwise), keeps the
FMU's log messages, resolves variable names to value references and always frees the
instance.  It imports nothing of the project, so it also serves the clean room.
"""

from __future__ import annotations

from contextlib import contextmanager
from pathlib import Path

import fmpy
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, calloc, free)

FMI2_STATUS_FATAL = 4

_extracted: dict[Path, tuple] = {}


def description_and_folder(fmu: Path):
    """Model description and extraction folder of ``fmu`` (extracted once per process)."""
    fmu = Path(fmu)
    if fmu not in _extracted:
        _extracted[fmu] = (fmpy.read_model_description(str(fmu)), fmpy.extract(str(fmu)))
    return _extracted[fmu]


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
        self.slave = FMU2Slave(guid=self.description.guid, unzipDirectory=folder,
                               modelIdentifier=self.description.coSimulation.modelIdentifier,
                               instanceName=instance_name)

        def logger(environment, instance, status, category, message):
            self.log.append((status, (category or b"").decode("utf-8", "replace"),
                             message.decode("utf-8", "replace")))

        self._callbacks = fmi2CallbackFunctions()  # owns the C callbacks while the instance lives
        self._callbacks.logger = fmi2CallbackLoggerTYPE(logger)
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
