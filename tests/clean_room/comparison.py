"""How a cross-check run is compared with its reference, and why to that tolerance.

A cross-check run is 800 communication steps of one FMU's discrete-time map (the plant's
RK4 step of 1 ms with the torque held, the filter's RK4 prediction and update, a memoryless
control law, the square).  The reference ``<Model>_ref.csv`` is the same map computed by
the independent implementation (``tests/conformance/independent``), which evaluates it by
other means: the mass matrix and the velocity terms by 40-point Gauss-Legendre quadrature
of the kinematics (exact for these entire functions to well below rounding), the filter's
Jacobian by complex-step differentiation (error h² = 1e-60), the fuzzy centroids by
Simpson's rule on linear pieces (exact), the LQR gain from the Hamiltonian's eigenvectors
(backward stable).  So the two differ by rounding only, and so do two runs of one
implementation on two CPUs (numpy's SIMD code paths round its transcendental functions
differently in the last ulp: AVX-512 against AVX2 against the baseline).

Rounding: about one ulp per step of each signal, accumulated over N = 800 steps, i.e.
N·ε = 1.8e-13 of the signal's scale.  Measured: at most 1.2e-14 between the FMU and the
independent implementation, 6.3e-15 between the reference as written on an AVX-512 CPU and
recomputed on an AVX2 one, 0 between AVX2 and the baseline paths.

What the check exists to see is a different map, and the smallest such difference is the
integrator's: the truncation error of RK4 at 1 ms, which the FMU's ``substeps = 2`` (two
RK4 steps of 0.5 ms) shows: it moves the plant's q̇₂ by 2.2e-8 of its scale, q₂ by 8.3e-9,
the slow angles less (θ₁ by 3.5e-11).

The tolerance, 1e-10 of each column's largest magnitude, lies between the two: 500 times
the rounding estimate, and q̇₂'s truncation error is 200 times the tolerance (a test shows
the check refuses the FMU with ``substeps = 2``).  It is scaled per column (not per
element) because every signal crosses zero somewhere, where a relative difference of two
roundings means nothing: at ``[553, 7]`` of the plant's reference q̇₂ passes -0.0144 on a
scale of 4.3, and a rounding difference of 3e-15 (3.4 ulps of the scale) is 2e-13 of it.
"""

from __future__ import annotations

import numpy as np

#: Allowed difference, relative to each column's largest magnitude (see the module's text).
CROSS_CHECK_TOLERANCE = 1e-10


def assert_close_to_scale(actual, desired, names, rel=CROSS_CHECK_TOLERANCE):
    """Every column of ``actual`` within ``rel`` × that column's largest ``|desired|``.

    Parameters
    ----------
    actual, desired : array_like, shape (n, m)
        The rows of two runs; ``desired`` is the reference.
    names : sequence of str
        The ``m`` column names, for the message.
    rel : float
        The allowed difference relative to each column's scale; a column that is zero
        throughout (the square's x velocity in its first 0.8 s) must be zero.

    Raises
    ------
    AssertionError
        Naming each column outside its tolerance, its worst row and values.
    """
    actual, desired = np.asarray(actual, dtype=float), np.asarray(desired, dtype=float)
    assert actual.shape == desired.shape, (actual.shape, desired.shape)
    assert np.isfinite(desired).all(), "a reference must be finite"
    scale = np.abs(desired).max(axis=0)
    difference = np.abs(actual - desired)
    worst = np.argmax(difference, axis=0)
    outside = [f"{name}: row {row}, {float(actual[row, j])!r} against {float(desired[row, j])!r} "
               f"({difference[row, j] / scale[j] if scale[j] else np.inf:.2g} of its scale "
               f"{scale[j]:.3g})"
               for j, (name, row) in enumerate(zip(names, worst, strict=True))
               if not difference[row, j] <= rel * scale[j]]
    assert not outside, (f"outside {rel:g} of each column's scale:\n  " + "\n  ".join(outside))
