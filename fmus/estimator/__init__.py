"""Numerical core of the ``Estimator`` FMU (no pythonfmu import): MODEL.md §3."""

from .fuzzy_alpha import FuzzyAlpha, alpha_system
from .kalman import (MODE_EKF, MODE_FLAEKF, MODE_NONE, OUTPUT_NAMES, FilterParameters,
                     PriorEstimate, StateEstimator)

__all__ = ["FuzzyAlpha", "alpha_system", "MODE_EKF", "MODE_FLAEKF", "MODE_NONE",
           "OUTPUT_NAMES", "FilterParameters", "PriorEstimate", "StateEstimator"]
