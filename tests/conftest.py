"""Session fixtures: the FMUs are built once per test session into a temporary folder, and
the clean room they are checked in is made once per session."""

import pytest

from flexible_robot_cosim.orchestrator.packaging.fmu_build import FMU_SOURCES, build_all
from flexible_robot_cosim.orchestrator.ssp_io.package import pack_ssp

from .clean_room_venv import make_clean_room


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


@pytest.fixture(scope="session")
def clean_room(built_fmus, tmp_path_factory):
    """A venv with fmpy, libcosimpy and the FMUs' requirements only (see tests/clean_room_venv.py)."""
    return make_clean_room(tmp_path_factory.mktemp("clean_room"), built_fmus.values())
