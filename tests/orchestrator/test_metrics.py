"""The metrics of a run on hand-built records whose answers are known in closed form, and
the run parameters they read."""

import math
from types import SimpleNamespace

import numpy as np
import pytest

from flexible_robot_cosim.fmus.fuzzy_controller import VIBRATION_SYSTEM
from flexible_robot_cosim.orchestrator.master.scenario import run_parameters
from flexible_robot_cosim.orchestrator.reporting.metrics import (
    ADAPTATION_NAMES, LAMBDA_SET_SHARES, RunParameters, compute_metrics)

COLUMNS = ("time", "plant.x_tip", "plant.y_tip", "trajectory.x_ref", "trajectory.y_ref",
           "plant.delta1", "plant.delta2", "controller.tau1", "controller.tau2",
           "estimator.theta1_hat", "plant.theta1", "estimator.theta2_hat", "plant.theta2",
           "estimator.dtheta1_hat", "plant.dtheta1", "estimator.dtheta2_hat", "plant.dtheta2",
           "controller.lambda", "estimator.alpha")


class Record:
    """A recorder's interface over columns given by name (the others zero)."""

    def __init__(self, time, **columns):
        self.columns = list(COLUMNS)
        self.table = np.zeros((len(time), len(COLUMNS)))
        self.table[:, 0] = time
        for name, values in columns.items():
            self.table[:, self.columns.index(name.replace("__", "."))] = values

    def column(self, name):
        return self.table[:, self.columns.index(name)]


def _time(stop, step=0.01):
    """Times of a run at 10 ms: sums of steps, as recorded (a boundary may sit a rounding
    error either side of its decimal value)."""
    return np.cumsum(np.r_[0.0, np.full(round(stop / step), step)])


def _last_second_of_sides(points, sides, step_points=1000, start=0):
    """Index ranges by hand: the 100 points of the last second of each side, the corner
    (point ``start + k·step_points``) included, the point a second before it not."""
    late = np.zeros(points, dtype=bool)
    for k in range(1, sides + 1):
        corner = start + k * step_points
        late[corner - 99:corner + 1] = True
    return late


def test_residual_deflection_is_the_rms_over_the_last_second_of_every_side():
    time = _time(42.0)
    late = _last_second_of_sides(len(time), 4)
    hold = np.arange(len(time)) > 4000  # after the fourth corner: 40.01 … 42 s
    # 3 and -4 mm in the windows, 7 and 1 mm in the hold, 50 mm elsewhere.
    delta1 = np.where(late, 3e-3, np.where(hold, 7e-3, 50e-3))
    delta2 = np.where(late, -4e-3, np.where(hold, 1e-3, 50e-3))
    metrics = compute_metrics(Record(time, plant__delta1=delta1, plant__delta2=delta2), 1.0,
                              RunParameters())
    assert metrics["residual_deflection"] == pytest.approx(math.sqrt((3**2 + 4**2) / 2) * 1e-3,
                                                           rel=1e-12)
    assert metrics["hold_deflection"] == pytest.approx(math.sqrt((7**2 + 1**2) / 2) * 1e-3,
                                                       rel=1e-12)
    assert metrics["rms_deflection"] == pytest.approx(math.sqrt(
        (400 * (3**2 + 4**2) + 200 * (7**2 + 1**2) + 3601 * 2 * 50**2) / (2 * 4201)) * 1e-3,
        rel=1e-12)


def test_the_windows_follow_the_trajectory_parameters_and_the_sides_the_run_finished():
    # Sides of 5 s from t = 2: corners at 7, 12, 17, 22; the run stops at 16.5 s, inside the
    # last second of the third side, which it did not finish.
    time = _time(16.5)
    finished = _last_second_of_sides(len(time), 2, step_points=500, start=200)
    unfinished = np.arange(len(time)) > 1600  # 16.01 … 16.5 s
    delta = np.where(finished, 2e-3, np.where(unfinished, 9.0, 30e-3))
    record = Record(time, plant__delta1=delta, plant__delta2=-delta)
    metrics = compute_metrics(record, 1.0, RunParameters(t_start=2.0, T_side=5.0))
    assert metrics["residual_deflection"] == pytest.approx(2e-3, rel=1e-12)
    assert math.isnan(metrics["hold_deflection"])  # no hold reached
    short = compute_metrics(record, 1.0, RunParameters(t_start=2.0, T_side=20.0))
    assert math.isnan(short["residual_deflection"])  # no side finished
    at_the_corner = Record(_time(40.0), plant__delta1=np.ones(4001))
    assert math.isnan(compute_metrics(at_the_corner, 1.0, RunParameters())["hold_deflection"])


