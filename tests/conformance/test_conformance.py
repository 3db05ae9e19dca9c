"""Conformance of every FMU: description, life cycle, cross-check, isolation, bad input.

The same checks run on each FMU listed in :mod:`tests.conformance.cases`.  The model
description is read here; every check that loads an FMU runs in the clean room, a process
of its own in a venv where nothing of the project is importable (:mod:`tests.clean_room`).
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import fmpy
import numpy as np
import pytest
from fmpy.validation import validate_fmu
from lxml import etree

from flexible_robot_cosim.orchestrator.packaging.fmu_build import (
    ENTRY_SUFFIX, FMU_SOURCES, build_fmu, bundled_package, fmus_folder)
from flexible_robot_cosim.orchestrator.packaging.fmu_docs import variable_table
from tests.clean_room.checks import read_csv
from tests.clean_room_venv import clean_environment

from .cases import CASES

case_ids = [case.model for case in CASES]


@pytest.fixture(params=CASES, ids=case_ids)
def case(request):
    return request.param


@pytest.fixture
def fmu(case, built_fmus) -> Path:
    return built_fmus[case.model]


def _description_tree(fmu):
    with zipfile.ZipFile(fmu) as archive:
        return etree.fromstring(archive.read("modelDescription.xml"))


def test_every_fmu_has_a_case():
    assert sorted(case_ids) == sorted(FMU_SOURCES)


def test_fmpy_validation_reports_no_problem(fmu):
    assert validate_fmu(str(fmu)) == []


def test_model_description_is_valid_against_the_fmi2_schema(fmu):
    schema_file = Path(fmpy.__file__).parent / "schema" / "fmi2" / "fmi2ModelDescription.xsd"
    schema = etree.XMLSchema(etree.parse(str(schema_file)))
    tree = _description_tree(fmu)
    assert schema.validate(tree), schema.error_log


def test_every_variable_has_a_description_and_every_real_a_declared_unit(fmu):
    """Only a covariance over the mixed-unit state may go without one, and must say so."""
    tree = _description_tree(fmu)
    declared_units = {u.get("name") for u in tree.iter("Unit")}
    for variable in tree.iter("ScalarVariable"):
        description = variable.get("description")
        assert description, variable.get("name")
        real = variable.find("Real")
        if real is not None and "mixed units" not in description:
            assert real.get("unit") in declared_units, variable.get("name")


def test_the_fmu_readme_holds_the_current_variable_table(case, fmu):
    """Regenerate with ``cosim describe <Model>`` when a variable changes."""
    readme = (case.folder / "README.md").read_text(encoding="utf-8")
    assert variable_table(fmu) in readme


def test_fmu_state_capabilities_are_declared_false(fmu):
    """pythonfmu's default state handling would lose the filters and noise generators."""
    capabilities = fmpy.read_model_description(str(fmu)).coSimulation
    assert not capabilities.canGetAndSetFMUstate and not capabilities.canSerializeFMUstate


def test_every_output_is_an_initial_unknown(fmu):
    description = fmpy.read_model_description(str(fmu))
    outputs = {v.name for v in description.modelVariables if v.causality == "output"}
    assert {u.variable.name for u in description.initialUnknowns} == outputs


def test_the_fmu_bundles_its_code_under_a_private_name_identical_to_the_source(case, fmu):
    source = FMU_SOURCES[case.model]
    package = bundled_package(fmu)
    assert package.startswith(f"_{source.package}_")
    with zipfile.ZipFile(fmu) as archive:
        names = archive.namelist()
        bundled = {n.removeprefix(f"resources/{package}/") for n in names
                   if n.startswith(f"resources/{package}/")}
        assert bundled == set(source.bundled_files())
        for name, module in source.bundled_files().items():
            assert archive.read(f"resources/{package}/{name}") == module.read_bytes(), name
        entry = archive.read(f"resources/{package}{ENTRY_SUFFIX}.py").decode()
        assert f"from {package}.{source.package}.slave import {case.model}\n" in entry
        requirements = archive.read("resources/requirements.txt").decode().split()
        assert requirements == list(source.requirements)
    # Nothing else of ours at the top of resources/ (pythonfmu adds its own package).
    top = {n.split("/")[1] for n in names if n.startswith("resources/")}
    assert top == {package, f"{package}{ENTRY_SUFFIX}.py", "requirements.txt", "slavemodule.txt",
                   "pythonfmu"}


def test_private_names_differ_between_fmus(built_fmus):
    names = {bundled_package(fmu) for fmu in built_fmus.values()}
    assert len(names) == len(FMU_SOURCES)


def _spec(case, fmu, **extra):
    """What a clean-room check needs to know of ``case``."""
    return {"fmu": str(fmu), "input_csv": str(case.input_csv),
            "reference_csv": str(case.reference_csv), "start_values": case.start_values,
            "variant": case.variant, "seed_parameter": case.seed_parameter, **extra}


