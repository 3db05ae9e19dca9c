"""Write the FMI Cross-Check pair ``<Model>_in.csv`` / ``<Model>_ref.csv``.

The reference is computed by the independent implementation of each case
(:mod:`tests.conformance.independent`), never by the code under test.  Regenerate every
pair (after a deliberate change of the model, in MODEL.md and the independent
implementation alike) with::

    python -m tests.conformance.reference

and review ``git diff fmus/*/*.csv``: no test ever writes these files.
"""

from __future__ import annotations

import numpy as np

from flexible_robot_cosim.orchestrator.packaging.fmu_build import FMU_SOURCES

from flexible_robot_cosim.orchestrator.checking.fmu_probes.instance import input_and_output_names

from .cases import CASES, ConformanceCase

#: Cross-check run: 0.8 s at the scenarios' 1 ms communication step (the square's case runs
#: its reference over a corner by an offset of its own).
STEP = 1e-3
STEPS = 800


def _write(path, header, columns):
    table = np.column_stack(columns)
    with open(path, "w", encoding="utf-8") as stream:
        stream.write(",".join(header) + "\n")
        for row in table:
            stream.write(",".join(repr(float(v)) for v in row) + "\n")


def cross_check_times():
    """The communication points of the cross-check run."""
    return np.arange(STEPS + 1) * STEP


def write_pair(case: ConformanceCase, fmu):
    """Compute the reference with the independent implementation and write both CSV files."""
    inputs, outputs = input_and_output_names(fmu)
    times = cross_check_times()
    table = case.make_inputs(times)
    _write(case.input_csv, ["time", *inputs], [times, table])
    _write(case.reference_csv, ["time", *outputs], [times, case.reference(times, table)])


if __name__ == "__main__":
    import tempfile
    from pathlib import Path

    from flexible_robot_cosim.orchestrator.packaging.fmu_build import build_fmu

    with tempfile.TemporaryDirectory() as folder:
        for case in CASES:
            fmu = build_fmu(FMU_SOURCES[case.model], Path(folder))
            write_pair(case, fmu)
            print(f"wrote {case.input_csv} and {case.reference_csv}")
