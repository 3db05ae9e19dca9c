"""Self-contained FMUs: x86-64 Linux and Windows FMUs (one file serves both; ``--platforms
linux`` for Linux alone) that bring the Python they need.

A lean FMU of ``cosim build`` runs its model in the importer's Python, so a C or C++ tool
has to be pointed at one (``LD_PRELOAD``, ``PYTHONHOME``, ``PYTHONPATH``).  A self-contained
FMU carries, under ``resources/python/``, this interpreter's shared library, its standard
library and the FMU's requirements (:mod:`.runtime`), and its binary is the native layer
(:mod:`..native_layer`) built to start that Python where the process has none and to keep
the host's where it has one (:mod:`.build`).  It needs gcc and this interpreter's headers
to be built.  For Windows it also carries, under ``resources/python-windows/``, the
embeddable CPython and Windows wheels from PyPI (:mod:`.windows_runtime`), started by a
Windows layer cross-compiled with mingw-w64.
"""

from __future__ import annotations

from pathlib import Path
import tempfile

from .. import PLATFORMS
from ..fmu_build import FMI_VERSIONS, build_all
from .build import make_all_self_contained


def build_self_contained(build_dir: Path, models=None, platforms=PLATFORMS) -> list[Path]:
    """Build the FMUs as :func:`~..fmu_build.build_all` does, both FMI versions, and write
    their self-contained twins, for ``platforms`` (:func:`.build.make_all_self_contained`), to
    ``build_dir/fmus`` and ``build_dir/fmus3``."""
    with tempfile.TemporaryDirectory(prefix="lean_") as scratch:
        lean = {build_dir / folder: build_all(Path(scratch) / folder, models, version)
                for version, folder in FMI_VERSIONS.items()}
        return make_all_self_contained(lean, platforms)
