"""Make a self-contained FMU of a built one: the native layer in front of pythonfmu's binary,
and the Python it needs under ``resources/python/`` (see the package's documentation)."""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
import html
import importlib.metadata
import importlib.util
import json
import os
from pathlib import Path
from platform import python_version
import py_compile
import re
import shutil
import tempfile
import zipfile

from lxml import etree

from .. import PLATFORMS as SYSTEMS
from ..native_layer.build import (LINUX_PLATFORMS as PLATFORMS, WINDOWS_PLATFORMS as WINDOWS,
                                  RENDEZVOUS_FILE, RENDEZVOUS_FILES, compile_layer,
                                  compile_rendezvous, model_identifiers, original_binary)
from .runtime import PythonRuntime
from .windows_runtime import FOLDER as WINDOWS_FOLDER, WindowsRuntime

def _self_contained_description(data: bytes) -> bytes:
    """The model description with ``needsExecutionTool="false"``: the FMU needs none now."""
    description = etree.fromstring(data)
    for element in description:
        if element.tag in ("CoSimulation", "ModelExchange"):
            element.set("needsExecutionTool", "false")
    return etree.tostring(description, xml_declaration=True, encoding="UTF-8")


def glibc_versions(data: bytes) -> set[tuple[int, int]]:
    """The ``GLIBC_x.y`` symbol versions a shared library's bytes name."""
    return {(int(a), int(b)) for a, b in re.findall(rb"GLIBC_(\d+)\.(\d+)", data)}


#: What the runtime archive records of itself (``resources/python/runtime.json``).
RUNTIME_RECORD = "resources/python/runtime.json"


def runtime_archive(runtime: PythonRuntime, requirements, destination: Path) -> Path:
    """A zip holding ``resources/python/`` laid out for ``requirements``: the start of every
    self-contained FMU with those requirements (copied, not compressed again, per FMU)."""
    with tempfile.TemporaryDirectory(prefix="runtime_") as scratch:
        folder = runtime.copy_to(Path(scratch) / "python", requirements)
        glibc = set()
        with zipfile.ZipFile(destination, "w", zipfile.ZIP_DEFLATED) as archive:
            for file in sorted(folder.rglob("*")):
                if file.is_file():
                    archive.write(file, f"resources/python/{file.relative_to(folder)}")
                    if ".so" in file.name:
                        glibc |= glibc_versions(file.read_bytes())
            archive.writestr(RUNTIME_RECORD, json.dumps({
                "python": python_version(), "requirements": list(requirements),
                "packages": {name: importlib.metadata.version(name)
                             for name in sorted(_names(requirements))},
                "glibc": max(glibc),
                "cpu_baseline": _cpu_baseline() if "numpy" in _names(requirements) else "x86-64"}))
    return destination


def _names(requirements) -> set[str]:
    return {re.split(r"[<>=!~;\[ ]", r, maxsplit=1)[0] for r in requirements}


def _cpu_baseline() -> str:
    """The x86-64 level the bundled numpy was compiled for (its dispatch's baseline)."""
    try:
        from numpy._core._multiarray_umath import __cpu_baseline__
    except ImportError:
        return "x86-64"
    return {"X86_V2": "x86-64-v2 (SSE4.2, POPCNT)", "X86_V3": "x86-64-v3 (AVX2)"}.get(
        __cpu_baseline__[-1] if __cpu_baseline__ else "", "x86-64")


_TARGET = """

Self-contained build (x86-64 {systems})
-----------------------------------{underline}
This FMU brings the Python it runs in: CPython {python}, its standard library and {packages}
under resources/python/.  Its binary (binaries/{platform}/{identifier}.so) is a native
layer in front of pythonfmu's ({original}).  In a process without Python (a C or C++ tool) it
starts the bundled interpreter at the first instantiation; in a process that runs Python it uses that
interpreter and takes from the bundle only the packages the host lacks (Python {version} hosts).
Nothing needs to be installed or set, and nothing beyond the FMI functions needs to be called.

What the target machine needs: x86-64 Linux with glibc {glibc} or newer (the newest symbol
version its binaries ask for) and a CPU of at least {cpu}.  {windows}

When it cannot start, the instantiation returns NULL and the importer's logger gets one message
that begins "{identifier} (self-contained):" and names what is missing: the bundled Python
library, the interpreter's start (its standard library), or a module of the model.
"""


def carried_packages(record: dict) -> str:
    """``numpy 2.4.6, scipy 1.17.0``: what a runtime carries besides the standard library."""
    return ", ".join(f"{name} {version}" for name, version in record["packages"].items()) \
        or "no other package"


_NO_WINDOWS = ("There is no Windows binary (built with --platforms linux): the Windows build "
               "of pythonfmu needs the importer's Python (the lean FMU).")
_WINDOWS = ("On x86-64 Windows 10 or newer, binaries/{platform}/{identifier}.dll is the layer "
            "in front of pythonfmu's DLL; it starts the embeddable CPython {python} under "
            "resources/python-windows with {packages} where the process has no Python.")


