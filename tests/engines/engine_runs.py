"""Driving our FMUs and SSP with independent engines (libcosim, ecos) and with our own master.

Both engines run a Jacobi fixed-step algorithm.  They buffer input values until the next
step and sample outputs after it, so a single FMU is compared with the same FMU driven
through fmpy in that order (set inputs, step, read).  A whole-system run is compared with
our master in Jacobi mode at the same step.

Tolerance: 1e-12 relative for a single FMU.  The engines do their own time arithmetic
(libcosim in integer nanoseconds, ecos accumulating seconds), so the ``t`` and ``h`` an FMU
receives can differ from our ``k·h`` in the last bit: the square's position at t and the
plant's RK4 step then differ by an ulp or two.
"""

from __future__ import annotations

from pathlib import Path
import tempfile

import numpy as np

from flexible_robot_cosim.orchestrator.master.scenario import component_parameters
from flexible_robot_cosim.orchestrator.ssp_io.package import list_scenarios
from flexible_robot_cosim.orchestrator.ssp_io.package import extract_ssp
from flexible_robot_cosim.orchestrator.ssp_io.system_structure import read_ssd
from flexible_robot_cosim.orchestrator.checking.fmu_probes.driving import read_csv
from flexible_robot_cosim.orchestrator.checking.fmu_probes.instance import open_instance
from tests.long_forms import short_or_long

STEP = 1e-3
STEP_NS = 1_000_000
#: Simulated seconds of a whole-system comparison: 3 s in the suite, the full 42 s in the
#: long form (``make bench``).  Both engines and our master are driven by the same FMUs from
#: the first step, so the comparison's tolerance holds from the start; the long form shows
#: the last-bit time differences stay bounded over the whole square.
SYSTEM_STOP_TIME = short_or_long(3.0, 42.0)

#: Recorded variables compared between engines: plant states and tip (no feedthrough),
#: and the feedthrough outputs of the estimator and the controller.
SYSTEM_VARIABLES = ["plant.x_tip", "plant.y_tip", "plant.theta1", "plant.theta2", "plant.q1",
                    "plant.q2", "plant.delta1", "plant.delta2", "estimator.theta1_hat",
                    "estimator.dtheta2_hat", "estimator.alpha", "controller.tau1",
                    "controller.tau2", "controller.lambda", "trajectory.x_ref"]


def cross_check_table(case):
    """(input names, input rows, output names) of a case's cross-check pair."""
    input_header, inputs = read_csv(case.input_csv)
    output_header, _ = read_csv(case.reference_csv)
    return input_header[1:], inputs[:, 1:], output_header[1:]


def fmpy_set_step_read(fmu, case, steps):
    """The FMU through fmpy: set inputs(tₖ), step, read the outputs, for ``steps`` steps."""
    input_names, inputs, output_names = cross_check_table(case)
    rows = []
    with open_instance(fmu, "expected") as instance:
        instance.initialize(case.start_values)
        for k in range(steps):
            if input_names:
                instance.set(dict(zip(input_names, inputs[k])))
            instance.slave.doStep(k * STEP, STEP)
            rows.append(instance.get(output_names))
    return np.array(rows)


def scenario_parameters(package, scenario_id) -> dict:
    """``{"instance.parameter": value}``: the SSD's bindings then the scenario's, as our master."""
    scenario = next(s for s in list_scenarios(package) if s.id == scenario_id)
    with tempfile.TemporaryDirectory() as folder:
        structure = read_ssd(extract_ssp(package, Path(folder)))
    per_instance = component_parameters(structure, scenario, {})
    return {f"{i}.{p}": v for i, values in per_instance.items() for p, v in values.items()}


def align(times, values, our_times, ours):
    """Our values at the engine's sample times (exact time match required)."""
    index = np.searchsorted(our_times, np.asarray(times) - 1e-12)
    assert np.all(index < len(our_times)) and np.allclose(our_times[index], times, atol=1e-12)
    return ours[index], np.asarray(values)
