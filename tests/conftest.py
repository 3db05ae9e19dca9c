"""Session fixtures: the FMUs of both FMI versions are built once per test session into a
temporary folder, and the clean room they are checked in is made once per session.  And,
where ``COSIM_TESTS_ROUND_OTHERWISE=1`` (the second run of test_across_cpus.py),
every ``numerics`` test runs with the elementary functions rounded as on another CPU."""

import os
from pathlib import Path

import pytest

from flexible_robot_cosim.orchestrator.packaging.fmu_build import build_all
from flexible_robot_cosim.orchestrator.ssp_io.package import pack_ssp

from .clean_room_venv import REUSED, clean_room_in, make_clean_room
from .other_rounding import ROUND_OTHERWISE, rounding_otherwise


@pytest.fixture(autouse=True)
def _rounding_as_on_another_cpu(request):
    if os.environ.get(ROUND_OTHERWISE) == "1" and request.node.get_closest_marker("numerics"):
        with rounding_otherwise():
            yield
    else:
        yield


@pytest.fixture(scope="session")
def build_dir(tmp_path_factory):
    """The session's build folder (BUILD/fmus, BUILD/fmus3, BUILD/ssp, as ``cosim build``)."""
    return tmp_path_factory.mktemp("build")


@pytest.fixture(scope="session")
def built_fmus(build_dir):
    """Paths of every freshly built FMI 2.0 FMU, by model name."""
    return {fmu.stem: fmu for fmu in build_all(build_dir / "fmus")}


@pytest.fixture(scope="session")
def built_fmus3(build_dir):
    """Paths of every freshly built FMI 3.0 FMU (the Model Exchange plant too), by model name."""
    return {fmu.stem: fmu for fmu in build_all(build_dir / "fmus3", fmi_version=3)}


@pytest.fixture(scope="session")
def fmus_by_version(built_fmus, built_fmus3):
    """``{2: built_fmus, 3: built_fmus3}``."""
    return {2: built_fmus, 3: built_fmus3}


@pytest.fixture(scope="session")
def ssp_package(built_fmus, build_dir):
    """The SSP package packed from the session's FMI 2.0 FMUs (BUILD/ssp/FlexibleRobot.ssp)."""
    return pack_ssp(build_dir / "fmus", build_dir / "ssp" / "FlexibleRobot.ssp")


@pytest.fixture(scope="session")
def ssp_package3(built_fmus3, build_dir):
    """The same system with the FMI 3.0 FMUs (BUILD/ssp/FlexibleRobot-fmi3.ssp)."""
    return pack_ssp(build_dir / "fmus3", build_dir / "ssp" / "FlexibleRobot-fmi3.ssp")


@pytest.fixture(scope="session")
def clean_room(built_fmus, built_fmus3, tmp_path_factory):
    """A venv with fmpy, libcosimpy and the FMUs' requirements only (see tests/clean_room_venv.py);
    the one of the parent test run where it says so (``COSIM_TESTS_CLEAN_ROOM``)."""
    if os.environ.get(REUSED):
        return clean_room_in(Path(os.environ[REUSED]))
    return make_clean_room(tmp_path_factory.mktemp("clean_room"),
                           [*built_fmus.values(), *built_fmus3.values()])
