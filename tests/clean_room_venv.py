"""A throw-away venv holding only fmpy, libcosimpy, hypothesis and what the FMUs declare they need.

The conformance checks run there (:mod:`tests.clean_room`), one process per check, so that
nothing of the project can stand in for the code an FMU bundles: the venv's ``sys.path``
is the standard library, its own site-packages and a folder holding only the harness.
"""

from __future__ import annotations

from dataclasses import dataclass
from importlib.metadata import version
import json
import os
from pathlib import Path
import shutil
import subprocess
import sys
import zipfile

HARNESS = Path(__file__).parent / "clean_room"
#: cosim check's probes, which the harness uses and copies beside itself.
PROBES = Path(__file__).parents[1] / "orchestrator" / "checking" / "fmu_probes"

#: What the clean room offers besides the FMUs' requirements, at the test process's versions:
#: the importers, and hypothesis for cosim check's call sequences.
IMPORTERS = ("fmpy", "libcosimpy", "hypothesis")


def fmu_requirements(fmus) -> list[str]:
    """The union of the ``resources/requirements.txt`` lines of ``fmus``, sorted."""
    lines = set()
    for fmu in fmus:
        with zipfile.ZipFile(fmu) as archive:
            lines.update(archive.read("resources/requirements.txt").decode().split())
    return sorted(lines)


def make_venv(venv: Path, packages) -> Path:
    """A fresh venv at ``venv`` with ``packages`` (pip requirements or files) installed; its
    interpreter.  pip installs quietly and without compiling every module of every package
    to bytecode first (half of an install's time; a module is compiled when it is imported)."""
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
    python = venv / "bin" / "python"
    if packages:
        installed = subprocess.run([str(python), "-m", "pip", "install", "--quiet",
                                    "--no-compile", *map(str, packages)],
                                   env=clean_environment(), capture_output=True, text=True)
        assert installed.returncode == 0, installed.stderr
    return python


def clean_environment() -> dict:
    """This process's environment without what would put other code on ``sys.path``."""
    env = {k: v for k, v in os.environ.items()
           if k not in ("PYTHONPATH", "PYTHONHOME", "PYTHONSTARTUP", "VIRTUAL_ENV")}
    env["PYTHONNOUSERSITE"] = "1"
    env["PIP_DISABLE_PIP_VERSION_CHECK"] = "1"
    return env


@dataclass(frozen=True)
class CleanRoom:
    """The venv's interpreter and the folder holding the harness copy."""

    python: Path
    harness_root: Path

    def run(self, check: str, spec: dict, timeout: float = 600) -> subprocess.CompletedProcess:
        """Run ``check`` of :mod:`tests.clean_room.checks` on ``spec`` in a new process."""
        return subprocess.run([str(self.python), "-m", "clean_room", check, json.dumps(spec)],
                              cwd=self.harness_root, env=clean_environment(), capture_output=True,
                              text=True, timeout=timeout)

    def check(self, check: str, **spec):
        """Run ``check`` and fail with its output unless it exits 0."""
        result = self.run(check, spec)
        assert result.returncode == 0 and result.stdout.endswith("passed\n"), (f"{check} failed in the clean room (exit {result.returncode}):"
                                        f"\n{result.stdout}\n{result.stderr}")


def clean_room_in(folder: Path) -> CleanRoom:
    """The clean room :func:`make_clean_room` made in ``folder``."""
    return CleanRoom(folder / "venv" / "bin" / "python", folder / "harness")


def make_clean_room(folder: Path, fmus) -> CleanRoom:
    """Create the venv in ``folder`` for ``fmus`` and copy the harness beside it."""
    make_venv(folder / "venv", [*fmu_requirements(fmus),
                                *(f"{name}=={version(name)}" for name in IMPORTERS)])
    for package in (HARNESS, PROBES):
        shutil.copytree(package, folder / "harness" / package.name,
                        ignore=shutil.ignore_patterns("__pycache__"))
    return clean_room_in(folder)
