"""The closed-form Mamdani evaluator against scikit-fuzzy and against itself."""

import random

import numpy as np
import pytest
import skfuzzy as fuzz
from skfuzzy import control as ctrl

from flexible_robot_cosim.fmus.shared.fuzzy_inference import PiecewiseLinear, TwoInputMamdani
from flexible_robot_cosim.fmus.shared.fuzzy_inference import mamdani


def test_piecewise_linear_keeps_the_vertices_and_interpolates_like_numpy():
    x = np.linspace(0.0, 2.0, 201)
    y = fuzz.trimf(x, [0.5, 1.0, 1.5])
    f = PiecewiseLinear.from_samples(x, y)
    assert f.xs == pytest.approx((0.0, 0.5, 1.0, 1.5, 2.0))
    for value in np.random.default_rng(0).uniform(-1.0, 3.0, 200):
        assert f(value) == pytest.approx(np.interp(value, x, y), abs=1e-14)


def test_partition_closed_form_equals_the_generic_breakpoint_integration():
    rng = random.Random(5)
    for _ in range(5000):
        a, b = rng.random(), rng.choice([rng.random(), 0.0, 1.0])
        if rng.random() < 0.2:
            b = a
        closed = mamdani._partition_integrals(a, b)
        generic = mamdani._two_clipped_lines(0.0, 1.0, a, -1.0, 1.0, -1.0, b, 1.0, 0.0, 1.0, 0.5)
        assert closed == pytest.approx(generic, abs=1e-15)


def _irregular_system():
    """Inputs with uneven sets; an output whose sets are NOT a partition (generic path)."""
    u = np.linspace(-1.0, 1.0, 401)
    y = np.union1d(np.linspace(0.0, 10.0, 4001), [1.0, 2.5, 4.0, 6.0, 7.5, 9.0])
    a, b, out = ctrl.Antecedent(u, "a"), ctrl.Antecedent(u, "b"), ctrl.Consequent(y, "out")
    a["neg"] = fuzz.trimf(u, [-1.0, -1.0, 0.2])
    a["pos"] = fuzz.trimf(u, [-0.4, 1.0, 1.0])
    b["low"] = fuzz.trimf(u, [-1.0, -1.0, 0.5])
    b["high"] = fuzz.trimf(u, [-0.5, 1.0, 1.0])
    out["small"] = fuzz.trimf(y, [0.0, 1.0, 4.0])
    out["mid"] = fuzz.trimf(y, [2.5, 4.0, 7.5])
    out["big"] = fuzz.trimf(y, [6.0, 9.0, 10.0])
    rules = [ctrl.Rule(a["neg"] & b["low"], out["small"]),
             ctrl.Rule(a["neg"] & b["high"], out["mid"]),
             ctrl.Rule(a["pos"] & b["low"], out["mid"]),
             ctrl.Rule(a["pos"] & b["high"], out["big"])]
    return ctrl.ControlSystem(rules)


def test_generic_path_agrees_with_skfuzzy_on_an_irregular_system():
    system = _irregular_system()
    fast = TwoInputMamdani(system, "a", "b", "out")
    assert not any(interval.partition for interval in fast._intervals)
    simulation = ctrl.ControlSystemSimulation(system)
    for a, b in np.random.default_rng(3).uniform(-1.0, 1.0, (200, 2)):
        simulation.input["a"], simulation.input["b"] = a, b
        simulation.compute()
        assert fast(a, b) == pytest.approx(simulation.output["out"], abs=1e-5)


def _simple(rule_factory, **consequent_options):
    u = np.linspace(0.0, 1.0, 11)
    a, b = ctrl.Antecedent(u, "a"), ctrl.Antecedent(u, "b")
    out = ctrl.Consequent(u, "out", **consequent_options)
    for variable in (a, b, out):
        variable["lo"] = fuzz.trimf(u, [0.0, 0.0, 1.0])
        variable["hi"] = fuzz.trimf(u, [0.0, 1.0, 1.0])
    return ctrl.ControlSystem([rule_factory(a, b, out)])


@pytest.mark.parametrize("factory, options, message", [
    (lambda a, b, out: ctrl.Rule(a["lo"] | b["lo"], out["lo"]), {}, "AND"),
    (lambda a, b, out: ctrl.Rule(a["lo"] & b["lo"], out["lo"] % 0.5), {}, "unweighted"),
    (lambda a, b, out: ctrl.Rule(a["lo"] & b["lo"], out["lo"]), {"defuzzify_method": "mom"},
     "centroid"),
])
def test_unsupported_systems_are_refused(factory, options, message):
    with pytest.raises(ValueError, match=message):
        TwoInputMamdani(_simple(factory, **options), "a", "b", "out")


def test_more_than_two_overlapping_output_terms_are_refused():
    u = np.linspace(0.0, 1.0, 11)
    a, b, out = ctrl.Antecedent(u, "a"), ctrl.Antecedent(u, "b"), ctrl.Consequent(u, "out")
    a["x"] = b["x"] = fuzz.trimf(u, [0.0, 0.5, 1.0])
    for label in ("p", "q", "r"):
        out[label] = fuzz.trimf(u, [0.0, 0.5, 1.0])
    system = ctrl.ControlSystem([ctrl.Rule(a["x"] & b["x"], out["p"])])
    with pytest.raises(ValueError, match="overlap"):
        TwoInputMamdani(system, "a", "b", "out")
