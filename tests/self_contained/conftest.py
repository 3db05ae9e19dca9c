"""The self-contained build (about 45 s), made once per pytest run beside the lean one and
shared by its workers (:mod:`tests.shared_artefacts`)."""

import pytest

from flexible_robot_cosim.orchestrator.packaging.fmu_build import FMI_VERSIONS
from flexible_robot_cosim.orchestrator.packaging.self_contained import build_self_contained
from flexible_robot_cosim.orchestrator.ssp_io.package import pack_ssp

from ..shared_artefacts import artefact, made_once

SSP_NAMES = {2: "FlexibleRobot.ssp", 3: "FlexibleRobot-fmi3.ssp"}


def _build(folder):
    build_self_contained(folder)
    for version, name in SSP_NAMES.items():
        pack_ssp(folder / FMI_VERSIONS[version], folder / "ssp" / name)


@artefact
def self_contained_dir(tmp_path_factory):
    """A build folder as ``cosim build --self-contained`` writes it (FMUs and SSPs)."""
    return made_once(tmp_path_factory, "self_contained", _build)


@pytest.fixture(scope="session")
def self_contained(self_contained_dir):
    """``{fmi_version: {model: self-contained FMU}}``."""
    return {version: {fmu.stem: fmu for fmu in sorted((self_contained_dir / folder).glob("*.fmu"))}
            for version, folder in FMI_VERSIONS.items()}
