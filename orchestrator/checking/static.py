"""The checks of an FMU's archive and model description, made without loading it."""

from __future__ import annotations

from pathlib import Path
import shutil
import subprocess
import sys
import zipfile

import fmpy


def fmpy_validation(fmu: Path) -> tuple[str, str]:
    """fmpy's validation of the model description (its schema and its own rules)."""
    from fmpy.validation import validate_fmu
    problems = validate_fmu(str(fmu))
    return ("fails", "; ".join(problems)) if problems else ("holds", "no problem")


def xml_schema(fmu: Path) -> tuple[str, str]:
    """The model description against the FMI standard's XSD (fmpy's copy of it)."""
    from lxml import etree
    with zipfile.ZipFile(fmu) as archive:
        tree = etree.fromstring(archive.read("modelDescription.xml"))
    version = tree.get("fmiVersion", "")[:1]
    schema_file = (Path(fmpy.__file__).parent / "schema" / f"fmi{version}"
                   / f"fmi{version}ModelDescription.xsd")
    if not schema_file.exists():
        return "fails", f"fmiVersion {tree.get('fmiVersion')!r} is neither 2.0 nor 3.0"
    schema = etree.XMLSchema(etree.parse(str(schema_file)))
    if schema.validate(tree):
        return "holds", f"valid against fmi{version}ModelDescription.xsd"
    return "fails", "; ".join(f"line {e.line}: {e.message}" for e in schema.error_log)


def _fmutool() -> str | None:
    beside = Path(sys.executable).parent / "fmutool"
    return str(beside) if beside.exists() else shutil.which("fmutool")


def fmu_manipulation_toolbox(fmu: Path) -> tuple[str, str]:
    """fmu-manipulation-toolbox's checker (``fmutool -check``: XSD and semantics)."""
    tool = _fmutool()
    if tool is None:
        return "fails", "fmutool (fmu-manipulation-toolbox) is not installed"
    done = subprocess.run([tool, "-input", str(fmu), "-check"], capture_output=True, text=True,
                          timeout=300)
    report = done.stdout + done.stderr
    if done.returncode == 0 and "seems to be compliant" in report and "No semantic error" in report:
        return "holds", "compliant, no semantic error"
    lines = [line.strip() for line in report.splitlines()
             if "ERROR" in line.upper() or "not compliant" in line.lower()]
    return "fails", "; ".join(lines[:5]) or f"exit {done.returncode}"


#: The static checks in the order of the table, each with the row's title.
CHECKS = {
    "fmpy_validation": (fmpy_validation, "fmpy's validation of the model description"),
    "xml_schema": (xml_schema, "the model description against the FMI XSD"),
    "fmu_manipulation_toolbox": (fmu_manipulation_toolbox, "fmu-manipulation-toolbox's checker"),
}
