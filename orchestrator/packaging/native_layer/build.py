"""Compile the native layer and put it into an FMU in front of pythonfmu's binary."""

from __future__ import annotations

from pathlib import Path
import shutil
import subprocess
import tempfile
import zipfile

from lxml import etree

from .forwarders import HEADERS, forwarders_source

#: The Linux x86-64 binary folder of each FMI version, and the Windows one.
LINUX_PLATFORMS = {2: "linux64", 3: "x86_64-linux"}
WINDOWS_PLATFORMS = {2: "win64", 3: "x86_64-windows"}

SOURCES = Path(__file__).parent
RENDEZVOUS_FILE = "flexible_robot_rendezvous.so"
RENDEZVOUS_SONAME = "libflexible_robot_rendezvous.so.1"


def original_binary(model_identifier: str) -> str:
    """The file name pythonfmu's binary is renamed to, beside the native layer."""
    return f"{model_identifier}_pythonfmu.so"


def _gcc(arguments, what: str) -> None:
    compiler = shutil.which("gcc") or shutil.which("cc")
    if compiler is None:
        raise ValueError(f"the native layer of our FMUs is compiled with gcc, not found on PATH "
                         f"(Debian: apt-get install gcc); needed for {what}")
    done = subprocess.run([compiler, "-O2", "-Wall", "-Werror", "-Wno-format-truncation",
                           "-fPIC", "-shared", "-fvisibility=hidden", *arguments],
                          capture_output=True, text=True)
    if done.returncode != 0:
        raise RuntimeError(f"compiling {what} failed:\n{done.stderr}")


def compile_layer(fmi_version: int, model_identifier: str, folder: Path, runtime=None) -> Path:
    """``gcc`` the layer of one FMU into ``folder/<model_identifier>.so``.

    Parameters
    ----------
    fmi_version : int
        2 or 3.
    model_identifier : str
        The FMU's (its functions' library name).
    folder : Path
        A scratch folder for the generated forwarders and the binary.
    runtime : PythonRuntime, optional
        The Python a self-contained FMU carries (its layer starts it); None for a lean FMU.

    Returns
    -------
    Path
        The binary.
    """
    (folder / "forwarders.inc").write_text(forwarders_source(fmi_version), encoding="utf-8")
    output = folder / f"{model_identifier}.so"
    defines = {"FMI_VERSION": str(fmi_version), "PLATFORM": f'"{LINUX_PLATFORMS[fmi_version]}"',
               "MODEL_IDENTIFIER": f'"{model_identifier}"',
               "ORIGINAL_BINARY": f'"{original_binary(model_identifier)}"'}
    sources, includes = [SOURCES / "layer.c"], []
    if runtime is not None:
        defines.update(BUNDLED_PYTHON="1", PYTHON_LIBRARY=f'"{runtime.library.name}"',
                       PYTHON_VERSION=f'"{runtime.version}"')
        sources.append(SOURCES / "bundled_python.c")
        includes.append(f"-I{runtime.include}")
    _gcc([*(f"-D{k}={v}" for k, v in defines.items()), *includes, f"-I{HEADERS}",
          f"-I{folder}", f"-I{SOURCES}", "-o", str(output), *map(str, sources), "-ldl",
          "-lpthread"], f"the native layer of {model_identifier}")
    return output


def compile_rendezvous(folder: Path) -> Path:
    """``gcc`` the rendezvous library (the same for every FMU) into ``folder``."""
    output = folder / RENDEZVOUS_FILE
    _gcc([f"-Wl,-soname,{RENDEZVOUS_SONAME}", f"-I{SOURCES}", "-o", str(output),
          str(SOURCES / "rendezvous.c"), "-lpthread"], "the native layer's rendezvous")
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
