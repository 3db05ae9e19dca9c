"""Packing the system into ``FlexibleRobot.ssp`` and finding its parts again.

Layout of the package: ``SystemStructure.ssd`` at the root, the FMUs under ``resources/``
(as the SSD's component sources say), the scenario parameter sets ``<id>.ssv`` beside the SSD.
"""

from __future__ import annotations

from dataclasses import dataclass
import importlib.resources
import os
from pathlib import Path
import tempfile
import zipfile

from .system_structure import SystemStructureError, read_ssd, read_ssv

#: The system structure and scenarios shipped with the project (package data).
SOURCE_FOLDER = Path(str(importlib.resources.files("flexible_robot_cosim.ssp")))
SSD_NAME = "FlexibleRobot.ssd"


def pack_ssp(fmu_folder: Path, destination: Path, source_folder: Path = SOURCE_FOLDER) -> Path:
    """Write the SSP package of ``source_folder``'s SSD and scenarios with the built FMUs.

    Raises
    ------
    SystemStructureError
        If a component's FMU is missing from ``fmu_folder``.
    """
    structure = read_ssd(source_folder / SSD_NAME)
    destination.parent.mkdir(parents=True, exist_ok=True)
    with zipfile.ZipFile(destination, "w", zipfile.ZIP_DEFLATED) as archive:
        archive.write(source_folder / SSD_NAME, "SystemStructure.ssd")
        for component in structure.components.values():
            fmu = fmu_folder / Path(component.source).name
            if not fmu.exists():
                raise SystemStructureError(f"component {component.name}: {fmu} is missing; "
                                           "build the FMUs first")
            archive.write(fmu, component.source, compress_type=_compression(fmu))
        for scenario in sorted((source_folder / "scenarios").glob("*.ssv")):
            archive.write(scenario, scenario.name)
    return destination


def _compression(fmu: Path) -> int:
    """How ``fmu`` goes into the package: stored where its own entries are mostly compressed
    already (a self-contained FMU: deflating its 50-70 MB again saves nothing and takes
    seconds, packing and unpacking), deflated otherwise (pythonfmu stores its entries)."""
    with zipfile.ZipFile(fmu) as archive:
        entries = archive.infolist()
    size = sum(entry.file_size for entry in entries)
    packed = sum(entry.compress_size for entry in entries)
    return zipfile.ZIP_STORED if size and packed < 0.8 * size else zipfile.ZIP_DEFLATED


def extract_ssp(package: Path, folder: Path) -> Path:
    """Unpack ``package`` into ``folder``; returns the path of its ``SystemStructure.ssd``."""
    with zipfile.ZipFile(package) as archive:
        archive.extractall(folder)
    return folder / "SystemStructure.ssd"


@dataclass(frozen=True)
class Scenario:
    """One parameter set (``<id>.ssv`` beside the package's SystemStructure.ssd)."""

    id: str
    description: str
    parameters: dict


def read_scenarios(folder: Path) -> list[Scenario]:
    """The scenarios of an unpacked package (``<id>.ssv`` beside its SSD), sorted by id.

    Raises
    ------
    SystemStructureError
        If a scenario's ``.ssv`` is invalid.
    """
    return [Scenario(*read_ssv(path)) for path in sorted(Path(folder).glob("*.ssv"))]


def list_scenarios(package: Path) -> list[Scenario]:
    """The scenarios packed in ``package``, sorted by id, after validating its SSD.

    Raises
    ------
    SystemStructureError
        If ``package`` is not a zip archive, its ``SystemStructure.ssd`` is missing or
        invalid, it holds no scenario, or a scenario's ``.ssv`` is invalid.
    """
    try:
        with zipfile.ZipFile(package) as archive, tempfile.TemporaryDirectory() as folder:
            names = archive.namelist()
            if "SystemStructure.ssd" not in names:
                raise SystemStructureError(f"{package}: holds no SystemStructure.ssd, so it is "
                                           "not an SSP package")
            archive.extractall(folder, ["SystemStructure.ssd",
                                        *(n for n in names if "/" not in n and n.endswith(".ssv"))])
            try:
                read_ssd(Path(folder) / "SystemStructure.ssd")
                found = read_scenarios(Path(folder))
            except SystemStructureError as error:  # name the package, not the temporary copy
                raise SystemStructureError(f"{package}: " + str(error).replace(
                    str(Path(folder)) + os.sep, "")) from None
            if not found:
                raise SystemStructureError(f"{package}: holds no scenario (no <id>.ssv beside "
                                           "SystemStructure.ssd)")
            return found
    except (zipfile.BadZipFile, OSError) as error:
        raise SystemStructureError(f"{package}: cannot be read as an SSP package: "
                                   f"{error}") from None
