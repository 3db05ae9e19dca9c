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

from .calls import CommonCalls
from .units import declare_unit_and_range, insert_unit_definitions

_KINDS = {float: Real, int: Integer, bool: Boolean}


class Fmi2Adapter(CommonCalls, Fmi2Slave):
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
        """Log ``message`` as an error.  FMI 2.0's logger takes a printf format and pythonfmu
        passes the text as one, so each '%' (of the importer's instance name, of a value's
        text) goes as '%%': a formatting importer would read arguments that are not there."""
        self.log(f"{self.instance_name}: {message}".replace("%", "%%"), Fmi2Status.error)

    # ------------------------------------------------------------ values
    def get_real(self, vrs):
        return self._get_outputs_first(vrs)

    def get_integer(self, vrs):
        return self._get_safely(vrs, int)

    def set_real(self, vrs, values):
        self._set_inputs_first(vrs, values)

    def set_integer(self, vrs, values):
        self._set_safely(vrs, values, int)

    # ------------------------------------------------------------ life cycle
    def setup_experiment(self, start_time: float, stop_time=None, tolerance=None):
        self._setup(start_time)

    def do_step(self, current_time: float, step_size: float) -> bool:
        """True, or False for ``fmi2Discard`` (pythonfmu has no other status)."""
        return self._step(current_time, step_size) is None

    # ------------------------------------------------------------ model description
    def to_xml(self, model_options=dict()) -> Element:
        """pythonfmu's description completed with units, ranges, dependencies,
        InitialUnknowns and the FMU-state capabilities."""
        root = super().to_xml(model_options)
        cosimulation = root.find("CoSimulation")
        cosimulation.set("canGetAndSetFMUstate", "true")
        cosimulation.set("canSerializeFMUstate", "true")
        described = self.described_variables()
        insert_unit_definitions(root, cosimulation,
                                (unit for unit, _, _ in described.values() if unit is not None))

        index_of = {}
        for position, scalar in enumerate(root.find("ModelVariables"), start=1):
            name = scalar.get("name")
            index_of[name] = position
            declare_unit_and_range(scalar[0], *described[name])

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
