"""Elementary functions that round otherwise: another CPU's libraries, emulated.

numpy's SIMD paths (AVX-512, AVX2, the baseline) and glibc's FMA variants of ``sin``,
``exp`` and the rest differ from one another in the last ulp of some results, so the
same code gives slightly different numbers on another x86-64 CPU (so may its BLAS kernels,
which this does not emulate).  :func:`rounding_otherwise` makes the elementary functions
do so here: within it, each inexact result of the transcendental functions of numpy and of
``math`` is one ulp away from this machine's, up or down as a bit of the argument decides.
Like a real CPU it is deterministic (the same argument, the same result) and leaves exact
results alone (cos 0 = 1, sin 0 = 0); square roots and arithmetic stay as they are (IEEE 754
rounds them correctly everywhere).
"""

from __future__ import annotations

from contextlib import contextmanager
import math
import struct

import numpy as np
import pytest

#: The environment variable that, set to 1, makes every ``numerics`` test run within
#: :func:`rounding_otherwise` (tests/conftest.py; the second run of test_across_cpus.py).
ROUND_OTHERWISE = "COSIM_TESTS_ROUND_OTHERWISE"

NUMPY_FUNCTIONS = ("sin", "cos", "tan", "arctan2", "exp", "log", "sinh", "cosh")
MATH_FUNCTIONS = ("sin", "cos", "tan", "atan2", "acos", "exp", "log", "sinh", "cosh")

_BITS = struct.Struct("<q")
_DOUBLE = struct.Struct("<d")
_nextafter, _isfinite = math.nextafter, math.isfinite  # kept: not among the functions replaced


def _up(argument: float) -> bool:
    """Whether a result moves up: two mantissa bits of its argument, XOR-ed."""
    bits = _BITS.unpack(_DOUBLE.pack(argument))[0]
    return bool(((bits >> 17) ^ (bits >> 31)) & 1)


def _moved(value: float, argument: float) -> float:
    """``value`` one ulp up or down as ``argument`` decides; 0, ±1 and non-finite values stay."""
    if value == 0.0 or value == 1.0 or value == -1.0 or not _isfinite(value):
        return value
    return _nextafter(value, math.inf if _up(argument) else -math.inf)


def _moved_array(values, arguments):
    """:func:`_moved` of each element (real or complex; arguments broadcast to values)."""
    if np.iscomplexobj(values):
        return _moved_array(np.real(values), arguments) + 1j * _moved_array(np.imag(values),
                                                                             arguments)
    real = np.asarray(np.real(arguments), dtype=float)
    bits = np.array(real, ndmin=1).view(np.int64).reshape(real.shape)
    toward = np.where(((bits >> 17) ^ (bits >> 31)) & 1, np.inf, -np.inf)
    values = np.asarray(values, dtype=float)
    exact = (values == 0.0) | (np.abs(values) == 1.0) | ~np.isfinite(values)
    return np.where(exact, values, np.nextafter(values, np.broadcast_to(toward, values.shape)))[()]


def _math_otherwise(function):
    def rounded_otherwise(*args):
        return _moved(function(*args), float(args[0]))
    return rounded_otherwise


def _numpy_otherwise(function):
    def rounded_otherwise(*args, **kwargs):
        values = function(*args, **kwargs)
        if isinstance(values, np.float64):  # a scalar call: the fast path
            return np.float64(_moved(float(values), float(np.real(args[0]))))
        return _moved_array(values, args[0])
    return rounded_otherwise


@contextmanager
def rounding_otherwise():
    """Within the block, numpy's and math's transcendental functions round otherwise."""
    with pytest.MonkeyPatch.context() as patched:
        for module, names, otherwise in ((np, NUMPY_FUNCTIONS, _numpy_otherwise),
                                         (math, MATH_FUNCTIONS, _math_otherwise)):
            for name in names:
                patched.setattr(module, name, otherwise(getattr(module, name)))
        yield
