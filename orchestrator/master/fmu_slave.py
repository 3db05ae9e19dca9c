"""An FMU instance as the master drives it, on ``fmpy.fmi2.FMU2Slave`` or ``fmpy.fmi3.FMU3Slave``.

The FMI version is the FMU's own (its model description); the two differ here only in the
calls (:class:`_Fmi2Calls`, :class:`_Fmi3Calls`), so both run the same algorithm.

Value references are resolved once and the input and output values live in preallocated
ctypes arrays: one ``fmi2GetReal`` for all outputs and one ``fmi2SetReal`` per input group
per communication step.  In that hot path (``fmi2SetReal``, ``fmi2GetReal``, ``fmi2DoStep``)
the functions fmpy loaded and typed are called directly, without releasing the GIL
(:class:`_Calls`), and their status checked here: fmpy's generic call wrapper costs
about 3 µs a call, which is more than a tenth of a run.  pythonfmu FMUs send their log only when logging is on, so the
instance is created with logging on and the messages of status Warning and above are kept.
"""

from __future__ import annotations

import ctypes
import difflib
from functools import partial
from pathlib import Path
import sys

import fmpy
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                       fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, fmi2Real, fmi2True,
                       fmi2ValueReference, calloc, free)
from fmpy.fmi3 import FMU3Slave, fmi3Boolean, fmi3Float64, fmi3LogMessageCallback

from ..errors import ConfigurationError, FmuDiscard, FmuFailure, ParametersRefused
from .extraction import extracted

FMI2_WARNING, FMI2_DISCARD, FMI2_ERROR, FMI2_FATAL = 1, 2, 3, 4


def logging_callbacks(on_message) -> fmi2CallbackFunctions:
    """fmi2 callbacks with fmpy's memory functions and a logger calling
    ``on_message(status, category, text)`` (category and text decoded).

    Keep the returned object alive as long as the instance: it owns the C callbacks.
    """
    def logger(environment, instance, status, category, message):
        on_message(status, (category or b"").decode("utf-8", "replace"),
                   message.decode("utf-8", "replace"))

    callbacks = fmi2CallbackFunctions()
    callbacks.logger = fmi2CallbackLoggerTYPE(logger)
    callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    return callbacks


def typed_accessor(slave, kind: str, variable_type: str):
    """``slave``'s ``set`` or ``get`` method (``kind``) for a variable of ``variable_type``
    (FMI 2.0's Real, Integer, Boolean; FMI 3.0's Float64, Int32, Boolean)."""
    return getattr(slave, f"{kind}{variable_type}")


#: The types of both versions by what they hold.
_REAL_TYPES, _INTEGER_TYPES = ("Real", "Float64"), ("Integer", "Int32")


def runs_python_in_caller_thread(description) -> bool:
    """Whether the FMU was made by PythonFMU or PythonFMU3: its calls run Python code in the
    calling thread, under the GIL they take."""
    return (description.generationTool or "").startswith(("PythonFMU ", "PythonFMU3 "))


class _Calls:
    """What both versions share in driving an instance: how the hot-path functions are called.

    ctypes releases the GIL around every call into a ``CDLL``; a pythonfmu FMU takes it back at
    once to run its Python, so a call costs a release and a re-acquisition for nothing (about
    7 µs of a 1 ms step of the four FMUs: ``benchmarks/master_floor.py``).  For FMUs that run
    Python in the calling thread (:func:`runs_python_in_caller_thread`) the hot-path functions
    are therefore taken from a ``PyDLL`` of the same handle, which keeps the GIL held
    (pythonfmu's ``PyGILState_Ensure`` is re-entrant).  An FMU calling Python from threads of
    its own (fmucontainer's system FMU holding pythonfmu FMUs crashes so) gets fmpy's ``CDLL``
    functions, GIL released.
    """

    def __init__(self, description):
        self.hold_gil = runs_python_in_caller_thread(description)

    def _functions(self, *names) -> list:
        """fmpy's loaded and typed functions ``names`` of the instance's library."""
        library = self.slave.dll
        if not self.hold_gil:
            return [getattr(library, name) for name in names]
        held = ctypes.PyDLL(library._name, handle=library._handle)
        functions = []
        for name in names:
            loaded, function = getattr(library, name), getattr(held, name)
            function.argtypes, function.restype = loaded.argtypes, loaded.restype
            functions.append(function)
        return functions


