"""Cost of one 1 ms communication step of the FlexibleRobot plant.

Through fmpy: set the two torques, ``doStep``, get all 17 outputs in one ``getReal``.
Core alone: ``FlexibleRobotPlant.step`` plus reading its outputs. Target: ≤ 40 µs through
fmpy on the project's 2-core machine.

    python benchmarks/plant_step.py [--steps N] [--fmu build/fmus/FlexibleRobot.fmu]
"""

from __future__ import annotations

import argparse
from pathlib import Path
import statistics
import tempfile
import time

import fmpy
from fmpy.fmi2 import FMU2Slave

from flexible_robot import FlexibleRobotPlant, OUTPUT_NAMES
from orchestrator.fmu_build import FMU_SOURCES, build_fmu

STEP = 1e-3
TARGET_US = 40.0


def _per_step_us(run, steps, repeats):
    """Best and median of ``repeats`` timings of ``run(steps)``, in µs per step."""
    samples = []
    for _ in range(repeats):
        started = time.perf_counter()
        run(steps)
        samples.append((time.perf_counter() - started) / steps * 1e6)
    return min(samples), statistics.median(samples)


def bench_fmu(fmu: Path, steps: int, repeats: int):
    description = fmpy.read_model_description(str(fmu))
    vr = {v.name: v.valueReference for v in description.modelVariables}
    slave = FMU2Slave(guid=description.guid, unzipDirectory=fmpy.extract(str(fmu)),
                      modelIdentifier="FlexibleRobot", instanceName="bench")
    slave.instantiate()
    slave.setupExperiment(startTime=0.0)
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    inputs = [vr["tau1"], vr["tau2"]]
    outputs = [vr[name] for name in OUTPUT_NAMES]
    clock = [0]

    def run(n):
        set_real, do_step, get_real = slave.setReal, slave.doStep, slave.getReal
        k = clock[0]
        for _ in range(n):
            set_real(inputs, [1.0, -0.5])
            do_step(k * STEP, STEP)
            get_real(outputs)
            k += 1
        clock[0] = k

    try:
        return _per_step_us(run, steps, repeats)
    finally:
        slave.terminate()
        slave.freeInstance()


def bench_core(steps: int, repeats: int):
    plant = FlexibleRobotPlant()

    def run(n):
        step, outputs = plant.step, plant.outputs
        for _ in range(n):
            step(1.0, -0.5, STEP)
            outputs()

    return _per_step_us(run, steps, repeats)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=20_000, help="steps per timing")
    parser.add_argument("--repeats", type=int, default=5, help="timings (best and median shown)")
    parser.add_argument("--fmu", type=Path, default=None,
                        help="FMU to time (default: build a fresh one in a temporary folder)")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as folder:
        fmu = args.fmu or build_fmu(FMU_SOURCES["FlexibleRobot"], Path(folder))
        fmu_best, fmu_median = bench_fmu(fmu, args.steps, args.repeats)
    core_best, core_median = bench_core(args.steps, args.repeats)
    print(f"FlexibleRobot, one {STEP * 1e3:g} ms communication step "
          f"({args.steps} steps x {args.repeats} timings)")
    print(f"  through fmpy (setReal 2, doStep, getReal {len(OUTPUT_NAMES)}): "
          f"best {fmu_best:6.1f} us, median {fmu_median:6.1f} us   target <= {TARGET_US:g} us "
          f"-> {'met' if fmu_median <= TARGET_US else 'NOT met'}")
    print(f"  core alone (step + outputs):                 "
          f"best {core_best:6.1f} us, median {core_median:6.1f} us")
    print(f"  FMI overhead: {fmu_median - core_median:.1f} us per step")


if __name__ == "__main__":
    main()
