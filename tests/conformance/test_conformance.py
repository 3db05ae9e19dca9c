"""Conformance of every FMU: description, life cycle, cross-check, isolation, bad input.

The same checks run on each FMU listed in :mod:`tests.conformance.cases`.  The model
description is read here; every check that loads an FMU runs in the clean room, a process
of its own in a venv where nothing of the project is importable (:mod:`tests.clean_room`).
"""

from __future__ import annotations

import html
import json
import shutil
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path

import fmpy
import numpy as np
import pytest
from lxml import etree

from flexible_robot_cosim.orchestrator.packaging.fmu_build import (
    COSIMULATION_MODELS, ENTRY_SUFFIX, FMU_SOURCES, build_fmu, bundled_package, fmus_folder)
from flexible_robot_cosim.orchestrator.checking import static
from flexible_robot_cosim.orchestrator.checking.runner import CheckOptions, check_fmus
from flexible_robot_cosim.orchestrator.checking.fmu_probes.contract import PROBES
from flexible_robot_cosim.orchestrator.packaging.fmu_docs import variable_table
from flexible_robot_cosim.orchestrator.checking.fmu_probes.driving import read_csv
from tests.clean_room.comparison import CROSS_CHECK_TOLERANCE, assert_close_to_scale
from tests.clean_room_venv import clean_environment
from tests.other_rounding import rounding_otherwise

from .cases import CASES
from .reference import cross_check_times

case_ids = [case.model for case in CASES]


@pytest.fixture(params=CASES, ids=case_ids)
def case(request):
    return request.param


@pytest.fixture(params=[2, 3], ids=["fmi2", "fmi3"])
def fmi_version(request):
    """Every FMU is built and checked as FMI 2.0 and as FMI 3.0."""
    return request.param


@pytest.fixture
def fmu(case, fmus_by_version, fmi_version) -> Path:
    return fmus_by_version[fmi_version][case.model]


def _description_tree(fmu):
    with zipfile.ZipFile(fmu) as archive:
        return etree.fromstring(archive.read("modelDescription.xml"))


def _variables(tree):
    """``(name, element holding type attributes)`` of every variable, FMI 2.0 or 3.0."""
    if tree.get("fmiVersion").startswith("2"):
        return [(v.get("name"), v[0]) for v in tree.iter("ScalarVariable")]
    return [(v.get("name"), v) for v in tree.find("ModelVariables")]


def test_every_fmu_has_a_case():
    """Every co-simulation FMU; the Model Exchange plant has its own tests."""
    assert sorted(case_ids) == sorted(COSIMULATION_MODELS)


#: A fixed seed and a small count for the suite's call sequences (the benchmark,
#: benchmarks/check_sequences.py, runs 2,000 per FMU and version).
SUITE_SEQUENCES, SUITE_SEED = 15, 20261217


def check_row(fmu, check, clean_room, **options):
    """``cosim check``'s row ``check`` of ``fmu``, its probes run in the clean room."""
    [row] = check_fmus([fmu], CheckOptions(python=str(clean_room.python), checks=(check,),
                                           sequences=SUITE_SEQUENCES, seed=SUITE_SEED,
                                           **options))
    return row


def assert_holds(row):
    """The row holds, and with none of the notes the standard allows but our FMUs never give:
    a refusal that names no variable, a value outside the declared range taken."""
    assert row.verdict == "holds", f"{row.check}: {row.verdict}: {row.detail}\n{row.output}"
    assert not row.data.get("unnamed") and not row.data.get("range_not_checked"), row.detail


@pytest.mark.parametrize("check", list(static.CHECKS))
def test_the_static_checks_hold(fmu, check, clean_room):
    """fmpy's validation, the FMI XSD, fmu-manipulation-toolbox's checker (cosim check's rows)."""
    assert_holds(check_row(fmu, check, clean_room))


def test_every_variable_has_a_description_and_every_real_a_declared_unit(fmu):
    """Only a covariance over the mixed-unit state may go without one, and must say so."""
    tree = _description_tree(fmu)
    declared_units = {u.get("name") for u in tree.iter("Unit")}
    for name, typed in _variables(tree):
        description = typed.getparent().get("description") or typed.get("description")
        assert description, name
        if typed.tag in ("Real", "Float64") and "mixed units" not in description:
            assert typed.get("unit") in declared_units, name


