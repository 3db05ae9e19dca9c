"""The ``ecos`` program (C++, shipped in the ecospy wheel beside ``proxyfmu``), a real FMI tool
with no Python in it, runs the self-contained SSPs with every Python of the machine hidden:
its CSV is byte-identical to the same program's run of the lean package under the export
README's three variables. (The program writes every value with ``std::to_string``, six
decimals: these CSVs agree to 1e-6 at every step of every variable; the bit-for-bit proof of
the same FMUs' arithmetic in a native host is the C host's, ``test_self_contained.py``.)

The program applies a parameter set the SSD binds to its components only when it is named
(``--parameterSet default``; without it every FMU keeps its start values), and it does not
read a package's ``.ssv`` files: a scenario is run from a copy of the package whose
components' own parameter set holds the scenario's values.
"""

from __future__ import annotations

import copy
import csv
import ctypes.util
import io
from pathlib import Path
import shutil
import subprocess
import zipfile

from lxml import etree
import pytest

from flexible_robot_cosim.orchestrator.packaging.export import python_environment

from tests.long_forms import LONG_FORM_ONLY, long_form, long_form_only, short_or_long

from .conftest import SSP_NAMES
from .hidden_python import can_hide, run_without_python

if ctypes.util.find_library("tbb") is None:
    pytest.skip("the ecos program needs Debian's libtbb12: sudo apt-get install libtbb12 "
                "(.ci/run installs it)", allow_module_level=True)
ecospy = pytest.importorskip("ecospy", reason="ecospy is not installed")
if can_hide() is not None:
    pytest.skip(str(can_hide()), allow_module_level=True)

pytestmark = pytest.mark.slow

VERSIONS = pytest.mark.parametrize("version", [2, 3], ids=["fmi2", "fmi3"])
#: Simulated seconds of the two scenario runs: 3 s prove the two packages' CSVs byte-equal
#: (every FMU stepped 3,000 times through the same program); ``make bench`` runs the 42 s.
STOP_TIME = short_or_long(3.0, 42.0)


@pytest.fixture(scope="module")
def programs(tmp_path_factory):
    """The ``ecos`` and ``proxyfmu`` executables, copied out of the venv (which is hidden)."""
    folder = tmp_path_factory.mktemp("ecos_program")
    for name in ("ecos", "proxyfmu"):
        shutil.copyfile(Path(ecospy.__file__).parent / "binaries" / name, folder / name)
        (folder / name).chmod(0o755)  # the wheel installs them without the executable bit
    return folder


def _simulate(programs: Path, package: Path, folder: Path, stop_time: float, *, hidden: bool,
              clean_room=None):
    """Run the ecos program on ``package`` in ``folder``; the bytes of the CSV it writes."""
    folder.mkdir(parents=True)
    command = [programs / "ecos", "simulate", "--path", package, "--stopTime", str(stop_time),
               "--stepSize", "0.001", "--parameterSet", "default"]
    path = f"{programs}:/usr/bin:/bin"  # proxyfmu beside it; ecos unpacks with the system's tools
    # ecos leaves the unpacked package in TMPDIR (110 MB a run): the test's folder takes it
    setting = {"PATH": path, "TMPDIR": str(folder)}
    if hidden:
        done = run_without_python(command, extra=[clean_room.python.parent.parent], cwd=folder,
                                  environment=setting)
    else:
        variables = [f"{k}={v}" for k, v in {**setting, **python_environment()}.items()]
        done = subprocess.run(["env", "-i", *variables, *map(str, command)],
                              cwd=folder, capture_output=True, text=True, timeout=900)
    assert done.returncode == 0, done.stdout[-3000:] + done.stderr[-3000:]
    return (folder / f"{package.stem}.csv").read_bytes()


NAMESPACES = {"ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
              "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues"}


def _with_new_ssd(package: Path, destination: Path, edit) -> Path:
    """A copy of ``package`` whose SSD is ``edit(ssd_bytes, package_zip)``."""
    with zipfile.ZipFile(package) as source, zipfile.ZipFile(destination, "w") as target:
        for item in source.infolist():
            data = source.read(item)
            if item.filename == "SystemStructure.ssd":
                data = edit(data, source)
            target.writestr(item, data)
    return destination


def _through_proxyfmu(ssd: bytes, package) -> bytes:
    """Every component a ``proxyfmu://`` source: each FMU in its own process."""
    return ssd.replace(b'source="resources/', b'source="proxyfmu://localhost?file=resources/')


