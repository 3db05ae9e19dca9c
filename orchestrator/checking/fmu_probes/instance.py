"""One FMU instance driven through fmpy's ctypes bindings, as an importer drives it.

:class:`Instance` wraps ``fmpy.fmi2.FMU2Slave`` or ``fmpy.fmi3.FMU3Slave`` (for Model Exchange
``FMU2Model`` or ``FMU3Model``): it instantiates
with logging on (pythonfmu drops every message otherwise), keeps the FMU's log messages,
resolves variable names to value references, reads and writes variables of any of the
types the checks use, and writes the name of every FMI call to the probe's journal before
making it (:mod:`.journal`), so that a crash is reported with the call it happened in.  An
FMI 3.0 FMU is driven through :class:`Fmi3AsFmi2`, which gives ``FMU3Slave`` the FMI 2.0
names the probes call, so every probe runs on both versions.
"""

from __future__ import annotations

from contextlib import contextmanager
from ctypes import byref
from pathlib import Path
import shutil

import fmpy
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (FMU2Model, FMU2Slave, fmi2CallbackAllocateMemoryTYPE,
                       fmi2CallbackFreeMemoryTYPE, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE,
                       calloc, free)
from fmpy.fmi3 import FMU3Model, FMU3Slave
from fmpy.logging import addLoggerProxy

from . import journal

STATUS_OK, STATUS_WARNING, STATUS_DISCARD, STATUS_ERROR, STATUS_FATAL = range(5)
STATUS_NAMES = ("OK", "Warning", "Discard", "Error", "Fatal", "Pending")

#: The variable types of both versions by what they hold.
REAL_TYPES, INTEGER_TYPES = ("Real", "Float64"), ("Integer", "Int32")
#: The types the probes read and write (FMI 3.0's other integer and float widths, strings
#: and binaries are left alone).
HANDLED_TYPES = (*REAL_TYPES, *INTEGER_TYPES, "Boolean")


def handled(variable) -> bool:
    """Whether the probes read and write ``variable``: a scalar of a handled type."""
    return variable.type in HANDLED_TYPES and not getattr(variable, "dimensions", None)


class Fmi3AsFmi2:
    """An ``FMU3Slave`` (or ``FMU3Model``) under FMI 2.0 names: setReal is fmi3SetFloat64,
    setupExperiment keeps the start time for fmi3EnterInitializationMode, doStep raises on
    Discard as fmpy does."""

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

    def doStep(self, currentCommunicationPoint, communicationStepSize,
               noSetFMUStatePriorToCurrentPoint=False):
        self._slave.doStep(currentCommunicationPoint, communicationStepSize,
                           noSetFMUStatePriorToCurrentPoint)

    def deSerializeFMUstate(self, data):
        return self._slave.deserializeFMUState(data)


#: The C function each FMI 3.0 call of :class:`Fmi3AsFmi2` makes, where its name is not the
#: FMI 2.0 one (setupExperiment makes none).
_FMI3_FUNCTIONS = {"setReal": "SetFloat64", "getReal": "GetFloat64", "setInteger": "SetInt32",
                   "getInteger": "GetInt32", "getFMUstate": "GetFMUState",
                   "setFMUstate": "SetFMUState", "freeFMUstate": "FreeFMUState",
                   "serializeFMUstate": "SerializeFMUState",
                   "deSerializeFMUstate": "DeserializeFMUState"}


def function_name(fmi_version: int, method: str, interface: str = "CoSimulation") -> str:
    """The FMI C function an fmpy method calls: ``doStep`` is ``fmi2DoStep`` or ``fmi3DoStep``."""
    if fmi_version == 3:
        if method == "instantiate":
            return "fmi3Instantiate" + interface
        return "fmi3" + _FMI3_FUNCTIONS.get(method, method[0].upper() + method[1:])
    return "fmi2" + method[0].upper() + method[1:]


