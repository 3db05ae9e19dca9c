"""The FMI 3.0 wrapper: :class:`~.logic.SlaveLogic` on pythonfmu3's ``Fmi3Slave``.

It maps pythonfmu3's calls onto the shared logic (so an FMI 3.0 FMU computes the numbers
of its FMI 2.0 twin by the same code) and completes pythonfmu3 0.3.4's model description:
the independent variable ``time``, units with their SI base units, declared ranges, exact
output ``dependencies``, ``canHandleVariableCommunicationStepSize="true"`` (its Python
build API writes false by mistake) and the FMU-state capabilities.

pythonfmu3's ``fmi3DoStep`` writes only the status and ``terminateSimulation``;
``eventHandlingNeeded`` and ``earlyReturn`` are left as the importer initialised them
(these FMUs have no events and never return early).
"""

from __future__ import annotations

from xml.etree.ElementTree import Element

from pythonfmu3 import Boolean, Fmi3Causality, Fmi3Status, Fmi3Variability
from pythonfmu3 import Float64, Int32
from pythonfmu3.cosimulation import CoSimulation
from pythonfmu3.default_experiment import DefaultExperiment
from pythonfmu3.enums import Fmi3Initial
from pythonfmu3.fmi3slave import Fmi3SlaveBase, Fmi3StepResult
from pythonfmu3.modelexchange import ModelExchange

from .calls import CommonCalls
from .logic import _Variable
from .units import declare_unit_and_range, insert_unit_definitions

_KINDS = {float: Float64, int: Int32, bool: Boolean}
_OK = Fmi3StepResult(status=Fmi3Status.ok)
_DISCARD = Fmi3StepResult(status=Fmi3Status.discard)


class _Fmi3Wrapper(CommonCalls, Fmi3SlaveBase):
    """What the co-simulation and the Model Exchange wrappers share."""

    FMI = "fmi3"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.time = 0.0  # pythonfmu3's ModelExchange checks it right after this __init__
        for attribute in ("description", "author", "version"):  # pythonfmu3 reads the instance's
            setattr(self, attribute, getattr(type(self), attribute, None))
        start, stop, step = self.experiment
        self.default_experiment = DefaultExperiment(start_time=start, stop_time=stop,
                                                    step_size=step)

    def declare_builtin_variables(self):
        """FMI 3.0's independent variable ``time`` [s]."""
        self._declare(_Variable("time", float, "independent"), "Simulation time")
        self._note_unit("time", "s")

    def declare_variable(self, variable, description: str) -> int:
        """Register ``variable`` (a ``logic._Variable``) with pythonfmu3; its value reference."""
        if variable.causality == "parameter":
            options = dict(causality=Fmi3Causality.parameter,
                           variability=(Fmi3Variability.tunable if variable.tunable
                                        else Fmi3Variability.fixed))
        elif variable.causality == "input":
            options = dict(causality=Fmi3Causality.input, variability=Fmi3Variability.continuous)
        elif variable.causality == "independent":
            options = dict(causality=Fmi3Causality.independent,
                           variability=Fmi3Variability.continuous)
        elif variable.causality == "state":
            options = dict(causality=Fmi3Causality.local, variability=Fmi3Variability.continuous,
                           initial=Fmi3Initial.exact, setter=self.state_setter(variable.name))
        elif variable.causality == "derivative":
            options = dict(causality=Fmi3Causality.local, variability=Fmi3Variability.continuous,
                           initial=Fmi3Initial.calculated,
                           derivative=self._value_references[variable.state])
        else:
            options = dict(causality=Fmi3Causality.output, variability=Fmi3Variability.continuous,
                           initial=Fmi3Initial.calculated)
        scalar = _KINDS[variable.kind](variable.name, description=description, **options)
        self.register_variable(scalar)
        return scalar.value_reference

    def log_error(self, message: str):
        self.log(f"{self.instance_name}: {message}", Fmi3Status.error)

    # ------------------------------------------------------------ values
    def get_float64(self, vrs):
        return self._get_outputs_first(vrs)

    def get_int32(self, vrs):
        return self._get_safely(vrs, int)

    def get_int64(self, vrs):
        return self._refused(vrs, "Int64")

    def get_uint64(self, vrs):
        return self._refused(vrs, "UInt64")

    def set_float64(self, vrs, values):
        self._set_inputs_first(vrs, values)

    def set_int32(self, vrs, values):
        self._set_safely(vrs, values, int)

    def set_int64(self, vrs, values):
        self._refused(vrs, "Int64", values)

    def set_uint64(self, vrs, values):
        self._refused(vrs, "UInt64", values)

    # ------------------------------------------------------------ life cycle
    def setup_experiment(self, start_time: float):
        self._setup(start_time)

    # ------------------------------------------------------------ model description
    def to_xml(self, model_options=dict()) -> Element:
        """pythonfmu3's description completed with units, ranges, output dependencies,
        variable step sizes and the FMU-state capabilities."""
        root = super().to_xml(model_options)
        cosimulation = root.find("CoSimulation")
        if cosimulation is not None:
            cosimulation.set("canHandleVariableCommunicationStepSize", "true")
            cosimulation.set("canGetAndSetFMUState", "true")
            cosimulation.set("canSerializeFMUState", "true")
        else:  # Model Exchange: no FMU state (the integrator's states are variables)
            cosimulation = root.find("ModelExchange")
        described = self.described_variables()
        insert_unit_definitions(root, cosimulation,
                                (unit for unit, _, _ in described.values() if unit is not None))
        for variable in root.find("ModelVariables"):
            declare_unit_and_range(variable, *described[variable.get("name")])
        dependencies = self.output_dependencies()
        name_of = {vr: variable.name for vr, variable in self.vars.items()}
        for unknown in root.find("ModelStructure"):
            if unknown.tag == "Output":  # initial unknowns depend on all knowns (no list)
                depends_on = dependencies[name_of[int(unknown.get("valueReference"))]]
                if depends_on is not None:
                    unknown.set("dependencies", " ".join(map(str, depends_on)))
        return root


class Fmi3Adapter(_Fmi3Wrapper, CoSimulation):
    """The pythonfmu3 side of an FMI 3.0 co-simulation slave; an FMU's class is
    ``(Model, Fmi3Adapter, Fmi3Slave)`` (pythonfmu3 finds it by that base's name)."""

    def do_step(self, current_time: float, step_size: float) -> Fmi3StepResult:
        """fmi3OK, or fmi3Discard where the FMI 2.0 twin returns fmi2Discard."""
        return _OK if self._step(current_time, step_size) is None else _DISCARD


class Fmi3ModelExchangeAdapter(_Fmi3Wrapper, ModelExchange):
    """The pythonfmu3 side of an FMI 3.0 Model Exchange model; an FMU's class is
    ``(Model, Fmi3ModelExchangeAdapter, Fmi3SlaveBase)``.  The importer's solver integrates
    the states the model registered with ``add_state``."""

    def get_continuous_state_derivatives(self):
        return self.state_derivatives()

    def set_time(self, time: float):
        self.time = time
        self._outputs_stale = True