@pytest.mark.parametrize("check", ["cross_check", "life_cycle", "simulate_with_fmpy",
                                   "two_instances", "reset", "repeated_instances"])
def test_fmu_in_the_clean_room(case, fmu, clean_room, check):
    """See each check's docstring in tests/clean_room/checks.py."""
    clean_room.check(check, **_spec(case, fmu))


def test_reference_file_matches_the_core_called_directly(case):
    header, reference = read_csv(case.reference_csv)
    _, inputs = read_csv(case.input_csv)
    outputs = case.core_reference(inputs[:, 0], inputs[:, 1:])
    np.testing.assert_allclose(outputs, reference[:, 1:], rtol=1e-10, atol=1e-10)


@pytest.mark.parametrize("case", [c for c in CASES if c.seed_parameter],
                         ids=lambda c: c.model)
def test_same_seed_is_bit_identical_and_another_seed_differs(case, built_fmus, clean_room):
    clean_room.check("seeds", **_spec(case, built_fmus[case.model]))


BAD_PARAMETERS = [(c, name, value) for c in CASES for name, value in c.bad_parameters]


@pytest.mark.parametrize("case, name, value", BAD_PARAMETERS,
                         ids=[f"{c.model}-{n}={v!r}" for c, n, v in BAD_PARAMETERS])
def test_invalid_parameter_is_refused_naming_it_and_its_value(case, name, value, built_fmus,
                                                              clean_room):
    clean_room.check("bad_parameter", **_spec(case, built_fmus[case.model], name=name, value=value))


def test_parameter_fixed_during_initialisation_mode_clears_the_refusal(case, fmu, clean_room):
    name, value = case.bad_parameters[0]
    clean_room.check("parameter_fixed_in_initialisation", **_spec(case, fmu, name=name, value=value))


@pytest.mark.parametrize("bad_value", [float("nan"), float("inf"), float("-inf")])
def test_non_finite_input_discards_the_step_naming_input_and_time(case, fmu, clean_room, bad_value):
    clean_room.check("non_finite_input", **_spec(case, fmu, bad_value=bad_value))


def _without(fmu: Path, member: str, destination: Path) -> Path:
    """A copy of ``fmu`` with the archive member ``member`` left out."""
    with zipfile.ZipFile(fmu) as source, zipfile.ZipFile(destination, "w") as target:
        assert member in source.namelist()
        for item in source.infolist():
            if item.filename != member:
                target.writestr(item, source.read(item))
    return destination


@pytest.mark.parametrize("module", ["shared/rigid_arm/kinematics.py", "flexible_robot/mode_shape.py"])
def test_an_fmu_missing_a_bundled_module_fails_the_clean_room(built_fmus, clean_room, tmp_path,
                                                               module):
    """The mutation the clean room exists for: with the source importable, the missing module
    would be taken from the source tree and every check would pass."""
    fmu = built_fmus["FlexibleRobot"]
    broken = _without(fmu, f"resources/{bundled_package(fmu)}/{module}",
                      tmp_path / "FlexibleRobot.fmu")
    case = next(c for c in CASES if c.model == "FlexibleRobot")
    result = clean_room.run("cross_check", _spec(case, broken))
    assert result.returncode != 0
    assert "Failed to instantiate model" in result.stdout + result.stderr


def test_the_clean_room_refuses_to_run_where_the_project_is_importable(built_fmus, clean_room):
    """The harness's own guard: under this test process's interpreter it must refuse."""
    result = subprocess.run([sys.executable, "-m", "clean_room", "cross_check",
                             '{"fmu": ""}'], cwd=clean_room.harness_root, env=clean_environment(),
                            capture_output=True, text=True)
    assert result.returncode == 3 and "not a clean room: flexible_robot_cosim" in result.stdout


def test_two_builds_of_one_fmu_side_by_side_each_behave_as_built(built_fmus, clean_room, tmp_path):
    """A second SquareTrajectory built from a source copy whose square has half the side."""
    root = tmp_path / "fmus"
    shutil.copytree(fmus_folder(), root, ignore=shutil.ignore_patterns("__pycache__"))
    square = root / "square_trajectory" / "square.py"
    code = square.read_text(encoding="utf-8")
    assert code.count("half = 0.5 * params.side") == 1
    square.write_text(code.replace("half = 0.5 * params.side", "half = 0.25 * params.side"),
                      encoding="utf-8")
    halved = build_fmu(FMU_SOURCES["SquareTrajectory"], tmp_path / "halved", root=root)
    original = built_fmus["SquareTrajectory"]
    assert bundled_package(halved) != bundled_package(original)
    clean_room.check("builds_side_by_side", fmus=[str(original), str(halved)])
