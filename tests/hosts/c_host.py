"""Build the C importer (``fmi_host.c``, FMI 2.0 or 3.0) and the configuration it reads.

The configuration comes from the SSD (components in its order, connections) and each FMU's
model description (GUID, value references of the inputs and Real outputs, parameter types);
nothing is hard-coded in the C program.  It runs under exactly the environment the export
README tells users to set: ``LD_PRELOAD``, ``PYTHONHOME``, ``PYTHONPATH`` and nothing else.
"""

from __future__ import annotations

from pathlib import Path, PureWindowsPath
import hashlib
import shutil
import subprocess

import fmpy

from flexible_robot_cosim.orchestrator.master.scenario import component_parameters
from flexible_robot_cosim.orchestrator.ssp_io.package import list_scenarios
from flexible_robot_cosim.orchestrator.packaging.export import python_environment
from flexible_robot_cosim.orchestrator.ssp_io.package import extract_ssp
from flexible_robot_cosim.orchestrator.ssp_io.system_structure import read_ssd

SOURCE = Path(__file__).parent / "fmi_host.c"
_TYPES = {"Real": "real", "Float64": "real", "Integer": "integer", "Int32": "integer",
          "Boolean": "boolean"}


def compile_host(folder: Path, fmi_version: int = 2, source: Path = SOURCE) -> Path:
    """``gcc`` the host ``source`` (default: ``fmi_host.c``) for ``fmi_version`` into
    ``folder`` (``fmi2_host``, ``stress2_host``...); the executable's path."""
    executable = folder / f"{source.stem.replace('_host', '')}{fmi_version}_host"
    subprocess.run([shutil.which("gcc") or "cc", "-O2", "-Wall", "-Werror",
                    f"-DFMI_VERSION={fmi_version}", "-o", str(executable), str(source), "-ldl",
                    "-lpthread"], check=True, capture_output=True, text=True)
    return executable


#: How a Windows importer writes an FMI 2.0 ``fmuResourceLocation`` (the FMU unpacked in
#: ``Z:\a b\``): ``uri`` ``file:///Z:/a%20b/resources`` (RFC 8089, as FMPy and the FMI
#: Library do), ``file-slash`` ``file:/Z:/a%20b/resources`` (no authority, as Java's
#: ``File.toURI`` does), ``raw-backslash`` ``file:///Z:\a b\resources`` (a path glued to the
#: scheme, as some tools do).
RESOURCE_FORMS = ("uri", "file-slash", "raw-backslash")


class Loaded:
    """An FMU extracted into a folder of its own under ``folder`` (the caller's, so that it
    goes with it: a self-contained FMU unpacks to 100 MB; the same FMU file is extracted once
    there, for both systems' hosts) and what the host needs of its model description
    (``resource_form``: of the Windows ``fmuResourceLocation``, see :data:`RESOURCE_FORMS`)."""

    def __init__(self, fmu: Path, instance: str, folder: Path, system: str = "linux",
                 resource_form: str = "uri"):
        self.instance, self.system, self.resource_form = instance, system, resource_form
        self.description = fmpy.read_model_description(str(fmu))
        digest = hashlib.sha256(str(Path(fmu).resolve()).encode()).hexdigest()[:12]
        self.folder = folder / f"{instance}_{Path(fmu).stem}_{digest}"
        if not self.folder.is_dir():
            fmpy.extract(str(fmu), str(self.folder))
        self.variables = {v.name: v for v in self.description.modelVariables}
        self.inputs = [v.name for v in self.description.modelVariables if v.causality == "input"]
        self.outputs = [v.name for v in self.description.modelVariables
                        if v.causality == "output" and v.type in ("Real", "Float64")]

    def declaration(self) -> str:
        """The host's ``fmu`` line: on Windows (Wine), the ``Z:`` paths of the same files."""
        identifier = self.description.coSimulation.modelIdentifier
        three = self.description.fmiVersion.startswith("3")
        platform, suffix = {("linux", False): ("linux64", ".so"),
                            ("linux", True): ("x86_64-linux", ".so"),
                            ("windows", False): ("win64", ".dll"),
                            ("windows", True): ("x86_64-windows", ".dll")}[self.system, three]
        binary = self.folder / "binaries" / platform / f"{identifier}{suffix}"
        resources = self.folder / "resources"
        if self.system == "windows":
            binary, resources = wine_path(binary), PureWindowsPath(wine_path(resources))
        if three:  # a platform tuple, a resource path
            location = f"{resources}{'/' if self.system == 'linux' else chr(92)}"
        elif self.system == "linux" or self.resource_form == "uri":
            location = resources.as_uri()
        elif self.resource_form == "file-slash":
            location = "file:/" + resources.as_uri()[len("file:///"):]
        else:
            location = f"file:///{resources}"
        token = self.description.instantiationToken if three else self.description.guid
        return "\t".join(["fmu", str(binary), self.instance, token, location])

    def parameter_lines(self, index: int, values: dict) -> list[str]:
        lines = []
        for name, value in values.items():
            variable = self.variables[name]
            number = float(value) if _TYPES[variable.type] == "real" else int(value)
            lines.append(f"{_TYPES[variable.type]} {index} {variable.valueReference} {number!r}")
        return lines

    def variable_lines(self, index: int) -> list[str]:
        return ([f"input {index} {self.variables[n].valueReference}" for n in self.inputs]
                + [f"output {index} {self.variables[n].valueReference}" for n in self.outputs])


