"""The project's fuzzy systems rebuilt with scikit-fuzzy: the independent implementation.

:func:`control_system` makes a ``skfuzzy.control.ControlSystem`` of a
:class:`TwoInputSystem` with skfuzzy's own pieces (``trimf`` on the sampled universe,
``Antecedent``/``Consequent``, ``Rule`` with ``&``, centroid); :func:`simulate` evaluates
it with a ``ControlSystemSimulation``.
"""

from __future__ import annotations

import numpy as np
import skfuzzy as fuzz
from skfuzzy import control as ctrl


def _variable(kind, definition):
    corners = sorted({v for triangle in definition.sets.values() for v in triangle})
    universe = np.union1d(np.linspace(definition.low, definition.high, definition.samples),
                          corners)
    options = {"defuzzify_method": "centroid"} if kind is ctrl.Consequent else {}
    variable = kind(universe, definition.label, **options)
    for term, triangle in definition.sets.items():
        variable[term] = fuzz.trimf(universe, list(triangle))
    return variable


def control_system(system) -> ctrl.ControlSystem:
    """``system`` as a scikit-fuzzy ControlSystem (min AND, max accumulation, centroid)."""
    first = _variable(ctrl.Antecedent, system.first)
    second = _variable(ctrl.Antecedent, system.second)
    output = _variable(ctrl.Consequent, system.output)
    return ctrl.ControlSystem([ctrl.Rule(first[a] & second[b], output[out])
                               for (a, b), out in system.rules.items()])


def simulate(system, points) -> list[float]:
    """skfuzzy's crisp output of ``system`` at each ``(first, second)`` of ``points``."""
    simulation = ctrl.ControlSystemSimulation(control_system(system))
    found = []
    for first, second in points:
        simulation.input[system.first.label] = first
        simulation.input[system.second.label] = second
        simulation.compute()
        found.append(simulation.output[system.output.label])
    return found


def vertices(system) -> dict:
    """``{(variable, term): (xs, ys)}``: the vertices of skfuzzy's sampled sets of ``system``.

    skfuzzy interpolates linearly between the samples of a set, so its membership function
    is the polyline through the samples where the slope changes (and the two ends).
    """
    found = {}
    control = control_system(system)
    for variable in (*control.antecedents, *control.consequents):
        x = variable.universe
        for term, value in variable.terms.items():
            y = value.mf
            slopes = np.diff(y) / np.diff(x)
            tolerance = 1e-9 * max(1.0, float(np.abs(slopes).max()))
            keep = [0, *np.flatnonzero(np.abs(np.diff(slopes)) > tolerance) + 1, len(x) - 1]
            found[(variable.label, term)] = (tuple(float(x[i]) for i in keep),
                                             tuple(float(y[i]) for i in keep))
    return found
