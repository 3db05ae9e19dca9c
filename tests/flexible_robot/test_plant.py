"""The FlexibleRobot plant: noise, determinism and divergence, core and FMU."""

import dataclasses
import math

import numpy as np
import pytest
from fmpy.fmi1 import FMICallException

from flexible_robot_cosim.fmus.flexible_robot import (ArmParameters, FlexibleRobotPlant,
                                                      InitialState, IntegrationSettings,
                                                      NoiseParameters, OUTPUT_NAMES,
                                                      PlantDivergedError, SensorFaults,
                                                      TorqueOffset)
from flexible_robot_cosim.orchestrator.checking.fmu_probes.instance import open_instance
from tests.conformance.independent.arm import ArmModel

from . import independent_model


STATE = ["theta1", "theta2", "q1", "q2", "dtheta1", "dtheta2", "dq1", "dq2"]
MEASURED = {"theta1_meas": ("theta1", "sigma_theta"), "theta2_meas": ("theta2", "sigma_theta"),
            "dtheta1_meas": ("dtheta1", "sigma_omega"), "dtheta2_meas": ("dtheta2", "sigma_omega")}


def _run(plant, steps, tau=(0.0, 0.0)):
    rows = [plant.outputs()]
    for _ in range(steps):
        plant.step(*tau, 1e-3)
        rows.append(plant.outputs())
    return {name: np.array(column) for name, column in zip(OUTPUT_NAMES, zip(*rows))}


@pytest.mark.numerics
def test_default_start_is_the_square_corner():
    out = dict(zip(OUTPUT_NAMES, FlexibleRobotPlant().outputs()))
    assert (out["x_tip"], out["y_tip"]) == pytest.approx((6.3, -6.3), abs=1e-8)


def test_measurement_noise_has_the_requested_standard_deviations():
    noise = NoiseParameters(sigma_w=0.0, sigma_theta=2e-3, sigma_omega=2e-2, sigma_delta=1e-3)
    run = _run(FlexibleRobotPlant(noise=noise), 20000)
    for measured, (true, sigma) in MEASURED.items():
        error = run[measured] - run[true]
        assert abs(error.mean()) < 4 * getattr(noise, sigma) / math.sqrt(len(error))
        assert error.std() == pytest.approx(getattr(noise, sigma), rel=0.03)
    deflection_error = run["delta1"] - 0.2 * run["q1"]
    assert deflection_error.std() == pytest.approx(1e-3, rel=0.03)


def test_without_noise_measurements_are_exact_and_rest_is_kept():
    noise = NoiseParameters(sigma_w=0.0, sigma_theta=0.0, sigma_omega=0.0)
    run = _run(FlexibleRobotPlant(noise=noise), 100)
    for measured, (true, _) in MEASURED.items():
        np.testing.assert_array_equal(run[measured], run[true])
    assert np.all(run["dtheta1"] == 0.0) and np.all(run["energy"] == 0.0)


def test_torque_disturbance_is_held_over_each_step_with_sigma_w():
    # From rest, one step with w held: dθ̇ ≈ M⁻¹ w h to first order; estimate σ of w from it.
    arm_inertia = FlexibleRobotPlant().arm.mass_matrix([0.0, 0.283794109, 0.0, 0.0])
    kicks = []
    noise = NoiseParameters(sigma_w=0.5, sigma_theta=0.0, sigma_omega=0.0)
    for seed in range(400):
        plant = FlexibleRobotPlant(noise=dataclasses.replace(noise, seed=seed))
        plant.step(0.0, 0.0, 1e-3)
        _, _, _, _, a, b, c, d = plant.state
        kicks.append((arm_inertia @ np.array([a, b, c, d]) / 1e-3)[:2])
    kicks = np.array(kicks)
    assert kicks.std(axis=0) == pytest.approx([0.5, 0.5], rel=0.1)
    assert abs(np.corrcoef(kicks.T)[0, 1]) < 0.15


def test_sigma_only_scales_the_shared_draws():
    low = _run(FlexibleRobotPlant(noise=NoiseParameters(sigma_theta=1e-3)), 50)
    high = _run(FlexibleRobotPlant(noise=NoiseParameters(sigma_theta=2e-3)), 50)
    np.testing.assert_allclose(high["theta1_meas"] - high["theta1"],
                               2 * (low["theta1_meas"] - low["theta1"]), rtol=1e-9, atol=1e-15)


def test_a_diverging_step_raises_and_keeps_the_state():
    plant = FlexibleRobotPlant()
    before = plant.state
    with pytest.raises(PlantDivergedError, match="state diverged.*non-finite state"):
        plant.step(1e300, 0.0, 1e-3)
    assert plant.state == before


