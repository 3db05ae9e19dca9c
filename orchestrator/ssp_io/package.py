"""Packing the system into ``FlexibleRobot.ssp`` and finding its parts again.

Layout of the package: ``SystemStructure.ssd`` at the root, the FMUs under ``resources/``
(as the SSD's component sources say), the scenario parameter sets ``<id>.ssv`` beside the SSD.
"""

from __future__ import annotations

import importlib.resources
from pathlib import Path
import zipfile

from .system_structure import SystemStructureError, read_ssd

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
            archive.write(fmu, component.source)
        for scenario in sorted((source_folder / "scenarios").glob("*.ssv")):
            archive.write(scenario, scenario.name)
    return destination


def extract_ssp(package: Path, folder: Path) -> Path:
    """Unpack ``package`` into ``folder``; returns the path of its ``SystemStructure.ssd``."""
    with zipfile.ZipFile(package) as archive:
        archive.extractall(folder)
    return folder / "SystemStructure.ssd"
