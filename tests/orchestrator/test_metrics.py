"""The metrics of a run on hand-built records whose answers are known in closed form."""

import math

import numpy as np
import pytest

from flexible_robot_cosim.orchestrator.reporting.metrics import (
    ADAPTATION_NAMES, RunParameters, compute_metrics)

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
    # Recorded times are sums of steps, so a boundary may sit a rounding error either side.
    return np.cumsum(np.r_[0.0, np.full(round(stop / step), step)])


def _in_windows(time, corners, width=1.0):
    return np.any([(time > c - width + 1e-9) & (time <= c + 1e-9) for c in corners], axis=0)


def test_residual_deflection_is_the_rms_over_the_last_second_of_every_side():
    time = _time(42.0)
    late = _in_windows(time, (10.0, 20.0, 30.0, 40.0))
    hold = time > 40.0 + 1e-9
    # 3 and -4 mm in the windows, 7 and 1 mm in the hold, 50 mm elsewhere.
    delta1 = np.where(late, 3e-3, np.where(hold, 7e-3, 50e-3))
    delta2 = np.where(late, -4e-3, np.where(hold, 1e-3, 50e-3))
    metrics = compute_metrics(Record(time, plant__delta1=delta1, plant__delta2=delta2), 1.0)
    assert late.sum() == 4 * 100  # (9, 10], (19, 20], (29, 30], (39, 40] at 10 ms
    assert metrics["residual_deflection"] == pytest.approx(math.sqrt((3**2 + 4**2) / 2) * 1e-3,
                                                           rel=1e-12)
    # The hold: t = 40 (the fourth corner, 3 and -4 mm) and the 200 points after it.
    assert metrics["hold_deflection"] == pytest.approx(
        math.sqrt((3**2 + 4**2 + 200 * (7**2 + 1**2)) / (2 * 201)) * 1e-3, rel=1e-12)


def test_the_windows_follow_the_trajectory_parameters_and_the_sides_the_run_finished():
    # Sides of 5 s from t = 2: corners at 7, 12, 17, 22; the run stops at 15 s.
    time = _time(15.0)
    finished = _in_windows(time, (7.0, 12.0))
    delta = np.where(finished, 2e-3, np.where(_in_windows(time, (17.0,)), 9.0, 30e-3))
    record = Record(time, plant__delta1=delta, plant__delta2=-delta)
    metrics = compute_metrics(record, 1.0, RunParameters(t_start=2.0, T_side=5.0))
    assert metrics["residual_deflection"] == pytest.approx(2e-3, rel=1e-12)
    assert metrics["hold_deflection"] is None or math.isnan(metrics["hold_deflection"])
    short = compute_metrics(record, 1.0, RunParameters(t_start=2.0, T_side=20.0))
    assert math.isnan(short["residual_deflection"])  # no side finished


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