def test_the_fmu_readme_holds_the_current_variable_table(case, built_fmus):
    """The FMI 2.0 table; regenerate with ``cosim describe <Model>`` when a variable changes."""
    readme = (case.folder / "README.md").read_text(encoding="utf-8")
    assert variable_table(built_fmus[case.model]) in readme


def test_both_versions_declare_the_same_variables(case, built_fmus, built_fmus3):
    """Same names, causalities, variabilities, starts, ranges and units; FMI 3.0 adds time."""
    def table(fmu):
        return {v.name: (v.causality, v.variability, v.start, v.min, v.max, v.unit)
                for v in fmpy.read_model_description(str(fmu)).modelVariables}
    three = table(built_fmus3[case.model])
    assert three.pop("time")[0] == "independent"
    assert three == table(built_fmus[case.model])


def test_fmu_state_capabilities_are_declared(fmu):
    """Implemented by the shared slave layer and each core (tested by the contract's fmu_state row)."""
    capabilities = fmpy.read_model_description(str(fmu)).coSimulation
    assert capabilities.canGetAndSetFMUstate and capabilities.canSerializeFMUstate
    assert capabilities.canHandleVariableCommunicationStepSize


def test_every_unit_is_defined_by_its_si_base_units(fmu):
    tree = _description_tree(fmu)
    for unit in tree.iter("Unit"):
        base, = unit.findall("BaseUnit")
        exponents = {k: int(v) for k, v in base.attrib.items()}
        assert exponents == EXPECTED_BASE_UNITS[unit.get("name")], unit.get("name")


#: Written out here, not taken from the code under test.
EXPECTED_BASE_UNITS = {
    "1": {}, "rad": {"rad": 1}, "rad/s": {"rad": 1, "s": -1}, "rad/s2": {"rad": 1, "s": -2},
    "1/s2": {"s": -2}, "rad2": {"rad": 2},
    "rad2/s2": {"rad": 2, "s": -2}, "1/s": {"s": -1}, "1/m": {"m": -1}, "s": {"s": 1},
    "m": {"m": 1}, "m/s": {"m": 1, "s": -1}, "m/s2": {"m": 1, "s": -2}, "kg": {"kg": 1},
    "kg/m": {"kg": 1, "m": -1}, "kg.m2": {"kg": 1, "m": 2}, "N/m": {"kg": 1, "s": -2},
    "N.s/m": {"kg": 1, "s": -1}, "N.m": {"kg": 1, "m": 2, "s": -2},
    "N.m2": {"kg": 1, "m": 3, "s": -2}, "J": {"kg": 1, "m": 2, "s": -2},
}


def test_the_deflection_and_mode_units_agree(built_fmus):
    """δ = 2A·q: with q dimensionless, A must be in metres."""
    tree = _description_tree(built_fmus["FlexibleRobot"])
    units = {v.get("name"): v[0].get("unit") for v in tree.iter("ScalarVariable")}
    assert units["delta1"] == units["A"] == "m" and units["q1"] == "1"


#: The ranges the FMUs' checks enforce, declared as min/max (None: not declared).
DECLARED_RANGES = {
    "Estimator": {"n_scale": ("0.0", "1.0"), "alpha_max": ("1.0", None), "mode": ("0", "2"),
                  "window": ("1", None), "sigma_theta": ("0.0", None)},
    "FuzzyController": {"elbow": ("-1", "1"), "law": ("0", "1"), "Kp": ("0.0", None)},
    "FlexibleRobot": {"substeps": ("1", None), "seed": ("0", None), "L1": ("0.0", None),
                      "max_step": ("0.0", None), "max_substeps": ("1", None), "A": (None, None)},
    "SquareTrajectory": {"side": ("0.0", None), "cx": (None, None)},
}


def test_declared_ranges(case, fmu):
    tree = _description_tree(fmu)
    declared = {name: (typed.get("min"), typed.get("max")) for name, typed in _variables(tree)}
    for name, expected in DECLARED_RANGES[case.model].items():
        assert declared[name] == expected, name


def test_every_output_is_an_initial_unknown(fmu):
    description = fmpy.read_model_description(str(fmu))
    outputs = {v.name for v in description.modelVariables if v.causality == "output"}
    assert {u.variable.name for u in description.initialUnknowns} == outputs


