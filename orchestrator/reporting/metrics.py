"""The metrics of a run (MODEL.md §6), from the recorded points.

e(t) = |[x_tip, y_tip] − [x_ref, y_ref]| with the *true* flexible tip of the plant.  Every
metric is in SI units; a run that stopped early has its metrics over what it recorded.

Besides MODEL.md's, the metrics say how the adaptive parts acted: the FLS's λ (its mean,
range, the time it spends above its nominal band and the time share each of its output
sets fires most strongly) when the controller's ``fls`` is on, and the FLAEKF's α (mean,
range) when the estimator's ``mode`` is 2; otherwise those are None.
"""

from __future__ import annotations

from dataclasses import dataclass
import math

import numpy as np

#: Recorded columns the metrics read.
TIP = ("plant.x_tip", "plant.y_tip")
REFERENCE = ("trajectory.x_ref", "trajectory.y_ref")
DEFLECTIONS = ("plant.delta1", "plant.delta2")
TORQUES = ("controller.tau1", "controller.tau2")
ANGLES = (("estimator.theta1_hat", "plant.theta1"), ("estimator.theta2_hat", "plant.theta2"))
RATES = (("estimator.dtheta1_hat", "plant.dtheta1"), ("estimator.dtheta2_hat", "plant.dtheta2"))
LAMBDA, ALPHA = "controller.lambda", "estimator.alpha"
#: The residual deflection is taken over the last RESIDUAL_WINDOW seconds of each side of the
#: square, before the reference comes to rest at the next corner [s].
RESIDUAL_WINDOW = 1.0
SIDES = 4
#: The residual and hold deflections in words, for the summaries.
DEFLECTION_DEFINITIONS = (
    f"The residual deflection is the RMS of δ₁ and δ₂ over the last {RESIDUAL_WINDOW:g} s of "
    "each side of the square, as the reference slows into the next corner; the hold deflection "
    "over the hold at the start corner after the fourth side.")
#: λ's nominal band: from λ(0, 0) = 1/6 (no deflection) to 1/4, where λ's output sets ZERO and
#: PM cross (above it λ is more PM than ZERO): the FLS scales the control law by Ks·λ, so
#: inside the band it acts as a gain between Ks/6 and Ks/4.
LAMBDA_BAND = (1.0 / 6.0, 0.25)
#: By output set of the FLS (``vibration_fls.LAMBDA_SETS``, in its order), the metric of the
#: time share it fires most strongly.  Named here so that importing the metrics does not import
#: the controller's package (and scipy); a test checks the names against the FLS's.
LAMBDA_SET_SHARES = {term: f"lambda_{term.lower()}_share" for term in ("ZERO", "PM", "PMAX")}
ADAPTATION_NAMES = ("lambda_mean", "lambda_min", "lambda_max", "lambda_above_band",
                    *LAMBDA_SET_SHARES.values(), "alpha_mean", "alpha_min", "alpha_max")
METRIC_NAMES = ("rms_tracking_error", "max_tracking_error", "final_tracking_error",
                "rms_deflection", "max_deflection", "residual_deflection", "hold_deflection",
                "rms_torque", "max_torque", "rms_theta_estimation_error",
                "rms_omega_estimation_error", *ADAPTATION_NAMES,
                "simulated_time", "wall_time", "real_time_factor")
#: Times closer than this are the same instant [s] (recorded times are sums of steps).
_SAME_TIME = 1e-9


@dataclass(frozen=True)
class RunParameters:
    """The parameters of a run its metrics depend on (defaults: MODEL.md's).

    Attributes
    ----------
    t_start, T_side : float
        The reference's start and time per side [s] (``trajectory.t_start``, ``T_side``): it
        comes to rest at the corners ``t_start + k·T_side``, k = 1 … 4, then holds.
    Kn : float
        The FLS's normalising gain (``controller.Kn``): its inputs are Kn·δ₁, Kn·δ₂.
    fls : bool
        Whether the FLS acts (``controller.fls``).
    fading : bool
        Whether the estimator is the FLAEKF (``estimator.mode`` = 2), so that α adapts.
    """

    t_start: float = 0.0
    T_side: float = 10.0
    Kn: float = 5.0
    fls: bool = False
    fading: bool = False

    def corners(self) -> np.ndarray:
        """The times the reference arrives at the corners [s]."""
        return self.t_start + self.T_side * np.arange(1, SIDES + 1)


def _rms(values: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(values)))) if values.size else math.nan


def _max(values: np.ndarray) -> float:
    return float(np.max(np.abs(values))) if values.size else math.nan


def tracking_error(recorder) -> np.ndarray:
    """e(t) [m] of every recorded point."""
    return np.hypot(recorder.column(TIP[0]) - recorder.column(REFERENCE[0]),
                    recorder.column(TIP[1]) - recorder.column(REFERENCE[1]))


