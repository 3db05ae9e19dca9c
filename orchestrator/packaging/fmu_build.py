"""Build the project's FMUs, FMI 2.0 with pythonfmu and FMI 3.0 with pythonfmu3, each
carrying its own code under a private name.

pythonfmu puts an FMU's ``resources/`` on ``sys.path`` and imports its entry module by
name, and Python caches modules by name: a module of the same name already imported in the
importing process (the project's own source, another FMU's copy, a host package) would
silently stand in for the bundled one.  So every FMU bundles its code as a *private
package* whose name carries the model and a hash of everything bundled::

    resources/
        slavemodule.txt                 -> _flexible_robot_3fa9c2d18e07_entry
        _flexible_robot_3fa9c2d18e07_entry.py   (imports the slave class)
        _flexible_robot_3fa9c2d18e07/   (a copy of the needed part of flexible_robot_cosim.fmus)
            __init__.py
            flexible_robot/...          (the FMU's core and its slave module)
            shared/__init__.py
            shared/rigid_arm/...        (each shared package it uses)
        requirements.txt

The modules import each other relatively, so the copy runs exactly as the source tree
does; no two FMUs, no two different builds of one FMU and no host package share a module
in one process.  Both versions bundle the same code but for the FMI wrapper
(``shared/fmi_slave_support/fmi2.py`` or ``fmi3.py``); the entry module composes the FMU's
model class with it.  The FMU also carries its README as ``documentation/index.html``.
"""

from __future__ import annotations

from contextlib import contextmanager
from dataclasses import dataclass
import hashlib
import html
import importlib
import importlib.metadata
import importlib.resources
from pathlib import Path
import shutil
import sys
import tempfile
import zipfile

#: The FMI versions built, with the folder each goes to under the build directory.
FMI_VERSIONS = {2: "fmus", 3: "fmus3"}

#: The FMI wrapper module of each version, in ``shared/fmi_slave_support/``.
_WRAPPERS = {2: "fmi2.py", 3: "fmi3.py"}

#: The package whose subtree the FMUs bundle.
FMUS_PACKAGE = "flexible_robot_cosim.fmus"


def fmus_folder() -> Path:
    """The installed (or checked-out) folder of :data:`FMUS_PACKAGE`."""
    return Path(str(importlib.resources.files(FMUS_PACKAGE)))


@dataclass(frozen=True)
class FmuSource:
    """Where an FMU's code lives and what it needs at run time.

    Attributes
    ----------
    model : str
        Model name: the slave class (defined in ``<package>/slave.py``) and the FMU's file name.
    package : str
        The FMU's own subpackage of :data:`FMUS_PACKAGE` (core, slave module, README and
        cross-check pair).
    shared : tuple of str
        Subpackages of ``FMUS_PACKAGE.shared`` bundled beside it.
    requirements : tuple of str
        Lines of the FMU's ``resources/requirements.txt``.
    module : str
        The module of the package that defines the model class.
    model_exchange : bool
        An FMI 3.0 Model Exchange model (built for FMI 3.0 only) rather than a
        co-simulation slave (built for both versions).
    """

    model: str
    package: str
    shared: tuple[str, ...]
    requirements: tuple[str, ...]
    module: str = "slave"
    model_exchange: bool = False

    @property
    def fmi_versions(self) -> tuple[int, ...]:
        """The FMI versions this FMU is built for."""
        return (3,) if self.model_exchange else tuple(FMI_VERSIONS)

    @property
    def folder(self) -> Path:
        """The FMU's source folder."""
        return fmus_folder() / self.package

    def bundled_files(self, root: Path | None = None, fmi_version: int = 2) -> dict[str, Path]:
        """Every module the FMU bundles: ``{path inside the private package: source file}``.

        Parameters
        ----------
        root : Path, optional
            A folder laid out as :data:`FMUS_PACKAGE` to build from (default: the installed one).
        fmi_version : int
            2 or 3: the other version's wrapper is left out.
        """
        root = fmus_folder() if root is None else Path(root)
        other = {f"shared/fmi_slave_support/{module}" for version, module in _WRAPPERS.items()
                 if version != fmi_version}
        files = {"__init__.py": root / "__init__.py", "shared/__init__.py": root / "shared" / "__init__.py"}
        for subpackage in (self.package, *(f"shared/{name}" for name in self.shared)):
            for module in sorted((root / subpackage).glob("*.py")):
                if f"{subpackage}/{module.name}" not in other:
                    files[f"{subpackage}/{module.name}"] = module
        return files