class _Fmi2Calls(_Calls):
    """What is FMI 2.0 in driving an instance."""

    version = 2
    real = fmi2Real
    value_reference = fmi2ValueReference

    def __init__(self, description, folder, name):
        super().__init__(description)
        self.slave = FMU2Slave(guid=description.guid, unzipDirectory=folder,
                               modelIdentifier=description.coSimulation.modelIdentifier,
                               instanceName=name)

    def instantiate(self, on_message):
        self._callbacks = logging_callbacks(on_message)
        self.slave.instantiate(callbacks=self._callbacks, loggingOn=True)
        set_real, get_real, do_step = self._functions("fmi2SetReal", "fmi2GetReal",
                                                      "fmi2DoStep")
        component = self.slave.component
        self.set_real = partial(set_real, component)  # (vr, n, values)
        self.get_real = partial(get_real, component)
        self.do_step = lambda t, h: do_step(component, t, h, fmi2True)

    def setup(self, start_time, stop_time):
        self.slave.setupExperiment(startTime=start_time, stopTime=stop_time)

    def enter_initialization(self):
        self.slave.enterInitializationMode()


class _Fmi3Calls(_Calls):
    """What is FMI 3.0 in driving an instance."""

    version = 3
    real = fmi3Float64
    value_reference = fmi2ValueReference  # fmi3ValueReference is the same unsigned int

    def __init__(self, description, folder, name):
        super().__init__(description)
        self.slave = FMU3Slave(guid=description.instantiationToken, unzipDirectory=folder,
                               modelIdentifier=description.coSimulation.modelIdentifier,
                               instanceName=name)
        self._start = (0.0, None)

    def instantiate(self, on_message):
        def log_message(environment, status, category, message):
            on_message(status, (category or b"").decode("utf-8", "replace"),
                       (message or b"").decode("utf-8", "replace"))

        self.slave.instantiate(loggingOn=True, logMessage=log_message)
        instance = self.slave.component
        set_real, get_real, do_step = self._functions("fmi3SetFloat64", "fmi3GetFloat64",
                                                      "fmi3DoStep")
        # eventHandlingNeeded, terminateSimulation, earlyReturn, lastSuccessfulTime
        returned = (fmi3Boolean(False), fmi3Boolean(False), fmi3Boolean(False), fmi3Float64())
        references = [ctypes.byref(value) for value in returned]
        no_state_before = fmi3Boolean(True)
        self.set_real = lambda vr, n, values: set_real(instance, vr, n, values, n)
        self.get_real = lambda vr, n, values: get_real(instance, vr, n, values, n)
        self.do_step = lambda t, h: do_step(instance, t, h, no_state_before, *references)

    def setup(self, start_time, stop_time):
        self._start = (start_time, stop_time)  # FMI 3.0 takes them entering initialisation

    def enter_initialization(self):
        start, stop = self._start
        self.slave.enterInitializationMode(startTime=start, stopTime=stop)


def _drop_pythonfmu_guard(library) -> None:
    """Reset pythonfmu's interpreter guard now, where the binary has one.

    pythonfmu and pythonfmu3 keep a static ``shared_ptr`` to an interpreter guard that their
    library's unload hook (``finalizePythonInterpreter``, run by ``_dl_fini`` at process
    exit) resets after the C++ runtime has already destroyed it: a use-after-free (valgrind:
    "Invalid read ... in finalizePythonInterpreter", a block freed in ``__run_exit_handlers``)
    that now and then aborts a Python process at its normal exit with ``corrupted
    double-linked list`` (exit -6), after every result was written.  In a process that runs
    Python already the guard neither starts nor stops anything, so it is dropped right after
    each instantiation; the hook then finds nothing to reset.  Our own FMUs' native layer
    does this itself (and exports no such function): this serves FMUs built with pythonfmu
    alone.  An FMU without the function is left alone.
    """
    try:
        drop = library.finalizePythonInterpreter
    except AttributeError:
        return
    drop.restype = None
    drop()


