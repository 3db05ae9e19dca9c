"""Helpers for defining the project's scikit-fuzzy systems from triangular sets."""

import numpy as np
import skfuzzy as fuzz
from skfuzzy import control as ctrl


def triangular_variable(kind, label: str, low: float, high: float, samples: int, sets: dict):
    """A skfuzzy ``Antecedent`` or ``Consequent`` with triangular sets.

    Parameters
    ----------
    kind : type
        ``skfuzzy.control.Antecedent`` or ``skfuzzy.control.Consequent``.
    label : str
        The variable's name.
    low, high : float
        Its universe.
    samples : int
        Samples of the universe; every set's vertices are added to them, so the sampled
        triangles are exact.
    sets : dict
        ``{term: (a, b, c)}``: feet ``a``, ``c`` and peak ``b`` (``a == b`` or ``b == c``
        for a shoulder).
    """
    vertices = sorted({v for corners in sets.values() for v in corners})
    universe = np.union1d(np.linspace(low, high, samples), vertices)
    options = {"defuzzify_method": "centroid"} if kind is ctrl.Consequent else {}
    variable = kind(universe, label, **options)
    for term, corners in sets.items():
        variable[term] = fuzz.trimf(universe, list(corners))
    return variable