#: Every FMU the project builds, by model name.
FMU_SOURCES = {
    source.model: source
    for source in (
        FmuSource("FlexibleRobot", "flexible_robot",
                  ("fmi_slave_support", "model_parameters", "rigid_arm"), ("numpy>=1.24",)),
        FmuSource("Estimator", "estimator",
                  ("fmi_slave_support", "model_parameters", "rigid_arm", "fuzzy_inference"),
                  ("numpy>=1.24",)),
        FmuSource("FuzzyController", "fuzzy_controller",
                  ("fmi_slave_support", "model_parameters", "rigid_arm", "fuzzy_inference"),
                  ("numpy>=1.24", "scipy>=1.10")),
        FmuSource("SquareTrajectory", "square_trajectory",
                  ("fmi_slave_support", "model_parameters"), ()),
        FmuSource("FlexibleRobotME", "flexible_robot",
                  ("fmi_slave_support", "model_parameters", "rigid_arm"), ("numpy>=1.24",),
                  module="model_exchange", model_exchange=True),
    )
}

#: The co-simulation FMUs, the components of the SSP packages.
COSIMULATION_MODELS = tuple(m for m, source in FMU_SOURCES.items() if not source.model_exchange)

#: Suffix of the entry module beside the private package (``slavemodule.txt`` names it).
ENTRY_SUFFIX = "_entry"

#: The entry module of each version: the model class of the private package composed with
#: the version's wrapper (pythonfmu3 finds the class by ``Fmi3Slave`` among its bases, on a
#: line starting with ``class``; pythonfmu executes the file again at each instantiation,
#: so its version binds the class made the first time instead of making another).
_ENTRY_CLASS = {
    2: '''from {package}.shared.fmi_slave_support import fmi2 as _fmi
from {package}.{subpackage} import {module} as _model

if "{model}" in globals():
    {model} = globals()["{model}"]
else:
    class {model}(_model.{model}, _fmi.Fmi2Adapter):
        """{model} on pythonfmu's FMI 2.0 Fmi2Slave."""
''',
    3: '''from pythonfmu3 import Fmi3Slave

{deferred_import}

class {model}(*_BASES, Fmi3Slave):
    """{model} on pythonfmu3's FMI 3.0 Fmi3Slave."""
''',
    "me": '''from pythonfmu3.fmi3slave import Fmi3SlaveBase

{deferred_import}

class {model}(*_BASES, Fmi3SlaveBase):
    """{model} on pythonfmu3's FMI 3.0 Model Exchange."""
''',
}

#: The FMI 3.0 entry modules import the model's code here and keep an ImportError for the
#: instantiation: pythonfmu3 (0.3.4) goes on after an entry module it could not import and
#: dereferences the missing module (a segfault of the importer, measured in fmpy with scipy
#: missing), but turns an exception of the class's constructor into a logged fmi3Fatal
#: message and a NULL instance.  With the imports in place the class is the same.
_DEFERRED_IMPORT = '''try:
    from {package}.shared.fmi_slave_support import fmi3 as _fmi
    from {package}.{subpackage} import {module} as _model
    _BASES = (_model.{model}, _fmi.{adapter})
    MODEL_IMPORT_ERROR = None
except ImportError as _error:
    MODEL_IMPORT_ERROR = _error

    class _Unimportable:
        """Refuses to be instantiated, naming what its model could not import."""

        def __init__(self, **_):
            raise ImportError(f"{model} cannot import its model: "
                              f"{{type(MODEL_IMPORT_ERROR).__name__}}: {{MODEL_IMPORT_ERROR}}")

    _BASES = (_Unimportable,)
'''

