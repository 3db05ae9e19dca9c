"""Numerical core of the ``SquareTrajectory`` FMU (no pythonfmu import): MODEL.md §2."""

from .square import OUTPUT_NAMES, SquareParameters, SquarePath

__all__ = ["OUTPUT_NAMES", "SquareParameters", "SquarePath"]
