"""``FlexibleRobotSystem.fmu``: the closed loop as one FMU (fmucontainer), against our master."""

import fmpy
import numpy as np
import pytest
from fmpy.validation import validate_fmu

from flexible_robot_cosim.orchestrator.master.scenario import run_scenario
from flexible_robot_cosim.orchestrator.packaging.system_fmu import OUTPUTS, build_system_fmu
from tests.hosts.c_host import compile_host, run_host, single_config

from .engine_runs import scenario_parameters

#: The scenario with no FMU that has both memory and feedthrough (the estimator passes the
#: measurements through, the PD law is memoryless): the container's sequential steps are then
#: our Gauss-Seidel exchange.  In the others the filter (or the PID's integral) has memory.
MEMORYLESS = ["baseline"]
WITH_MEMORY = ["lqg-ekf", "lqg-flaekf", "fls-lqg-ekf", "fls-lqg-flaekf", "pid"]


@pytest.fixture(scope="module")
def system_fmu(ssp_package, tmp_path_factory):
    return build_system_fmu(ssp_package, tmp_path_factory.mktemp("system"))


def _container(fmu, package, scenario, stop_time=2.0):
    return fmpy.simulate_fmu(str(fmu), stop_time=stop_time, step_size=1e-3, output_interval=1e-3,
                             start_values=scenario_parameters(package, scenario))


def test_the_system_fmu_validates_with_the_parameters_and_outputs_it_promises(system_fmu):
    assert validate_fmu(str(system_fmu)) == []
    variables = {v.name: v for v in fmpy.read_model_description(str(system_fmu)).modelVariables}
    assert {name for name, v in variables.items() if v.causality == "output"} == {
        name for _, name in OUTPUTS}
    assert variables["estimator.mode"].start == "0" and variables["controller.fls"].start in (
        "0", "false")  # the SSD's default bindings: the baseline
    assert {"controller.Ks", "controller.Kn", "controller.lqg", "plant.seed"} <= set(variables)


@pytest.mark.parametrize("scenario", MEMORYLESS)
def test_without_memory_behind_a_feedthrough_it_is_our_gauss_seidel_master(system_fmu, ssp_package,
                                                                     tmp_path, scenario):
    container = _container(system_fmu, ssp_package, scenario)
    ours = run_scenario(ssp_package, scenario, tmp_path, stop_time=2.0, progress=False)
    for component, name in OUTPUTS:
        np.testing.assert_allclose(container[name], ours.recorder.column(f"{component}.{name}"),
                                   rtol=1e-12, atol=1e-12, err_msg=name)


@pytest.mark.parametrize("scenario", WITH_MEMORY)
def test_with_memory_behind_a_feedthrough_it_lags_and_tracks_as_well(system_fmu, ssp_package,
                                                                    tmp_path, scenario):
    """The documented difference: the container reads a feedthrough FMU's outputs after its
    step, with the inputs it had before (the filter's new prior with the previous measurement,
    the PID's new integral with the previous error); the first point agrees, later ones do
    not, and the RMS tracking error over 2 s is within 25 % of our master's."""
    container = _container(system_fmu, ssp_package, scenario)
    ours = run_scenario(ssp_package, scenario, tmp_path, stop_time=2.0, progress=False)
    mine = ours.recorder.column("controller.tau1")
    assert container["tau1"][0] == mine[0] and not np.allclose(container["tau1"], mine)

    def rms_error(x, y, xr, yr):
        return float(np.sqrt(np.mean((x - xr) ** 2 + (y - yr) ** 2)))

    theirs = rms_error(container["x_tip"], container["y_tip"], container["x_ref"],
                       container["y_ref"])
    assert theirs == pytest.approx(ours.metrics["rms_tracking_error"], rel=0.25)


def test_the_c_host_runs_the_system_fmu_as_fmpy_does(system_fmu, ssp_package, tmp_path):
    host = compile_host(tmp_path, 2)
    config, outputs = single_config(system_fmu, tmp_path, {}, {}, 500)
    result = run_host(host, config)
    assert result.returncode == 0, result.stderr[-2000:]
    table = np.array([[float(v) for v in line.split(",")] for line in result.stdout.splitlines()])
    reference = _container(system_fmu, ssp_package, "baseline", stop_time=0.5)
    np.testing.assert_allclose(table[:, 1:], np.column_stack([reference[n] for n in outputs]),
                               rtol=1e-12, atol=1e-14)
