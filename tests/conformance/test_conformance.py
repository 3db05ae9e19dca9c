"""Conformance of every FMU: description, life cycle, cross-check, isolation, bad input.

The same checks run on each FMU listed in :mod:`tests.conformance.cases`.
"""

from __future__ import annotations

import math
import zipfile
from pathlib import Path

import fmpy
import numpy as np
import pytest
from fmpy.fmi1 import FMICallException
from fmpy.validation import validate_fmu
from lxml import etree

from orchestrator.fmu_build import FMU_SOURCES, package_folder
from orchestrator.fmu_docs import variable_table
from tests.fmu_instance import open_instance

from .cases import CASES
from .reference import input_and_output_names, read_csv

FMI2_STATUS_DISCARD, FMI2_STATUS_ERROR = 2, 3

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


def test_bundled_shared_packages_are_identical_to_the_source(case, fmu):
    source = FMU_SOURCES[case.model]
    with zipfile.ZipFile(fmu) as archive:
        for package in (source.package, *source.shared):
            for module in package_folder(package).glob("*.py"):
                if module.name.endswith("_slave.py"):
                    continue
                bundled = archive.read(f"resources/{package}/{module.name}")
                assert bundled == module.read_bytes(), f"{package}/{module.name}"
        assert archive.read("resources/slavemodule.txt").decode() == Path(source.script).stem
        requirements = archive.read("resources/requirements.txt").decode().split()
        assert requirements == list(source.requirements)


def test_slave_module_names_are_unique_across_fmus():
    stems = [Path(source.script).stem for source in FMU_SOURCES.values()]
    packages = [source.package for source in FMU_SOURCES.values()]
    assert len(set(stems)) == len(stems)
    assert len(set(packages)) == len(packages)
    assert not set(stems) & set(packages)


def _drive(instance, case, fmu, inputs, sign=1.0):
    """Cross-check order at each tₖ: set inputs(tₖ), read outputs(tₖ), step to tₖ₊₁."""
    input_names, output_names = input_and_output_names(case, fmu)
    in_vr, out_vr = instance.vr(input_names), instance.vr(output_names)
    times = inputs[:, 0]
    rows = []
    for k in range(len(times)):
        if in_vr:
            instance.slave.setReal(in_vr, list(sign * inputs[k, 1:]))
        rows.append(instance.slave.getReal(out_vr))
        if k + 1 < len(times):
            instance.slave.doStep(times[k], times[k + 1] - times[k])
    return np.array(rows)


def _run_cross_check(fmu, case, instance_name="cross_check", start_values=None):
    _, inputs = read_csv(case.input_csv)
    with open_instance(fmu, instance_name) as instance:
        instance.initialize({**case.start_values, **(start_values or {})})
        rows = _drive(instance, case, fmu, inputs)
    return np.column_stack([inputs[:, 0], rows])


def test_fmu_reproduces_the_cross_check_reference(case, fmu):
    header, reference = read_csv(case.reference_csv)
    _, output_names = input_and_output_names(case, fmu)
    assert header == ["time", *output_names]
    result = _run_cross_check(fmu, case)
    np.testing.assert_allclose(result, reference, rtol=1e-10, atol=1e-10)


def test_reference_file_matches_the_core_called_directly(case):
    header, reference = read_csv(case.reference_csv)
    _, inputs = read_csv(case.input_csv)
    outputs = case.core_reference(inputs[:, 0], inputs[:, 1:])
    np.testing.assert_allclose(outputs, reference[:, 1:], rtol=1e-10, atol=1e-10)


def test_full_life_cycle_through_fmu2slave(case, fmu):
    _, output_names = input_and_output_names(case, fmu)
    _, inputs = read_csv(case.input_csv)
    with open_instance(fmu, "life_cycle") as instance:
        instance.slave.setupExperiment(startTime=0.0, stopTime=1.0)
        instance.slave.enterInitializationMode()
        initial = instance.get(output_names)
        instance.slave.exitInitializationMode()
        assert instance.get(output_names) == initial
        values = _drive(instance, case, fmu, inputs[:101])[-1].tolist()
        assert all(math.isfinite(v) for v in values)
        assert values != initial
    assert not [m for status, _, m in instance.log if status >= FMI2_STATUS_DISCARD]


def test_simulate_fmu_runs_with_fmpy_defaults(case, fmu):
    result = fmpy.simulate_fmu(str(fmu), stop_time=0.5, step_size=1e-3, output_interval=1e-3)
    assert len(result) == 501
    assert result["time"][-1] == pytest.approx(0.5)
    _, output_names = input_and_output_names(case, fmu)
    assert all(np.all(np.isfinite(result[name])) for name in output_names)


