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
:func:`stored` keeps bytes a process receives (a sweep's SSP package, sent to each worker)
in one file per content the same way.
"""

from __future__ import annotations

import atexit
import hashlib
from pathlib import Path
import shutil
import tempfile

import fmpy

#: What this process made, by what and the SHA-256 of the content: folders and files.
_MADE: dict[tuple[str, str], Path] = {}


def extracted(fmu: Path) -> Path:
    """The folder holding ``fmu`` unpacked, made at the first call for its content."""
    key = ("extracted", hashlib.sha256(Path(fmu).read_bytes()).hexdigest())
    folder = _MADE.get(key)
    if folder is None or not folder.is_dir():
        folder = Path(tempfile.mkdtemp(prefix=f"cosim_{Path(fmu).stem}_"))
        try:
            fmpy.extract(str(fmu), str(folder))
        except BaseException:
            shutil.rmtree(folder, ignore_errors=True)
            raise
        _MADE[key] = folder
    return folder


def stored(data: bytes, suffix: str) -> Path:
    """A file holding ``data`` (its name ending in ``suffix``), made at the first call for it."""
    key = ("stored", hashlib.sha256(data).hexdigest())
    path = _MADE.get(key)
    if path is None or not path.is_file():
        handle, name = tempfile.mkstemp(prefix="cosim_", suffix=suffix)
        with open(handle, "wb") as stream:
            stream.write(data)
        path = _MADE[key] = Path(name)
    return path


@atexit.register
def remove_extractions():
    """Remove every folder and file this module made (once nothing uses them)."""
    while _MADE:
        path = _MADE.popitem()[1]
        if path.is_dir():
            shutil.rmtree(path, ignore_errors=True)
        else:
            path.unlink(missing_ok=True)
