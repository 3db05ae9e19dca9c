"""The suite's long forms: every test marked ``long_form`` run again at its full length.

``make test`` proves each of these properties with the shortest run that proves it (3 s of
a scenario, 10,000 filter steps); this runs the same tests, the same code, at the length
they had before the suite was cut to its ten minutes (``tests/long_forms.py``):

=========================================================  =============  ==============
test                                                       suite          long form
=========================================================  =============  ==============
ecos program, self-contained SSP = lean, fls-lqg-flaekf,   3 s            42 s
FMI 2.0 (byte-equal CSVs); FMI 3.0, and the baseline         (not run)      42 s
ecos program with proxyfmu sources, FMI 3.0                 (not run)      0.5 s
ecospy: the SSP against our master (Jacobi), 2 scenarios    3 s            42 s
× 2 FMI versions
libcosim: the SSP against our master (Jacobi), 2 scenarios  3 s            42 s
FMI 3.0 package bit-identical to FMI 2.0, 2 scenarios       3 s            42 s
the filter covariance stays symmetric positive definite     10,000 steps   100,000 steps
``cosim run all`` (six scenarios): each completes, FLS       3 s            42 s
tracks better than the baseline, the claims' summary
one scenario rounded otherwise: metrics by rounding only    3 s            42 s
(and, in full, the README table's digits unchanged)
=========================================================  =============  ==============

    python benchmarks/long_forms.py [--workers 2] [--json]

Runs ``pytest -m long_form -n WORKERS`` with ``COSIM_TESTS_LONG_FORMS=1``; prints each
test's outcome and time and exits with pytest's code (13 tests, 5.4 minutes on 2 cores on
2026-12-18).
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path
import subprocess
import sys
import tempfile
import time
from xml.etree import ElementTree

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from tests.long_forms import LONG_FORMS  # noqa: E402


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--workers", type=int, default=2, help="pytest-xdist workers (2)")
    parser.add_argument("--json", action="store_true", help="print the results as JSON")
    args = parser.parse_args(argv)
    if args.workers < 1:
        parser.error(f"--workers {args.workers}: must be >= 1")
    with tempfile.TemporaryDirectory(prefix="long_forms_") as folder:
        report = Path(folder) / "junit.xml"
        started = time.perf_counter()
        done = subprocess.run([sys.executable, "-m", "pytest", "-m", "long_form", "-n",
                               str(args.workers), "-q", "-p", "no:cacheprovider",
                               f"--junitxml={report}", str(ROOT / "tests")],
                              cwd=ROOT, env={**os.environ, LONG_FORMS: "1"},
                              capture_output=True, text=True)
        wall = time.perf_counter() - started
        cases = ElementTree.parse(report).getroot().iter("testcase") if report.exists() else []
        results = [{"test": f"{case.get('classname')}::{case.get('name')}",
                    "seconds": round(float(case.get("time")), 1),
                    "outcome": ("failed" if case.find("failure") is not None
                                or case.find("error") is not None else
                                "skipped" if case.find("skipped") is not None else "passed")}
                   for case in cases]
    if args.json:
        print(json.dumps({"wall_seconds": round(wall, 1), "exit": done.returncode,
                          "tests": results}, indent=1))
    else:
        for result in results:
            print(f"{result['outcome']:8} {result['seconds']:7.1f} s  {result['test']}")
        print(f"{len(results)} long forms in {wall:.0f} s, pytest exit {done.returncode}")
        if done.returncode != 0:
            print(done.stdout[-5000:], done.stderr[-3000:], sep="\n")
    return done.returncode


if __name__ == "__main__":
    sys.exit(main())
