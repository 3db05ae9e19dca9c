"""Do-nothing twins of the project's FMUs, for the floor of the FMI boundary.

Each twin is a pythonfmu ``Fmi2Slave`` with the variables of the real FMU (names, order,
types, causalities, variabilities, start values) and its declared output dependencies, whose
``do_step`` returns at once: getters and setters are pythonfmu's own.  ``null_package``
writes an SSP package holding the twins in place of the real FMUs, with the same SSD and
scenarios, so the master runs it as it runs the real one.

    python benchmarks/null_fmus.py [--ssp build/ssp/FlexibleRobot.ssp] [--out build/null]
"""

from __future__ import annotations

import argparse
from pathlib import Path
import tempfile
import zipfile

import fmpy
from pythonfmu.builder import FmuBuilder

_SOURCE = '''\
from xml.etree.ElementTree import Element

from pythonfmu import Boolean, Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real
from pythonfmu.enums import Fmi2Initial

VARIABLES = {variables!r}
DEPENDENCIES = {dependencies!r}
_KINDS = {{"Real": Real, "Integer": Integer, "Boolean": Boolean}}


class {model}(Fmi2Slave):
    """Does nothing: the variables of {model}, pythonfmu's getters and setters."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        for name, kind, causality, variability, start in VARIABLES:
            setattr(self, name, start)
            options = dict(causality=getattr(Fmi2Causality, causality))
            if causality == "output":
                options.update(variability=Fmi2Variability.continuous,
                               initial=Fmi2Initial.calculated)
            elif causality == "parameter":
                options.update(variability=getattr(Fmi2Variability, variability))
            self.register_variable(_KINDS[kind](name, **options))

    def do_step(self, current_time, step_size):
        return True

    def to_xml(self, model_options=dict()) -> Element:
        root = super().to_xml(model_options)
        for unknown in root.find("ModelStructure").find("Outputs"):
            name = root.find("ModelVariables")[int(unknown.get("index")) - 1].get("name")
            if DEPENDENCIES.get(name) is not None:
                unknown.set("dependencies", DEPENDENCIES[name])
        return root
'''


def build_null_fmu(fmu: Path, destination: Path) -> Path:
    """Build the do-nothing twin of ``fmu`` (an FMI 2.0 FMU) into ``destination``."""
    description = fmpy.read_model_description(str(fmu))
    model = description.coSimulation.modelIdentifier
    index = {v.name: i for i, v in enumerate(description.modelVariables, start=1)}
    variables = [(v.name, v.type, v.causality, v.variability,
                  {"Real": float, "Integer": int, "Boolean": lambda s: s in (True, "true", "1")}
                  [v.type](v.start) if v.start is not None else 0.0)
                 for v in description.modelVariables]
    dependencies = {u.variable.name: (None if u.dependencies is None else
                                      " ".join(str(index[d.name]) for d in u.dependencies))
                    for u in description.outputs}
    with tempfile.TemporaryDirectory() as folder:
        script = Path(folder) / f"{model.lower()}_null.py"
        script.write_text(_SOURCE.format(model=model, variables=variables,
                                         dependencies=dependencies), encoding="utf-8")
        destination.mkdir(parents=True, exist_ok=True)
        return Path(FmuBuilder.build_FMU(script, dest=destination))


def null_package(package: Path, destination: Path) -> Path:
    """A copy of the SSP ``package`` whose FMUs are their do-nothing twins."""
    destination.mkdir(parents=True, exist_ok=True)
    target = destination / f"{package.stem}-null.ssp"
    with tempfile.TemporaryDirectory() as folder, zipfile.ZipFile(package) as source, \
            zipfile.ZipFile(target, "w", zipfile.ZIP_DEFLATED) as archive:
        for name in source.namelist():
            if name.endswith(".fmu"):
                real = Path(folder) / Path(name).name
                real.write_bytes(source.read(name))
                archive.write(build_null_fmu(real, Path(folder) / "null"), name)
            else:
                archive.writestr(name, source.read(name))
    return target


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ssp", type=Path, default=Path("build/ssp/FlexibleRobot.ssp"))
    parser.add_argument("--out", type=Path, default=Path("build/null"))
    args = parser.parse_args()
    print(f"wrote {null_package(args.ssp, args.out)}")


if __name__ == "__main__":
    main()