def _scenario(name: str):
    """The edit that writes scenario ``name``'s values into the components' own parameter sets."""
    def edit(ssd: bytes, package) -> bytes:
        root = etree.fromstring(ssd)
        for parameter in etree.fromstring(package.read(f"{name}.ssv")).iterfind(
                ".//ssv:Parameter", NAMESPACES):
            component, variable = parameter.get("name").split(".", 1)
            (parameters,) = root.xpath(
                f"//ssd:Component[@name='{component}']/ssd:ParameterBindings/ssd:ParameterBinding"
                "/ssd:ParameterValues/ssv:ParameterSet/ssv:Parameters", namespaces=NAMESPACES)
            for old in parameters.xpath(f"ssv:Parameter[@name='{variable}']", namespaces=NAMESPACES):
                parameters.remove(old)
            value = copy.deepcopy(parameter)
            value.set("name", variable)
            parameters.append(value)
        return etree.tostring(root, xml_declaration=True, encoding="UTF-8")
    return edit


def _rows(data: bytes) -> int:
    """The number of rows (without the header) of the ecos program's CSV."""
    return len(data.splitlines()) - 1


def _column(data: bytes, name: str) -> set[str]:
    """The values a column of the ecos program's CSV takes."""
    rows = csv.reader(io.StringIO(data.decode()), skipinitialspace=True)
    index = next(rows).index(name)
    return {row[index] for row in rows}


@long_form_only
@VERSIONS
def test_the_self_contained_ssp_in_the_ecos_program_without_any_python_writes_the_lean_csv(
        programs, self_contained_dir, ssp_package, ssp_package3, clean_room, tmp_path, version):
    """The baseline (the SSD's default parameter set), 42 s: in the long form only; the
    suite proves the same bytes with fls-lqg-flaekf (below, every FMU at work) and with
    proxyfmu (the SSD's default set)."""
    lean = {2: ssp_package, 3: ssp_package3}[version]
    expected = _simulate(programs, lean, tmp_path / "lean", STOP_TIME, hidden=False)
    for column, value in [("controller::fls[BOOL]", "0"), ("controller::lqg[BOOL]", "0"),
                          ("estimator::mode[INT]", "0")]:
        assert _column(expected, column) == {value}, column
    ours = _simulate(programs, self_contained_dir / "ssp" / SSP_NAMES[version], tmp_path / "sc",
                     STOP_TIME, hidden=True, clean_room=clean_room)
    assert _rows(expected) >= round(STOP_TIME / 0.001) and ours == expected


@long_form
@pytest.mark.parametrize("version", [2, pytest.param(3, marks=LONG_FORM_ONLY)],
                         ids=["fmi2", "fmi3"])
def test_the_fls_lqg_flaekf_scenario_in_the_ecos_program_without_any_python_writes_the_lean_csv(
        programs, self_contained_dir, ssp_package, ssp_package3, clean_room, tmp_path, version):
    """Fig. 8 (d), 3 s (42 s in its long form): the FLS, the LQG law and the FLAEKF, all three
    visibly switched on.  FMI 3.0 in the long form only: the suite runs the self-contained
    FMI 3.0 SSP in the C host, bit-identical to our master (test_self_contained.py)."""
    lean = _with_new_ssd({2: ssp_package, 3: ssp_package3}[version], tmp_path / "lean.ssp",
                         _scenario("fls-lqg-flaekf"))
    ours = _with_new_ssd(self_contained_dir / "ssp" / SSP_NAMES[version], tmp_path / "sc.ssp",
                         _scenario("fls-lqg-flaekf"))
    expected = _simulate(programs, lean, tmp_path / "lean", STOP_TIME, hidden=False)
    assert _rows(expected) >= round(STOP_TIME / 0.001)
    for column, value in [("controller::fls[BOOL]", "1"), ("controller::lqg[BOOL]", "1"),
                          ("estimator::mode[INT]", "2")]:
        assert _column(expected, column) == {value}, column
    assert _simulate(programs, ours, tmp_path / "sc", STOP_TIME, hidden=True,
                     clean_room=clean_room) == expected


@pytest.mark.parametrize("version", [2, pytest.param(3, marks=LONG_FORM_ONLY)],
                         ids=["fmi2", "fmi3"])
def test_with_proxyfmu_sources_each_fmu_in_its_own_process_writes_the_same_csv(
        programs, self_contained_dir, ssp_package, ssp_package3, clean_room, tmp_path, version):
    """Each self-contained FMU in a ``proxyfmu`` process of its own, 0.5 s (FMI 3.0 in the long
    form only: one process per FMU is the same for both versions)."""
    lean = {2: ssp_package, 3: ssp_package3}[version]
    proxied = _with_new_ssd(self_contained_dir / "ssp" / SSP_NAMES[version],
                            tmp_path / SSP_NAMES[version], _through_proxyfmu)
    expected = _simulate(programs, lean, tmp_path / "lean", 0.5, hidden=False)
    assert _simulate(programs, proxied, tmp_path / "proxied", 0.5, hidden=True,
                     clean_room=clean_room) == expected
