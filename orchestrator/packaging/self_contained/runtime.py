"""The Python a self-contained FMU carries: this interpreter's library, its standard library
and the FMU's requirements, as installed here (from PyPI and the system's packages).

Laid out under the FMU's ``resources/python/`` as the native layer expects it::

    lib/libpython3.X.so.1.0
    lib/python3.X/...              the standard library, lib-dynload/ with it
    site-packages/numpy, ...       each requirement's files and its vendored libraries

Left out: what the FMUs never import (the standard library's tests, IDLE, tkinter, the
installers, ``site-packages``; each package's tests, C headers, Cython and Fortran sources,
type stubs) and, of scipy, every subpackage but those the FMUs use
(:data:`SUBPACKAGES`); the interpreter's own binaries (libpython and ``lib-dynload/``) lose
their debugging information (``strip --strip-debug``: 17 of libpython's 23 MB here, nothing
the loader maps) and the build machine's library search paths (:func:`remove_search_paths`).
Everything is compiled to bytecode here, checked by nothing but its presence (an unpacked
zip gives its files other times than those a timestamped ``.pyc`` records: Python would
parse every module again at every start, about 6 s), and the FMU never writes into the
folder it was unpacked to.
"""

from __future__ import annotations

import compileall
from dataclasses import dataclass
import importlib.metadata
from pathlib import Path
import py_compile
import re
import shutil
import struct
import subprocess
import sys
import sysconfig

#: Top-level folders of the standard library no FMU imports.
STDLIB_LEFT_OUT = {"site-packages", "dist-packages", "test", "idlelib", "tkinter", "turtledemo",
                   "ensurepip", "lib2to3", "pydoc_data", "venv", "__pycache__"}

#: Of a package, the folders and files no FMU imports.
PACKAGE_FOLDERS_LEFT_OUT = {"tests", "__pycache__", "include", "_pyinstaller"}
PACKAGE_SUFFIXES_LEFT_OUT = (".pyi", ".pxd", ".pyx", ".h", ".c", ".cpp", ".f", ".f90", ".pyc")

#: The subpackages kept of a requirement that is bigger than what the FMUs use of it:
#: the FuzzyController solves its Riccati equation with scipy.linalg (which imports
#: scipy._lib, and from scipy 1.18 on, the Windows runtime's, scipy._external); scipy's other
#: subpackages are 120 MB the FMUs never import.
SUBPACKAGES = {"scipy": ("_lib", "_external", "linalg")}


@dataclass(frozen=True)
class PythonRuntime:
    """The interpreter a self-contained FMU is built with and carries.

    Attributes
    ----------
    version : str
        ``"3.11"``: the FMU runs this version, and its packages are built for it.
    library : Path
        The shared libpython.
    stdlib : Path
        The standard library folder (with ``lib-dynload/``).
    include : Path
        The C headers, to compile the native layer against.
    """

    version: str
    library: Path
    stdlib: Path
    include: Path

    @classmethod
    def of_this_interpreter(cls) -> "PythonRuntime":
        """The running interpreter's; ValueError where it has no shared library or headers."""
        version = f"{sys.version_info.major}.{sys.version_info.minor}"
        name = sysconfig.get_config_var("INSTSONAME") or sysconfig.get_config_var("LDLIBRARY")
        library = Path(sysconfig.get_config_var("LIBDIR") or "") / (name or "")
        if not name or not name.endswith((".so", ".so.1.0")) or not library.is_file():
            raise ValueError(f"a self-contained FMU needs a Python with a shared libpython; "
                             f"{sys.executable} has none ({library}): use one built with "
                             f"--enable-shared, or Debian's python3 (libpython{version})")
        include = Path(sysconfig.get_paths()["include"])
        if not (include / "Python.h").is_file():
            raise ValueError(f"a self-contained FMU is compiled against Python's headers, "
                             f"not found in {include} (Debian: apt-get install "
                             f"libpython{version}-dev)")
        return cls(version, library, Path(sysconfig.get_paths()["stdlib"]), include)

    def layer_start(self) -> tuple[str, dict, list]:
        """What the native layer is compiled with to start this runtime: its start's source,
        its defines and include flags."""
        return ("bundled_python.c", {"RUNTIME_FOLDER": '"python"',
                                     "PYTHON_LIBRARY": f'"lib/{self.library.name}"',
                                     "PYTHON_VERSION": f'"{self.version}"'},
                [f"-I{self.include}"])

    def copy_to(self, destination: Path, requirements) -> Path:
        """Lay the runtime out in ``destination`` (``resources/python``) for ``requirements``
        (lines of a requirements file); return ``destination``."""
        lib = destination / "lib"
        lib.mkdir(parents=True)
        shutil.copy2(self.library, lib / self.library.name)
        shutil.copytree(self.stdlib, lib / f"python{self.version}", symlinks=False,
                        ignore=_left_out_of_stdlib(self.stdlib))
        binaries = [lib / self.library.name,
                    *(lib / f"python{self.version}" / "lib-dynload").glob("*.so")]
        _strip_debugging_information(binaries)
        for binary in binaries:
            remove_search_paths(binary)
        site = destination / "site-packages"
        site.mkdir()
        for requirement in requirements:
            _copy_distribution(_distribution_name(requirement), site)
        compileall.compile_dir(destination, quiet=2, workers=1,
                               invalidation_mode=py_compile.PycInvalidationMode.UNCHECKED_HASH)
        return destination


