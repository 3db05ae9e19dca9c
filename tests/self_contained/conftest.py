"""The self-contained build (about 40 s: Linux and, where mingw-w64 is installed, Windows),
made once per pytest run beside the lean one and shared by its workers
(:mod:`tests.shared_artefacts`); and Wine, for the Windows binaries."""

import os
import shutil
import subprocess
from pathlib import Path

import pytest

from flexible_robot_cosim.orchestrator.packaging import PLATFORMS
from flexible_robot_cosim.orchestrator.packaging.fmu_build import FMI_VERSIONS
from flexible_robot_cosim.orchestrator.packaging.self_contained import build_self_contained
from flexible_robot_cosim.orchestrator.ssp_io.package import pack_ssp

from ..hosts.c_host import SOURCE
from ..shared_artefacts import artefact, made_once

SSP_NAMES = {2: "FlexibleRobot.ssp", 3: "FlexibleRobot-fmi3.ssp"}

WINE = shutil.which("wine")
MINGW = shutil.which("x86_64-w64-mingw32-gcc")
#: The marks of a test under Wine.
UNDER_WINE = [pytest.mark.slow,
              pytest.mark.skipif(WINE is None or MINGW is None,
                                 reason="needs Debian's wine64 and gcc-mingw-w64-x86-64 "
                                        "(.ci/run installs them)")]


def _build(folder):
    # as 'cosim build --self-contained' does: both systems (Linux alone without mingw-w64)
    build_self_contained(folder, None, PLATFORMS if MINGW else ("linux",))
    for version, name in SSP_NAMES.items():
        pack_ssp(folder / FMI_VERSIONS[version], folder / "ssp" / name)


@artefact
def self_contained_dir(tmp_path_factory):
    """A build folder as ``cosim build --self-contained`` writes it (FMUs and SSPs)."""
    return made_once(tmp_path_factory, "self_contained", _build)


@artefact
def self_contained_export(self_contained_dir, tmp_path_factory):
    """``cosim export --self-contained`` of that build (its system FMU too)."""
    from flexible_robot_cosim.orchestrator.packaging.export import export
    return made_once(tmp_path_factory, "self_contained_export",
                     lambda folder: export(self_contained_dir, folder))


@pytest.fixture(scope="session")
def self_contained(self_contained_dir):
    """``{fmi_version: {model: self-contained FMU}}``."""
    return {version: {fmu.stem: fmu for fmu in sorted((self_contained_dir / folder).glob("*.fmu"))}
            for version, folder in FMI_VERSIONS.items()}


@pytest.fixture(scope="module")
def wine(tmp_path_factory):
    """Run a Windows program under Wine, in a prefix of its own (no Windows Python in it),
    with a UTF-8 locale; ``environment``: more variables.

    The prefix's wineserver and Wine's own services are started first, persistent, with no
    pipe of ours (a service started by a run keeps that run's pipes open for seconds after
    it exits): a run then takes about 1 s of Wine instead of 3; they stop with the module."""
    prefix = tmp_path_factory.mktemp("wine_prefix")
    base = {"WINEPREFIX": str(prefix), "WINEDEBUG": "-all", "PATH": "/usr/bin:/bin",
            "HOME": os.environ.get("HOME", str(prefix)), "LANG": "C.UTF-8",
            "WINEDLLOVERRIDES": "mscoree,mshtml="}  # no .NET or HTML engine wanted
    server = shutil.which("wineserver") or "/usr/lib/wine/wineserver64"  # wine's, wine64's
    subprocess.run([server, "-p"], env=base, check=True)
    subprocess.run([WINE, "cmd", "/c", "exit"], env=base, stdin=subprocess.DEVNULL,
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, timeout=300)

    def run(program: Path, *arguments: str, environment: dict | None = None):
        return subprocess.run([WINE, str(program), *arguments], capture_output=True,
                              text=True, env={**base, **(environment or {})}, timeout=600)
    run.prefix = prefix
    yield run
    subprocess.run([server, "-k"], env=base)


@pytest.fixture(scope="module")
def windows_hosts(tmp_path_factory):
    """The C host cross-compiled with mingw-w64 for FMI 2.0 and 3.0."""
    folder = tmp_path_factory.mktemp("windows_hosts")
    hosts = {}
    for version in (2, 3):
        hosts[version] = folder / f"fmi{version}_host.exe"
        subprocess.run([MINGW, "-O2", "-Wall", "-Werror", f"-DFMI_VERSION={version}",
                        "-static", "-o", str(hosts[version]), str(SOURCE), "-lpthread"],
                       check=True, capture_output=True, text=True)
    return hosts
