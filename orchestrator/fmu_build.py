"""Build the project's FMUs with pythonfmu.

Each FMU bundles its slave script (at the root of ``resources/``, under a module name
unique to the FMU), its own core package, the shared packages it uses (copied from the
same source tree, so every FMU carries identical versions), a ``requirements.txt`` for
``pythonfmu deploy`` and its README as ``documentation/index.html``.
"""

from __future__ import annotations

from dataclasses import dataclass
import html
import importlib
from pathlib import Path
import shutil
import tempfile

from pythonfmu.builder import FmuBuilder


@dataclass(frozen=True)
class FmuSource:
    """Where an FMU's code lives and what it needs at run time.

    Attributes
    ----------
    model : str
        Model name (the slave class name and the FMU's file name).
    package : str
        The FMU's own core package; its folder also holds the slave script and README.
    script : str
        File name of the slave script inside the package folder.
    shared : tuple of str
        Shared packages bundled beside the core package.
    requirements : tuple of str
        Lines of the FMU's ``resources/requirements.txt``.
    """

    model: str
    package: str
    script: str
    shared: tuple[str, ...]
    requirements: tuple[str, ...]

    @property
    def folder(self) -> Path:
        """The package's source folder."""
        return package_folder(self.package)


def package_folder(package: str) -> Path:
    """Source folder of an importable package."""
    return Path(importlib.import_module(package).__file__).parent


#: What an FMU with a scikit-fuzzy system needs (scikit-fuzzy 0.5 leaves out the last two).
_FUZZY_REQUIREMENTS = ("numpy>=1.24", "scipy>=1.10", "scikit-fuzzy>=0.5", "networkx>=2.6",
                       "packaging>=21")

#: Every FMU the project builds, by model name.
FMU_SOURCES = {
    source.model: source
    for source in (
        FmuSource("FlexibleRobot", "flexible_robot", "flexible_robot_slave.py",
                  ("fmi_slave_support", "model_parameters", "rigid_arm"), ("numpy>=1.24",)),
        FmuSource("Estimator", "estimator", "estimator_slave.py",
                  ("fmi_slave_support", "model_parameters", "rigid_arm", "fuzzy_inference"),
                  _FUZZY_REQUIREMENTS),
        FmuSource("FuzzyController", "fuzzy_controller", "fuzzy_controller_slave.py",
                  ("fmi_slave_support", "model_parameters", "rigid_arm", "fuzzy_inference"),
                  _FUZZY_REQUIREMENTS),
        FmuSource("SquareTrajectory", "square_trajectory", "square_trajectory_slave.py",
                  ("fmi_slave_support", "model_parameters"), ()),
    )
}


def _copy_package(package: str, destination: Path):
    """Copy a package's modules (``*.py`` only, no caches or data) into ``destination``."""
    target = destination / package
    target.mkdir()
    for module in sorted(package_folder(package).glob("*.py")):
        if not module.name.endswith("_slave.py"):
            shutil.copy2(module, target / module.name)


def _documentation(source: FmuSource, destination: Path) -> Path:
    readme = source.folder / "README.md"
    folder = destination / "documentation"
    folder.mkdir()
    text = readme.read_text(encoding="utf-8") if readme.exists() else source.model
    (folder / "index.html").write_text(
        f"<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>{source.model}</title></head>"
        f"<body><pre>{html.escape(text)}</pre></body></html>\n", encoding="utf-8")
    return folder


def build_fmu(source: FmuSource, destination: Path) -> Path:
    """Build one FMU into ``destination/<model>.fmu`` and return its path."""
    destination.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix=f"build_{source.model}_") as staging_name:
        staging = Path(staging_name)
        script = staging / source.script
        shutil.copy2(source.folder / source.script, script)
        bundled = staging / "bundled"
        bundled.mkdir()
        for package in (source.package, *source.shared):
            _copy_package(package, bundled)
        requirements = bundled / "requirements.txt"
        requirements.write_text("\n".join(source.requirements) + "\n", encoding="utf-8")
        project_files = [*(bundled / p for p in (source.package, *source.shared)), requirements]
        return Path(FmuBuilder.build_FMU(
            script, dest=destination / f"{source.model}.fmu", project_files=project_files,
            documentation_folder=_documentation(source, staging)))


def build_all(destination: Path, models=None) -> list[Path]:
    """Build every FMU (or those named in ``models``) into ``destination``."""
    names = list(FMU_SOURCES) if models is None else list(models)
    unknown = [name for name in names if name not in FMU_SOURCES]
    if unknown:
        raise ValueError(f"unknown FMU {', '.join(unknown)}; known: {', '.join(FMU_SOURCES)}")
    return [build_fmu(FMU_SOURCES[name], destination) for name in names]