def _strip_debugging_information(binaries) -> None:
    """``strip --strip-debug`` each of ``binaries`` in place (binutils', beside gcc)."""
    strip = shutil.which("strip")
    if strip is None:
        raise ValueError("a self-contained FMU's runtime is stripped of debugging information "
                         "with binutils' strip, not found on PATH (Debian: apt-get install "
                         "binutils, which gcc needs too)")
    binaries = [str(b) for b in binaries]
    if binaries:
        subprocess.run([strip, "--strip-debug", *binaries], check=True, capture_output=True)


_DT_NULL, _DT_RPATH, _DT_RUNPATH = 0, 15, 29


def remove_search_paths(binary: Path) -> None:
    """Remove the library search paths (``DT_RUNPATH``, ``DT_RPATH``) a 64-bit ELF library was
    linked with, in place, as ``patchelf --remove-rpath`` does: the build machine's folders
    (``/root/.pyenv/versions/3.11.7/lib`` here) must not be searched on the target's."""
    data = bytearray(binary.read_bytes())
    header, = struct.unpack_from("<Q", data, 0x20)
    size, count = struct.unpack_from("<HH", data, 0x36)
    dynamic = [struct.unpack_from("<IIQQQQ", data, header + i * size) for i in range(count)]
    for kind, _, offset, _, _, length in dynamic:
        if kind != 2:  # PT_DYNAMIC
            continue
        entries = [struct.unpack_from("<qQ", data, offset + 16 * i) for i in range(length // 16)]
        end = next(i for i, (tag, _) in enumerate(entries) if tag == _DT_NULL)
        kept = [e for e in entries[:end] if e[0] not in (_DT_RPATH, _DT_RUNPATH)]
        if len(kept) == end:
            return
        for i, (tag, value) in enumerate(kept + [(_DT_NULL, 0)] * (len(entries) - len(kept))):
            struct.pack_into("<qQ", data, offset + 16 * i, tag, value)
        binary.write_bytes(bytes(data))
        return


def _left_out_of_stdlib(stdlib: Path):
    def ignore(folder, names):
        if Path(folder) == stdlib:
            return [n for n in names if n in STDLIB_LEFT_OUT or n.startswith("config-")]
        return [n for n in names if n in ("__pycache__", "test", "tests")]  # ctypes/test, ...
    return ignore


def _distribution_name(requirement: str) -> str:
    """``numpy`` of ``numpy>=1.24``."""
    return re.split(r"[<>=!~;\[ ]", requirement.strip(), maxsplit=1)[0]


def _kept(relative: Path, name: str) -> bool:
    """Whether file ``relative`` of distribution ``name`` goes into the FMU."""
    parts = relative.parts
    if parts[0].endswith(".dist-info"):  # its licences travel with the code
        return parts[-1] == "METADATA" or "licenses" in parts or parts[-1].startswith("LICENSE")
    if relative.suffix in PACKAGE_SUFFIXES_LEFT_OUT or any(
            part in PACKAGE_FOLDERS_LEFT_OUT for part in parts[:-1]):
        return False
    kept = SUBPACKAGES.get(name)
    return kept is None or parts[0] != name or len(parts) == 2 or parts[1] in kept


def _copy_distribution(name: str, site: Path):
    """The installed files of distribution ``name`` that an FMU may import, into ``site``."""
    distribution = importlib.metadata.distribution(name)
    for file in distribution.files or ():
        relative = Path(file)
        if relative.parts[0] == ".." or not _kept(relative, name):
            continue
        source = Path(distribution.locate_file(file))
        if source.is_file():
            (site / relative).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(source, site / relative)
