"""The α system: the fast evaluation against scikit-fuzzy, and Table I's shape."""

import numpy as np
import pytest

from flexible_robot_cosim.fmus.estimator import FuzzyAlpha, alpha_system
from flexible_robot_cosim.fmus.estimator.fuzzy_alpha import LEVELS, TABLE_I

from ..fuzzy_inference.scikit_fuzzy import functions, sampled_sets, simulate


@pytest.mark.numerics
@pytest.mark.parametrize("alpha_max", [1.2, 1.5])
def test_fast_alpha_agrees_with_skfuzzy_control(alpha_max):
    """skfuzzy's aggregate sampled at Δ = (α_max − 1)/2400 misses the kinks between samples:
    an error of order Δ² ≤ 4.3e-8 in α; 1e-6 allowed (as the vibration FLS's test)."""
    fast = FuzzyAlpha(alpha_max)
    rng = np.random.default_rng(1)
    grid = [(a, b) for a in np.linspace(0, 1, 7) for b in np.linspace(0, 1, 7)]
    points = [*rng.uniform(0, 1, (250, 2)), *grid]
    for (mean_in, pz_in), expected in zip(points, simulate(alpha_system(alpha_max), points)):
        assert fast(mean_in, pz_in) == pytest.approx(expected, abs=1e-6)


@pytest.mark.numerics
@pytest.mark.parametrize("alpha_max", [1.2, 1.5, 1.0001, *np.random.default_rng(6).uniform(1, 11, 20)])
def test_the_sets_are_skfuzzys_sampled_triangles_exactly(alpha_max):
    """As skfuzzy's trimf samples them on the same universe, reduced as the FMU reduced
    them when it read a skfuzzy system: equal to the bit."""
    system = alpha_system(float(alpha_max))
    assert functions(system) == sampled_sets(system)


@pytest.mark.numerics
def test_corners_are_the_centroids_of_the_end_sets():
    fast = FuzzyAlpha(1.2)
    width = 0.2
    # Z = tri(1, 1, 1 + w/3): centroid 1 + w/9; L = tri(amax − w/3, amax, amax): amax − w/9.
    assert fast(0.0, 0.0) == pytest.approx(1.0 + width / 9, rel=1e-12)
    assert fast(1.0, 1.0) == pytest.approx(1.2 - width / 9, rel=1e-12)
    assert fast(1.0, 0.0) == pytest.approx(1.2 - width / 9, rel=1e-12)  # Table I: (Z, L) → L


@pytest.mark.numerics
@pytest.mark.parametrize("alpha_max", [1.2, 1.5])
def test_at_the_set_peaks_alpha_is_the_centroid_of_table_ones_conclusion(alpha_max):
    """At (peak, peak) exactly one rule fires, fully: α is its output set's centroid."""
    fast = FuzzyAlpha(alpha_max)
    w = alpha_max - 1.0
    centroid = {"Z": 1 + w / 9, "S": 1 + w / 3, "M": 1 + 2 * w / 3, "L": alpha_max - w / 9}
    for i, pz_level in enumerate(LEVELS):
        for j, mean_level in enumerate(LEVELS):
            expected = centroid[TABLE_I[pz_level][j]]
            assert fast(j / 3, i / 3) == pytest.approx(expected, rel=1e-12), (pz_level, mean_level)


def test_alpha_is_bounded_on_a_grid():
    fast = FuzzyAlpha(1.2)
    values = np.array([[fast(m, p) for m in np.linspace(0, 1, 41)] for p in np.linspace(0, 1, 41)])
    assert values.min() >= 1.0 and values.max() <= 1.2


def test_inputs_are_clipped_to_their_universe():
    fast = FuzzyAlpha(1.2)
    assert fast(-3.0, 7.0) == fast(0.0, 1.0)


def test_alpha_max_one_gives_exactly_one():
    assert FuzzyAlpha(1.0)(0.7, 0.2) == 1.0


def test_rule_base_is_table_one():
    """Table I (row P_z, column Mean), as printed in the paper; symmetric in its two inputs."""
    rules = alpha_system(1.2).rules
    assert [rules[(mean, "Z")] for mean in LEVELS] == ["Z", "S", "M", "L"]
    assert [rules[(mean, "S")] for mean in LEVELS] == ["S", "M", "L", "L"]
    assert all(rules[(mean, pz)] == rules[(pz, mean)] for mean in LEVELS for pz in LEVELS)
    assert sum(out == "L" for out in rules.values()) == 10 and len(rules) == 16