def test_lambda_and_alpha_statistics_and_the_strongest_output_set():
    time = _time(0.99)  # 100 points
    # Kn = 5: (0, 0) -> ZERO fires alone; Kn δ = (-1, 2) -> ZERO 0.2, PM 0.4, PMAX 0.2 (PM);
    # Kn δ = (5, 5) -> PMAX alone.  20, 30 and 50 points of them.
    delta1 = np.r_[np.zeros(20), np.full(30, -0.2), np.full(50, 1.0)]
    delta2 = np.r_[np.zeros(20), np.full(30, 0.4), np.full(50, 1.0)]
    lam = np.r_[np.full(60, 1 / 6), np.full(25, 0.3), np.full(15, 0.25)]
    alpha = np.r_[np.full(90, 1.0), np.full(10, 1.2)]
    record = Record(time, plant__delta1=delta1, plant__delta2=delta2, controller__lambda=lam,
                    estimator__alpha=alpha)
    metrics = compute_metrics(record, 1.0, RunParameters(Kn=5.0, fls=True, fading=True))
    assert metrics["lambda_mean"] == pytest.approx((60 / 6 + 25 * 0.3 + 15 * 0.25) / 100,
                                                   rel=1e-12)
    assert (metrics["lambda_min"], metrics["lambda_max"]) == (1 / 6, 0.3)
    assert metrics["lambda_above_band"] == 0.25  # 0.25 itself is inside the band
    assert (metrics["lambda_zero_share"], metrics["lambda_pm_share"],
            metrics["lambda_pmax_share"]) == (0.2, 0.3, 0.5)
    assert (metrics["alpha_mean"], metrics["alpha_min"], metrics["alpha_max"]) == pytest.approx(
        (1.02, 1.0, 1.2), rel=1e-12)
    # Kn = 1 scales the same deflections to (-0.2, 0.4) and (1, 1): ZERO is the strongest.
    weak = compute_metrics(record, 1.0, RunParameters(Kn=1.0, fls=True))
    assert weak["lambda_zero_share"] == 1.0
    assert weak["alpha_mean"] is None  # the EKF: α does not adapt
    off = compute_metrics(record, 1.0, RunParameters())
    assert all(off[name] is None for name in ADAPTATION_NAMES)
    broken = Record(time, plant__delta1=np.r_[delta1[:99], np.nan], plant__delta2=delta2,
                    controller__lambda=lam)
    assert math.isnan(compute_metrics(broken, 1.0, RunParameters(fls=True))["lambda_pm_share"])


def test_the_share_metrics_name_the_fls_output_sets_in_their_order():
    assert list(LAMBDA_SET_SHARES) == list(VIBRATION_SYSTEM.output.sets)


def test_run_parameters_come_from_the_bindings_else_the_start_values_else_the_defaults():
    def slave(name, **variables):
        return SimpleNamespace(name=name, variables={
            n: SimpleNamespace(type=t, start=v) for n, (t, v) in variables.items()})

    fmi2 = [slave("trajectory", T_side=("Real", "7.5"), t_start=("Real", "0.5")),
            slave("controller", Kn=("Real", "5"), fls=("Boolean", "true")),
            slave("estimator", mode=("Integer", "2"))]
    assert run_parameters(fmi2, {"controller": {"Kn": 25.0}}) == RunParameters(
        t_start=0.5, T_side=7.5, Kn=25.0, fls=True, fading=True)
    fmi3 = [slave("controller", Kn=("Float64", "40"), fls=("Boolean", "false")),
            slave("estimator", mode=("Int32", "1"))]
    assert run_parameters(fmi3, {"estimator": {"mode": 2}}) == RunParameters(
        Kn=40.0, fls=False, fading=True)
    assert run_parameters([], {}) == RunParameters()  # an SSP without these instances
