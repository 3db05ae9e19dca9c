"""Compile the native layer and put it into an FMU in front of pythonfmu's binary."""

from __future__ import annotations

from dataclasses import dataclass
import hashlib
from pathlib import Path
import shutil
import subprocess
import tempfile
import threading
import zipfile

from lxml import etree

from .forwarders import HEADERS, forwarders_source

#: The Linux x86-64 binary folder of each FMI version, and the Windows one.
LINUX_PLATFORMS = {2: "linux64", 3: "x86_64-linux"}
WINDOWS_PLATFORMS = {2: "win64", 3: "x86_64-windows"}

SOURCES = Path(__file__).parent
RENDEZVOUS_SONAME = "libflexible_robot_rendezvous.so.1"


@dataclass(frozen=True)
class System:
    """How the layer is compiled for one operating system (x86-64)."""

    name: str
    platforms: dict           # FMI version: the binaries folder
    suffix: str               # of a shared library
    compilers: tuple          # tried in turn
    package: str              # the Debian package of the compiler
    flags: tuple
    libraries: tuple


SYSTEMS = {
    "linux": System("linux", LINUX_PLATFORMS, ".so", ("gcc", "cc"), "gcc",
                    ("-fPIC", "-fvisibility=hidden"), ("-ldl", "-lpthread")),
    # mingw-w64; static: the binaries need nothing of the machine but KERNEL32 and msvcrt
    "windows": System("windows", WINDOWS_PLATFORMS, ".dll", ("x86_64-w64-mingw32-gcc",),
                      "gcc-mingw-w64-x86-64", ("-static",), ("-lpsapi",)),
}

#: The rendezvous library's file name on each system.
RENDEZVOUS_FILES = {"linux": "flexible_robot_rendezvous.so",
                    "windows": "flexible_robot_rendezvous.dll"}
RENDEZVOUS_FILE = RENDEZVOUS_FILES["linux"]


def original_binary(model_identifier: str, system: str = "linux") -> str:
    """The file name pythonfmu's binary is renamed to, beside the native layer."""
    return f"{model_identifier}_pythonfmu{SYSTEMS[system].suffix}"


def _compile(system: System, arguments, what: str) -> None:
    compiler = next((found for name in system.compilers if (found := shutil.which(name))), None)
    if compiler is None:
        raise ValueError(f"the native layer of our FMUs for {system.name} is compiled with "
                         f"{system.compilers[0]}, not found on PATH (Debian: apt-get install "
                         f"{system.package}); needed for {what}")
    done = subprocess.run([compiler, "-O2", "-Wall", "-Werror", "-Wno-format-truncation",
                           "-shared", *system.flags, *arguments, *system.libraries],
                          capture_output=True, text=True)
    if done.returncode != 0:
        raise RuntimeError(f"compiling {what} failed:\n{done.stderr}")


def compile_layer(fmi_version: int, model_identifier: str, folder: Path, runtime=None,
                  system: str = "linux") -> Path:
    """Write the layer of one FMU to ``folder/<model_identifier>.so`` (``.dll``).

    The binary is the same for every model identifier (it takes its name from its own file):
    it is compiled once per FMI version, runtime and system in a process, and copied.

    Parameters
    ----------
    fmi_version : int
        2 or 3.
    model_identifier : str
        The FMU's (its functions' library name).
    folder : Path
        A scratch folder for the generated forwarders and the binary.
    runtime : PythonRuntime or WindowsRuntime, optional
        The Python a self-contained FMU carries (its layer starts it), of ``system``; None for
        a lean FMU.
    system : str
        ``"linux"`` (gcc) or ``"windows"`` (mingw-w64).

    Returns
    -------
    Path
        The binary.
    """
    target = SYSTEMS[system]
    output = folder / f"{model_identifier}{target.suffix}"
    output.write_bytes(_compiled(("layer", fmi_version, runtime, system, _sources_digest()),
                                 lambda scratch: _compile_layer(fmi_version, scratch, runtime,
                                                                target)))
    return output


#: Binaries compiled in this process, by what they were compiled of.
_COMPILED: dict = {}
_COMPILING = threading.Lock()


