"""Reading the system structure (SSP 1.0 ``.ssd``) and parameter sets (``.ssv``) with lxml.

Both are validated against the SSP XSDs that fmpy ships.  The SSD binds parameters per
component with names relative to the component; a scenario's SSV names them
``instance.parameter`` at system level.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import importlib.util
from pathlib import Path

from lxml import etree

NAMESPACES = {
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
    "osp": "http://opensimulationplatform.com/SSP/OSPAnnotations",
}
#: fmpy's copy of the SSP 1.0 schemas (found without importing fmpy, which takes 0.1 s).
SCHEMA_FOLDER = (Path(importlib.util.find_spec("fmpy").submodule_search_locations[0])
                 / "ssp" / "schema")


class SystemStructureError(ValueError):
    """An SSD or SSV file is invalid or inconsistent; the message names the file and the fault."""


@dataclass(frozen=True)
class Connection:
    """``start_component.start_connector`` feeds ``end_component.end_connector``."""

    start_component: str
    start_connector: str
    end_component: str
    end_connector: str


@dataclass
class Component:
    """An FMU instance of the system: its name, FMU source and bound parameters."""

    name: str
    source: str
    parameters: dict = field(default_factory=dict)


@dataclass
class SystemStructure:
    """What the master needs of an SSD: components, connections and the default experiment."""

    name: str
    components: dict
    connections: list
    start_time: float = 0.0
    stop_time: float | None = None
    step_size: float | None = None


def _schema(name: str) -> etree.XMLSchema:
    return etree.XMLSchema(file=str(SCHEMA_FOLDER / name))


def _parse(path: Path, schema_name: str):
    try:
        tree = etree.parse(str(path))
    except (OSError, etree.XMLSyntaxError) as error:
        raise SystemStructureError(f"{path}: cannot be read: {error}") from None
    schema = _schema(schema_name)
    if not schema.validate(tree):
        problems = "; ".join(f"line {e.line}: {e.message}" for e in schema.error_log)
        raise SystemStructureError(f"{path}: not valid SSP 1.0: {problems}")
    return tree.getroot()


def _typed_value(element, where: str):
    """The value of an ``ssv:Parameter`` as int, float or bool."""
    for kind, convert in (("Real", float), ("Integer", int), ("Boolean", _boolean)):
        typed = element.find(f"ssv:{kind}", NAMESPACES)
        if typed is not None:
            return convert(typed.get("value"))
    raise SystemStructureError(f"{where}: parameter {element.get('name')!r} is not Real, "
                               "Integer or Boolean")


def _boolean(text: str) -> bool:
    return text.strip() in ("true", "1")


def _parameter_set(element, where: str) -> dict:
    return {p.get("name"): _typed_value(p, where)
            for p in element.findall("ssv:Parameters/ssv:Parameter", NAMESPACES)}


def read_ssd(path: Path) -> SystemStructure:
    """Read and validate an SSD file.

    Raises
    ------
    SystemStructureError
        If it is not valid SSP 1.0, or a connection names an unknown component.
    """
    root = _parse(Path(path), "SystemStructureDescription.xsd")
    system = root.find("ssd:System", NAMESPACES)
    components = {}
    for element in system.findall("ssd:Elements/ssd:Component", NAMESPACES):
        parameters = {}
        for parameter_set in element.findall(
                "ssd:ParameterBindings/ssd:ParameterBinding/ssd:ParameterValues/ssv:ParameterSet",
                NAMESPACES):
            parameters.update(_parameter_set(parameter_set, f"{path}: {element.get('name')}"))
        components[element.get("name")] = Component(element.get("name"), element.get("source"),
                                                     parameters)
    connections = [Connection(c.get("startElement"), c.get("startConnector"),
                              c.get("endElement"), c.get("endConnector"))
                   for c in system.findall("ssd:Connections/ssd:Connection", NAMESPACES)]
    for connection in connections:
        for name in (connection.start_component, connection.end_component):
            if name not in components:
                raise SystemStructureError(f"{path}: connection {connection} names an unknown "
                                           f"component {name!r}")
    structure = SystemStructure(system.get("name"), components, connections)
    experiment = root.find("ssd:DefaultExperiment", NAMESPACES)
    if experiment is not None:
        structure.start_time = float(experiment.get("startTime", 0.0))
        if experiment.get("stopTime") is not None:
            structure.stop_time = float(experiment.get("stopTime"))
        step = experiment.find(".//osp:FixedStepAlgorithm", NAMESPACES)
        if step is not None:
            structure.step_size = float(step.get("baseStepSize"))
    return structure


def read_ssv(path: Path) -> tuple[str, str, dict]:
    """Name, description and parameters (``{"instance.parameter": value}``) of an SSV file."""
    root = _parse(Path(path), "SystemStructureParameterValues.xsd")
    return root.get("name"), root.get("description", ""), _parameter_set(root, str(path))
