"""Two-input Mamdani systems: defined as plain data, evaluated exactly and fast (no pythonfmu).

A :class:`TwoInputSystem` holds the triangular sets (:class:`TriangularVariable`) and the
rule table; :class:`TwoInputMamdani` evaluates its min/max/centroid inference in closed
form, about a thousand times faster than a scikit-fuzzy ``ControlSystemSimulation`` step
(which the tests use as an independent implementation, with the same sampled membership
functions).  Nothing here imports scikit-fuzzy: this package needs numpy only.
"""

from .definitions import TriangularVariable, TwoInputSystem
from .mamdani import PiecewiseLinear, TwoInputMamdani

__all__ = ["PiecewiseLinear", "TriangularVariable", "TwoInputMamdani", "TwoInputSystem"]