_ENTRY_MODULE = '''"""The entry module of this FMI {version}.0 {model} build: the model class of the bundled package."""

{entry_class}

# pythonfmu 0.7 (findClass in PySlaveInstance.cpp) executes this file again in this module's
# namespace at every fmi2Instantiate, then releases a reference to that namespace which it
# never owned (Py_DECREF of PyModule_GetDict's borrowed result): a module holding no
# function would lose its namespace at the first instance.  Each execution keeps one
# reference here, so the namespace outlives any number of instances.  (Executed again, the
# file binds the class of the first execution instead of making a new one: findClass keeps
# a list of each class's MRO it examines, so every new class would stay alive, ~3 kB each.)
globals().setdefault("_namespace_references", []).append(globals())
'''


def private_package_name(source: FmuSource, files: dict[str, Path], requirements: str,
                         fmi_version: int = 2, entry_template: str = "") -> str:
    """``_<package>_<hash>``: the FMU's package name, unique to its model, FMI version and
    content (its entry module's template included)."""
    digest = hashlib.sha256(f"{source.model} FMI {fmi_version}".encode())
    digest.update(entry_template.encode())
    for name in sorted(files):
        digest.update(f"\0{name}\0".encode())
        digest.update(files[name].read_bytes())
    digest.update(requirements.encode())
    return f"_{source.package}_{digest.hexdigest()[:12]}"


def bundled_package(fmu: Path) -> str:
    """The private package name a built FMU carries (read from its ``slavemodule.txt``)."""
    with zipfile.ZipFile(fmu) as archive:
        entry = archive.read("resources/slavemodule.txt").decode().strip()
    return entry.removesuffix(ENTRY_SUFFIX)


#: Appended to every FMU's documentation: the FMI contract of the shared slave layer.
CONTRACT_README = ("shared", "fmi_slave_support", "README.md")


def _documentation(source: FmuSource, destination: Path) -> Path:
    """``documentation/index.html``: the FMU's README, then the shared FMI contract."""
    folder = destination / "documentation"
    folder.mkdir()
    parts = [source.folder / "README.md", fmus_folder().joinpath(*CONTRACT_README)]
    text = "\n\n".join(part.read_text(encoding="utf-8") for part in parts)
    (folder / "index.html").write_text(
        f"<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>{source.model}</title></head>"
        f"<body><pre>{html.escape(text)}</pre></body></html>\n", encoding="utf-8")
    return folder


#: The package whose builder builds each FMI version's FMUs.
_BUILDER_PACKAGES = {2: "pythonfmu", 3: "pythonfmu3"}


def _in_package(name: str, package: str) -> bool:
    return name == package or name.startswith(package + ".")


@contextmanager
def _build_imports(fmi_version: int, package: str, entry: str):
    """pythonfmu's or pythonfmu3's ``FmuBuilder.build_FMU`` from the installed package, with
    this process's modules as they were once the build is done.

    - The builder imports the FMU's entry module (``entry``, and through it the bundled
      ``package``) in this process to write the model description.  Left cached, that
      staging copy would stand in for the built FMU if this process later loaded it; a copy
      already loaded (the same FMU, run in this process) would stand in for the staging one.
      Both are set aside for the build, and what it imported is forgotten afterwards.
    - pythonfmu and pythonfmu3 bundle a copy of themselves, without their binaries, in every
      FMU's ``resources/``.  An FMU run in this process (through our master, libcosim, ecos
      or fmpy) imports that copy from its folder, where it stays in ``sys.modules``; its
      builder finds no binaries beside itself and writes FMUs without any (seen: every FMI
      3.0 FMU built after an FMI 3.0 run in the same process).  Such a copy is set aside too,
      and the installed package imported in its place for the build.
    """
    builder = _BUILDER_PACKAGES[fmi_version]
    installed = Path(importlib.metadata.distribution(builder).locate_file(builder)).resolve()

    def from_installed(module):
        file = getattr(module, "__file__", None)
        return file is not None and Path(file).resolve().is_relative_to(installed)

    foreign = any(_in_package(name, builder) and not from_installed(module)
                  for name, module in sys.modules.items())
    replaced = [package, entry] + ([builder] if foreign else [])

    def names():
        return [n for n in sys.modules if any(_in_package(n, r) for r in replaced)]

    path = list(sys.path)
    aside = {name: sys.modules.pop(name) for name in names()}
    if foreign:
        sys.path.insert(0, str(installed.parent))
    try:
        yield importlib.import_module(f"{builder}.builder").FmuBuilder.build_FMU
    finally:
        sys.path[:] = path
        for name in names():
            del sys.modules[name]
        sys.modules.update(aside)