def _compiled(key, compile_into) -> bytes:
    with _COMPILING:  # one compilation of each, whichever thread asks first
        if key not in _COMPILED:
            with tempfile.TemporaryDirectory(prefix="layer_") as scratch:
                _COMPILED[key] = compile_into(Path(scratch)).read_bytes()
        return _COMPILED[key]


def _sources_digest() -> str:
    """A digest of the layer's sources (a binary compiled of other sources is not reused)."""
    digest = hashlib.sha256()
    for source in sorted(SOURCES.glob("*.[ch]")) + [Path(__file__).with_name("forwarders.py")]:
        digest.update(source.read_bytes())
    return digest.hexdigest()


def _compile_layer(fmi_version: int, folder: Path, runtime, target: System) -> Path:
    (folder / "forwarders.inc").write_text(forwarders_source(fmi_version), encoding="utf-8")
    output = folder / f"layer{target.suffix}"
    defines = {"FMI_VERSION": str(fmi_version), "PLATFORM": f'"{target.platforms[fmi_version]}"'}
    sources, includes = [SOURCES / "layer.c"], []
    if runtime is not None:
        start, runtime_defines, includes = runtime.layer_start()
        defines.update(BUNDLED_PYTHON="1", **runtime_defines)
        sources.append(SOURCES / start)
    _compile(target, [*(f"-D{k}={v}" for k, v in defines.items()), *includes, f"-I{HEADERS}",
                      f"-I{folder}", f"-I{SOURCES}", "-o", str(output), *map(str, sources)],
             f"the native layer ({target.name}, FMI {fmi_version}.0)")
    return output


def compile_rendezvous(folder: Path, system: str = "linux") -> Path:
    """Write the rendezvous library (the same for every FMU; compiled once) into ``folder``."""
    output = folder / RENDEZVOUS_FILES[system]
    output.write_bytes(_compiled(("rendezvous", system, _sources_digest()),
                                 lambda scratch: _compile_rendezvous(scratch, system)))
    return output


def _compile_rendezvous(folder: Path, system: str) -> Path:
    output = folder / RENDEZVOUS_FILES[system]
    soname = [f"-Wl,-soname,{RENDEZVOUS_SONAME}"] if system == "linux" else []
    _compile(SYSTEMS[system], [*soname, f"-I{SOURCES}", "-o", str(output),
                               str(SOURCES / "rendezvous.c")], "the native layer's rendezvous")
    return output


def model_identifiers(description: bytes) -> list[str]:
    """The model identifiers a model description declares (co-simulation, model exchange)."""
    return [element.get("modelIdentifier") for element in etree.fromstring(description)
            if element.tag in ("CoSimulation", "ModelExchange")]


def add_layer(fmu: Path) -> Path:
    """Put the lean native layer in front of pythonfmu's Linux binary of ``fmu``, in place
    (the layer becomes ``<id>.so``, pythonfmu's ``<id>_pythonfmu.so``); return ``fmu``."""
    with zipfile.ZipFile(fmu) as archive:
        items = [(item, archive.read(item)) for item in archive.infolist()]
    description = dict((i.filename, d) for i, d in items)["modelDescription.xml"]
    version = int(etree.fromstring(description).get("fmiVersion")[0])
    platform = LINUX_PLATFORMS[version]
    identifiers = model_identifiers(description)
    with tempfile.TemporaryDirectory(prefix="layer_") as scratch:
        scratch = Path(scratch)
        with zipfile.ZipFile(fmu, "w", zipfile.ZIP_DEFLATED) as archive:
            for item, data in items:
                binary = Path(item.filename)
                if item.filename.startswith(f"binaries/{platform}/") and binary.stem in identifiers:
                    item.filename = f"binaries/{platform}/{original_binary(binary.stem)}"
                archive.writestr(item, data)
            for identifier in identifiers:
                archive.write(compile_layer(version, identifier, scratch),
                              f"binaries/{platform}/{identifier}.so")
            archive.write(compile_rendezvous(scratch), f"binaries/{platform}/{RENDEZVOUS_FILE}")
    return fmu