def test_the_fmu_bundles_its_code_under_a_private_name_identical_to_the_source(case, fmu,
                                                                            fmi_version):
    source = FMU_SOURCES[case.model]
    package = bundled_package(fmu)
    assert package.startswith(f"_{source.package}_")
    with zipfile.ZipFile(fmu) as archive:
        names = archive.namelist()
        bundled = {n.removeprefix(f"resources/{package}/") for n in names
                   if n.startswith(f"resources/{package}/")}
        assert bundled == set(source.bundled_files(fmi_version=fmi_version))
        for name, module in source.bundled_files(fmi_version=fmi_version).items():
            assert archive.read(f"resources/{package}/{name}") == module.read_bytes(), name
        entry = archive.read(f"resources/{package}{ENTRY_SUFFIX}.py").decode()
        assert f"from {package}.{source.package} import slave as _model\n" in entry
        if fmi_version == 2:
            assert f"class {case.model}(_model.{case.model}, _fmi.Fmi2Adapter):" in entry
        else:  # imports kept for the instantiation when they fail (fmu_build._DEFERRED_IMPORT)
            assert f"    _BASES = (_model.{case.model}, _fmi.Fmi3Adapter)\n" in entry
            assert f"class {case.model}(*_BASES, Fmi3Slave):" in entry
        other = 5 - fmi_version
        assert not any(n.endswith(f"fmi_slave_support/fmi{other}.py") for n in names)
        requirements = archive.read("resources/requirements.txt").decode().split()
        assert requirements == list(source.requirements)
    # Nothing else of ours at the top of resources/ (pythonfmu adds its own package).
    top = {n.split("/")[1] for n in names if n.startswith("resources/")}
    assert top == {package, f"{package}{ENTRY_SUFFIX}.py", "requirements.txt", "slavemodule.txt",
                   {2: "pythonfmu", 3: "pythonfmu3"}[fmi_version]}


def test_private_names_differ_between_fmus_and_versions(built_fmus, built_fmus3):
    names = {bundled_package(fmu) for fmu in [*built_fmus.values(), *built_fmus3.values()]}
    assert len(names) == len(built_fmus) + len(built_fmus3) == 2 * len(FMU_SOURCES) - 1


@pytest.mark.numerics
def test_the_fmu_reproduces_its_cross_check_reference(case, fmu, clean_room):
    """The FMU against ``<Model>_ref.csv``, in the clean room (tests/clean_room/checks.py)."""
    clean_room.check("cross_check", **case.spec(fmu))


def test_two_instances_in_lockstep_stay_independent(case, fmu, clean_room):
    """See two_instances in tests/clean_room/checks.py."""
    clean_room.check("two_instances", **case.spec(fmu))


@pytest.mark.numerics
def test_the_cross_check_pair_is_what_the_independent_implementation_gives(case):
    """Recomputed here, never written: ``python -m tests.conformance.reference`` does that.

    The times are exact (k·h, written with ``repr``).  The inputs are one evaluation of sines
    and cosines, so another CPU gives them a few ulps apart: 1e-14 of each column's scale
    (45 ulps) allowed.  The outputs to the cross-check tolerance, as the FMU's: the reference
    was written on one CPU and is recomputed on another (tests/clean_room/comparison.py)."""
    input_header, inputs = read_csv(case.input_csv)
    times = cross_check_times()
    np.testing.assert_array_equal(inputs[:, 0], times)
    assert_close_to_scale(case.make_inputs(times).reshape(len(times), -1), inputs[:, 1:],
                          input_header[1:], rel=1e-14)
    header, reference = read_csv(case.reference_csv)
    assert_close_to_scale(case.reference(times, inputs[:, 1:]), reference[:, 1:], header[1:])


#: The cases whose stored pair the old tolerance (1e-13 of each element) refused when the
#: elementary functions round otherwise (test_across_cpus.py runs every pair test so).
ROUNDING_SENSITIVE = [c for c in CASES if c.model in ("FlexibleRobot", "FuzzyController")]


@pytest.mark.parametrize("case", ROUNDING_SENSITIVE, ids=lambda c: c.model)
def test_the_cross_check_pair_holds_where_elementary_functions_round_otherwise(case):
    """As on another CPU (tests/other_rounding.py): sin, cos, exp, ... one ulp off.  The
    reference must still be what the independent implementation gives, to the tolerance
    from the method's error."""
    _, inputs = read_csv(case.input_csv)
    header, reference = read_csv(case.reference_csv)
    times = cross_check_times()
    with rounding_otherwise():
        recomputed = case.reference(times, inputs[:, 1:])
    assert not np.array_equal(recomputed, case.reference(times, inputs[:, 1:]))  # it rounded
    assert_close_to_scale(recomputed, reference[:, 1:], header[1:])


