"""Numerical core of the ``FuzzyController`` FMU (no pythonfmu import): MODEL.md §4."""

from .control_law import (INPUT_NAMES, LAW_JACOBIAN_PD, LAW_JOINT_PID, OUTPUT_NAMES,
                          ControllerParameters, FuzzyController, lqr_gain)
from .vibration_fls import TABLE_II, VIBRATION_SYSTEM, VibrationFLS

__all__ = ["INPUT_NAMES", "LAW_JACOBIAN_PD", "LAW_JOINT_PID", "OUTPUT_NAMES",
           "ControllerParameters", "FuzzyController", "lqr_gain", "TABLE_II", "VIBRATION_SYSTEM",
           "VibrationFLS"]