class _Journaled:
    """The slave, each call written to the journal (its C function's name) before it is made,
    each status above Warning kept (``statuses``).  A step does not promise that no earlier
    state will be restored (``noSetFMUStatePriorToCurrentPoint`` false): the probes do."""

    def __init__(self, slave, fmi_version: int):
        self._slave, self._version = slave, fmi_version
        self.statuses: list[int] = []

    def __getattr__(self, name):
        attribute = getattr(self._slave, name)
        if not callable(attribute):
            return attribute
        if self._version == 3 and name == "setupExperiment":
            return attribute  # no C call: the start time waits for fmi3EnterInitializationMode
        function = function_name(self._version, name)

        if name == "doStep":
            def call(t, h):
                journal.write({"call": function})
                return self._checked(attribute, t, h, False)
        else:
            def call(*args, **kwargs):
                journal.write({"call": function})
                return self._checked(attribute, *args, **kwargs)

        return call

    def _checked(self, attribute, *args, **kwargs):
        try:
            return attribute(*args, **kwargs)
        except FMICallException as raised:
            self.statuses.append(raised.status)
            raise


#: The log of each FMI 2.0 instance, by the componentEnvironment its callbacks carry.
_fmi2_logs: dict[int, callable] = {}


def _dispatch(environment, instance_name, status, category, message):
    keep = _fmi2_logs.get(environment or 0)
    if keep is not None:
        keep(status, category, message)


#: One logger for every FMI 2.0 instance of the process, behind fmpy's native proxy, which
#: formats a message with its variadic arguments (ctypes cannot) and keeps one logger per
#: process; the componentEnvironment says whose message it is.
_FMI2_LOGGER = fmi2CallbackLoggerTYPE(_dispatch)

_extracted: dict[Path, tuple] = {}


def description_and_folder(fmu: Path):
    """Model description and extraction folder of ``fmu`` (extracted once per process)."""
    fmu = Path(fmu)
    if fmu not in _extracted:
        _extracted[fmu] = (fmpy.read_model_description(str(fmu)), fmpy.extract(str(fmu)))
    return _extracted[fmu]


def remove_extracted() -> None:
    """Remove the folders this process extracted FMUs into (each probe is a process of its
    own; the process ends with ``os._exit``, which runs no ``atexit``).  Loaded binaries
    stay mapped: nothing of the process needs the files."""
    while _extracted:
        shutil.rmtree(_extracted.popitem()[1][1], ignore_errors=True)


def input_and_output_names(fmu):
    """The FMU's input and output names, in the order of its model description."""
    description, _ = description_and_folder(fmu)
    inputs = [v.name for v in description.modelVariables if v.causality == "input"]
    outputs = [v.name for v in description.modelVariables if v.causality == "output"]
    return inputs, outputs


#: ``Instance(resource=...)``'s default: the resource location fmpy computes.
RESOURCE_AS_FMPY = object()


def _hand_resource(slave, function: str, position: int, resource) -> None:
    """Make ``slave``'s instantiation hand ``resource`` (text, or None for NULL) as argument
    ``position`` of ``function`` instead of the location fmpy computes."""
    if resource is RESOURCE_AS_FMPY:
        return
    original = getattr(slave, function)
    given = None if resource is None else resource.encode("utf-8")

    def instantiate(*arguments):
        return original(*arguments[:position], given, *arguments[position + 1:])
    setattr(slave, function, instantiate)


#: The interfaces an :class:`Instance` instantiates: fmpy's classes by FMI version.
INTERFACES = {"CoSimulation": {2: FMU2Slave, 3: FMU3Slave},
              "ModelExchange": {2: FMU2Model, 3: FMU3Model}}


def interface_of(description, interface: str):
    """The model description's element of ``interface`` (``coSimulation``, ``modelExchange``)."""
    return getattr(description, interface[0].lower() + interface[1:])


