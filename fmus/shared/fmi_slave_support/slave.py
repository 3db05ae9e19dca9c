"""``CoreSlave``: a pythonfmu ``Fmi2Slave`` that delegates to a numerical core.

Error statuses.  pythonfmu 0.7 turns a Python exception into ``fmi2Fatal`` and, measured
here, corrupts the interpreter doing so (the importing process segfaults a few raises
later); a ``do_step`` returning False is ``fmi2Discard``; it has no other error path.  So no
exception ever leaves a :class:`CoreSlave`:

* invalid parameters are logged when the core is built (at ``fmi2ExitInitializationMode``,
  or at the first output read in initialisation mode) with status ``fmi2Error`` and
  category ``logStatusError``, one message per parameter naming it and its value.  The
  instance is then *refused*: its outputs are NaN and every ``fmi2DoStep`` returns
  ``fmi2Discard`` with the same reasons;
* a step that cannot be completed (a non-finite input, or the core raising an
  ``ArithmeticError``, e.g. because its state became non-finite) is logged the same way
  with the simulated time and returns ``fmi2Discard``; the core keeps the state it had
  before the step;
* any other exception of the core is logged as an internal error with its traceback and
  also returns ``fmi2Discard``.
"""

from __future__ import annotations

from abc import abstractmethod
import dataclasses
import math
import traceback
from typing import Callable, Sequence
from xml.etree.ElementTree import Element, SubElement

from pythonfmu import Boolean, Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real
from pythonfmu.default_experiment import DefaultExperiment
from pythonfmu.enums import Fmi2Initial, Fmi2Status


class ParameterError(ValueError):
    """Raised by a core factory for invalid parameters; one message per parameter."""

    def __init__(self, problems: Sequence[str]):
        self.problems = list(problems)
        super().__init__("; ".join(self.problems))


_KINDS = {float: Real, int: Integer, bool: Boolean}