def _side_ends(time: np.ndarray, run: RunParameters) -> np.ndarray:
    """Which points lie in the last :data:`RESIDUAL_WINDOW` seconds of a side the run finished."""
    late = np.zeros(time.shape, dtype=bool)
    for corner in run.corners():
        if corner <= time[-1] + _SAME_TIME:  # the side finished
            late |= (time > corner - RESIDUAL_WINDOW + _SAME_TIME) & (time <= corner + _SAME_TIME)
    return late


def _deflection_rms(recorder, points: np.ndarray) -> float:
    return _rms(np.concatenate([recorder.column(c)[points] for c in DEFLECTIONS]))


def adaptation_metrics(recorder, run: RunParameters) -> dict:
    """How the FLS and the FLAEKF acted: :data:`ADAPTATION_NAMES` (None where one did not).

    The FLS's output set that fires most strongly at a point is recomputed from the recorded
    deflections (the controller's inputs) with ``run.Kn``, by the FMU's own rule base
    (:meth:`.TwoInputSystem.firing_strengths`); a tie goes to the set named first, and a
    non-finite deflection makes the shares NaN.

    Parameters
    ----------
    recorder : MemoryRecorder
        The recorded points (``controller.lambda``, ``estimator.alpha``, the deflections).
    run : RunParameters
        Whether the FLS acts and with which Kn, whether α adapts.

    Returns
    -------
    dict
        :data:`ADAPTATION_NAMES`: λ [-] and α [-] statistics, time shares in [0, 1].
    """
    found = dict.fromkeys(ADAPTATION_NAMES)
    if run.fls:
        from ...fmus.fuzzy_controller.vibration_fls import VIBRATION_SYSTEM
        lam = recorder.column(LAMBDA)
        inputs = [run.Kn * recorder.column(c) for c in DEFLECTIONS]
        strengths = VIBRATION_SYSTEM.firing_strengths(*inputs)
        strongest = np.argmax(np.stack(list(strengths.values())), axis=0)
        finite = np.isfinite(inputs[0]) & np.isfinite(inputs[1])
        found |= {"lambda_mean": float(np.mean(lam)), "lambda_min": float(np.min(lam)),
                  "lambda_max": float(np.max(lam)),
                  "lambda_above_band": float(np.mean(lam > LAMBDA_BAND[1]))}
        found |= {LAMBDA_SET_SHARES[term]: float(np.mean(np.where(finite, strongest == i, np.nan)))
                  for i, term in enumerate(strengths)}
    if run.fading:
        alpha = recorder.column(ALPHA)
        found |= {"alpha_mean": float(np.mean(alpha)), "alpha_min": float(np.min(alpha)),
                  "alpha_max": float(np.max(alpha))}
    return found


def compute_metrics(recorder, wall_time: float, run: RunParameters) -> dict:
    """The metrics of MODEL.md §6 (without ``status``, which the runner adds), and how the
    adaptive parts acted (:func:`adaptation_metrics`).

    ``residual_deflection`` is the RMS of δ₁ and δ₂ together over the last
    :data:`RESIDUAL_WINDOW` seconds of every side the run finished (the reference slowing
    into a corner: what is left of the vibration the side excited), ``hold_deflection`` over
    the points after the fourth corner (the reference at rest).

    Parameters
    ----------
    recorder : MemoryRecorder
        The recorded points.
    wall_time : float
        The run's wall time [s].
    run : RunParameters
        The parameters the metrics depend on (corner times, Kn, which parts adapt).

    Returns
    -------
    dict
        :data:`METRIC_NAMES`, in SI units.  A metric that cannot be computed (nothing
        recorded: the run failed before its first point; no side finished; no hold reached)
        is None or NaN.
    """
    if not len(recorder.table):
        return dict.fromkeys(METRIC_NAMES) | {"simulated_time": 0.0, "wall_time": wall_time}
    time = recorder.column("time")
    error = tracking_error(recorder)
    deflections = np.concatenate([recorder.column(c) for c in DEFLECTIONS])
    torques = np.concatenate([recorder.column(c) for c in TORQUES])
    angle_errors = np.concatenate([recorder.column(a) - recorder.column(b) for a, b in ANGLES])
    rate_errors = np.concatenate([recorder.column(a) - recorder.column(b) for a, b in RATES])
    simulated = float(time[-1] - time[0])
    return {
        "rms_tracking_error": _rms(error),
        "max_tracking_error": _max(error),
        "final_tracking_error": float(error[-1]),
        "rms_deflection": _rms(deflections),
        "max_deflection": _max(deflections),
        "residual_deflection": _deflection_rms(recorder, _side_ends(time, run)),
        "hold_deflection": _deflection_rms(recorder, time > run.corners()[-1] + _SAME_TIME),
        "rms_torque": _rms(torques),
        "max_torque": _max(torques),
        "rms_theta_estimation_error": _rms(angle_errors),
        "rms_omega_estimation_error": _rms(rate_errors),
        **adaptation_metrics(recorder, run),
        "simulated_time": simulated,
        "wall_time": wall_time,
        "real_time_factor": simulated / wall_time if wall_time > 0 else math.nan,
    }
