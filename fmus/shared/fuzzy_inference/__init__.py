"""Fast, exact evaluation of the project's scikit-fuzzy Mamdani systems (no pythonfmu).

The systems are *defined* with ``skfuzzy.control`` (membership functions and rule base are
the single source of truth); :class:`TwoInputMamdani` reads them from the ControlSystem and
evaluates min/max/centroid inference in closed form, about a thousand times faster than a
``ControlSystemSimulation`` step.
"""

from .definitions import triangular_variable
from .mamdani import PiecewiseLinear, TwoInputMamdani

__all__ = ["PiecewiseLinear", "TwoInputMamdani", "triangular_variable"]