def test_substeps_refine_the_integration():
    # max_step = 1 s: the 10 ms steps are cut by substeps alone.
    coarse = FlexibleRobotPlant(noise=NoiseParameters(sigma_w=0.0),
                                integration=IntegrationSettings(substeps=1, max_step=1.0))
    fine = FlexibleRobotPlant(noise=NoiseParameters(sigma_w=0.0),
                              integration=IntegrationSettings(substeps=4, max_step=1.0))
    finest = FlexibleRobotPlant(noise=NoiseParameters(sigma_w=0.0),
                                integration=IntegrationSettings(substeps=16, max_step=1.0))
    for plant in (coarse, fine, finest):
        for _ in range(200):
            plant.step(50.0, -20.0, 1e-2)
    err_coarse = np.abs(np.subtract(coarse.state, finest.state)).max()
    err_fine = np.abs(np.subtract(fine.state, finest.state)).max()
    assert err_fine < err_coarse / 50


@pytest.mark.numerics
def test_fmu_conserves_energy_over_ten_seconds(built_fmus):
    start = {"sigma_w": 0.0, "zeta_s": 0.0, "q1_0": 0.05, "q2_0": -0.03,
             "dtheta1_0": 0.3, "dtheta2_0": -0.5, "dq2_0": 0.4}
    names = STATE + ["energy"]
    with open_instance(built_fmus["FlexibleRobot"], "energy") as instance:
        instance.initialize(start)
        out_vr = instance.vr(names)
        rows = [instance.slave.getReal(out_vr)]
        for k in range(10_000):
            instance.slave.doStep(k * 1e-3, 1e-3)
            if k % 500 == 499:
                rows.append(instance.slave.getReal(out_vr))
    rows = np.array(rows)
    reported = rows[:, -1]
    assert np.abs(reported / reported[0] - 1.0).max() < 1e-6
    p = {f: getattr(ArmParameters(), f) for f in ArmParameters.__dataclass_fields__}
    independent = np.array([independent_model.energy(row[:8], p) for row in rows])
    assert np.abs(independent / independent[0] - 1.0).max() < 1e-6
    # The FMU's closed-form energy against the independent quadrature on the same states:
    # rounding only (measured 1.4e-15); 1e-10 allowed.
    np.testing.assert_allclose(reported, independent, rtol=1e-10)
    assert rows[-1, 0] != rows[0, 0]  # it did move


def test_initial_state_parameters_reach_the_outputs_in_initialisation_mode(built_fmus):
    with open_instance(built_fmus["FlexibleRobot"], "init") as instance:
        instance.slave.setupExperiment(startTime=0.0)
        instance.slave.enterInitializationMode()
        instance.set({"theta1_0": 0.0, "theta2_0": 0.0})
        assert instance.get(["x_tip", "y_tip", "theta1"]) == pytest.approx([9.0, 0.0, 0.0])
        instance.set({"theta2_0": math.pi / 2})
        assert instance.get(["x_tip", "y_tip"]) == pytest.approx([4.5, 4.5])
        instance.slave.exitInitializationMode()
        assert instance.get(["theta2"]) == pytest.approx([math.pi / 2])


def test_a_communication_step_is_cut_into_rk4_steps_of_at_most_max_step():
    settings = IntegrationSettings()
    assert [settings.steps(h) for h in (1e-3, 1e-2, 0.1, 0.25)] == [1, 10, 100, 250]
    assert settings.steps(1e-3 * (1 + 4e-16)) == 1  # a step computed from times, a bit over
    assert settings.steps(1e-4) == 1
    assert IntegrationSettings(substeps=4).steps(1e-3) == 4
    assert IntegrationSettings(max_step=2e-4).steps(1e-3) == 5


QUIET = NoiseParameters(sigma_w=0.0, sigma_theta=0.0, sigma_omega=0.0)


def _response(h, stop, torque, initial=InitialState(q1_0=0.05, dtheta2_0=0.2)):
    """The state at ``stop`` with ``torque(t)`` sampled and held over steps of ``h``."""
    plant = FlexibleRobotPlant(noise=QUIET, initial_state=initial)
    for k in range(round(stop / h)):
        plant.step(*torque(k * h), h)
    return np.array(plant.state)


