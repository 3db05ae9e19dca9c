"""``SlaveLogic``: the FMI-version-neutral slave layer of every FMU, over a numerical core.

It holds the variables, the FMI state machine, the checks of every call, the core's
life cycle and the FMU state; the thin wrappers :mod:`.fmi2` (pythonfmu's ``Fmi2Slave``)
and :mod:`.fmi3` (pythonfmu3's ``Fmi3Slave``) only map the FMI calls onto it and write the
model description, so both versions compute the same numbers by the same code.  An FMU's
model class subclasses :class:`SlaveLogic`; the build composes it with one wrapper.

What pythonfmu 0.7 lets a slave express (its ``src/pythonfmu/PySlaveInstance.cpp`` and
``fmi2.cpp``; pythonfmu3 0.3.4 alike, but a step may also return ``fmi3Error``): a Python
exception from any entry point becomes ``fmi2Fatal``
(``handle_py_exception`` releases the Python instance and keeps dangling pointers: later
calls, or a few such instances in one process, segfault); ``do_step`` returning False is
``fmi2Discard``; nothing else.  There is no path to ``fmi2Error``, and messages reach the
importer only when it instantiated with ``loggingOn``.  So no exception ever leaves a
slave, and a call it must refuse is refused this way:

* nothing is changed, and an error (status ``fmi2Error``, category ``logStatusError``) is
  logged naming the instance, the call, the variable or state and why;
* a refused ``fmi2DoStep`` returns ``fmi2Discard``; other calls return ``fmi2OK``;
* a read of an unknown value reference, or of a variable of another type, gives NaN (0,
  False, "" for Integer, Boolean, String).

Refused, and the FMU can go on: a set of an output, of an unknown value reference, of a
variable of another type, of a fixed parameter after ``fmi2ExitInitializationMode``, of an
invalid value of a tunable parameter, or of anything after ``fmi2Terminate``; a step before
``fmi2ExitInitializationMode`` or after ``fmi2Terminate``, with a step size that is not
finite and > 0, from a communication point that is not the FMU's own time, or with a
non-finite input.

Refused, and the run is over (every later step is discarded, naming why, until
``fmi2Reset``): invalid parameters at ``fmi2ExitInitializationMode`` (logged then, one
message per parameter; the outputs are NaN), a step the core cannot complete (an
``ArithmeticError``: the state became non-finite; the core keeps its state before the
step), any other exception of the core (logged with its traceback).

Tunable parameters take their new value from the next step.  The FMU state
(``fmi2GetFMUstate``, ``fmi2SetFMUstate``, ``fmi2SerializeFMUstate``) is the slave's whole
state: its phase and time, every variable and the core's own state (``get_state`` and
``set_state`` of the core), serialized as JSON.
"""

from __future__ import annotations

from abc import abstractmethod
import dataclasses
from dataclasses import dataclass
import functools
import json
import math
import traceback
from typing import Sequence



def _shielded(call: str):
    """Make a method log an exception as an internal error of FMI ``call`` (and return None)
    instead of raising: no exception may reach pythonfmu (see the module doc)."""
    def shield(method):
        @functools.wraps(method)
        def shielded(self, *args):
            try:
                return method(self, *args)
            except Exception:
                self.log_error(f"internal error in {self.FMI}{call}:\n{traceback.format_exc()}")
                return None
        return shielded
    return shield


class ParameterError(ValueError):
    """Raised by a core factory for invalid parameters; one message per parameter."""

    def __init__(self, problems: Sequence[str]):
        self.problems = list(problems)
        super().__init__("; ".join(self.problems))


_TYPE_NAMES = {float: "Real", int: "Integer", bool: "Boolean", str: "String"}
#: What a refused read gives, by type.
_PLACEHOLDERS = {float: math.nan, int: 0, bool: False, str: ""}

# The phases of the FMI 2.0 co-simulation state machine a slave can see.
INSTANTIATED = "instantiated"
INITIALISATION = "initialisation mode"
STEPPING = "step mode"
TERMINATED = "terminated"
_PHASES = {phase: phase for phase in (INSTANTIATED, INITIALISATION, STEPPING, TERMINATED)}

