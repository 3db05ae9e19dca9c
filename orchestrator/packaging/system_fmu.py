"""``FlexibleRobotSystem.fmu``: the closed loop as one FMU, for tools that import one FMU but
no SSP (Simulink, the paper's own tool among them).

fmu-manipulation-toolbox's ``fmucontainer`` packs the four FMI 2.0 FMUs, wired as the SSD
wires them, into one FMI 2.0 co-simulation FMU whose native ``container.so`` steps them in
*sequential* mode, in our master's Gauss-Seidel order.  The embedded FMUs are named after
their SSD components, so the container's parameters are named ``instance.parameter`` as in
the scenario sets (``estimator.mode``, ``controller.Ks``: every parameter is exposed); the
SSD's default bindings (the baseline's switches) are their start values.  Its outputs are
the tip, the reference, the deflections, the torques, λ and α, under their FMUs' names.

What the container computes (its ``container_do_one_step_sequential``): each FMU in turn gets
its inputs from the link buffers, steps, and writes its outputs to the buffers, so an FMU
later in the order steps with the outputs the earlier ones have *after* their step, and a
feedthrough FMU's outputs are read right after its step, with the inputs it had before.  With
no FMU that both has memory and feedthrough (``baseline``: the estimator passes the
measurements through, the PD law is memoryless) that is our Gauss-Seidel master exactly; a
filtering estimator's outputs then pair its new prior with the previous measurement, and the
PID's its new integral with the previous error: a different algorithm (the runs differ from
the second step on; see the export README).
"""

from __future__ import annotations

from pathlib import Path
import shutil
import subprocess
import sys
import tempfile
import zipfile

from ..master.algorithm import Wiring
from ..master.fmu_slave import FmuSlave
from ..ssp_io.package import extract_ssp
from ..ssp_io.system_structure import read_ssd

SYSTEM_NAME = "FlexibleRobotSystem"

#: The container's outputs, named as in their FMU: (component, output) — tip, reference,
#: deflections, torques, λ, α.
OUTPUTS = (("plant", "x_tip"), ("plant", "y_tip"), ("trajectory", "x_ref"),
           ("trajectory", "y_ref"), ("plant", "delta1"), ("plant", "delta2"),
           ("controller", "tau1"), ("controller", "tau2"), ("controller", "lambda"),
           ("estimator", "alpha"))


def _start_text(value) -> str:
    if isinstance(value, bool):
        return "1" if value else "0"
    return repr(value)


def container_description(package: Path, folder: Path) -> Path:
    """Write ``folder/<SYSTEM_NAME>.csv`` and the FMUs it names (``<component>.fmu``)."""
    structure = read_ssd(extract_ssp(package, folder / "ssp"))
    slaves = []
    for name, component in structure.components.items():
        shutil.copy2(folder / "ssp" / component.source, folder / f"{name}.fmu")
        slaves.append(FmuSlave(name, folder / f"{name}.fmu"))
    order = [slaves[i].name for i in Wiring(slaves, structure.connections).gauss_seidel_order()]
    rows = ["rule;from_fmu;from_port;to_fmu;to_port"]
    rows += [f"FMU;{name}.fmu;;;" for name in order]
    rows += [f"LINK;{c.start_component}.fmu;{c.start_connector};{c.end_component}.fmu;"
             f"{c.end_connector}" for c in structure.connections]
    rows += [f"OUTPUT;{component}.fmu;{output};;{output}" for component, output in OUTPUTS]
    rows += [f"START;{component.name}.fmu;{parameter};{_start_text(value)};"
             for component in structure.components.values()
             for parameter, value in component.parameters.items()]
    description = folder / f"{SYSTEM_NAME}.csv"
    description.write_text("\n".join(rows) + "\n", encoding="utf-8")
    return description