def test_the_free_response_does_not_depend_on_the_communication_step():
    """The same 1 ms RK4 steps inside 1, 10 or 100 ms communication steps."""
    free = [_response(h, 1.0, lambda t: (0.0, 0.0)) for h in (1e-3, 1e-2, 0.1)]
    np.testing.assert_allclose(free[1], free[0], rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(free[2], free[0], rtol=1e-12, atol=1e-14)


def test_the_forced_response_converges_as_the_communication_step_shrinks():
    """A torque held over each communication step (zero-order hold): error O(h)."""
    def torque(t):
        return 40.0 * math.sin(2 * math.pi * 1.5 * t), -15.0 * math.cos(2 * math.pi * t)

    reference = _response(1e-4, 1.0, torque)
    errors = [np.abs(_response(h, 1.0, torque) - reference).max() for h in (0.1, 1e-2, 1e-3)]
    assert errors[0] > 0.0 and errors[1] < errors[0] / 5 and errors[2] < errors[1] / 5, errors


@pytest.mark.parametrize("h", [1e-3, 1e-2, 0.1])
def test_the_disturbance_per_unit_time_does_not_depend_on_the_communication_step(h):
    """θ₁ is cyclic (no gravity), so its momentum p₁ = (M q̇)₁ integrates τ₁ + w₁ exactly:
    with w held at std σw·√(h₀/h) over each step h, Var p₁(T) = σw² h₀ T whatever h."""
    sigma_w, stop = 0.5, 0.2  # two steps of the longest h
    momenta = []
    for seed in range(300):
        plant = FlexibleRobotPlant(noise=NoiseParameters(sigma_w=sigma_w, sigma_theta=0.0,
                                                         sigma_omega=0.0, seed=seed))
        for k in range(round(stop / h)):
            plant.step(0.0, 0.0, h)
        q, dq = np.array(plant.state[:4]), np.array(plant.state[4:])
        momenta.append((plant.arm.mass_matrix(q) @ dq)[:2])
    expected = sigma_w * math.sqrt(1e-3 * stop)
    assert np.std(momenta, axis=0) == pytest.approx([expected, expected], rel=0.15)


QUIET_DRAWS = dict(sigma_w=0.0, sigma_theta=2e-3, sigma_omega=2e-2)


def _measured(faults, steps=400):
    plant = FlexibleRobotPlant(noise=NoiseParameters(**QUIET_DRAWS), faults=faults)
    rows = [plant.outputs()]
    for k in range(steps):
        plant.step(0.0, 0.0, 1e-3, (k + 1) * 1e-3)
        rows.append(plant.outputs())
    return np.array(rows)


def test_a_noise_burst_scales_the_same_draws_inside_its_window_only():
    """[0.1005, 0.3005) s at factor 5 (edges between communication points, where float
    time arithmetic cannot decide): errors exactly 5× those of the run without, elsewhere
    equal."""
    column = {name: i for i, name in enumerate(OUTPUT_NAMES)}
    calm = _measured(SensorFaults())
    burst = _measured(SensorFaults(noise_burst_start=0.1005, noise_burst_duration=0.2,
                                   noise_burst_factor=5.0))
    times = np.arange(401) * 1e-3
    inside = (times >= 0.1005) & (times < 0.3005)
    for measured, true in (("theta1_meas", "theta1"), ("dtheta2_meas", "dtheta2")):
        calm_error = calm[:, column[measured]] - calm[:, column[true]]
        burst_error = burst[:, column[measured]] - burst[:, column[true]]
        np.testing.assert_allclose(burst_error[inside], 5.0 * calm_error[inside], rtol=1e-9)
        np.testing.assert_array_equal(burst_error[~inside], calm_error[~inside])
    assert np.std(burst[inside, column["theta1_meas"]] - burst[inside, column["theta1"]]) \
        == pytest.approx(5 * 2e-3, rel=0.2)


def test_an_angle_bias_steps_in_at_its_start():
    column = {name: i for i, name in enumerate(OUTPUT_NAMES)}
    calm = _measured(SensorFaults())
    biased = _measured(SensorFaults(theta_bias1=0.01, theta_bias2=-0.02, bias_start=0.2005))
    times = np.arange(401) * 1e-3
    after = times >= 0.2005
    for name, bias in (("theta1_meas", 0.01), ("theta2_meas", -0.02)):
        difference = biased[:, column[name]] - calm[:, column[name]]
        np.testing.assert_allclose(difference[after], bias, rtol=1e-12)
        np.testing.assert_array_equal(difference[~after], 0.0)
    np.testing.assert_array_equal(biased[:, column["dtheta1_meas"]], calm[:, column["dtheta1_meas"]])


def test_the_default_faults_leave_every_output_bit_identical():
    np.testing.assert_array_equal(_measured(SensorFaults()), _measured(SensorFaults(
        noise_burst_start=1.0, noise_burst_duration=0.0, noise_burst_factor=7.0,
        theta_bias1=0.0, theta_bias2=0.0, bias_start=0.0)))


NO_NOISE = dict(sigma_w=0.0, sigma_theta=0.0, sigma_omega=0.0)
#: Between communication points, so float time arithmetic cannot move the edge.
OFFSET_START = 0.1005


def _joint1_momentum(states) -> np.ndarray:
    """p₁ = (M q̇)₁ of each state, with the independent arm's mass matrix."""
    model = ArmModel()
    return np.array([(model.mass_and_bias(x[:4], x[4:])[0] @ np.asarray(x[4:]))[0]
                     for x in states])


@pytest.mark.numerics
def test_a_torque_offset_drives_the_cyclic_momentum_as_the_closed_form_says():
    """No gravity: θ₁ is cyclic, so ṗ₁ = τ₁ exactly; an offset of 20 N·m from t₀ (and one of
    −60 N·m at joint 2, which p₁ does not see) makes p₁(t) = 20·(t − t₀) after t₀, 0 before."""
    plant = FlexibleRobotPlant(noise=NoiseParameters(**NO_NOISE), offset=TorqueOffset(
        tau_offset1=20.0, tau_offset2=-60.0, offset_start=OFFSET_START))
    states = [plant.state]
    for k in range(400):
        plant.step(0.0, 0.0, 1e-3, (k + 1) * 1e-3)
        states.append(plant.state)
    times = np.arange(401) * 1e-3
    first = math.ceil(OFFSET_START / 1e-3) * 1e-3  # the first step carrying the offset
    expected = 20.0 * np.clip(times - first, 0.0, None)
    np.testing.assert_allclose(_joint1_momentum(states), expected, rtol=1e-8, atol=1e-10)
    assert states[-1][5] != 0.0  # joint 2 moved too


def test_an_offset_is_the_same_torque_as_one_through_the_input():
    offset = FlexibleRobotPlant(noise=NoiseParameters(**NO_NOISE),
                                offset=TorqueOffset(tau_offset1=20.0, tau_offset2=-60.0))
    driven = FlexibleRobotPlant(noise=NoiseParameters(**NO_NOISE))
    np.testing.assert_array_equal(_run(offset, 200)["theta1"], _run(driven, 200, (20.0, -60.0))["theta1"])
    assert offset.state == driven.state


def test_an_offset_leaves_every_output_before_its_start_bit_identical():
    calm = _run(FlexibleRobotPlant(), 300)
    late = _run(FlexibleRobotPlant(offset=TorqueOffset(tau_offset1=20.0, tau_offset2=-20.0,
                                                       offset_start=0.2005)), 300)
    for name in OUTPUT_NAMES:
        np.testing.assert_array_equal(late[name][:202], calm[name][:202])
    assert late["theta1"][-1] != calm["theta1"][-1]
    assert TorqueOffset().problems() == []
    assert TorqueOffset(tau_offset1=math.nan).problems() == ["tau_offset1 = nan must be finite"]


@pytest.mark.numerics
def test_the_fmu_applies_the_offset_from_its_start(built_fmus):
    names = STATE
    with open_instance(built_fmus["FlexibleRobot"], "offset") as instance:
        instance.initialize({**NO_NOISE, "tau_offset1": 20.0, "tau_offset2": -60.0,
                             "offset_start": OFFSET_START})
        out_vr = instance.vr(names)
        rows = [instance.slave.getReal(out_vr)]
        for k in range(300):
            instance.slave.doStep(k * 1e-3, 1e-3)
            rows.append(instance.slave.getReal(out_vr))
    times = np.arange(301) * 1e-3
    expected = 20.0 * np.clip(times - math.ceil(OFFSET_START / 1e-3) * 1e-3, 0.0, None)
    np.testing.assert_allclose(_joint1_momentum(np.array(rows)), expected, rtol=1e-8, atol=1e-10)


def test_a_step_longer_than_max_substeps_rk4_steps_is_refused_and_the_run_goes_on(built_fmus):
    """h = 1e6 s would take 1e9 RK4 steps (half an hour of the importer waiting: cosim
    check's sequences found the hang): discarded at once, naming max_substeps; the next
    1 ms steps are those of an undisturbed run.  100 s at 1 ms, 100,000 steps, is the most."""
    settings = IntegrationSettings()
    assert settings.step_problem(100.0) is None
    assert "more than max_substeps = 100000" in settings.step_problem(100.001)
    fmu, names = built_fmus["FlexibleRobot"], ["theta1", "q2", "dq2"]
    runs = []
    for disturbed in (False, True):
        with open_instance(fmu, "long_step") as instance:
            instance.initialize()
            rows = []
            for k in range(5):
                if disturbed and k == 2:
                    with pytest.raises(FMICallException) as refused:
                        instance.slave.doStep(k * 1e-3, 1e6)
                    assert refused.value.status == 2  # Discard
                    assert ("communicationStepSize = 1000000.0 s would take 1000000000 RK4 "
                            "steps") in instance.messages(3)
                instance.slave.doStep(k * 1e-3, 1e-3)
                rows.append(instance.get(names))
            runs.append(rows)
    assert runs[1] == runs[0]