def test_the_cross_check_tolerance_is_below_the_integrators_error(built_fmus, clean_room):
    """The plant with two RK4 steps of 0.5 ms per communication step is another map, by
    RK4's truncation error: the cross-check must refuse it, naming q̇₂ (moved most, by 200
    times the tolerance)."""
    case = next(c for c in CASES if c.model == "FlexibleRobot")
    spec = case.spec(built_fmus["FlexibleRobot"])
    result = clean_room.run("cross_check", {**spec, "start_values": {"substeps": 2}})
    assert result.returncode == 1, result.stdout + result.stderr
    assert f"outside {CROSS_CHECK_TOLERANCE:g} of each column's scale" in result.stdout
    assert "\n  dq2: row " in result.stdout, result.stdout


@pytest.mark.parametrize("case", [c for c in CASES if c.seed_parameter],
                         ids=lambda c: c.model)
def test_same_seed_is_bit_identical_and_another_seed_differs(case, fmus_by_version, fmi_version,
                                                            clean_room):
    clean_room.check("seeds", **case.spec(fmus_by_version[fmi_version][case.model]))


BAD_PARAMETERS = [(c, name, value) for c in CASES for name, value in c.bad_parameters]


_VERDICTS: dict = {}


def _bad_parameter_verdicts(case, fmu: Path, clean_room) -> tuple[dict, str]:
    """The clean room's ``bad_parameters`` check of every bad parameter of ``case`` on ``fmu``,
    one process for them all (122 processes were 50 s of the suite), made once per ``fmu`` in
    this process: ``({"name=value": "" or what failed}, the process's output)``; the verdicts
    are empty if it crashed."""
    if fmu in _VERDICTS:
        return _VERDICTS[fmu]
    with tempfile.TemporaryDirectory(prefix="bad_parameters_") as folder:
        out = Path(folder) / "verdicts.json"
        done = clean_room.run("bad_parameters", case.spec(
            fmu, pairs=[list(pair) for pair in case.bad_parameters], out=str(out)))
        verdicts = json.loads(out.read_text(encoding="utf-8")) if out.exists() else {}
    _VERDICTS[fmu] = verdicts, f"exit {done.returncode}\n{done.stdout}\n{done.stderr}"
    return _VERDICTS[fmu]


@pytest.mark.parametrize("case, name, value", BAD_PARAMETERS,
                         ids=[f"{c.model}-{n}={v!r}" for c, n, v in BAD_PARAMETERS])
def test_invalid_parameter_is_refused_naming_it_and_its_value(case, name, value, fmus_by_version,
                                                              fmi_version, clean_room):
    """Logged as an error naming both, NaN outputs, every step discarded (the clean room's
    ``bad_parameter``, run for all of one FMU's bad parameters in one process)."""
    verdicts, output = _bad_parameter_verdicts(case, fmus_by_version[fmi_version][case.model],
                                               clean_room)
    pair = f"{name}={value!r}"
    assert pair in verdicts, f"the check did not reach {pair}:\n{output}"
    assert verdicts[pair] == "", verdicts[pair]


def test_parameter_fixed_during_initialisation_mode_clears_the_refusal(case, fmu, clean_room):
    name, value = case.bad_parameters[0]
    clean_room.check("parameter_fixed_in_initialisation", **case.spec(fmu, name=name, value=value))


WITH_INPUTS = [c for c in CASES if len(read_csv(c.input_csv)[0]) > 1]


def test_only_the_trajectory_has_no_input():
    assert {c.model for c in CASES} - {c.model for c in WITH_INPUTS} == {"SquareTrajectory"}


@pytest.mark.parametrize("bad_value", [float("nan"), float("inf"), float("-inf")])
@pytest.mark.parametrize("case", WITH_INPUTS, ids=lambda c: c.model)
def test_non_finite_input_discards_the_step_naming_input_and_time(case, fmus_by_version,
                                                                  fmi_version, clean_room,
                                                                  bad_value):
    fmu = fmus_by_version[fmi_version][case.model]
    clean_room.check("non_finite_input", **case.spec(fmu, bad_value=bad_value))


def _contract_options(case):
    return {"start_values": case.start_values, "inputs_csv": str(case.input_csv)}


@pytest.mark.parametrize("check", [name for name in PROBES
                                   if name not in ("tunable_parameters", "output_dependencies",
                                                   "variable_step_sizes")])
