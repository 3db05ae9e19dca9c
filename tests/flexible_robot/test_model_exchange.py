"""The FMI 3.0 Model Exchange plant against the co-simulation plant, through fmpy."""

import subprocess
import sys
from pathlib import Path

import fmpy
import numpy as np
import pytest
from fmpy.validation import validate_fmu

from flexible_robot_cosim.orchestrator.checking.runner import (
    MODEL_EXCHANGE_PROBES, MODEL_EXCHANGE_SEQUENCES, CheckOptions, check_fmus)


START = {"q1": 0.05, "dtheta2": 0.2}
QUIET = {"sigma_w": 0.0, "sigma_theta": 0.0, "sigma_omega": 0.0, "max_step": 1e-4,
         "q1_0": 0.05, "dtheta2_0": 0.2}
COMPARED = ["x_tip", "y_tip", "delta1", "delta2", "theta1_meas", "dtheta2_meas"]


@pytest.fixture(scope="module")
def model_exchange(built_fmus3):
    return built_fmus3["FlexibleRobotME"]


def test_the_model_exchange_fmu_validates_and_is_compliant(model_exchange):
    assert validate_fmu(str(model_exchange)) == []
    description = fmpy.read_model_description(str(model_exchange))
    assert description.modelExchange is not None and description.coSimulation is None
    assert len(description.derivatives) == 8
    result = subprocess.run([str(Path(sys.executable).parent / "fmutool"), "-input",
                             str(model_exchange), "-check"], capture_output=True, text=True)
    assert "No semantic error against the FMI-3 standard." in result.stdout + result.stderr


def _model_exchange(fmu, inputs, stop_time=10.0):
    return fmpy.simulate_fmu(str(fmu), stop_time=stop_time, output_interval=0.01,
                             relative_tolerance=1e-11, start_values={**START, **inputs})


def _cosimulation(fmu, inputs, stop_time=10.0):
    return fmpy.simulate_fmu(str(fmu), stop_time=stop_time, step_size=1e-3, output_interval=0.01,
                             start_values={**QUIET, **inputs})


@pytest.mark.numerics
@pytest.mark.parametrize("inputs, turn", [({}, (0.05, 1.0)),
                                          ({"tau1": 20.0, "tau2": -5.0}, (5.0, 50.0))],
                         ids=["free", "forced"])
def test_cvode_on_the_model_exchange_plant_agrees_with_the_cosimulation_plant(
        model_exchange, built_fmus3, inputs, turn):
    """CVode (rtol 1e-11) against RK4 at 0.1 ms with no noise, 10 s; the torques (inputs at
    their start values) turn the arm by 5 rad and more.  Two integrators of one model, so
    they differ by their truncation errors: RK4's at 0.1 ms (fastest mode 27 rad/s, ωh =
    0.003) and CVode's at rtol 1e-11, measured 4.4e-9 apart at most; 1e-6 allowed."""
    me = _model_exchange(model_exchange, inputs)
    cs = _cosimulation(built_fmus3["FlexibleRobot"], inputs)
    assert len(me) == len(cs) == 1001
    for name in COMPARED:
        np.testing.assert_allclose(me[name], cs[name], rtol=0, atol=1e-6, err_msg=name)
    low, high = turn
    assert low < np.abs(me["theta1_meas"] - me["theta1_meas"][0]).max() < high


def test_the_free_model_exchange_plant_conserves_energy(model_exchange):
    energy = _model_exchange(model_exchange, {})["energy"]
    assert energy[0] > 1e-4
    assert np.abs(energy - energy[0]).max() / energy[0] < 1e-6


def test_every_model_exchange_row_of_cosim_check_holds(model_exchange, clean_room):
    """``cosim check``'s Model Exchange rows on the plant as built, its probes in the clean
    room (tests/checking/test_model_exchange_check.py: a mutant fails each)."""
    checks = (*MODEL_EXCHANGE_PROBES, MODEL_EXCHANGE_SEQUENCES)
    rows = check_fmus([model_exchange], CheckOptions(python=str(clean_room.python),
                                                     checks=checks, sequences=15, seed=20261220))
    assert [row.check for row in rows] == list(checks)
    for row in rows:
        assert row.verdict == "holds", f"{row.check}: {row.verdict}: {row.detail}\n{row.output}"
    derivatives = {row.check: row for row in rows}["me_derivatives"]
    assert "RK4 converges at order" in derivatives.detail, derivatives.detail