def build_system_fmu(package: Path, destination: Path, self_contained: bool = False) -> Path:
    """Build ``destination/FlexibleRobotSystem.fmu`` from the FMI 2.0 SSP ``package``.

    Parameters
    ----------
    package : Path
        The SSP package (lean or self-contained FMUs).
    destination : Path
        The folder of the system FMU.
    self_contained : bool
        Embed self-contained FMUs without runtimes of their own and carry one runtime, for
        all their requirements, in the container's ``resources/python`` (each embedded FMU
        finds it there): the system FMU then needs no Python either, at the size of one
        runtime.  Where the package's FMUs serve Windows too, so does the system FMU
        (fmucontainer's ``win64`` container, the Windows runtime in
        ``resources/python-windows``).

    Raises
    ------
    RuntimeError
        With fmucontainer's output, if it does not produce the FMU.
    """
    with tempfile.TemporaryDirectory(prefix="system_fmu_") as staging_name:
        staging = Path(staging_name)
        description = container_description(package, staging)
        if self_contained:
            requirements, windows = _embed_self_contained(staging)
        tool = Path(sys.executable).parent / "fmucontainer"
        result = subprocess.run([str(tool), "-container", f"{description.name}:0.001",
                                 "-sequential", "-auto-parameter", "-no-auto-output",
                                 "-fmu-directory", str(staging)],
                                cwd=staging, capture_output=True, text=True)
        built = staging / f"{SYSTEM_NAME}.fmu"
        if result.returncode != 0 or not built.is_file():
            raise RuntimeError(f"fmucontainer failed:\n{result.stdout}\n{result.stderr}")
        destination.mkdir(parents=True, exist_ok=True)
        if self_contained:
            return _with_one_runtime(built, requirements, windows, destination / built.name)
        return Path(shutil.copy2(built, destination / built.name))


def _embed_self_contained(staging: Path) -> tuple[list[str], bool]:
    """Replace each ``staging/<component>.fmu`` by its self-contained twin without a runtime;
    return the union of their requirements, and whether they all serve Windows."""
    from .self_contained.build import embedded_twin, requirements_of
    from .self_contained.runtime import PythonRuntime
    runtime = PythonRuntime.of_this_interpreter()
    requirements, windows = set(), True
    for fmu in sorted(staging.glob("*.fmu")):
        requirements.update(requirements_of(fmu))
        with zipfile.ZipFile(fmu) as archive:
            windows &= any(n.startswith("binaries/win64/") and n.endswith("_pythonfmu.dll")
                           for n in archive.namelist())
        twin = embedded_twin(fmu, staging / "embedded", runtime)
        shutil.move(twin, fmu)
    return sorted(requirements), windows


def _with_one_runtime(container: Path, requirements, windows: bool, target: Path) -> Path:
    """``container`` with one runtime for ``requirements`` in its ``resources/python`` (and
    with ``windows``, the Windows one in ``resources/python-windows``) and
    ``needsExecutionTool="false"``, written to ``target``; without ``windows``, the
    container's Windows binaries are left out (its FMUs have none to run)."""
    from lxml import etree

    from .self_contained.build import runtime_archive
    from .self_contained.runtime import PythonRuntime
    from .self_contained.windows_runtime import WindowsRuntime
    runtime_archive(PythonRuntime.of_this_interpreter(), requirements, target)
    if windows:
        WindowsRuntime.in_cache().add_to(requirements, target)
    with zipfile.ZipFile(container) as source, zipfile.ZipFile(target, "a",
                                                                zipfile.ZIP_DEFLATED) as out:
        for item in source.infolist():
            if not windows and item.filename.startswith(("binaries/win64/", "binaries/win32/")):
                continue
            data = source.read(item)
            if item.filename == "modelDescription.xml":
                description = etree.fromstring(data)
                description.find("CoSimulation").set("needsExecutionTool", "false")
                data = etree.tostring(description, xml_declaration=True, encoding="UTF-8")
            out.writestr(item, data)
    return target
