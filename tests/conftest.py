"""Session fixtures: the FMUs are built once per test session into a temporary folder."""

import pytest

from orchestrator.fmu_build import FMU_SOURCES, build_all
from orchestrator.ssp_package import pack_ssp


@pytest.fixture(scope="session")
def built_fmus(tmp_path_factory):
    """Paths of every freshly built FMU, by model name."""
    build_dir = tmp_path_factory.mktemp("build")
    return dict(zip(FMU_SOURCES, build_all(build_dir / "fmus")))


@pytest.fixture(scope="session")
def ssp_package(built_fmus):
    """The SSP package packed from the session's FMUs (BUILD/ssp/FlexibleRobot.ssp)."""
    fmus = next(iter(built_fmus.values())).parent
    return pack_ssp(fmus, fmus.parent / "ssp" / "FlexibleRobot.ssp")
