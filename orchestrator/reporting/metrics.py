"""The metrics of a run (MODEL.md §6), from the recorded points.

e(t) = |[x_tip, y_tip] − [x_ref, y_ref]| with the *true* flexible tip of the plant.  Every
metric is in SI units; a run that stopped early has its metrics over what it recorded.
"""

from __future__ import annotations

import math

import numpy as np

#: Recorded columns the metrics read.
TIP = ("plant.x_tip", "plant.y_tip")
REFERENCE = ("trajectory.x_ref", "trajectory.y_ref")
DEFLECTIONS = ("plant.delta1", "plant.delta2")
TORQUES = ("controller.tau1", "controller.tau2")
ANGLES = (("estimator.theta1_hat", "plant.theta1"), ("estimator.theta2_hat", "plant.theta2"))
RATES = (("estimator.dtheta1_hat", "plant.dtheta1"), ("estimator.dtheta2_hat", "plant.dtheta2"))
RESIDUAL_WINDOW = 2.0
METRIC_NAMES = ("rms_tracking_error", "max_tracking_error", "final_tracking_error",
                "rms_deflection", "max_deflection", "residual_deflection", "rms_torque",
                "max_torque", "rms_theta_estimation_error", "rms_omega_estimation_error",
                "simulated_time", "wall_time", "real_time_factor")


def _rms(values: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(values)))) if values.size else math.nan


def _max(values: np.ndarray) -> float:
    return float(np.max(np.abs(values))) if values.size else math.nan


def tracking_error(recorder) -> np.ndarray:
    """e(t) [m] of every recorded point."""
    return np.hypot(recorder.column(TIP[0]) - recorder.column(REFERENCE[0]),
                    recorder.column(TIP[1]) - recorder.column(REFERENCE[1]))


def compute_metrics(recorder, wall_time: float) -> dict:
    """The metrics of MODEL.md §6 (without ``status``, which the runner adds).

    A metric that cannot be computed (nothing recorded: the run failed before its first
    point) is None.
    """
    if not len(recorder.table):
        return dict.fromkeys(METRIC_NAMES) | {"simulated_time": 0.0, "wall_time": wall_time}
    time = recorder.column("time")
    error = tracking_error(recorder)
    deflections = np.concatenate([recorder.column(c) for c in DEFLECTIONS])
    late = time >= (time[-1] - RESIDUAL_WINDOW) if time.size else time
    residual = np.concatenate([recorder.column(c)[late] for c in DEFLECTIONS])
    torques = np.concatenate([recorder.column(c) for c in TORQUES])
    angle_errors = np.concatenate([recorder.column(a) - recorder.column(b) for a, b in ANGLES])
    rate_errors = np.concatenate([recorder.column(a) - recorder.column(b) for a, b in RATES])
    simulated = float(time[-1] - time[0]) if time.size else 0.0
    return {
        "rms_tracking_error": _rms(error),
        "max_tracking_error": _max(error),
        "final_tracking_error": float(error[-1]) if error.size else math.nan,
        "rms_deflection": _rms(deflections),
        "max_deflection": _max(deflections),
        "residual_deflection": _rms(residual),
        "rms_torque": _rms(torques),
        "max_torque": _max(torques),
        "rms_theta_estimation_error": _rms(angle_errors),
        "rms_omega_estimation_error": _rms(rate_errors),
        "simulated_time": simulated,
        "wall_time": wall_time,
        "real_time_factor": simulated / wall_time if wall_time > 0 else math.nan,
    }