class Instance:
    """One instantiated FMU with name-based access and its captured log.

    ``folder`` is where the FMU was extracted (default: this process's one extraction);
    ``resource``, the resource location handed to the instantiation (default: fmpy's);
    ``interface``, ``"CoSimulation"`` or ``"ModelExchange"``.

    ``log`` holds ``(status, category, message)`` of every message the FMU sent.
    """

    def __init__(self, fmu: Path, instance_name: str, folder: Path | None = None,
                 resource=RESOURCE_AS_FMPY, interface: str = "CoSimulation"):
        self.description, extracted = description_and_folder(fmu)
        folder = str(folder or extracted)
        self.variables = {v.name: v for v in self.description.modelVariables}
        self.log: list[tuple[int, str, str]] = []
        #: 2 or 3, from the model description.
        self.fmi_version = int(self.description.fmiVersion[0])

        def keep(status, category, message):
            self.log.append((status, (category or b"").decode("utf-8", "replace"),
                             (message or b"").decode("utf-8", "replace")))

        identifier = interface_of(self.description, interface).modelIdentifier
        instantiate = function_name(self.fmi_version, "instantiate", interface)
        journal.write({"call": instantiate})
        made = INTERFACES[interface][self.fmi_version]
        if self.fmi_version == 3:
            slave = made(guid=self.description.instantiationToken, unzipDirectory=folder,
                         modelIdentifier=identifier, instanceName=instance_name)
            _hand_resource(slave, instantiate, 2, resource)
            slave.instantiate(loggingOn=True,
                              logMessage=lambda environment, *entry: keep(*entry))
            self.slave = _Journaled(Fmi3AsFmi2(slave), 3)
            return
        slave = made(guid=self.description.guid, unzipDirectory=folder,
                     modelIdentifier=identifier, instanceName=instance_name)
        _hand_resource(slave, instantiate, 3, resource)
        self._callbacks = fmi2CallbackFunctions()  # owns the C callbacks while the instance lives
        key = len(_fmi2_logs) + 1
        _fmi2_logs[key] = keep
        self._callbacks.componentEnvironment = key
        self._callbacks.logger = _FMI2_LOGGER
        self._callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self._callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        addLoggerProxy(byref(self._callbacks))
        slave.instantiate(callbacks=self._callbacks, loggingOn=True)
        self.slave = _Journaled(slave, 2)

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

    def read(self, names) -> list:
        """Values of ``names`` of any handled type, each read with the getter of its type."""
        return [getattr(self.slave, f"get{self.variables[n].type}")(self.vr([n]))[0]
                for n in names]

    def initialize(self, start_values: dict | None = None, start_time: float = 0.0):
        """setupExperiment, enter initialisation, set ``start_values``, exit initialisation."""
        self.slave.setupExperiment(startTime=start_time)
        self.slave.enterInitializationMode()
        self.set(start_values or {})
        self.slave.exitInitializationMode()

    def messages(self, minimum_status: int = 1) -> str:
        """The captured messages with status ≥ ``minimum_status``, one per line."""
        return "\n".join(m for status, _, m in self.log if status >= minimum_status)

    def fatal(self) -> bool:
        """Whether a call returned Fatal or the FMU logged a Fatal message (then only
        freeInstance may be called)."""
        return (STATUS_FATAL in self.slave.statuses
                or any(status == STATUS_FATAL for status, _, _ in self.log))

    def returned_error(self) -> bool:
        """Whether a call returned Error or worse: FMI then allows only reset, a state
        restore or freeInstance, so what follows is the FMU's own business."""
        return any(status >= STATUS_ERROR for status in self.slave.statuses)


@contextmanager
def open_instance(fmu: Path, instance_name: str = "instance", **where):
    """Yield an :class:`Instance` (``where``: its ``folder`` and ``resource``); terminate it
    (unless it failed fatally) and free it.

    After ``fmi2Fatal`` only ``fmi2FreeInstance`` may be called (FMI 2.0, 4.2.4); a
    pythonfmu FMU crashes the process at a later garbage collection otherwise.
    """
    instance = Instance(fmu, instance_name, **where)
    try:
        yield instance
    finally:
        if not instance.fatal():
            try:
                instance.slave.terminate()
            except FMICallException:  # e.g. an instance still in initialisation mode
                pass
        instance.slave.freeInstance()
