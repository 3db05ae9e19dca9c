"""The vibration FLS: Table II's shape and agreement with scikit-fuzzy."""

import numpy as np
import pytest
from scipy.integrate import trapezoid

from flexible_robot_cosim.fmus.fuzzy_controller import VIBRATION_SYSTEM, VibrationFLS

from ..fuzzy_inference.scikit_fuzzy import functions, sampled_sets, simulate


@pytest.fixture(scope="module")
def fls():
    return VibrationFLS()


@pytest.mark.numerics
def test_lambda_at_zero_deflection_is_one_sixth(fls):
    assert fls(0.0, 0.0) == pytest.approx(1.0 / 6.0, rel=1e-14)


def test_lambda_is_symmetric_in_signs_and_in_swapping(fls):
    for d1, d2 in np.random.default_rng(2).uniform(-6.0, 6.0, (200, 2)):
        value = fls(d1, d2)
        for other in (fls(-d1, d2), fls(d1, -d2), fls(-d1, -d2), fls(d2, d1)):
            assert other == pytest.approx(value, abs=1e-13)


def test_lambda_never_decreases_with_deflection_along_the_axes(fls):
    grid = np.linspace(0.0, 5.0, 501)
    for values in ([fls(d, 0.0) for d in grid], [fls(0.0, d) for d in grid]):
        assert np.all(np.diff(values) >= -1e-14)
    assert fls(5.0, 5.0) == pytest.approx(1.0 - 1.0 / 6.0)  # PMAX alone: its centroid


@pytest.mark.numerics
def test_fast_lambda_agrees_with_skfuzzy_control(fls):
    """skfuzzy aggregates the clipped output sets at its universe's samples (Δ = 1/2400) and
    so cuts every kink of the aggregate that lies between two samples: an error of order
    Δ² = 1.7e-7 in λ (measured: 1e-7); 1e-6 allowed."""
    points = [*np.random.default_rng(4).uniform(-5.0, 5.0, (250, 2)),
              *[(a, b) for a in (-5, -2.5, 0, 2.5, 5) for b in (-5, -2.5, 0, 2.5, 5)]]
    for (d1, d2), expected in zip(points, simulate(VIBRATION_SYSTEM, points)):
        assert fls(d1, d2) == pytest.approx(expected, abs=1e-6)


@pytest.mark.numerics
def test_the_sets_are_skfuzzys_sampled_triangles_exactly():
    assert functions(VIBRATION_SYSTEM) == sampled_sets(VIBRATION_SYSTEM)


def test_inputs_beyond_the_universe_are_clipped(fls):
    assert fls(40.0, -9.0) == fls(5.0, -5.0)


def test_rule_table_is_table_two():
    """Table II as printed (row δ₁, column δ₂: N, ZERO, P)."""
    printed = {"N": ("PMAX", "PM", "PMAX"), "ZERO": ("PM", "ZERO", "PM"),
               "P": ("PMAX", "PM", "PMAX")}
    assert VIBRATION_SYSTEM.rules == {(d1, d2): out for d1, row in printed.items()
                                      for d2, out in zip(("N", "ZERO", "P"), row)}


def test_firing_strengths_by_hand():
    """At Kn·δ = (-1, 2): N 0.2, ZERO 0.6 on δ₁; ZERO 0.2, P 0.4 on δ₂, so ZERO fires at
    min(0.6, 0.2), PM at max(min(0.2, 0.2), min(0.6, 0.4)), PMAX at min(0.2, 0.4); inputs
    beyond the universe are clipped to it."""
    strengths = VIBRATION_SYSTEM.firing_strengths([-1.0, 0.0, 7.0, -5.0], [2.0, 0.0, 0.1, 5.0])
    assert list(strengths) == ["ZERO", "PM", "PMAX"]
    expected = {"ZERO": (0.2, 1.0, 0.0, 0.0), "PM": (0.4, 0.0, 0.96, 0.0),
                "PMAX": (0.2, 0.0, 0.02, 1.0)}
    for term, values in expected.items():
        np.testing.assert_allclose(strengths[term], values, rtol=1e-12, atol=1e-15)


def test_firing_strengths_clip_the_output_sets_into_the_fls_lambda(fls):
    """The aggregate max_j min(c_j, MF_j(λ)), integrated by the trapezoid rule on a grid of
    step 5e-6, has the centroid the FLS computes in closed form: the rule's error, of order
    step² at the aggregate's kinks, is far below the 1e-8 allowed."""
    grid = np.linspace(0.0, 1.0, 200_001)
    sets = {"ZERO": (0.0, 0.0, 0.5), "PM": (0.0, 0.5, 1.0), "PMAX": (0.5, 1.0, 1.0)}
    shapes = {t: np.interp(grid, (a, b, c), (1.0 if a == b else 0.0, 1.0, 1.0 if b == c else 0.0))
              for t, (a, b, c) in sets.items()}
    points = np.random.default_rng(7).uniform(-5.0, 5.0, (40, 2))
    strengths = VIBRATION_SYSTEM.firing_strengths(points[:, 0], points[:, 1])
    for i, (d1, d2) in enumerate(points):
        aggregate = np.max([np.minimum(strengths[t][i], shapes[t]) for t in sets], axis=0)
        centroid = trapezoid(grid * aggregate, grid) / trapezoid(aggregate, grid)
        assert centroid == pytest.approx(fls(d1, d2), abs=1e-8)
