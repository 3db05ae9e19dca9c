"""Our FMUs and SSP in libcosim (Open Simulation Platform), compared with our master."""

import numpy as np
import pytest

libcosim = pytest.importorskip("libcosimpy", reason="libcosimpy is not installed")

from libcosimpy.CosimEnums import CosimVariableType  # noqa: E402
from libcosimpy.CosimExecution import CosimExecution  # noqa: E402
from libcosimpy.CosimLogging import CosimLogLevel, log_output_level  # noqa: E402
from libcosimpy.CosimManipulator import CosimManipulator  # noqa: E402
from libcosimpy.CosimObserver import CosimObserver  # noqa: E402
from libcosimpy.CosimSlave import CosimLocalSlave  # noqa: E402

from flexible_robot_cosim.orchestrator.master.scenario import run_scenario  # noqa: E402
from tests.conformance.cases import CASES  # noqa: E402

from tests.long_forms import long_form  # noqa: E402

from .engine_runs import (STEP_NS, SYSTEM_STOP_TIME, SYSTEM_VARIABLES, align,  # noqa: E402
                          cross_check_table, fmpy_set_step_read, scenario_parameters)

log_output_level(CosimLogLevel.ERROR)
STEPS_ALONE = 300


def _references(execution, index):
    return {v.name.decode(): v.reference for v in execution.slave_variables(index)}


def _initial_value(execution, index, reference, value):
    if isinstance(value, bool):
        execution.boolean_initial_value(index, reference, value)
    elif isinstance(value, int):
        execution.integer_initial_value(index, reference, value)
    else:
        execution.real_initial_value(index, reference, float(value))


@pytest.mark.parametrize("case", CASES, ids=[c.model for c in CASES])
def test_each_fmu_alone_in_libcosim_equals_the_same_fmu_through_fmpy(case, built_fmus):
    fmu = built_fmus[case.model]
    input_names, inputs, output_names = cross_check_table(case)
    execution = CosimExecution.from_step_size(STEP_NS)
    index = execution.add_local_slave(CosimLocalSlave(fmu_path=str(fmu), instance_name="alone"))
    refs = _references(execution, index)
    for name, value in case.start_values.items():
        _initial_value(execution, index, refs[name], value)
    override = CosimManipulator.create_override()
    execution.add_manipulator(override)
    observer = CosimObserver.create_last_value()
    execution.add_observer(observer)
    rows = []
    for k in range(STEPS_ALONE):
        if input_names:
            override.slave_real_values(index, [refs[n] for n in input_names], list(inputs[k]))
        assert execution.step(1)
        rows.append(observer.last_real_values(index, [refs[n] for n in output_names]))
    expected = fmpy_set_step_read(fmu, case, STEPS_ALONE)
    np.testing.assert_allclose(np.array(rows), expected, rtol=1e-12, atol=1e-14)


def _libcosim_system(package, scenario_id, stop_time):
    execution = CosimExecution.from_ssp_file(str(package), step_size=STEP_NS)
    for name, value in scenario_parameters(package, scenario_id).items():
        instance, parameter = name.split(".")
        index = execution.slave_index_from_instance_name(instance)
        _initial_value(execution, index, _references(execution, index)[parameter], value)
    steps = round(stop_time * 1e9 / STEP_NS)
    observer = CosimObserver.create_time_series(buffer_size=steps + 10)
    execution.add_observer(observer)
    series = {}
    for name in SYSTEM_VARIABLES:
        instance, variable = name.split(".")
        index = execution.slave_index_from_instance_name(instance)
        reference = _references(execution, index)[variable]
        observer.start_time_series(index, reference, CosimVariableType.REAL)
        series[name] = (index, reference)
    assert execution.simulate_until(round(stop_time * 1e9))
    return {name: observer.time_series_real_samples(index, reference, from_step=0,
                                                    sample_count=steps + 5)
            for name, (index, reference) in series.items()}


@pytest.mark.slow
@long_form
@pytest.mark.parametrize("scenario", ["baseline", "fls-lqg-flaekf"])
def test_the_ssp_in_libcosim_equals_our_master_in_jacobi_mode(ssp_package, tmp_path, scenario):
    """Same file, same parameters, SYSTEM_STOP_TIME (3 s; 42 s in the long form) at 1 ms:
    equal to 1e-9 relative (measured: ~1e-12)."""
    samples = _libcosim_system(ssp_package, scenario, SYSTEM_STOP_TIME)
    ours = run_scenario(ssp_package, scenario, tmp_path, stop_time=SYSTEM_STOP_TIME,
                        algorithm="jacobi", progress=False)
    assert ours.metrics["status"] == "completed"
    our_times = ours.recorder.column("time")
    steps = round(SYSTEM_STOP_TIME * 1e9 / STEP_NS)
    for name, (times, _, values) in samples.items():
        assert len(times) >= steps - 10, name
        mine, theirs = align(np.array(times) / 1e9, values, our_times, ours.recorder.column(name))
        scale = 1.0 + np.abs(mine).max()
        assert np.abs(mine - theirs).max() <= 1e-9 * scale, name