class CoreSlave(Fmi2Slave):
    """Base class of this project's slaves.

    A subclass registers its variables with :meth:`add_parameter`, :meth:`add_input` and
    :meth:`add_output` and implements three hooks:

    ``build_core()``
        Create the numerical core from the current parameter values; raise
        :class:`ParameterError` for invalid ones.
    ``core_outputs()``
        Return the outputs at :attr:`time`, in registration order, as a sequence of floats.
    ``core_step(current_time, step_size)``
        Advance the core with the current inputs.  A core that cannot complete the step
        raises an ``ArithmeticError`` (or a subclass of its own) and keeps its state.

    During initialisation mode the core is rebuilt lazily whenever a parameter changed,
    so outputs read there (for a master's initial exchange) follow the parameters.
    """

    author = "flexible-robot co-simulation components"
    version = "0.1.0"
    #: The paper's scenarios: 42 s at a 1 ms communication step.
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=42.0, step_size=1e-3)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self._units: dict[str, str] = {}
        self._output_names: list[str] = []
        self._output_dependencies: dict[str, tuple[str, ...] | None] = {}
        self._output_values: list[float] = []
        self._parameter_names: set[str] = set()
        self._input_names: list[str] = []
        self._core = None
        #: The communication point the outputs belong to [s].
        self.time = 0.0
        self._refusal: list[str] = []
        self._outputs_stale = False
        self._output_index: dict[int, int] = {}  # value reference -> position in the outputs
        self._input_attributes: dict[int, tuple[str, bool]] = {}  # vr -> (name, feedthrough)

    # ------------------------------------------------------------ registration
    def add_parameter(self, name: str, default, description: str, unit: str | None = None):
        """Register a fixed parameter whose type follows ``default`` (float, int or bool)."""
        setattr(self, name, default)
        kind = _KINDS[type(default)]
        self.register_variable(kind(name, causality=Fmi2Causality.parameter,
                                    variability=Fmi2Variability.fixed, description=description,
                                    setter=self._parameter_setter(name)))
        self._parameter_names.add(name)
        self._note_unit(name, unit)

    def add_parameter_group(self, group):
        """Register every field of the dataclass ``group`` as a parameter.

        The fields carry their unit and description (``model_parameters.parameter``).
        """
        for field in dataclasses.fields(group):
            self.add_parameter(field.name, field.default, field.metadata["description"],
                               field.metadata["unit"])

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
        setter = self._feedthrough_setter(name) if feedthrough else None
        variable = Real(name, causality=Fmi2Causality.input, description=description, setter=setter)
        self.register_variable(variable)
        self._input_attributes[variable.value_reference] = (name, feedthrough)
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
        variable = Real(name, causality=Fmi2Causality.output, variability=Fmi2Variability.continuous,
                        initial=Fmi2Initial.calculated, description=description,
                        getter=self._output_getter(index))
        self.register_variable(variable)
        self._output_index[variable.value_reference] = index
        self._note_unit(name, unit)

    def add_outputs(self, table: dict, depends_on: Sequence[str] | None = None):
        """Register ``{name: (unit, description)}`` as outputs with the same dependencies."""
        for name, (unit, description) in table.items():
            self.add_output(name, description, unit, depends_on)

    def _note_unit(self, name, unit):
        if unit is not None:
            self._units[name] = unit

    def _parameter_setter(self, name) -> Callable:
        def set_parameter(value):
            setattr(self, name, value)
            self._core = None  # rebuilt from the new values when next needed
            self._refusal = []
        return set_parameter

    def _feedthrough_setter(self, name) -> Callable:
        def set_input(value):
            setattr(self, name, value)
            self._outputs_stale = True
        return set_input

    def _output_getter(self, index) -> Callable:
        def get_output():
            self._ensure_outputs()
            return self._output_values[index]
        return get_output

    def _ensure_outputs(self):
        if self._core is None:
            if not self._refusal:
                self._prepare_core()
        elif self._outputs_stale:
            self._refresh_outputs()

    # ------------------------------------------------------------ fast value access
    def get_real(self, vrs):
        """pythonfmu's ``get_real``, reading outputs straight from the output array."""
        self._ensure_outputs()
        index, values = self._output_index, self._output_values
        try:
            return [values[index[vr]] for vr in vrs]
        except KeyError:  # not only outputs: pythonfmu's general path
            return super().get_real(vrs)

    def set_real(self, vrs, values):
        """pythonfmu's ``set_real``, writing inputs straight to their attributes."""
        attributes = self._input_attributes
        try:
            targets = [attributes[vr] for vr in vrs]
        except KeyError:  # not only inputs: pythonfmu's general path
            return super().set_real(vrs, values)
        for (name, feedthrough), value in zip(targets, values):
            setattr(self, name, value)
            if feedthrough:
                self._outputs_stale = True

    # ------------------------------------------------------------ model description
    def to_xml(self, model_options=dict()) -> Element:
        """pythonfmu's description completed with units, dependencies and InitialUnknowns."""
        root = super().to_xml(model_options)
        children = list(root)
        after_cosimulation = children.index(root.find("CoSimulation")) + 1
        unit_definitions = Element("UnitDefinitions")
        for unit in sorted(set(self._units.values())):
            SubElement(unit_definitions, "Unit", name=unit)
        if len(unit_definitions):
            root.insert(after_cosimulation, unit_definitions)

        index_of = {}
        for position, scalar in enumerate(root.find("ModelVariables"), start=1):
            name = scalar.get("name")
            index_of[name] = position
            if name in self._units:
                scalar[0].set("unit", self._units[name])

        structure = root.find("ModelStructure")
        outputs = structure.find("Outputs")
        if outputs is not None:
            for unknown in outputs:
                name = self.vars[int(unknown.get("index")) - 1].name
                depends_on = self._output_dependencies[name]
                if depends_on is not None:
                    unknown.set("dependencies", " ".join(str(index_of[d]) for d in depends_on))
            initial = SubElement(structure, "InitialUnknowns")
            for name in self._output_names:
                SubElement(initial, "Unknown", index=str(index_of[name]))
        return root

    # ------------------------------------------------------------ FMI life cycle
    def _log_error(self, message: str):
        self.log(f"{self.instance_name}: {message}", Fmi2Status.error)

    def _prepare_core(self):
        """Build the core, or record and log why the parameters are refused."""
        try:
            self._core = self.build_core()
        except ParameterError as error:
            self._refusal = [f"invalid parameter {problem}" for problem in error.problems]
        except Exception:  # never let an exception reach pythonfmu (see the module doc)
            self._refusal = [f"internal error building the model:\n{traceback.format_exc()}"]
        if self._refusal:
            for reason in self._refusal:
                self._log_error(reason)
            self._output_values[:] = [math.nan] * len(self._output_values)
        else:
            self._refresh_outputs()

    def _refresh_outputs(self):
        self._outputs_stale = False
        try:
            self._output_values[:] = self.core_outputs()
        except Exception:  # never let an exception reach pythonfmu (see the module doc)
            self._log_error(f"internal error computing the outputs:\n{traceback.format_exc()}")
            self._output_values[:] = [math.nan] * len(self._output_values)

    def setup_experiment(self, start_time: float, stop_time=None, tolerance=None):
        self.time = start_time
        self._outputs_stale = True

    def exit_initialization_mode(self):
        if self._core is None and not self._refusal:
            self._prepare_core()

    def do_step(self, current_time: float, step_size: float) -> bool:
        if self._refusal:
            self._log_error(f"step from t = {current_time:.9g} s refused: "
                            + "; ".join(self._refusal))
            return False
        for name in self._input_names:
            value = getattr(self, name)
            if not math.isfinite(value):
                self._log_error(f"input {name} = {value!r} is not finite at "
                                f"t = {current_time:.9g} s; step discarded")
                return False
        try:
            self.core_step(current_time, step_size)
        except ArithmeticError as error:
            self._log_error(f"step from t = {current_time:.9g} s (h = {step_size:.9g} s) "
                            f"discarded: {error}")
            return False
        except Exception:  # never let an exception reach pythonfmu (see the module doc)
            self._log_error(f"internal error in the step from t = {current_time:.9g} s; step "
                            f"discarded:\n{traceback.format_exc()}")
            return False
        # Computed when first read: with direct feedthrough the master sets new inputs first.
        self.time = current_time + step_size
        self._outputs_stale = True
        return True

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
