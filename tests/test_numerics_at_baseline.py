"""The numerical tests hold on a CPU with nothing above numpy's baseline, not only on this one.

numpy picks SIMD code paths at run time (on x86-64: the X86_V2 baseline, X86_V3 = AVX2,
X86_V4 = AVX-512), and they round transcendental functions differently in the last ulp, so
reference data written on one CPU is recomputed a little differently on another.  The tests
marked ``numerics`` (comparisons with stored data and between two implementations, each
tolerance from its method's error: tests/README.md) must hold on every x86-64 CPU numpy
supports.  Here they run again in a subprocess with ``NPY_DISABLE_CPU_FEATURES`` naming every
dispatch target this CPU has, so numpy runs as on a CPU with its baseline features only; the
FMUs of the clean room inherit the setting.  BLAS is left as it is (``OPENBLAS_CORETYPE``
untouched).
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent

try:  # numpy 2
    from numpy._core import _multiarray_umath as _cpu
except ImportError:  # numpy 1
    from numpy.core import _multiarray_umath as _cpu

#: The numerics tests of the suite when this was written: 12 cross-check runs and pairs,
#: 122 physics and control tests (a marker lost in a rewrite shows here).
NUMERICS_TESTS = 134


def dispatched_here() -> list[str]:
    """The dispatch targets numpy uses on this CPU (e.g. ``['X86_V3']`` on an AVX2 CPU)."""
    return [f for f in _cpu.__cpu_dispatch__ if _cpu.__cpu_features__.get(f)]


@pytest.mark.slow
def test_the_numerical_tests_pass_with_numpys_dispatch_switched_down_to_the_baseline():
    disabled = dispatched_here()
    if not disabled:
        pytest.skip(f"this CPU has no dispatch target above numpy's baseline "
                    f"{_cpu.__cpu_baseline__}: the suite already ran there")
    env = {**os.environ, "NPY_DISABLE_CPU_FEATURES": " ".join(disabled)}
    probe = "from tests.test_numerics_at_baseline import dispatched_here; print(*dispatched_here())"
    still = subprocess.run([sys.executable, "-c", probe], cwd=ROOT, env=env, capture_output=True,
                           text=True, check=True).stdout.split()
    assert still == [], f"NPY_DISABLE_CPU_FEATURES={' '.join(disabled)} left {still} on"
    run = subprocess.run([sys.executable, "-m", "pytest", "-m", "numerics", "-q", "-rfE",
                          "-p", "no:cacheprovider", str(ROOT / "tests")],
                         cwd=ROOT, env=env, capture_output=True, text=True, timeout=1800)
    assert run.returncode == 0, run.stdout[-20000:] + run.stderr[-5000:]
    summary = run.stdout.strip().splitlines()[-1]
    passed = re.search(r"(\d+) passed", summary)
    assert passed and int(passed.group(1)) >= NUMERICS_TESTS, summary
