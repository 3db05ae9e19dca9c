"""The project's fuzzy systems rebuilt with scikit-fuzzy: the independent implementation.

:func:`control_system` makes a ``skfuzzy.control.ControlSystem`` of a
:class:`TwoInputSystem` with skfuzzy's own pieces (``trimf`` on the sampled universe,
``Antecedent``/``Consequent``, ``Rule`` with ``&``, centroid); :func:`simulate` evaluates
it with a ``ControlSystemSimulation``; :func:`sampled_sets` reads its sampled sets back.
"""

from __future__ import annotations

import numpy as np
import skfuzzy as fuzz
from skfuzzy import control as ctrl

from flexible_robot_cosim.fmus.shared.fuzzy_inference import PiecewiseLinear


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


def sampled_sets(system) -> dict:
    """``{(variable, term): PiecewiseLinear}`` of skfuzzy's own samples of each set of
    ``system`` (its universe, ``trimf``), reduced to their vertices as the FMUs did when
    they read their systems from skfuzzy."""
    control = control_system(system)
    return {(variable.label, term): PiecewiseLinear.from_samples(variable.universe, value.mf)
            for variable in (*control.antecedents, *control.consequents)
            for term, value in variable.terms.items()}


def functions(system) -> dict:
    """``{(variable, term): PiecewiseLinear}`` of ``system`` as the FMUs evaluate it."""
    return {(variable.label, term): function
            for variable in (system.first, system.second, system.output)
            for term, function in variable.functions().items()}