#: Version of the serialized FMU state (``format`` key).
STATE_FORMAT = 1

#: Relative tolerance on ``currentCommunicationPoint`` against the FMU's own time: masters
#: count time in their own arithmetic (integer nanoseconds, t0 + k·h), a last bit apart.
TIME_TOLERANCE = 1e-9


@dataclass(frozen=True)
class _Variable:
    """What the slave needs to know of one of its variables."""

    name: str
    kind: type
    causality: str  # "parameter", "input", "output", "independent" (FMI 3.0's time), or
    # for Model Exchange "state" (a continuous state) and "derivative" (its time derivative)
    tunable: bool = False
    feedthrough: bool = False
    group: type | None = None  # the parameter dataclass it belongs to
    state: str | None = None  # for a derivative: the name of its state


class SlaveLogic:
    """The slave layer shared by the FMI 2.0 and 3.0 wrappers.

    An FMU's model class subclasses it, registers its variables in ``__init__`` (after
    ``super().__init__(**kwargs)``) with :meth:`add_parameter_group`, :meth:`add_parameter`,
    :meth:`add_input` and :meth:`add_output`, and implements three hooks (four with
    tunable parameters):

    ``build_core()``
        Create the numerical core from the current parameter values; raise
        :class:`ParameterError` for invalid ones.  The core has ``get_state()`` (JSON data)
        and ``set_state(state)``.
    ``core_outputs()``
        Return the outputs at :attr:`time`, in registration order, as a sequence of floats.
    ``core_step(current_time, step_size)``
        Advance the core with the current inputs.  A core that cannot complete the step
        raises an ``ArithmeticError`` (or a subclass of its own) and keeps its state.
    ``retune_core()``
        Give the core the current values of the tunable parameters (called before the step
        that follows a change).
    ``core_step_problem(step_size)``, optional
        Why the core refuses a communication step of that size (None: it does not); the
        step is then refused as a bad step size is, and the run goes on.

    A wrapper (later in the class's MRO) provides ``FMI`` (the function prefix of its
    messages, ``fmi2`` or ``fmi3``), ``declare_builtin_variables()`` (what its FMI version
    requires, e.g. FMI 3.0's ``time``), ``declare_variable(variable, description)``
    (register the variable with its pythonfmu, return its value reference) and
    ``log_error(message)``, and maps the FMI calls onto the ``_get``, ``_set``,
    ``_get_outputs_first``, ``_set_inputs_first``, ``_setup``, ``_enter_initialisation``,
    ``_exit_initialisation``, ``_terminate``, ``_step``, ``_snapshot`` and ``_restore``
    methods here.

    During initialisation mode the core is rebuilt lazily whenever a parameter changed,
    so outputs read there (for a master's initial exchange) follow the parameters.
    """

    author = "flexible-robot co-simulation components"
    version = "0.1.0"
    #: The paper's scenarios: 42 s at a 1 ms communication step (start, stop, step) [s].
    experiment = (0.0, 42.0, 1e-3)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self._units: dict[str, str] = {}
        self._bounds: dict[str, tuple] = {}
        self._output_names: list[str] = []
        self._output_dependencies: dict[str, tuple[str, ...] | None] = {}
        self._output_values: list[float] = []
        self._input_names: list[str] = []
        self._parameter_names: list[str] = []
        self._state_names: list[str] = []
        self._variables: dict[int, _Variable] = {}
        self._value_references: dict[str, int] = {}
        self._output_index: dict[int, int] = {}  # value reference -> position in the outputs
        self._input_attributes: dict[int, tuple[str, bool]] = {}  # vr -> (name, feedthrough)
        self._real_attributes: dict[int, str] = {}  # vr -> name of every other Float variable
        self._core = None
        self._core_key = None  # the fixed parameters the core was built with
        #: The communication point the outputs belong to [s].
        self.time = 0.0
        self._phase = INSTANTIATED
        self._refusal: list[str] = []  # why the parameters are refused
        self._ended: str | None = None  # why the run is over
        self._outputs_stale = False
        self._retune_pending = False
        self.declare_builtin_variables()

    # ------------------------------------------------------------ registration
    def add_parameter(self, name: str, default, description: str, unit: str | None = None, *,
                      minimum=None, maximum=None, tunable: bool = False, group=None):
        """Register a parameter whose type follows ``default`` (float, int or bool).

        Parameters
        ----------
        minimum, maximum : number, optional
            Declared as ``min``/``max``.
        tunable : bool
            Settable between steps (``variability="tunable"``), applied from the next step.
        group : dataclass, optional
            The parameter group whose ``problems()`` checks a tuned value.
        """
        setattr(self, name, default)
        kind = type(default)
        vr = self._declare(_Variable(name, kind, "parameter", tunable, group=group), description)
        self._parameter_names.append(name)
        self._note_unit(name, unit)
        if minimum is not None or maximum is not None:
            self._bounds[name] = (minimum, maximum)

    def add_parameter_group(self, group):
        """Register every field of the dataclass ``group`` as a parameter.

        The fields carry their unit, description, range and tunability
        (``model_parameters.parameter``).
        """
        for field in dataclasses.fields(group):
            meta = field.metadata
            self.add_parameter(field.name, field.default, meta["description"], meta["unit"],
                               minimum=meta["min"], maximum=meta["max"], tunable=meta["tunable"],
                               group=group)

    def parameter_group(self, group):
        """An instance of the dataclass ``group`` from the current parameter values."""
        return group(**{field.name: getattr(self, field.name) for field in dataclasses.fields(group)})

    def parameter_groups(self, groups) -> list:
        """Instances of every dataclass of ``groups``, each checked by its ``problems()``.

        Raises
        ------
        ParameterError
            Naming every invalid parameter of every group.
        """
        instances = [self.parameter_group(group) for group in groups]
        problems = [problem for instance in instances for problem in instance.problems()]
        if problems:
            raise ParameterError(problems)
        return instances

    def add_input(self, name: str, start: float, description: str, unit: str | None = None,
                  feedthrough: bool = False):
        """Register a continuous Real input with its start value.

        Parameters
        ----------
        feedthrough : bool
            The outputs depend on this input at the same instant: setting it makes the
            outputs be recomputed (``core_outputs``) when next read.
        """
        setattr(self, name, start)
        vr = self._declare(_Variable(name, float, "input", feedthrough=feedthrough), description)
        self._input_attributes[vr] = (name, feedthrough)
        self._input_names.append(name)
        self._note_unit(name, unit)

    def add_output(self, name: str, description: str, unit: str | None = None,
                   depends_on: Sequence[str] | None = None):
        """Register a calculated Real output.

        Parameters
        ----------
        depends_on : sequence of str or None
            The inputs with direct feedthrough to this output; ``()`` for none (the output
            is a function of the state only), ``None`` for "all inputs".
        """
        index = len(self._output_names)
        self._output_names.append(name)
        self._output_values.append(0.0)
        self._output_dependencies[name] = None if depends_on is None else tuple(depends_on)
        self._output_index[self._declare(_Variable(name, float, "output"), description)] = index
        self._note_unit(name, unit)

    def add_state(self, name: str, start: float, description: str, unit: str | None,
                  derivative_unit: str | None):
        """Register a continuous state (Model Exchange) and its derivative ``der(name)``."""
        setattr(self, name, start)
        self._declare(_Variable(name, float, "state"), description)
        self._declare(_Variable(f"der({name})", float, "derivative", state=name),
                      f"Time derivative of {name}")
        self._state_names.append(name)
        self._note_unit(name, unit)
        self._note_unit(f"der({name})", derivative_unit)

    def state_setter(self, name: str):
        """The setter of state ``name``: the outputs follow the new value when next read."""
        def set_state(value):
            setattr(self, name, value)
            self._outputs_stale = True
        return set_state

    def state_derivatives(self) -> list[float]:
        """The derivatives of the states at the current time, inputs and states (NaN, with
        an error logged, when they cannot be computed)."""
        try:
            self._ensure_outputs()
            if self._core is None:
                return [math.nan] * len(self._state_names)
            return list(self.core_derivatives())
        except Exception:  # never let an exception reach pythonfmu (see the module doc)
            self.log_error(f"internal error computing the state derivatives at t = "
                           f"{self.time:.9g} s:\n{traceback.format_exc()}")
            return [math.nan] * len(self._state_names)

    def add_outputs(self, table: dict, depends_on: Sequence[str] | None = None):
        """Register ``{name: (unit, description)}`` as outputs with the same dependencies."""
        for name, (unit, description) in table.items():
            self.add_output(name, description, unit, depends_on)

    def _declare(self, variable: _Variable, description: str) -> int:
        vr = self.declare_variable(variable, description)
        self._variables[vr] = variable
        self._value_references[variable.name] = vr
        if variable.kind is float and variable.causality not in ("output", "derivative"):
            self._real_attributes[vr] = variable.name
        return vr

    def _note_unit(self, name, unit):
        if unit is not None:
            self._units[name] = unit

    # ------------------------------------------------------------ outputs
    def _ensure_outputs(self):
        if self._core is None:
            if not self._refusal:
                self._prepare_core()
        elif self._outputs_stale:
            self._refresh_outputs()

    def _prepare_core(self):
        """Build the core, or record and log why the parameters are refused."""
        try:
            self._core = self.build_core()
            self._core_key = self._fixed_parameters()
            self._retune_pending = False
        except ParameterError as error:
            self._refusal = [f"invalid parameter {problem}" for problem in error.problems]
        except Exception:  # never let an exception reach pythonfmu (see the module doc)
            self._refusal = [f"internal error building the model:\n{traceback.format_exc()}"]
        if self._refusal:
            for reason in self._refusal:
                self.log_error(reason)
            self._output_values[:] = [math.nan] * len(self._output_values)
        else:
            self._refresh_outputs()

    def _refresh_outputs(self):
        self._outputs_stale = False
        try:
            self._output_values[:] = self.core_outputs()
        except Exception:  # never let an exception reach pythonfmu (see the module doc)
            self.log_error(f"internal error computing the outputs:\n{traceback.format_exc()}")
            self._output_values[:] = [math.nan] * len(self._output_values)

    def _fixed_parameters(self) -> tuple:
        return tuple(getattr(self, v.name) for v in self._variables.values()
                     if v.causality == "parameter" and not v.tunable)

    # ------------------------------------------------------------ reading values
    def _get_outputs_first(self, vrs) -> list:
        """Float values, outputs straight from the output array (the master's hot path)."""
        try:
            self._ensure_outputs()
            index, values = self._output_index, self._output_values
            try:
                return [values[index[vr]] for vr in vrs]
            except KeyError:  # not only outputs: a host reading every variable (ecos does)
                return self._get_floats(vrs)
        except Exception:  # never let an exception reach pythonfmu (see the module doc)
            self.log_error(f"internal error reading Real values:\n{traceback.format_exc()}")
            return [math.nan] * len(vrs)

    def _get_floats(self, vrs) -> list:
        """Float values of outputs, parameters and inputs in one pass; anything else (an
        unknown reference, a derivative, another type) by :meth:`_get`."""
        index, values, attributes = self._output_index, self._output_values, self._real_attributes
        found = []
        for vr in vrs:
            position = index.get(vr)
            if position is not None:
                found.append(values[position])
            elif vr in attributes:
                found.append(float(getattr(self, attributes[vr])))
            else:
                return self._get(vrs, float)
        return found

    def _get_safely(self, vrs, kind) -> list:
        try:
            return self._get(vrs, kind)
        except Exception:  # never let an exception reach pythonfmu (see the module doc)
            self.log_error(f"internal error reading {_TYPE_NAMES[kind]} values:\n"
                           f"{traceback.format_exc()}")
            return [_PLACEHOLDERS[kind]] * len(vrs)

    def _get(self, vrs, kind) -> list:
        values = []
        for vr in vrs:
            variable = self._variables.get(vr)
            problem = self._type_problem(variable, vr, kind)
            if problem:
                self.log_error(f"reading {_TYPE_NAMES[kind]} values: {problem}; it reads as "
                               f"{_PLACEHOLDERS[kind]!r}")
                values.append(_PLACEHOLDERS[kind])
            elif variable.causality == "output":
                self._ensure_outputs()
                values.append(self._output_values[self._output_index[vr]])
            elif variable.causality == "derivative":
                values.append(self.state_derivatives()[self._state_names.index(variable.state)])
            else:
                values.append(kind(getattr(self, variable.name)))
        return values

    @staticmethod
    def _type_problem(variable, vr, kind) -> str | None:
        if variable is None:
            return f"no variable has value reference {vr}"
        if variable.kind is not kind:
            return f"{variable.name} (value reference {vr}) is {_TYPE_NAMES[variable.kind]}"
        return None

    # ------------------------------------------------------------ setting values
    def _set_inputs_first(self, vrs, values):
        """Set float values, inputs straight to their attributes (the master's hot path)."""
        try:
            attributes = self._input_attributes
            try:
                targets = [attributes[vr] for vr in vrs]
            except KeyError:  # not only inputs
                return self._set(vrs, values, float)
            if self._phase is TERMINATED:
                return self._set(vrs, values, float)
            for (name, feedthrough), value in zip(targets, values):
                setattr(self, name, value)
                if feedthrough:
                    self._outputs_stale = True
        except Exception:  # never let an exception reach pythonfmu (see the module doc)
            self.log_error(f"internal error setting Real values:\n{traceback.format_exc()}")

    def _refused(self, vrs, type_name: str, values=None) -> list:
        """A read (``values`` None) or write of a type the FMU has no variable of."""
        action = "reading" if values is None else "setting"
        self.log_error(f"{action} {type_name} values refused: this FMU has no {type_name} "
                       f"variable (value references {list(vrs)})")
        return [0] * len(vrs) if values is None else None

    def _set_safely(self, vrs, values, kind):
        try:
            self._set(vrs, values, kind)
        except Exception:  # never let an exception reach pythonfmu (see the module doc)
            self.log_error(f"internal error setting {_TYPE_NAMES[kind]} values:\n"
                           f"{traceback.format_exc()}")

    def _set(self, vrs, values, kind):
        """Check every value first; set them all, or none and log why."""
        changes, problems = [], []
        for vr, value in zip(vrs, values):
            variable = self._variables.get(vr)
            problem = self._type_problem(variable, vr, kind) or self._set_problem(variable, value)
            if problem:
                problems.append(problem)
            else:
                changes.append((variable, value))
        if problems:
            for problem in problems:
                self.log_error(f"setting {_TYPE_NAMES[kind]} values refused, nothing was set: "
                               f"{problem}")
            return
        for variable, value in changes:
            setattr(self, variable.name, value)
            if variable.causality == "input":
                if variable.feedthrough:
                    self._outputs_stale = True
            elif self._phase is STEPPING:  # a tunable parameter: the core takes it next step
                self._retune_pending = True
            else:
                self._core = None  # rebuilt from the new values when next needed
                self._refusal = []

    def _set_problem(self, variable: _Variable, value) -> str | None:
        name = variable.name
        if variable.causality == "output":
            return f"{name} is an output: the FMU computes it"
        if variable.causality == "independent":
            return f"{name} is the independent variable: it advances with each step"
        if variable.causality == "derivative":
            return f"{name} is a state derivative: the FMU computes it"
        if self._phase is TERMINATED:
            return f"{name} cannot be set after {self.FMI}Terminate"
        if variable.causality != "parameter" or self._phase is not STEPPING:
            return None
        current = getattr(self, name)
        if not variable.tunable:
            return (f"{name} is a fixed parameter: it can only be set before "
                    f"{self.FMI}ExitInitializationMode ({value!r} refused, {current!r} kept)")
        candidate = self.parameter_group(variable.group)
        problems = dataclasses.replace(candidate, **{name: value}).problems()
        if problems:
            return f"{'; '.join(problems)} ({current!r} kept)"
        return None

    # ------------------------------------------------------------ model description
    def described_variables(self) -> dict:
        """``{name: (unit, minimum, maximum)}`` of every variable, for the descriptions."""
        return {variable.name: (self._units.get(variable.name),
                                *self._bounds.get(variable.name, (None, None)))
                for variable in self._variables.values()}

    def output_dependencies(self):
        """``{output: value references of the inputs it depends on}`` (None: all inputs)."""
        return {name: None if inputs is None else [self._value_references[i] for i in inputs]
                for name, inputs in self._output_dependencies.items()}

    # ------------------------------------------------------------ FMI life cycle
    @_shielded("SetupExperiment")
    def _setup(self, start_time: float):
        if self._phase is not INSTANTIATED:
            self.log_error(f"{self.FMI}SetupExperiment refused in {self._phase}: it belongs "
                           f"before {self.FMI}EnterInitializationMode")
            return
        self.time = start_time
        self._outputs_stale = True

    @_shielded("EnterInitializationMode")
    def _enter_initialisation(self):
        if self._phase is not INSTANTIATED:
            self.log_error(f"{self.FMI}EnterInitializationMode refused in {self._phase}")
            return
        self._phase = INITIALISATION

    @_shielded("ExitInitializationMode")
    def _exit_initialisation(self):
        if self._phase is not INITIALISATION:
            self.log_error(f"{self.FMI}ExitInitializationMode refused in {self._phase}: "
                           f"call {self.FMI}EnterInitializationMode first")
            return
        if self._core is None and not self._refusal:
            self._prepare_core()
        self._phase = STEPPING

    def _terminate(self):
        self._phase = TERMINATED

    def _step_problem(self, current_time: float, step_size: float) -> str | None:
        if self._phase is INSTANTIATED:
            return (f"the instance is not initialised: {self.FMI}EnterInitializationMode and "
                    f"{self.FMI}ExitInitializationMode come first")
        if self._phase is INITIALISATION:
            return (f"the instance is in initialisation mode: {self.FMI}ExitInitializationMode "
                    "comes first")
        if self._phase is TERMINATED:
            return (f"the instance was terminated ({self.FMI}Terminate): only {self.FMI}Reset or "
                    f"{self.FMI}FreeInstance may follow")
        if self._refusal:
            return "; ".join(self._refusal)
        if self._ended:
            return f"the run is over: {self._ended}; {self.FMI}Reset starts a new one"
        if not (math.isfinite(step_size) and step_size > 0.0):
            return f"communicationStepSize = {step_size!r} s must be finite and > 0"
        too_long = self.core_step_problem(step_size)
        if too_long:
            return too_long
        if not (math.isfinite(current_time)
                and abs(current_time - self.time) <= TIME_TOLERANCE * max(1.0, abs(self.time))):
            return (f"currentCommunicationPoint = {current_time!r} s is not this FMU's time "
                    f"{self.time!r} s (the previous communication point plus its step size)")
        for name in self._input_names:
            value = getattr(self, name)
            if not math.isfinite(value):
                return f"input {name} = {value!r} is not finite at t = {current_time:.9g} s"
        return None

    def _step(self, current_time: float, step_size: float) -> str | None:
        """Do a communication step; None when done, else why it was refused or failed."""
        try:
            problem = self._step_problem(current_time, step_size)
            if problem:
                message = f"step from t = {current_time:.9g} s refused: {problem}"
                self.log_error(message)
                return message
            if self._retune_pending:
                self.retune_core()
                self._retune_pending = False
            try:
                self.core_step(current_time, step_size)
            except ArithmeticError as error:
                self._ended = f"the step from t = {current_time:.9g} s failed ({error})"
                message = (f"step from t = {current_time:.9g} s (h = {step_size:.9g} s) "
                           f"discarded: {error}")
                self.log_error(message)
                return message
        except Exception:  # never let an exception reach pythonfmu (see the module doc)
            self._ended = f"an internal error in the step from t = {current_time:.9g} s"
            message = (f"internal error in the step from t = {current_time:.9g} s; step "
                       f"discarded:\n{traceback.format_exc()}")
            self.log_error(message)
            return message
        # Computed when first read: with direct feedthrough the master sets new inputs first.
        self.time = current_time + step_size
        self._outputs_stale = True
        return None

    # ------------------------------------------------------------ FMU state
    @_shielded("GetFMUstate")
    def _snapshot(self):
        """The whole state, as JSON-ready data (pythonfmu keeps the object as the FMU state;
        None, with an error logged, when it cannot be taken)."""
        return {
            "format": STATE_FORMAT, "model": type(self).__name__, "phase": self._phase,
            "time": self.time, "refusal": list(self._refusal), "ended": self._ended,
            "values": {name: getattr(self, name)
                       for name in (*self._parameter_names, *self._input_names)},
            "outputs": list(self._output_values), "outputs_stale": self._outputs_stale,
            "retune_pending": self._retune_pending,
            "core": None if self._core is None else self._core.get_state(),
        }

    def _restore(self, state):
        try:
            problem = self._state_problem(state)
            if problem:
                self.log_error(f"{self.FMI}SetFMUstate refused, nothing changed: {problem}")
                return
            for name, value in state["values"].items():
                setattr(self, name, value)
            if state["core"] is None:
                self._core = None
            else:
                if self._core is None or self._core_key != self._fixed_parameters():
                    self._core = self.build_core()
                    self._core_key = self._fixed_parameters()
                self._core.set_state(state["core"])
                self.retune_core()
            self._phase = _PHASES[state["phase"]]  # the constant itself: phases compare by identity
            self.time = state["time"]
            self._refusal = list(state["refusal"])
            self._ended = state["ended"]
            self._output_values[:] = state["outputs"]
            self._outputs_stale = state["outputs_stale"]
            self._retune_pending = state["retune_pending"]
        except Exception:  # never let an exception reach pythonfmu (see the module doc)
            self._ended = "an FMU state could not be restored"
            self.log_error(f"internal error in {self.FMI}SetFMUstate; the run is over:\n"
                            f"{traceback.format_exc()}")

    def _state_problem(self, state) -> str | None:
        if not isinstance(state, dict) or state.get("format") != STATE_FORMAT:
            return "not an FMU state of this FMU (unreadable, or of another version)"
        if state.get("model") != type(self).__name__:
            return f"a state of {state.get('model')}, not of {type(self).__name__}"
        if state.get("phase") not in _PHASES or set(state["values"]) != {
                *self._parameter_names, *self._input_names}:
            return "a state of another build of this FMU (its variables differ)"
        return None

    @staticmethod
    def encode_state(state) -> bytes:
        """JSON, floats exactly (``repr``), NaN and infinities as JSON's extensions."""
        try:
            return json.dumps(state).encode("utf-8")
        except Exception:  # never let an exception reach pythonfmu: an empty, unreadable state
            return b""

    @staticmethod
    def decode_state(data: bytes):
        try:
            return json.loads(data.decode("utf-8"))
        except Exception:  # never let an exception reach pythonfmu: fmi2SetFMUstate refuses it
            return None

    # ------------------------------------------------------------ hooks
    @abstractmethod
    def build_core(self):
        """Create the numerical core from the parameters (:class:`ParameterError` if invalid)."""

    @abstractmethod
    def core_outputs(self) -> Sequence[float]:
        """The outputs of the core, in registration order."""

    @abstractmethod
    def core_step(self, current_time: float, step_size: float):
        """Advance the core by one communication step with the current inputs."""

    def core_step_problem(self, step_size: float) -> str | None:
        """Why the core refuses a communication step of ``step_size`` (none by default)."""
        return None

    def retune_core(self):
        """Give the core the current values of the tunable parameters (none by default)."""