def _documented(page: bytes, record: dict, identifier: str, platform: str, glibc,
                windows: dict | None, version: int) -> bytes:
    """The FMU's documentation page with what its self-contained build needs of the target."""
    where = _NO_WINDOWS if windows is None else _WINDOWS.format(
        platform=WINDOWS[version], identifier=identifier, python=windows["python"],
        packages=carried_packages(windows))
    systems = "Linux" if windows is None else "Linux and Windows"
    text = _TARGET.format(systems=systems, underline="-" * (len(systems) - 5),
                          python=record["python"], version=record["python"].rsplit(".", 1)[0],
                          packages=carried_packages(record),
                          platform=platform, identifier=identifier,
                          original=original_binary(identifier), glibc="%d.%d" % glibc,
                          cpu=record["cpu_baseline"], windows=where)
    return page.replace(b"</pre>", html.escape(text).encode() + b"</pre>", 1)


def requirements_of(fmu: Path) -> tuple[str, ...]:
    """The lines of ``fmu``'s ``resources/requirements.txt``."""
    with zipfile.ZipFile(fmu) as archive:
        return tuple(archive.read("resources/requirements.txt").decode().split())


def make_self_contained(fmu: Path, destination: Path, runtime: PythonRuntime,
                        runtime_zip: Path | None, windows: WindowsRuntime | None = None) -> Path:
    """Write the self-contained twin of the built ``fmu`` to ``destination/<name>.fmu``.

    Parameters
    ----------
    fmu : Path
        A lean FMU of ``cosim build`` (FMI 2.0 or 3.0).
    destination : Path
        Its folder (created if missing); not ``fmu``'s.
    runtime : PythonRuntime
        The interpreter the FMU carries.
    runtime_zip : Path or None
        The :func:`runtime_archive` of that interpreter for the FMU's requirements; None for
        an FMU that will be embedded in a container carrying one runtime for all
        (:func:`embedded_twin`).  With ``windows``, the archive holds the Windows runtime
        too (:meth:`.WindowsRuntime.add_to`).
    windows : WindowsRuntime, optional
        Also serve x86-64 Windows: pythonfmu's DLL behind a Windows layer of ours that
        starts the Windows runtime (default: Linux only).

    Returns
    -------
    Path
        The new FMU.
    """
    destination.mkdir(parents=True, exist_ok=True)
    target = destination / fmu.name
    if target.resolve() == fmu.resolve():
        raise ValueError(f"{fmu}: a self-contained FMU is written beside the lean one, not over it")
    record = windows_record = None
    if runtime_zip is None:
        zipfile.ZipFile(target, "w").close()
    else:
        shutil.copyfile(runtime_zip, target)
        with zipfile.ZipFile(runtime_zip) as runtime_only:
            record = json.loads(runtime_only.read(RUNTIME_RECORD))
            if windows is not None:
                windows_record = json.loads(runtime_only.read(f"{WINDOWS_FOLDER}/runtime.json"))
    with zipfile.ZipFile(fmu) as lean:
        description = lean.read("modelDescription.xml")
        version = int(etree.fromstring(description).get("fmiVersion")[0])
        identifiers = model_identifiers(description)
        platform = PLATFORMS[version]
        with tempfile.TemporaryDirectory(prefix="native_") as scratch, \
                zipfile.ZipFile(target, "a", zipfile.ZIP_DEFLATED) as archive:
            names = {Path(n).name for n in lean.namelist()
                     if n.startswith(f"binaries/{platform}/")}
            for item in lean.infolist():
                name = item.filename
                if name.startswith(f"binaries/{WINDOWS[version]}/"):
                    if windows is None:
                        continue  # the Windows binary would need the importer's Python
                    if Path(name).stem in identifiers:  # pythonfmu's, behind our layer
                        name = (f"binaries/{WINDOWS[version]}/"
                                f"{original_binary(Path(name).stem, 'windows')}")
                if name.startswith("binaries/darwin64/"):
                    continue  # pythonfmu's macOS binary needs the importer's Python
                if name == "documentation/index.html" and record is not None:
                    continue  # written below, with what the target needs
                data = lean.read(item)
                if name == "modelDescription.xml":
                    data = _self_contained_description(data)
                binary = Path(name)
                if name.startswith(f"binaries/{platform}/") and binary.stem in identifiers:
                    if original_binary(binary.stem) in names:
                        continue  # the lean layer: replaced by one that starts the bundled Python
                    name = f"binaries/{platform}/{original_binary(binary.stem)}"  # pythonfmu's
                archive.writestr(name, data)
                if name.startswith("resources/") and name.endswith(".py"):
                    archive.writestr(importlib.util.cache_from_source(name),
                                     _bytecode(data, Path(scratch) / "module.py"))
            glibc = {tuple(record["glibc"])} if record else set()
            for identifier in identifiers:
                layer = compile_layer(version, identifier, Path(scratch), runtime)
                archive.write(layer, f"binaries/{platform}/{identifier}.so")
                glibc |= glibc_versions(layer.read_bytes())
            if RENDEZVOUS_FILE not in names:  # a lean FMU of pythonfmu's alone
                archive.write(compile_rendezvous(Path(scratch)),
                              f"binaries/{platform}/{RENDEZVOUS_FILE}")
            for name in names:
                glibc |= glibc_versions(lean.read(f"binaries/{platform}/{name}"))
            if windows is not None:
                for identifier in identifiers:
                    layer = compile_layer(version, identifier, Path(scratch), windows, "windows")
                    archive.write(layer, f"binaries/{WINDOWS[version]}/{identifier}.dll")
                archive.write(compile_rendezvous(Path(scratch), "windows"),
                              f"binaries/{WINDOWS[version]}/{RENDEZVOUS_FILES['windows']}")
            if record is not None:
                page = _documented(lean.read("documentation/index.html"), record,
                                   identifiers[0], platform, max(glibc), windows_record, version)
                archive.writestr("documentation/index.html", page)
    return target


