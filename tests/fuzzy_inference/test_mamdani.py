"""The closed-form Mamdani evaluator against scikit-fuzzy and against itself."""

import random

import numpy as np
import pytest
import skfuzzy as fuzz

from flexible_robot_cosim.fmus.shared.fuzzy_inference import (TriangularVariable, TwoInputMamdani,
                                                              TwoInputSystem)
from flexible_robot_cosim.fmus.shared.fuzzy_inference import definitions, mamdani

from .scikit_fuzzy import functions, sampled_sets, simulate


@pytest.mark.numerics
def test_a_triangle_is_skfuzzys_trimf_sampled_and_interpolated():
    variable = TriangularVariable("x", 0.0, 2.0, 201, {"t": (0.5, 1.0, 1.5), "s": (0.0, 0.0, 0.7)})
    functions = variable.functions()
    assert functions["t"].xs == (0.0, 0.5, 1.0, 1.5, 2.0)
    assert functions["t"].ys == (0.0, 0.0, 1.0, 0.0, 0.0)
    x = np.union1d(np.linspace(0.0, 2.0, 201), [0.0, 0.5, 0.7, 1.0, 1.5])
    for term, triangle in variable.sets.items():
        samples = fuzz.trimf(x, list(triangle))
        for value in np.random.default_rng(0).uniform(-1.0, 3.0, 200):
            assert functions[term](value) == pytest.approx(np.interp(value, x, samples), abs=1e-14)


@pytest.mark.numerics
def test_partition_closed_form_equals_the_generic_breakpoint_integration():
    rng = random.Random(5)
    for _ in range(5000):
        a, b = rng.random(), rng.choice([rng.random(), 0.0, 1.0])
        if rng.random() < 0.2:
            b = a
        closed = mamdani._partition_integrals(a, b)
        generic = mamdani._two_clipped_lines(0.0, 1.0, a, -1.0, 1.0, -1.0, b, 1.0, 0.0, 1.0, 0.5)
        # Both integrate the same linear pieces exactly, in Python floats (the same on every
        # CPU): they differ by the rounding of a dozen operations on values <= 1, 4.5 ulps.
        assert closed == pytest.approx(generic, abs=1e-15)


#: Inputs with uneven sets; an output whose sets are NOT a partition (the generic path).
IRREGULAR = TwoInputSystem(
    TriangularVariable("a", -1.0, 1.0, 401, {"neg": (-1.0, -1.0, 0.2), "pos": (-0.4, 1.0, 1.0)}),
    TriangularVariable("b", -1.0, 1.0, 401, {"low": (-1.0, -1.0, 0.5), "high": (-0.5, 1.0, 1.0)}),
    TriangularVariable("out", 0.0, 10.0, 4001, {"small": (0.0, 1.0, 4.0), "mid": (2.5, 4.0, 7.5),
                                               "big": (6.0, 9.0, 10.0)}),
    {("neg", "low"): "small", ("neg", "high"): "mid", ("pos", "low"): "mid",
     ("pos", "high"): "big"})


@pytest.mark.numerics
def test_the_sets_are_skfuzzys_sampled_triangles_exactly():
    assert functions(IRREGULAR) == sampled_sets(IRREGULAR)


@pytest.mark.numerics
def test_triangle_samples_are_skfuzzys_trimf_to_the_bit():
    rng = np.random.default_rng(8)
    for _ in range(300):
        low, high = np.sort(rng.uniform(-10.0, 10.0, 2))
        a, b, c = np.sort(rng.uniform(low, high, 3))
        a, b, c = rng.choice([(a, b, c), (low, low, c), (a, high, high), (a, a, c), (a, c, c)])
        x = np.union1d(np.linspace(low, high, int(rng.integers(2, 500))), [a, b, c])
        assert np.array_equal(definitions._triangle_samples(x, float(a), float(b), float(c)),
                              fuzz.trimf(x, [a, b, c]))


@pytest.mark.numerics
def test_generic_path_agrees_with_skfuzzy_on_an_irregular_system():
    """skfuzzy's aggregate sampled at Δ = 10/4000 misses the kinks between samples: an error
    of order Δ² = 6e-6 (measured: 1.5e-6); 1e-5 allowed."""
    fast = TwoInputMamdani(IRREGULAR)
    assert not any(interval.partition for interval in fast._intervals)
    points = np.random.default_rng(3).uniform(-1.0, 1.0, (200, 2))
    for (a, b), expected in zip(points, simulate(IRREGULAR, points)):
        assert fast(a, b) == pytest.approx(expected, abs=1e-5)


def test_a_rule_without_any_firing_input_raises_and_nan_propagates():
    sparse = TwoInputSystem(IRREGULAR.first, IRREGULAR.second, IRREGULAR.output,
                            {("neg", "low"): "small"})
    fast = TwoInputMamdani(sparse)
    assert fast(-1.0, -1.0) == pytest.approx(5.0 / 3.0)  # small alone: (0 + 1 + 4) / 3
    with pytest.raises(ValueError, match="no rule fires"):
        fast(1.0, 1.0)
    assert np.isnan(fast(float("nan"), 0.0))


@pytest.mark.parametrize("sets, message", [
    ({"x": (0.5, 0.2, 0.9)}, "not a triangle"),
    ({"x": (0.3, 0.3, 0.3)}, "not a triangle"),
])
def test_sets_that_are_not_triangles_are_refused(sets, message):
    with pytest.raises(ValueError, match=message):
        TriangularVariable("v", 0.0, 1.0, 11, sets)


def test_an_empty_universe_is_refused():
    with pytest.raises(ValueError, match="empty"):
        TriangularVariable("v", 1.0, 1.0, 11, {"x": (0.0, 0.5, 1.0)})


def test_a_rule_naming_an_unknown_set_is_refused():
    with pytest.raises(ValueError, match="b has no set 'medium'"):
        TwoInputSystem(IRREGULAR.first, IRREGULAR.second, IRREGULAR.output,
                       {("neg", "medium"): "small"})


def test_more_than_two_overlapping_output_sets_are_refused():
    same = {label: (0.0, 0.5, 1.0) for label in ("p", "q", "r")}
    x = TriangularVariable("x", 0.0, 1.0, 11, {"x": (0.0, 0.5, 1.0)})
    system = TwoInputSystem(x, x, TriangularVariable("out", 0.0, 1.0, 11, same),
                            {("x", "x"): "p"})
    with pytest.raises(ValueError, match="overlap"):
        TwoInputMamdani(system)