def wine_path(path: Path) -> str:
    """``path`` as a Windows program under Wine names it (Wine's ``Z:`` drive is ``/``)."""
    return "Z:" + str(Path(path).resolve()).replace("/", "\\")


def system_config(package: Path, scenario_id: str, folder: Path, stop_time: float,
                  step: float = 1e-3, system: str = "linux") -> tuple[Path, list[str]]:
    """The configuration of ``package``'s closed loop with ``scenario_id``'s parameters, and
    the names ``instance.output`` of the host's output columns (``system``: the binaries
    the host loads, ``"linux"`` or ``"windows"``)."""
    ssd = folder / "ssp" / "SystemStructure.ssd"
    structure = read_ssd(ssd if ssd.is_file() else extract_ssp(package, folder / "ssp"))
    scenario = next(s for s in list_scenarios(package) if s.id == scenario_id)
    parameters = component_parameters(structure, scenario, {})
    loaded = [Loaded(folder / "ssp" / c.source, name, folder / "unpacked", system)
              for name, c in structure.components.items()]
    position = {fmu.instance: i for i, fmu in enumerate(loaded)}
    lines = [fmu.declaration() for fmu in loaded]
    for i, fmu in enumerate(loaded):
        lines += fmu.parameter_lines(i, parameters.get(fmu.instance, {})) + fmu.variable_lines(i)
    for c in structure.connections:
        to, source = position[c.end_component], position[c.start_component]
        lines.append(f"connect {to} {loaded[to].inputs.index(c.end_connector)} {source} "
                     f"{loaded[source].outputs.index(c.start_connector)}")
    lines.append(f"run 0.0 {step!r} {round(stop_time / step)}")
    config = folder / f"system-{system}.cfg"
    config.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return config, [f"{fmu.instance}.{name}" for fmu in loaded for name in fmu.outputs]


def single_config(fmu: Path, folder: Path, start_values: dict, inputs: dict,
                  steps: int, step: float = 1e-3, system: str = "linux",
                  resource_form: str = "uri") -> tuple[Path, list[str]]:
    """One FMU alone, its inputs held at ``inputs``."""
    loaded = Loaded(fmu, "alone", folder / "unpacked", system, resource_form)
    lines = [loaded.declaration(), *loaded.parameter_lines(0, {**start_values, **inputs}),
             *loaded.variable_lines(0), f"run 0.0 {step!r} {steps}"]
    config = folder / f"alone-{system}.cfg"
    config.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return config, loaded.outputs


def run_host(executable: Path, config: Path, environment: dict | None = None):
    """Run the host under ``env -i`` plus ``environment`` (default: the export README's)."""
    env = python_environment() if environment is None else environment
    return subprocess.run(["env", "-i", *(f"{k}={v}" for k, v in env.items()), str(executable),
                           str(config)], capture_output=True, text=True, timeout=600)