def _bytecode(source: bytes, scratch: Path) -> bytes:
    """The ``.pyc`` of a module's ``source``, valid however its file's time is unpacked (the
    bundled runtime's too: :mod:`.runtime`)."""
    scratch.write_bytes(source)
    compiled = py_compile.compile(str(scratch), cfile=str(scratch.with_suffix(".pyc")),
                                  doraise=True,
                                  invalidation_mode=py_compile.PycInvalidationMode.UNCHECKED_HASH)
    return Path(compiled).read_bytes()


def is_self_contained(fmu: Path) -> bool:
    """Whether ``fmu`` is a self-contained FMU (with or without its own runtime): one of ours
    that needs no execution tool (a lean one needs the importer's Python)."""
    with zipfile.ZipFile(fmu) as archive:
        names = set(archive.namelist())
        description = etree.fromstring(archive.read("modelDescription.xml"))
    ours = any(name.endswith("_pythonfmu.so") for name in names)
    return ours and all(element.get("needsExecutionTool") == "false" for element in description
                        if element.tag in ("CoSimulation", "ModelExchange"))


def embedded_twin(fmu: Path, destination: Path, runtime: PythonRuntime) -> Path:
    """A self-contained FMU without a runtime of its own, of a lean or self-contained ``fmu``:
    embedded in a container's ``resources/``, it uses the container's ``resources/python``
    (and ``resources/python-windows`` for the Windows binaries a self-contained ``fmu``
    carries)."""
    if not is_self_contained(fmu):
        return make_self_contained(fmu, destination, runtime, None)
    destination.mkdir(parents=True, exist_ok=True)
    target = destination / fmu.name
    with zipfile.ZipFile(fmu) as source, zipfile.ZipFile(target, "w", zipfile.ZIP_DEFLATED) as out:
        for item in source.infolist():
            if not item.filename.startswith(("resources/python/", f"{WINDOWS_FOLDER}/")):
                out.writestr(item, source.read(item))
    return target


def make_all_self_contained(fmus_by_folder: dict, platforms=SYSTEMS) -> list[Path]:
    """The self-contained twins of lean FMUs, with the running interpreter.

    Parameters
    ----------
    fmus_by_folder : dict
        ``{destination folder: [lean FMU, ...]}``; one runtime archive serves every FMU with
        the same requirements, in any folder.
    platforms : sequence of str
        ``"linux"`` (always served), ``"windows"``: also x86-64 Windows, with the Windows
        runtime (:mod:`.windows_runtime`, downloaded from PyPI into its cache once)
        (default: both).

    Returns
    -------
    list of Path
        The self-contained FMUs, in the order given.

    Raises
    ------
    ValueError
        An unknown platform, or a Windows runtime neither in the cache nor on PyPI.
    """
    unknown = sorted(set(platforms) - set(SYSTEMS))
    if unknown or "linux" not in platforms:
        raise ValueError(f"--platforms {','.join(platforms)}: the platforms are "
                         f"{', '.join(SYSTEMS)}, and linux is always one of them")
    runtime = PythonRuntime.of_this_interpreter()
    windows = WindowsRuntime.in_cache() if "windows" in platforms else None
    jobs = [(fmu, Path(destination), requirements_of(fmu))
            for destination, fmus in fmus_by_folder.items() for fmu in fmus]
    with tempfile.TemporaryDirectory(prefix="runtimes_") as scratch, \
            ThreadPoolExecutor(os.cpu_count() or 1) as pool:  # zlib and gcc run beside the GIL

        def archive(index: int, requirements) -> Path:
            made = runtime_archive(runtime, requirements, Path(scratch) / f"runtime{index}.zip")
            if windows is not None:  # both runtimes in the one archive each FMU copies
                windows.add_to(requirements, made)
            return made

        needed = list(dict.fromkeys(requirements for _, _, requirements in jobs))
        archives = dict(zip(needed, pool.map(archive, range(len(needed)), needed)))
        return list(pool.map(lambda job: make_self_contained(job[0], job[1], runtime,
                                                             archives[job[2]], windows), jobs))
