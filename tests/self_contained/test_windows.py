"""Self-contained FMUs on Windows, proved under Wine: built with ``--platforms linux,windows``,
their Windows binaries (our layer, cross-compiled with mingw-w64, in front of pythonfmu's
DLL) start the bundled embeddable CPython in a Windows C host that has no Python.

The host is the project's C host (``tests/hosts/fmi_host.c``) cross-compiled with
mingw-w64; it loads each FMU with ``LoadLibraryA`` and no flags, as the FMI Library does
(the FMU's folder is then not searched: the layer loads what it needs by full path).  Each
run has a private ``WINEPREFIX`` in which no Windows Python is installed.  The
SquareTrajectory's arithmetic is IEEE's on both systems and no elementary function is
called, so its Windows outputs equal the Linux C host's bit for bit.  The closed loop (in the
long form: every FMU built for Windows too) calls the Windows C library's and numpy's
Windows builds' elementary functions, which round otherwise in the last bit; those
differences go round the loop, so it is compared to 1e-9 of each signal's scale, the
tolerance of the other engines' system runs (tests/README.md; measured 6.7e-14).
"""

from __future__ import annotations

import os
import shutil
import subprocess
import zipfile
from pathlib import Path

import pytest

import numpy as np

from flexible_robot_cosim.orchestrator.packaging.fmu_build import FMI_VERSIONS
from flexible_robot_cosim.orchestrator.packaging.self_contained import build_self_contained
from flexible_robot_cosim.orchestrator.packaging.self_contained.build import (
    make_all_self_contained)
from flexible_robot_cosim.orchestrator.ssp_io.package import pack_ssp

from tests.hosts.c_host import SOURCE, run_host, single_config, system_config, wine_path
from tests.long_forms import LONG_FORM_ONLY, LONG_FORMS, long_form_only

from .conftest import SSP_NAMES

WINE = shutil.which("wine")
MINGW = shutil.which("x86_64-w64-mingw32-gcc")
pytestmark = [pytest.mark.slow,
              pytest.mark.skipif(WINE is None or MINGW is None,
                                 reason="needs Debian's wine64 and gcc-mingw-w64-x86-64 "
                                        "(.ci/run installs them)")]

VERSIONS = pytest.mark.parametrize("version", [2, 3], ids=["fmi2", "fmi3"])
FOLDERS = {2: "fmus", 3: "fmus3"}
STEPS = 1000


@pytest.fixture(scope="module")
def windows_build(built_fmus, built_fmus3, tmp_path_factory):
    """SquareTrajectory, self-contained for Linux and Windows, FMI 2.0 (and 3.0 in the long
    form), of the run's lean build."""
    folder = tmp_path_factory.mktemp("windows_build")
    lean = {folder / FOLDERS[2]: [built_fmus["SquareTrajectory"]]}
    if os.environ.get(LONG_FORMS) == "1":
        lean[folder / FOLDERS[3]] = [built_fmus3["SquareTrajectory"]]
    make_all_self_contained(lean, ("linux", "windows"))
    return folder


@pytest.fixture(scope="module")
def windows_system(tmp_path_factory):
    """Every FMU self-contained for Linux and Windows, and the two SSPs of them."""
    folder = tmp_path_factory.mktemp("windows_system")
    build_self_contained(folder, None, ("linux", "windows"))
    for version, name in SSP_NAMES.items():
        pack_ssp(folder / FMI_VERSIONS[version], folder / "ssp" / name)
    return folder


@pytest.fixture(scope="module")
def wine(tmp_path_factory):
    """Run a Windows program under Wine, in a prefix of this run's own (no Windows Python
    in it); the first start makes the prefix."""
    prefix = tmp_path_factory.mktemp("wine_prefix")
    environment = {"WINEPREFIX": str(prefix), "WINEDEBUG": "-all", "PATH": "/usr/bin:/bin",
                   "HOME": os.environ.get("HOME", str(prefix)),
                   "WINEDLLOVERRIDES": "mscoree,mshtml="}  # no .NET or HTML engine wanted

    def run(program: Path, *arguments: str):
        return subprocess.run([WINE, str(program), *arguments], capture_output=True,
                              text=True, env=environment, timeout=600)
    return run


