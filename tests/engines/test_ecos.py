"""Our FMUs and SSP in ecos, compared with our master."""

import ctypes.util

import numpy as np
import pytest

if ctypes.util.find_library("tbb") is None:
    pytest.skip("the ecos tests need Debian's libtbb12: sudo apt-get install libtbb12 "
                "(.ci/run installs it)", allow_module_level=True)
ecospy = pytest.importorskip("ecospy", reason="ecospy is not installed")

from ecospy import EcosSimulation, EcosSimulationStructure  # noqa: E402

from flexible_robot_cosim.orchestrator.master.scenario import run_scenario  # noqa: E402
from tests.conformance.cases import CASES  # noqa: E402
from tests.long_forms import long_form  # noqa: E402

from .engine_runs import (STEP, SYSTEM_STOP_TIME, SYSTEM_VARIABLES, cross_check_table,  # noqa: E402
                          fmpy_set_step_read, scenario_parameters)

STEPS_ALONE = 300
#: Outputs that depend on their FMU's inputs at the same instant: ecos reads them after it
#: has passed the new inputs on, so for a memoryless law its sample at tₖ is our master's
#: at tₖ₊₁ (the controller; the estimator in mode 0, which passes the measurement through).
#: A filtering estimator read so gives its update with the *next* measurement, a value our
#: master in Jacobi mode never reads (it reads before setting that measurement): its
#: outputs are compared only in mode 0; the plant's agreement shows the loop is the same.
FEEDTHROUGH_PREFIXES = ("estimator.", "controller.")


def _set(simulation, identifier, value):
    if isinstance(value, bool):
        simulation.set_bool(identifier, value)
    elif isinstance(value, int):
        simulation.set_integer(identifier, value)
    else:
        simulation.set_real(identifier, float(value))


@pytest.mark.parametrize("version", [2, 3], ids=["fmi2", "fmi3"])
@pytest.mark.parametrize("case", CASES, ids=[c.model for c in CASES])
def test_each_fmu_alone_in_ecos_equals_the_same_fmu_through_fmpy(case, fmus_by_version, version):
    fmu = fmus_by_version[version][case.model]
    input_names, inputs, output_names = cross_check_table(case)
    structure = EcosSimulationStructure()
    structure.add_model("alone", str(fmu))
    simulation = EcosSimulation(structure=structure, step_size=STEP)
    for name, value in case.start_values.items():
        _set(simulation, f"alone::{name}", value)
    assert simulation.init(0.0)
    rows = []
    for k in range(STEPS_ALONE):
        for name, value in zip(input_names, inputs[k]):
            simulation.set_real(f"alone::{name}", float(value))
        simulation.step(1)
        rows.append([simulation.get_real(f"alone::{n}") for n in output_names])
    simulation.terminate()
    np.testing.assert_allclose(np.array(rows), fmpy_set_step_read(fmu, case, STEPS_ALONE),
                               rtol=1e-12, atol=1e-14)


@pytest.mark.slow
@long_form
@pytest.mark.parametrize("version", [2, 3], ids=["fmi2", "fmi3"])
@pytest.mark.parametrize("scenario", ["baseline", "fls-lqg-flaekf"])
def test_the_ssp_in_ecos_equals_our_master_in_jacobi_mode(ssp_package, ssp_package3, tmp_path,
                                                          scenario, version):
    """Plant variables equal at every step (measured: exactly); the controller's one sample
    later (see FEEDTHROUGH_PREFIXES); 1e-9 relative allowed.  The FMI 3.0 package
    (FlexibleRobot-fmi3.ssp) the same way.  SYSTEM_STOP_TIME: 3 s (42 s in the long form)."""
    ssp_package = {2: ssp_package, 3: ssp_package3}[version]
    simulation = EcosSimulation(step_size=STEP, ssp_path=str(ssp_package))
    for name, value in scenario_parameters(ssp_package, scenario).items():
        _set(simulation, name.replace(".", "::"), value)
    assert simulation.init(0.0)
    identifiers = [n.replace(".", "::") for n in SYSTEM_VARIABLES]
    rows = [[simulation.get_real(i) for i in identifiers]]
    for _ in range(round(SYSTEM_STOP_TIME / STEP)):
        simulation.step(1)
        rows.append([simulation.get_real(i) for i in identifiers])
    simulation.terminate()
    theirs = np.array(rows)
    ours = run_scenario(ssp_package, scenario, tmp_path, stop_time=SYSTEM_STOP_TIME,
                        algorithm="jacobi", progress=False)
    assert ours.recorder.column("time").shape == (theirs.shape[0],)
    filtering = scenario_parameters(ssp_package, scenario)["estimator.mode"] != 0
    for j, name in enumerate(SYSTEM_VARIABLES):
        if filtering and name.startswith("estimator."):
            continue
        mine = ours.recorder.column(name)
        if name.startswith(FEEDTHROUGH_PREFIXES):
            mine, other = mine[1:], theirs[:-1, j]
        else:
            other = theirs[:, j]
        scale = 1.0 + np.abs(mine).max()
        assert np.abs(mine - other).max() <= 1e-9 * scale, name
