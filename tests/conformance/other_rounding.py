"""Elementary functions that round otherwise: another CPU, emulated.

numpy's SIMD paths (AVX-512, AVX2, the baseline) and glibc's FMA variants of ``sin``,
``exp`` and the rest differ from one another in the last ulp of some results; that is all
that changes when the same code runs on another x86-64 CPU.  :func:`rounding_otherwise`
makes it happen on this one: each result of the transcendental functions of numpy and of
``math`` moves by one ulp up or down, at random.  Square roots and arithmetic stay as
they are (IEEE 754 rounds them correctly on every CPU).
"""

from __future__ import annotations

from contextlib import contextmanager
import math

import numpy as np

NUMPY_FUNCTIONS = ("sin", "cos", "tan", "arctan2", "exp", "log", "sinh", "cosh")
MATH_FUNCTIONS = ("sin", "cos", "tan", "atan2", "acos", "exp", "log", "sinh", "cosh")


def _one_ulp_away(values, rng):
    """``values`` (real or complex, any shape) each moved one ulp up or down."""
    if np.iscomplexobj(values):
        return _one_ulp_away(np.real(values), rng) + 1j * _one_ulp_away(np.imag(values), rng)
    values = np.asarray(values, dtype=float)
    moved = np.nextafter(values, np.where(rng.random(values.shape) < 0.5, -np.inf, np.inf))
    return moved[()]


@contextmanager
def rounding_otherwise(monkeypatch, seed=0):
    """Within the block, numpy's and math's transcendental functions round otherwise.

    Parameters
    ----------
    monkeypatch : pytest.MonkeyPatch
        Undoes the replacement after the block (and after the test).
    seed : int
        Seed of the random directions.
    """
    rng = np.random.default_rng(seed)

    def otherwise(function):
        return lambda *args, **kwargs: _one_ulp_away(function(*args, **kwargs), rng)

    with monkeypatch.context() as patched:
        for module, names in ((np, NUMPY_FUNCTIONS), (math, MATH_FUNCTIONS)):
            for name in names:
                patched.setattr(module, name, otherwise(getattr(module, name)))
        yield
