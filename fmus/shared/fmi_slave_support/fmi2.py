"""The FMI 2.0 wrapper: :class:`~.logic.SlaveLogic` on pythonfmu's ``Fmi2Slave``.

It maps pythonfmu's calls onto the shared logic and completes pythonfmu 0.7's model
description: units with their SI base units, declared ranges, exact output dependencies,
``InitialUnknowns`` and the FMU-state capabilities.
"""

from __future__ import annotations

from xml.etree.ElementTree import Element, SubElement

from pythonfmu import Boolean, Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real
from pythonfmu.default_experiment import DefaultExperiment
from pythonfmu.enums import Fmi2Initial, Fmi2Status

from .logic import SlaveLogic
from .units import base_unit_attributes

_KINDS = {float: Real, int: Integer, bool: Boolean}


class Fmi2Adapter(Fmi2Slave):
    """The pythonfmu side of an FMI 2.0 slave; an FMU's class is ``(Model, Fmi2Adapter)``."""

    FMI = "fmi2"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        start, stop, step = self.experiment
        self.default_experiment = DefaultExperiment(start_time=start, stop_time=stop,
                                                    step_size=step)

    def declare_builtin_variables(self):
        """FMI 2.0 needs none (time is not a variable)."""

    def declare_variable(self, variable, description: str) -> int:
        """Register ``variable`` (a ``logic._Variable``) with pythonfmu; its value reference."""
        if variable.causality == "parameter":
            options = dict(causality=Fmi2Causality.parameter,
                           variability=(Fmi2Variability.tunable if variable.tunable
                                        else Fmi2Variability.fixed))
        elif variable.causality == "input":
            options = dict(causality=Fmi2Causality.input)
        else:
            options = dict(causality=Fmi2Causality.output, variability=Fmi2Variability.continuous,
                           initial=Fmi2Initial.calculated)
        scalar = _KINDS[variable.kind](variable.name, description=description, **options)
        self.register_variable(scalar)
        return scalar.value_reference

    def log_error(self, message: str):
        self.log(f"{self.instance_name}: {message}", Fmi2Status.error)

    # ------------------------------------------------------------ values
    def get_real(self, vrs):
        return self._get_outputs_first(vrs)

    def get_integer(self, vrs):
        return self._get_safely(vrs, int)

    def get_boolean(self, vrs):
        return self._get_safely(vrs, bool)

    def get_string(self, vrs):
        return self._get_safely(vrs, str)

    def set_real(self, vrs, values):
        self._set_inputs_first(vrs, values)

    def set_integer(self, vrs, values):
        self._set_safely(vrs, values, int)

    def set_boolean(self, vrs, values):
        self._set_safely(vrs, values, bool)

    def set_string(self, vrs, values):
        self._set_safely(vrs, values, str)

    # ------------------------------------------------------------ life cycle
    def setup_experiment(self, start_time: float, stop_time=None, tolerance=None):
        self._setup(start_time)

    def enter_initialization_mode(self):
        self._enter_initialisation()

    def exit_initialization_mode(self):
        self._exit_initialisation()

    def do_step(self, current_time: float, step_size: float) -> bool:
        """True, or False for ``fmi2Discard`` (pythonfmu has no other status)."""
        return self._step(current_time, step_size) is None

    def terminate(self):
        self._terminate()

    # ------------------------------------------------------------ FMU state
    def _get_fmu_state(self):
        return self._snapshot()

    def _set_fmu_state(self, state):
        self._restore(state)

    # pythonfmu calls these two on the class
    _fmu_state_to_bytes = staticmethod(SlaveLogic.encode_state)
    _fmu_state_from_bytes = staticmethod(SlaveLogic.decode_state)

    # ------------------------------------------------------------ model description
    def to_xml(self, model_options=dict()) -> Element:
        """pythonfmu's description completed with units, ranges, dependencies,
        InitialUnknowns and the FMU-state capabilities."""
        root = super().to_xml(model_options)
        cosimulation = root.find("CoSimulation")
        cosimulation.set("canGetAndSetFMUstate", "true")
        cosimulation.set("canSerializeFMUstate", "true")
        described = {name: (unit, low, high) for name, unit, low, high in self.described_variables()}
        units = sorted({unit for unit, _, _ in described.values() if unit is not None})
        if units:
            definitions = Element("UnitDefinitions")
            for unit in units:
                SubElement(SubElement(definitions, "Unit", name=unit), "BaseUnit",
                           base_unit_attributes(unit))
            root.insert(list(root).index(cosimulation) + 1, definitions)

        index_of = {}
        for position, scalar in enumerate(root.find("ModelVariables"), start=1):
            name = scalar.get("name")
            index_of[name] = position
            unit, low, high = described[name]
            for attribute, value in (("unit", unit), ("min", low), ("max", high)):
                if value is not None:
                    scalar[0].set(attribute, value if attribute == "unit" else repr(value))

        structure = root.find("ModelStructure")
        outputs = structure.find("Outputs")
        if outputs is not None:
            dependencies = self.output_dependencies()
            name_of = {vr: variable.name for vr, variable in self.vars.items()}
            for unknown in outputs:
                name = self.vars[int(unknown.get("index")) - 1].name
                if dependencies[name] is not None:
                    unknown.set("dependencies", " ".join(str(index_of[name_of[vr]])
                                                         for vr in dependencies[name]))
            initial = SubElement(structure, "InitialUnknowns")
            for unknown in outputs:
                SubElement(initial, "Unknown", index=unknown.get("index"))
        return root
