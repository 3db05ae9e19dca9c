"""The vibration FLS: Table II's shape and agreement with scikit-fuzzy."""

import numpy as np
import pytest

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
