"""The numbers hold on another x86-64 CPU, not only on the one that wrote the references.

Another CPU computes the same code a little differently in two ways: numpy picks other
SIMD code paths at run time (on x86-64 the X86_V2 baseline, X86_V3 = AVX2, X86_V4 =
AVX-512), and glibc other variants of ``sin``, ``exp`` and the rest (FMA or not); both
round some elementary-function results otherwise in the last ulp.  The tests marked
``numerics`` (comparisons with stored data and between two implementations, each to a
tolerance from its method's error: tests/README.md) must hold whatever the CPU.  Here they
run again in a subprocess with ``NPY_DISABLE_CPU_FEATURES`` naming every dispatch target
this CPU has (numpy as on a CPU with its baseline features only; the clean room's FMUs
inherit it) and with every elementary function rounded otherwise (tests/other_rounding.py),
because on some CPUs, this AVX2 one among them, numpy's baseline paths give the same bits
as its AVX2 ones for every function the project uses.  BLAS is left as it is
(``OPENBLAS_CORETYPE`` untouched).  And a whole scenario, rounded otherwise, keeps the
README's numbers.
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from flexible_robot_cosim.orchestrator.master.scenario import run_scenario

from .long_forms import SCENARIO_STOP_TIME, long_form
from .other_rounding import ROUND_OTHERWISE, rounding_otherwise
from .shared_artefacts import SHARED, shared_root

ROOT = Path(__file__).resolve().parent.parent

try:  # numpy 2
    from numpy._core import _multiarray_umath as _cpu
except ImportError:  # numpy 1
    from numpy.core import _multiarray_umath as _cpu


def dispatched_here() -> list[str]:
    """The dispatch targets numpy uses on this CPU (e.g. ``['X86_V3']`` on an AVX2 CPU)."""
    return [f for f in _cpu.__cpu_dispatch__ if _cpu.__cpu_features__.get(f)]


def _pytest(*arguments, files, env=None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "pytest", "-m", "numerics", "-q",
                           "-p", "no:cacheprovider", *arguments, *map(str, files)],
                          cwd=ROOT, env=env, capture_output=True, text=True, timeout=1800)


def _numerics_files(session) -> list[Path]:
    """The test files that hold a ``numerics`` test, from this run's own collection (the
    child collects only these: the whole suite's collection takes 10 s); the whole suite
    where this run selected none of them (this test run alone)."""
    return sorted({Path(item.path) for item in session.items
                   if item.get_closest_marker("numerics")}) or [ROOT / "tests"]


@pytest.mark.slow
def test_the_numerical_tests_pass_at_numpys_baseline_with_elementary_functions_rounded_otherwise(
        build_dir, clean_room, tmp_path_factory, request):
    disabled = dispatched_here()
    # the child run takes this run's FMUs and clean room instead of making its own
    env = {**os.environ, "NPY_DISABLE_CPU_FEATURES": " ".join(disabled), ROUND_OTHERWISE: "1",
           SHARED: str(shared_root(tmp_path_factory))}
    probe = "from tests.test_across_cpus import dispatched_here; print(*dispatched_here())"
    still = subprocess.run([sys.executable, "-c", probe], cwd=ROOT, env=env, capture_output=True,
                           text=True, check=True).stdout.split()
    assert still == [], f"NPY_DISABLE_CPU_FEATURES={' '.join(disabled)} left {still} on"
    run = _pytest("-rfE", files=_numerics_files(request.session), env=env)
    assert run.returncode == 0, run.stdout[-20000:] + run.stderr[-5000:]
    # every numerics test ran and passed: none skipped, failed or in error (one collection)
    summary = run.stdout.strip().splitlines()[-1]
    assert re.fullmatch(r"[1-9]\d* passed, \d+ deselected(, \d+ warnings?)? in .*", summary), \
        summary


#: The README's table: the metrics it shows, to the digits it shows.
TABLE = {"rms_tracking_error": 3, "max_tracking_error": 3, "rms_deflection": 3}


@long_form
@pytest.mark.slow
def test_a_scenario_rounded_otherwise_keeps_the_readmes_numbers(ssp_package, full_runs, tmp_path):
    """fls-lqg-flaekf (every FMU at work): its results.csv moves, its metrics by rounding
    only (42,000 steps of rounding in full, N·ε = 9e-12 relative: 1e-9 allowed), in full
    (the long form) the README table's digits not at all.  Here: the run's ``cosim run all``
    (``full_runs``), 3 s in the suite."""
    here = json.loads((full_runs / "fls-lqg-flaekf" / "metrics.json").read_text())
    with rounding_otherwise():
        there = run_scenario(ssp_package, "fls-lqg-flaekf", tmp_path / "there",
                             stop_time=SCENARIO_STOP_TIME, progress=False)
    assert (full_runs / "fls-lqg-flaekf" / "results.csv").read_bytes() \
        != (tmp_path / "there" / "fls-lqg-flaekf" / "results.csv").read_bytes()
    for name, digits in TABLE.items():
        mine, theirs = here[name], there.metrics[name]
        assert abs(theirs - mine) <= 1e-9 * abs(mine), (name, mine, theirs)
        if SCENARIO_STOP_TIME == 42.0:  # the README's table is of the full runs
            assert round(theirs, digits) == round(mine, digits), (name, mine, theirs)
