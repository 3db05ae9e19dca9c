"""Cost of one 1 ms communication step of the FlexibleRobot plant.

Through fmpy: set the two torques, get all 17 outputs in one ``getReal``, ``doStep``.
Core alone: ``FlexibleRobotPlant.step`` plus reading its outputs.  Target: ≤ 40 µs through
fmpy on the project's 2-core machine.

    python benchmarks/plant_step.py [--steps N] [--repeats R]
"""

import argparse

from flexible_robot_cosim.fmus.flexible_robot import OUTPUT_NAMES, FlexibleRobotPlant
from step_timing import STEP, per_step_us, report, time_fmu_step

TARGET_US = 40.0


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=20_000, help="steps per timing")
    parser.add_argument("--repeats", type=int, default=5, help="timings (best and median shown)")
    args = parser.parse_args()
    fmu = time_fmu_step("FlexibleRobot", {"tau1": 1.0, "tau2": -0.5}, OUTPUT_NAMES,
                        args.steps, args.repeats)
    plant = FlexibleRobotPlant()

    def run(n):
        step, outputs = plant.step, plant.outputs
        for _ in range(n):
            outputs()
            step(1.0, -0.5, STEP)

    report(f"FlexibleRobot, one {STEP * 1e3:g} ms step ({args.steps} steps x {args.repeats})",
           fmu, per_step_us(run, args.steps, args.repeats), TARGET_US,
           f"setReal 2, getReal {len(OUTPUT_NAMES)}, doStep")


if __name__ == "__main__":
    main()