@pytest.fixture(scope="module")
def windows_hosts(tmp_path_factory):
    """The C host cross-compiled for FMI 2.0 and 3.0."""
    folder = tmp_path_factory.mktemp("windows_hosts")
    hosts = {}
    for version in (2, 3):
        hosts[version] = folder / f"fmi{version}_host.exe"
        subprocess.run([MINGW, "-O2", "-Wall", "-Werror", f"-DFMI_VERSION={version}",
                        "-static", "-o", str(hosts[version]), str(SOURCE), "-lpthread"],
                       check=True, capture_output=True, text=True)
    return hosts


def test_a_self_contained_fmu_carries_windows_binaries_and_runtime(windows_build):
    with zipfile.ZipFile(windows_build / "fmus" / "SquareTrajectory.fmu") as archive:
        names = set(archive.namelist())
    assert {"binaries/win64/SquareTrajectory.dll", "binaries/win64/SquareTrajectory_pythonfmu.dll",
            "binaries/win64/flexible_robot_rendezvous.dll",
            "resources/python-windows/python313.dll", "resources/python-windows/python313._pth",
            "binaries/linux64/SquareTrajectory.so"} <= names
    assert not any(n.startswith("binaries/darwin64/") for n in names)


@pytest.mark.parametrize("version", [2, pytest.param(3, marks=LONG_FORM_ONLY)],
                         ids=["fmi2", "fmi3"])
def test_the_windows_binaries_in_a_c_host_under_wine_equal_the_linux_ones(
        windows_build, windows_hosts, c_hosts, wine, tmp_path, version):
    fmu = windows_build / FOLDERS[version] / "SquareTrajectory.fmu"
    config, _ = single_config(fmu, tmp_path / "windows", {}, {}, STEPS, system="windows")
    windows = wine(windows_hosts[version], wine_path(config))
    assert windows.returncode == 0, windows.stdout[-2000:] + windows.stderr[-3000:]
    config, _ = single_config(fmu, tmp_path / "linux", {}, {}, STEPS)
    linux = run_host(c_hosts[version], config, environment={})
    assert linux.returncode == 0, linux.stderr[-3000:]
    rows = windows.stdout.splitlines()
    assert len(rows) == STEPS + 1 and rows == linux.stdout.splitlines()


def test_a_damaged_windows_runtime_is_a_logged_failure_and_no_instance(
        windows_build, windows_hosts, wine, tmp_path):
    """The standard library's zip removed: the layer names it, the instance is NULL, the
    host ends with its failed-call code (1), never a crash."""
    fmu = windows_build / "fmus" / "SquareTrajectory.fmu"
    config, _ = single_config(fmu, tmp_path, {}, {}, 10, system="windows")
    [unpacked] = (tmp_path / "unpacked").iterdir()
    (unpacked / "resources" / "python-windows" / "python313.zip").unlink()
    done = wine(windows_hosts[2], wine_path(config))
    assert done.returncode == 1, done.stdout[-2000:] + done.stderr[-3000:]
    assert "SquareTrajectory (self-contained): cannot start the bundled Python" in done.stderr
    assert "python313.zip" in done.stderr


def _table(stdout: str) -> np.ndarray:
    return np.array([[float(v) for v in row.split(",")] for row in stdout.splitlines()])


@long_form_only
@VERSIONS
def test_the_closed_loop_of_the_windows_binaries_under_wine_equals_the_linux_c_hosts(
        windows_system, windows_hosts, c_hosts, wine, tmp_path, version):
    """fls-lqg-flaekf (every FMU at work), 1 s, all four FMUs' Windows binaries in one
    Windows C host, against the Linux C host on the same FMUs."""
    package = windows_system / "ssp" / SSP_NAMES[version]
    config, _ = system_config(package, "fls-lqg-flaekf", tmp_path / "windows", 1.0,
                              system="windows")
    windows = wine(windows_hosts[version], wine_path(config))
    assert windows.returncode == 0, windows.stderr[-3000:]
    config, columns = system_config(package, "fls-lqg-flaekf", tmp_path / "linux", 1.0)
    linux = run_host(c_hosts[version], config, environment={})
    assert linux.returncode == 0, linux.stderr[-3000:]
    theirs, ours = _table(windows.stdout), _table(linux.stdout)
    assert theirs.shape == ours.shape == (1001, len(columns) + 1)
    scale = np.maximum(np.abs(ours).max(axis=0), 1e-300)
    worst = (np.abs(theirs - ours) / scale).max(axis=0)
    assert worst.max() <= 1e-9, dict(zip(["k", *columns], worst.tolist()))
