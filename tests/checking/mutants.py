"""Mutants of built FMUs for the checker's tests, and ``cosim check`` run on them.

Each mutant is a copy of a built FMU with one thing broken: a member left out or rewritten,
code appended to its entry module (which pythonfmu runs at every instantiation, so a patch
guards itself with ``globals().setdefault``), or pythonfmu's own binary in place of our
native layer.
"""

from __future__ import annotations

import json
import subprocess
import sys
import zipfile
from pathlib import Path

import fmpy

from flexible_robot_cosim.orchestrator.packaging.fmu_build import ENTRY_SUFFIX, bundled_package


def cosim_check(fmus, clean_room, tmp_path, *options):
    """``cosim check FMU... --json`` with the probes in the clean room; (exit code, rows, stdout)."""
    report = tmp_path / "check.json"
    done = subprocess.run([sys.executable, "-m", "flexible_robot_cosim.orchestrator", "check",
                           *map(str, fmus), "--python", str(clean_room.python), "--json",
                           str(report), *options], capture_output=True, text=True, timeout=900)
    rows = json.loads(report.read_text())["rows"] if report.exists() else []
    return done.returncode, {row["check"]: row for row in rows}, done.stdout + done.stderr


def rewritten(fmu: Path, destination: Path, change) -> Path:
    """A copy of ``fmu`` whose members pass through ``change(name, data) -> data or None``
    (None leaves the member out)."""
    with zipfile.ZipFile(fmu) as source, zipfile.ZipFile(destination, "w") as target:
        for item in source.infolist():
            data = change(item.filename, source.read(item))
            if data is not None:
                target.writestr(item, data)
    return destination


def with_entry_code(fmu: Path, destination: Path, code: str) -> Path:
    """``fmu`` with ``code`` appended to its entry module (where the model class is named
    by the FMU's model identifier)."""
    entry = f"resources/{bundled_package(fmu)}{ENTRY_SUFFIX}.py"
    return rewritten(fmu, destination,
                     lambda name, data: data + f"\n{code}\n".encode() if name == entry else data)


def model_class(fmu: Path) -> str:
    """The model class's name in the entry module: the model identifier."""
    description = fmpy.read_model_description(str(fmu))
    return (description.coSimulation or description.modelExchange).modelIdentifier


def without_the_layer(fmu: Path, destination: Path) -> Path:
    """``fmu`` as pythonfmu alone builds it: its Linux binary pythonfmu's, no layer."""
    identifier = model_class(fmu)
    with zipfile.ZipFile(fmu) as source:
        [folder] = {Path(n).parent.as_posix() for n in source.namelist()
                    if n.endswith(f"/{identifier}_pythonfmu.so")}
        original = source.read(f"{folder}/{identifier}_pythonfmu.so")

    def change(name, data):
        if name == f"{folder}/{identifier}.so":
            return original
        return None if name.startswith(f"{folder}/") else data
    return rewritten(fmu, destination, change)