class FmuSlave:
    """One FMU instance: parameters, initialisation, batched inputs/outputs, steps.

    Parameters
    ----------
    name : str
        Instance name (the SSD component name).
    fmu : Path
        The FMU file (unpacked once per process and content: :mod:`.extraction`).

    A pythonfmu instance puts its ``resources/`` folder at the front of ``sys.path`` and
    nothing takes it out; :meth:`close` removes the entry the instance added, so a process
    running many instances keeps ``sys.path`` as it was.
    """

    def __init__(self, name: str, fmu: Path):
        self.name = name
        if not Path(fmu).is_file():
            raise ConfigurationError(f"component {name}: its FMU {Path(fmu).name} is missing "
                                     "from the SSP package")
        try:
            self.description = fmpy.read_model_description(str(fmu))
            self._folder = str(extracted(fmu))
        except Exception as error:  # fmpy raises a variety: BadZipFile, ValidationError, KeyError
            raise ConfigurationError(f"component {name}: {Path(fmu).name} is not a readable FMU: "
                                     f"{error}") from None
        self.variables = {v.name: v for v in self.description.modelVariables}
        self.input_names = [v.name for v in self.description.modelVariables if v.causality == "input"]
        self.output_names = [v.name for v in self.description.modelVariables
                             if v.causality == "output" and v.type in _REAL_TYPES]
        self.output_dependencies = {}
        for unknown in self.description.outputs:
            deps = unknown.dependencies
            self.output_dependencies[unknown.variable.name] = (
                None if deps is None else frozenset(d.name for d in deps))
        self.log: list[tuple[int, str]] = []  # (status, message), status Warning and above
        self._fatal = False
        self._instantiated = False
        self._path_entry = None  # what instantiating put at the front of sys.path
        self._initialization_log = 0
        self.time = 0.0
        calls = _Fmi3Calls if self.description.fmiVersion.startswith("3") else _Fmi2Calls
        self._calls = calls(self.description, self._folder, name)
        self._slave = self._calls.slave
        #: The FMI version of the FMU (2 or 3).
        self.fmi_version = self._calls.version
        self._fmi = f"fmi{self.fmi_version}"
        vr_type, real = self._calls.value_reference, self._calls.real
        self._input_vr = (vr_type * len(self.input_names))(
            *[self.variables[n].valueReference for n in self.input_names])
        self.inputs = (real * len(self.input_names))()
        self._output_vr = (vr_type * len(self.output_names))(
            *[self.variables[n].valueReference for n in self.output_names])
        self.outputs = (real * len(self.output_names))()
        self._input_groups = {}

    # ------------------------------------------------------------------ life cycle
    def instantiate(self):
        """Load the FMU and create the instance (logging on)."""
        def keep(status, category, text):
            if status >= FMI2_WARNING:
                self.log.append((status, text))
            if status >= FMI2_FATAL:
                self._fatal = True

        entries = len(sys.path)
        try:
            self._call(f"{self._fmi}Instantiate", lambda: self._calls.instantiate(keep))
        finally:
            if len(sys.path) == entries + 1:
                self._path_entry = sys.path[0]
            _drop_pythonfmu_guard(self._slave.dll)
        self._instantiated = True
        # The functions fmpy loaded and typed, called directly in the hot path.
        self._set_real, self._get_real = self._calls.set_real, self._calls.get_real
        self._do_step = self._calls.do_step

    def setup(self, start_time: float, stop_time: float | None = None):
        self.time = start_time
        self._call(f"{self._fmi}SetupExperiment",
                   lambda: self._calls.setup(start_time, stop_time))

    def enter_initialization(self):
        self._initialization_log = len(self.log)
        self._call(f"{self._fmi}EnterInitializationMode", self._calls.enter_initialization)

    @property
    def messages(self) -> list[str]:
        """The texts of :attr:`log`."""
        return [text for _, text in self.log]

    def exit_initialization(self):
        """Leave initialisation.

        An FMU that logged errors during initialisation (our FMUs refuse invalid parameters so,
        since pythonfmu cannot return fmi2Error safely) fails it although its calls returned OK.
        """
        self._call(f"{self._fmi}ExitInitializationMode", self._slave.exitInitializationMode)
        errors = [text for status, text in self.log[self._initialization_log:]
                  if status >= FMI2_ERROR]
        if errors:
            raise ParametersRefused(self.name, f"{self._fmi}ExitInitializationMode (errors "
                                    "logged)", self.time, FMI2_ERROR, errors)

    def close(self):
        """Terminate (unless the instance failed fatally), free, and take the instance's entry
        out of ``sys.path``; never raises."""
        if self._instantiated:
            if not self._fatal:
                try:
                    self._slave.terminate()
                except FMICallException:
                    pass
            self._slave.freeInstance()
            self._instantiated = False
        if self._path_entry is not None:
            if self._path_entry in sys.path:
                sys.path.remove(self._path_entry)
            self._path_entry = None

    # ------------------------------------------------------------------ values
    def set_parameters(self, values: dict):
        """Set start values of parameters (or inputs) by name, typed by the model description.

        Raises
        ------
        ConfigurationError
            For an unknown name (with the closest names) or a value of the wrong type.
        """
        for name, value in values.items():
            variable = self.variables.get(name)
            if variable is None or variable.causality not in ("parameter", "input"):
                close = difflib.get_close_matches(name, [v for v, var in self.variables.items()
                                                        if var.causality == "parameter"], n=3)
                hint = f"; did you mean {', '.join(close)}?" if close else ""
                raise ConfigurationError(f"{self.name}: no parameter named {name!r}{hint}")
            converted = _convert(self.name, variable, value)
            setter = typed_accessor(self._slave, "set", variable.type)
            self._call(f"{self._fmi}Set{variable.type}({name})",
                       lambda: setter([variable.valueReference], [converted]))

    def read_parameter(self, name: str):
        """The current value of a variable by name (for checks after initialisation)."""
        variable = self.variables[name]
        return typed_accessor(self._slave, "get", variable.type)([variable.valueReference])[0]

    def set_inputs(self, indices=None):
        """Send the inputs at ``indices`` (all for None) of :attr:`inputs` in one ``fmi2SetReal``
        (``fmi3SetFloat64``)."""
        if indices is None:
            vr, values, count = self._input_vr, self.inputs, len(self.input_names)
        else:
            group = self._input_groups.get(indices)
            if group is None:
                group = self._input_groups[indices] = (
                    (self._calls.value_reference * len(indices))(
                        *[self._input_vr[i] for i in indices]),
                    (self._calls.real * len(indices))())
            vr, values = group
            count = len(indices)
            inputs = self.inputs
            for position, i in enumerate(indices):
                values[position] = inputs[i]
        status = self._set_real(vr, count, values)
        if status > FMI2_WARNING:
            raise self._error(f"{self._fmi}SetReal", status)

    def get_outputs(self):
        """Read every Real output into :attr:`outputs` in one ``fmi2GetReal``
        (``fmi3GetFloat64``); returns it."""
        status = self._get_real(self._output_vr, len(self.output_names), self.outputs)
        if status > FMI2_WARNING:
            raise self._error(f"{self._fmi}GetReal", status)
        return self.outputs

    def do_step(self, time: float, step: float):
        status = self._do_step(time, step)
        if status > FMI2_WARNING:
            raise self._error(f"{self._fmi}DoStep", status, time)
        self.time = time + step

    # ------------------------------------------------------------------ errors
    def _error(self, call, status, time=None):
        kind = FmuDiscard if status == FMI2_DISCARD else FmuFailure
        if status >= FMI2_FATAL:
            self._fatal = True
        return kind(self.name, call, self.time if time is None else time, status, self.messages)

    def _call(self, call, function):
        try:
            return function()
        except FMICallException as error:
            raise self._error(call, error.status) from None
        except Exception as error:  # e.g. fmpy's "Failed to instantiate model"
            raise FmuFailure(self.name, f"{call} ({error})", self.time, FMI2_ERROR,
                             self.messages) from None


def _convert(instance, variable, value):
    where = f"{instance}.{variable.name}"
    if variable.type in _REAL_TYPES:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigurationError(f"{where} = {value!r}: expected a number")
        return float(value)
    if variable.type in _INTEGER_TYPES:
        if isinstance(value, bool) or not (isinstance(value, int) or
                                           (isinstance(value, float) and value.is_integer())):
            raise ConfigurationError(f"{where} = {value!r}: expected an integer")
        return int(value)
    if variable.type == "Boolean":
        if isinstance(value, bool):
            return value
        if value in (0, 1):
            return bool(value)
        raise ConfigurationError(f"{where} = {value!r}: expected true or false")
    raise ConfigurationError(f"{where}: type {variable.type} is not supported")
