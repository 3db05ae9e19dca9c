"""One extraction of each FMU per process, however many instances and runs use it.

``fmpy.extract`` unpacks into a new temporary folder that nothing removes: a worker running a
thousand sweep tasks would leave four thousand folders behind, each a new copy of the FMU's
shared library for the loader.  The master unpacks an FMU once per process, keyed by the
SHA-256 of its bytes (a run unpacks the SSP package into a temporary folder of its own, so
the same FMU arrives under a new path each time), and removes the folders when the process
ends (``atexit``, or :func:`remove_extractions` where a process ends without it).

Sharing one folder between instances is what FMI allows of a binary (several instances of one
library); pythonfmu reads its entry module from the folder at each instantiation and the
folders stay until the process ends, so the modules imported from them stay valid.
"""

from __future__ import annotations

import atexit
import hashlib
from pathlib import Path
import shutil
import tempfile

import fmpy

_FOLDERS: dict[str, Path] = {}


def extracted(fmu: Path) -> Path:
    """The folder holding ``fmu`` unpacked, made at the first call for its content."""
    digest = hashlib.sha256(Path(fmu).read_bytes()).hexdigest()
    folder = _FOLDERS.get(digest)
    if folder is None or not folder.is_dir():
        folder = Path(tempfile.mkdtemp(prefix=f"cosim_{Path(fmu).stem}_"))
        try:
            fmpy.extract(str(fmu), str(folder))
        except BaseException:
            shutil.rmtree(folder, ignore_errors=True)
            raise
        _FOLDERS[digest] = folder
    return folder


@atexit.register
def remove_extractions():
    """Remove every folder :func:`extracted` made (once no instance uses them)."""
    while _FOLDERS:
        shutil.rmtree(_FOLDERS.popitem()[1], ignore_errors=True)