def test_the_fmi_contract_holds(case, fmu, clean_room, check):
    """One row of cosim check's contract table (the FMU READMEs' table), with the case's start
    values and cross-check inputs; see each probe's docstring in
    orchestrator/checking/fmu_probes/contract.py."""
    assert_holds(check_row(fmu, check, clean_room, **_contract_options(case)))


def test_each_tunable_parameter_has_an_effect_from_the_next_step(case, fmu, clean_room):
    """cosim check's row, and what it saw: only the PID's tunables, inactive under the
    case's FLS-LQG law, leave the outputs alone (and move them under the PID law)."""
    row = check_row(fmu, "tunable_parameters", clean_room, **_contract_options(case))
    if not case.tunable:
        assert row.verdict == "n/a", row
        return
    assert_holds(row)
    inactive = [name for name, start in case.tunable.items() if start]
    assert row.data["without_effect"] == inactive, row.data
    for name, start in case.tunable.items():
        if start:
            options = {**_contract_options(case), "start_values": {**case.start_values, **start}}
            row = check_row(fmu, "tunable_parameters", clean_room, **options)
            assert name not in row.data["without_effect"], (name, row.data)


def test_the_declared_output_dependencies_are_exactly_those_seen(case, fmu, clean_room):
    """cosim check's row (no undeclared dependency), and no declared one unseen: each input
    perturbed alone at three points of the cross-check run."""
    row = check_row(fmu, "output_dependencies", clean_room, **_contract_options(case))
    if case.model == "SquareTrajectory":
        assert row.verdict == "n/a", row
        return
    assert_holds(row)
    assert row.data["observed"] == row.data["declared"], row.data


def test_variable_step_sizes_and_a_response_independent_of_the_step(case, fmu, clean_room):
    """cosim check's row; with no noise and no input (``quiet``) the plant's response at
    100 ms equals its response at 1 ms (it sub-steps)."""
    options = {"start_values": {**case.start_values, **case.quiet}}
    row = check_row(fmu, "variable_step_sizes", clean_room, **options)
    assert_holds(row)
    if case.quiet:
        final = row.data["final"]
        np.testing.assert_allclose(final["0.1"], final["0.001"], rtol=1e-9, atol=1e-12)


def test_random_call_sequences_neither_crash_nor_hang_and_every_refusal_is_logged(fmu,
                                                                                   clean_room):
    """A fixed-seed set of cosim check's sequences (``benchmarks/check_sequences.py`` runs
    2,000 per FMU and version); none ends in Fatal."""
    row = check_row(fmu, "sequences", clean_room)
    assert_holds(row)
    assert row.data["sequences"] >= SUITE_SEQUENCES and row.data["fatal"] == 0, row.data


def test_a_run_that_the_model_cannot_complete_is_over(case, fmu, clean_room):
    """See run_ended in tests/clean_room/checks.py."""
    clean_room.check("run_ended", **case.spec(fmu))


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
    result = clean_room.run("cross_check", case.spec(broken))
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


def test_the_fmu_documentation_holds_its_readme_and_the_fmi_contract(case, fmu):
    with zipfile.ZipFile(fmu) as archive:
        page = archive.read("documentation/index.html").decode("utf-8")
    title = (case.folder / "README.md").read_text(encoding="utf-8").splitlines()[0]
    assert html.escape(title) in page
    assert "The FMI 2.0 contract every FMU of this project keeps" in page
    assert "What pythonfmu 0.7 cannot express, and why" in page


_AS_FIND_CLASS_DOES = """
import importlib, sys
resources, module, model = sys.argv[1:4]
sys.path.insert(0, resources)
entry = importlib.import_module(module)
first = getattr(entry, model)
for _ in range(3):  # pythonfmu 0.7's findClass at each fmi2Instantiate
    local = {}
    exec(compile(open(f"{resources}/{module}.py").read(), module, "exec"), vars(entry), local)
    assert local[model] is first, "a new class at each instantiation"
print("same class")
"""


def test_the_fmi2_entry_module_executed_again_binds_its_first_class(case, built_fmus, tmp_path):
    """findClass keeps alive every class it examines: a new class per instance would leak."""
    import subprocess
    import sys
    fmu = built_fmus[case.model]
    with zipfile.ZipFile(fmu) as archive:
        archive.extractall(tmp_path)
        module = archive.read("resources/slavemodule.txt").decode().strip()
    done = subprocess.run([sys.executable, "-c", _AS_FIND_CLASS_DOES, str(tmp_path / "resources"),
                           module, case.model], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0 and done.stdout.strip() == "same class", done.stderr