def test_two_instances_in_one_process_stay_independent(case, fmu):
    alone = _run_cross_check(fmu, case, "alone")
    input_names, output_names = input_and_output_names(case, fmu)
    _, inputs = read_csv(case.input_csv)
    with open_instance(fmu, "first") as first, open_instance(fmu, "second") as second:
        first.initialize(case.start_values)
        second.initialize({**case.start_values, **case.variant})
        in_vr, out_vr = first.vr(input_names), first.vr(output_names)
        rows = []
        for k in range(len(inputs)):
            if in_vr:
                second.slave.setReal(in_vr, list(-inputs[k, 1:]))
                first.slave.setReal(in_vr, list(inputs[k, 1:]))
            other = second.slave.getReal(out_vr)
            rows.append(first.slave.getReal(out_vr))
            if k + 1 < len(inputs):
                h = inputs[k + 1, 0] - inputs[k, 0]
                second.slave.doStep(inputs[k, 0], h)
                first.slave.doStep(inputs[k, 0], h)
    np.testing.assert_array_equal(np.array(rows), alone[:, 1:])
    assert other != rows[-1]


def test_reset_then_same_parameters_equals_a_fresh_instance(case, fmu):
    fresh = _run_cross_check(fmu, case, "fresh")
    _, inputs = read_csv(case.input_csv)
    with open_instance(fmu, "reset") as instance:
        instance.initialize({**case.start_values, **case.variant})
        _drive(instance, case, fmu, inputs[:50], sign=-1.0)
        instance.slave.reset()
        instance.initialize(case.start_values)
        rows = _drive(instance, case, fmu, inputs)
    np.testing.assert_array_equal(rows, fresh[:, 1:])


@pytest.mark.parametrize("case", [c for c in CASES if c.seed_parameter],
                         ids=lambda c: c.model)
def test_same_seed_is_bit_identical_and_another_seed_differs(case, built_fmus):
    fmu = built_fmus[case.model]
    first = _run_cross_check(fmu, case, "seed_a", {case.seed_parameter: 5})
    again = _run_cross_check(fmu, case, "seed_b", {case.seed_parameter: 5})
    other = _run_cross_check(fmu, case, "seed_c", {case.seed_parameter: 6})
    np.testing.assert_array_equal(first, again)
    assert not np.array_equal(first, other)


BAD_PARAMETERS = [(c, name, value) for c in CASES for name, value in c.bad_parameters]


@pytest.mark.parametrize("case, name, value", BAD_PARAMETERS,
                         ids=[f"{c.model}-{n}={v!r}" for c, n, v in BAD_PARAMETERS])
def test_invalid_parameter_is_refused_naming_it_and_its_value(case, name, value, built_fmus):
    """Logged as an error at initialisation; outputs NaN; every step discarded.

    (pythonfmu cannot return fmi2Error from fmi2ExitInitializationMode without
    corrupting the interpreter, see fmi_slave_support.slave.)
    """
    fmu = built_fmus[case.model]
    _, output_names = input_and_output_names(case, fmu)
    with open_instance(fmu, "bad_parameter") as instance:
        instance.initialize({name: value})
        errors = instance.messages(FMI2_STATUS_ERROR)
        assert all(math.isnan(v) for v in instance.get(output_names))
        for _ in range(2):
            with pytest.raises(FMICallException) as raised:
                instance.slave.doStep(0.0, 1e-3)
            assert raised.value.status == FMI2_STATUS_DISCARD
    assert f"bad_parameter: invalid parameter {name} = {value!r}" in errors
    assert f"refused: invalid parameter {name} = {value!r}" in instance.messages(FMI2_STATUS_ERROR)


def test_parameter_fixed_during_initialisation_mode_clears_the_refusal(case, fmu):
    name, value = case.bad_parameters[0]
    _, output_names = input_and_output_names(case, fmu)
    with open_instance(fmu, "corrected") as instance:
        instance.slave.setupExperiment(startTime=0.0)
        instance.slave.enterInitializationMode()
        instance.set({name: value})
        assert all(math.isnan(v) for v in instance.get(output_names))
        default = instance.variables[name].start
        instance.set({name: type(value)(default)})
        assert all(math.isfinite(v) for v in instance.get(output_names))
        instance.slave.exitInitializationMode()
        instance.slave.doStep(0.0, 1e-3)


@pytest.mark.parametrize("bad_value", [float("nan"), float("inf"), float("-inf")])
def test_non_finite_input_discards_the_step_naming_input_and_time(case, fmu, bad_value):
    input_names, output_names = input_and_output_names(case, fmu)
    _, inputs = read_csv(case.input_csv)
    for position, name in enumerate(input_names):
        with open_instance(fmu, "bad_input") as instance:
            instance.initialize()
            _drive(instance, case, fmu, inputs[:4])
            good = inputs[3, 1 + position]
            before = instance.get(output_names)
            instance.set({name: bad_value})
            with pytest.raises(FMICallException) as raised:
                instance.slave.doStep(inputs[3, 0], 1e-3)
            assert raised.value.status == FMI2_STATUS_DISCARD
            instance.set({name: good})  # the state before the step is kept
            assert instance.get(output_names) == before
        message = instance.messages(FMI2_STATUS_ERROR)
        assert f"input {name} = {bad_value!r}" in message
        assert "t = 0.003 s" in message
