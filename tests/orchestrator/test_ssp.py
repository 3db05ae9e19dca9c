"""The system structure, the scenario parameter sets and the SSP package."""

import zipfile

import pytest

from flexible_robot_cosim.orchestrator.errors import ConfigurationError
from flexible_robot_cosim.orchestrator.master.execution import Execution
from flexible_robot_cosim.orchestrator.master.fmu_slave import FmuSlave
from flexible_robot_cosim.orchestrator.master.scenario import component_parameters
from flexible_robot_cosim.orchestrator.ssp_io.package import list_scenarios
from flexible_robot_cosim.orchestrator.ssp_io.package import SOURCE_FOLDER, SSD_NAME, extract_ssp
from flexible_robot_cosim.orchestrator.ssp_io.system_structure import (
    SystemStructureError, read_ssd, read_ssv)

SCENARIOS = {"baseline": (0, False, False, 0), "lqg-ekf": (1, True, False, 0),
             "lqg-flaekf": (2, True, False, 0), "fls-lqg-ekf": (1, True, True, 0),
             "fls-lqg-flaekf": (2, True, True, 0), "pid": (0, False, False, 1)}


@pytest.fixture
def package(ssp_package):
    return ssp_package


def test_ssd_validates_and_describes_the_system():
    structure = read_ssd(SOURCE_FOLDER / SSD_NAME)  # validates against the SSP 1.0 XSD
    assert list(structure.components) == ["trajectory", "plant", "estimator", "controller"]
    assert len(structure.connections) == 18
    assert (structure.start_time, structure.stop_time, structure.step_size) == (0.0, 42.0, 0.001)
    assert structure.components["estimator"].parameters == {"mode": 0}


def test_every_connection_joins_an_output_to_an_input_and_every_input_is_fed(built_fmus):
    structure = read_ssd(SOURCE_FOLDER / SSD_NAME)
    slaves = {name: FmuSlave(name, built_fmus[component.source.split("/")[-1][:-4]])
              for name, component in structure.components.items()}
    fed = set()
    for c in structure.connections:
        assert c.start_connector in slaves[c.start_component].output_names, c
        assert c.end_connector in slaves[c.end_component].input_names, c
        fed.add((c.end_component, c.end_connector))
    assert fed == {(n, i) for n, s in slaves.items() for i in s.input_names}


@pytest.mark.parametrize("scenario", sorted(SCENARIOS))
def test_scenario_parameter_sets_validate(scenario):
    name, description, parameters = read_ssv(SOURCE_FOLDER / "scenarios" / f"{scenario}.ssv")
    mode, lqg, fls, law = SCENARIOS[scenario]
    assert name == scenario and description
    assert parameters == {"estimator.mode": mode, "controller.lqg": lqg,
                          "controller.fls": fls, "controller.law": law}


def test_the_package_packs_and_reloads(package, tmp_path):
    with zipfile.ZipFile(package) as archive:
        names = set(archive.namelist())
    assert "SystemStructure.ssd" in names
    assert {f"resources/{m}.fmu" for m in
            ("SquareTrajectory", "FlexibleRobot", "Estimator", "FuzzyController")} <= names
    assert {s.id for s in list_scenarios(package)} == set(SCENARIOS)
    structure = read_ssd(extract_ssp(package, tmp_path))
    for component in structure.components.values():
        assert (tmp_path / component.source).is_file()


@pytest.mark.parametrize("scenario", sorted(SCENARIOS))
def test_each_scenarios_parameters_reach_the_fmus(package, tmp_path, scenario):
    ssd = extract_ssp(package, tmp_path)
    structure = read_ssd(ssd)
    chosen = next(s for s in list_scenarios(package) if s.id == scenario)
    overrides = {"controller.Ks": 7.5, "plant.seed": 4, "plant.zeta_s": 0.01,
                  "estimator.alpha_max": 1.35, "trajectory.side": 10.0}
    parameters = component_parameters(structure, chosen, overrides)
    slaves = [FmuSlave(name, ssd.parent / c.source) for name, c in structure.components.items()]
    execution = Execution(slaves, structure.connections, 0.0, 1.0, 1e-3)
    try:
        execution.initialize(parameters)
        by_name = {s.name: s for s in slaves}
        mode, lqg, fls, law = SCENARIOS[scenario]
        assert parameters["estimator"]["mode"] == mode and parameters["controller"]["law"] == law
        assert parameters["controller"]["lqg"] == lqg and parameters["controller"]["fls"] == fls
        # Every value the run set reads back unchanged: no silent clipping or defaulting.
        for instance, values in parameters.items():
            for name, value in values.items():
                assert by_name[instance].read_parameter(name) == value, f"{instance}.{name}"
    finally:
        for slave in slaves:
            slave.close()


def test_overrides_must_name_an_instance_and_a_parameter(package):
    structure = read_ssd(SOURCE_FOLDER / SSD_NAME)
    scenario = list_scenarios(package)[0]
    with pytest.raises(ConfigurationError, match="'Ks' is not <instance>.<parameter>"):
        component_parameters(structure, scenario, {"Ks": 1.0})
    with pytest.raises(ConfigurationError, match="'robot.Ks'"):
        component_parameters(structure, scenario, {"robot.Ks": 1.0})


def test_an_invalid_ssd_names_the_file_and_the_fault(tmp_path):
    bad = tmp_path / "bad.ssd"
    bad.write_text((SOURCE_FOLDER / SSD_NAME).read_text().replace('kind="input"', 'kind="sideways"'))
    with pytest.raises(SystemStructureError, match="bad.ssd: not valid SSP 1.0"):
        read_ssd(bad)