def build_fmu(source: FmuSource, destination: Path, root: Path | None = None,
              fmi_version: int = 2) -> Path:
    """Build one FMU into ``destination/<model>.fmu`` and return its path; its Linux binary
    is our native layer in front of pythonfmu's (:mod:`.native_layer`).

    Parameters
    ----------
    source : FmuSource
        What to build.
    destination : Path
        Folder of the FMU (created if missing).
    root : Path, optional
        A folder laid out as :data:`FMUS_PACKAGE` to take the code from (default: the
        installed package); READMEs always come from the installed package.
    fmi_version : int
        2 (pythonfmu, ``Fmi2Slave``) or 3 (pythonfmu3, ``Fmi3Slave``).
    """
    if fmi_version not in source.fmi_versions:
        raise ValueError(f"{source.model} is built for FMI {source.fmi_versions}, "
                         f"not {fmi_version!r}")
    destination.mkdir(parents=True, exist_ok=True)
    files = source.bundled_files(root, fmi_version)
    requirements_text = "\n".join(source.requirements) + "\n"
    template = _ENTRY_CLASS["me" if source.model_exchange else fmi_version]
    package = private_package_name(source, files, requirements_text, fmi_version, template)
    entry = package + ENTRY_SUFFIX
    names = dict(model=source.model, package=package, subpackage=source.package,
                 module=source.module)
    adapter = "Fmi3ModelExchangeAdapter" if source.model_exchange else "Fmi3Adapter"
    entry_class = template.format(**names, deferred_import=_DEFERRED_IMPORT.format(
        **names, adapter=adapter))
    with tempfile.TemporaryDirectory(prefix=f"build_{source.model}_") as staging_name:
        staging = Path(staging_name)
        for name, module in files.items():
            (staging / package / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(module, staging / package / name)
        script = staging / f"{entry}.py"
        script.write_text(_ENTRY_MODULE.format(version=fmi_version, model=source.model,
                                               entry_class=entry_class), encoding="utf-8")
        requirements = staging / "requirements.txt"
        requirements.write_text(requirements_text, encoding="utf-8")
        with _build_imports(fmi_version, package, entry) as builder:
            built = Path(builder(
                script, dest=destination if fmi_version == 3 else destination / f"{source.model}.fmu",
                project_files=[staging / package, requirements],
                documentation_folder=_documentation(source, staging)))
        from .native_layer import add_layer  # lxml and fmpy's headers: not for `cosim --help`
        return add_layer(built)


def build_all(destination: Path, models=None, fmi_version: int = 2) -> list[Path]:
    """Build every FMU (or those named in ``models``) of one FMI version into ``destination``;
    a model not built for that version (the Model Exchange one for FMI 2.0) is skipped."""
    names = list(FMU_SOURCES) if models is None else list(models)
    unknown = [name for name in names if name not in FMU_SOURCES]
    if unknown:
        raise ValueError(f"unknown FMU {', '.join(unknown)}; known: {', '.join(FMU_SOURCES)}")
    return [build_fmu(FMU_SOURCES[name], destination, fmi_version=fmi_version) for name in names
            if fmi_version in FMU_SOURCES[name].fmi_versions]
