"""Session fixtures: the FMUs of both FMI versions, their SSP packages and the clean room they
are checked in, each made once per pytest run and shared by its xdist workers
(:mod:`tests.shared_artefacts`).  And, where ``COSIM_TESTS_ROUND_OTHERWISE=1`` (the second
run of test_across_cpus.py), every ``numerics`` test runs with the elementary functions
rounded as on another CPU."""

import os

import pytest

from flexible_robot_cosim.orchestrator.packaging.fmu_build import build_all
from flexible_robot_cosim.orchestrator.ssp_io.package import pack_ssp

from .clean_room_venv import clean_room_in, make_clean_room
from .hosts.c_host import compile_host
from .long_forms import SCENARIO_STOP_TIME
from .other_rounding import ROUND_OTHERWISE, rounding_otherwise
from .shared_artefacts import ARTEFACT_FIXTURES, artefact, made_once


@pytest.fixture(autouse=True)
def _rounding_as_on_another_cpu(request):
    if os.environ.get(ROUND_OTHERWISE) == "1" and request.node.get_closest_marker("numerics"):
        with rounding_otherwise():
            yield
    else:
        yield


@artefact
def build_dir(tmp_path_factory):
    """The run's build folder, as ``cosim build`` writes it: BUILD/fmus and BUILD/fmus3 (every
    FMU of each FMI version), BUILD/ssp/FlexibleRobot.ssp and FlexibleRobot-fmi3.ssp."""
    def build(folder):
        build_all(folder / "fmus")
        build_all(folder / "fmus3", fmi_version=3)
        pack_ssp(folder / "fmus", folder / "ssp" / "FlexibleRobot.ssp")
        pack_ssp(folder / "fmus3", folder / "ssp" / "FlexibleRobot-fmi3.ssp")
    return made_once(tmp_path_factory, "build", build)


@pytest.fixture(scope="session")
def built_fmus(build_dir):
    """Paths of every freshly built FMI 2.0 FMU, by model name."""
    return {fmu.stem: fmu for fmu in sorted((build_dir / "fmus").glob("*.fmu"))}


@pytest.fixture(scope="session")
def built_fmus3(build_dir):
    """Paths of every freshly built FMI 3.0 FMU (the Model Exchange plant too), by model name."""
    return {fmu.stem: fmu for fmu in sorted((build_dir / "fmus3").glob("*.fmu"))}


@pytest.fixture(scope="session")
def fmus_by_version(built_fmus, built_fmus3):
    """``{2: built_fmus, 3: built_fmus3}``."""
    return {2: built_fmus, 3: built_fmus3}


@pytest.fixture(scope="session")
def ssp_package(build_dir):
    """The SSP package of the run's FMI 2.0 FMUs (BUILD/ssp/FlexibleRobot.ssp)."""
    return build_dir / "ssp" / "FlexibleRobot.ssp"


@pytest.fixture(scope="session")
def ssp_package3(build_dir):
    """The same system with the FMI 3.0 FMUs (BUILD/ssp/FlexibleRobot-fmi3.ssp)."""
    return build_dir / "ssp" / "FlexibleRobot-fmi3.ssp"


@artefact
def clean_room(built_fmus, built_fmus3, tmp_path_factory):
    """A venv with fmpy, libcosimpy and the FMUs' requirements only (see tests/clean_room_venv.py)."""
    folder = made_once(tmp_path_factory, "clean_room", lambda folder: make_clean_room(
        folder, [*built_fmus.values(), *built_fmus3.values()]))
    return clean_room_in(folder)


@artefact
def c_hosts(tmp_path_factory):
    """The C importer (tests/hosts/fmi_host.c) compiled for FMI 2.0 and for FMI 3.0, by version."""
    folder = made_once(tmp_path_factory, "c_hosts", lambda folder: [
        compile_host(folder, version) for version in (2, 3)])
    return {version: folder / f"fmi{version}_host" for version in (2, 3)}


@artefact
def full_runs(ssp_package, tmp_path_factory):
    """The folder ``cosim run all`` writes for the six scenarios (``SCENARIO_STOP_TIME`` each:
    3 s, 42 s in the long form; on two workers), made once per run:
    FOLDER/<scenario>/results.csv, metrics.json, FOLDER/summary.md."""
    def run_all(folder):
        from flexible_robot_cosim.orchestrator.cli import main
        assert main(["run", "all", "--ssp", str(ssp_package), "--out", str(folder),
                     "--stop-time", str(SCENARIO_STOP_TIME), "--force"]) == 0
    return made_once(tmp_path_factory, "full_runs", run_all)


def pytest_collection_modifyitems(config, items):
    """Tests that need no shared artefact first, then the slow ones, then the rest (a stable
    sort: within each part, the collection's order).  xdist's worksteal hands the first half
    of this order to one worker and the second half to the other: the first runs the unit
    tests while the second builds the FMUs and the clean room, so neither waits for the
    other's build at the start, and the long runs start early rather than ending the run."""
    def part(item):
        if not ARTEFACT_FIXTURES & set(getattr(item, "fixturenames", ())):
            return 0
        return 1 if item.get_closest_marker("slow") else 2
    items.sort(key=part)
