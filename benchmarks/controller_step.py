"""Cost of one 1 ms communication step of the FuzzyController with FLS and LQG.

Through fmpy: set the ten inputs, get the five outputs in one ``getReal`` (the law, by
direct feedthrough), ``doStep``.  A deflection changes every step, so every evaluation is
computed.  Core alone: ``FuzzyController.outputs`` plus ``step``.  Target: ≤ 30 µs.

    python benchmarks/controller_step.py [--steps N] [--repeats R] [--law 0]
"""

import argparse
import math

from flexible_robot_cosim.fmus.fuzzy_controller import (INPUT_NAMES, OUTPUT_NAMES,
                                                        ControllerParameters, FuzzyController)
from step_timing import STEP, per_step_us, report, time_fmu_step

TARGET_US = 30.0


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=20_000, help="steps per timing")
    parser.add_argument("--repeats", type=int, default=5, help="timings (best and median shown)")
    parser.add_argument("--law", type=int, default=0, help="0 Jacobian-transpose PD, 1 joint PID")
    args = parser.parse_args()
    values = (6.3, -6.25, 0.0, 0.05, -0.9272, 0.2838, 0.001, 0.004, 0.012, -0.008)
    switches = {"fls": True, "lqg": True, "law": args.law}
    fmu = time_fmu_step("FuzzyController", dict(zip(INPUT_NAMES, values)), OUTPUT_NAMES,
                        args.steps, args.repeats, start_values=switches, varying="delta1")
    controller = FuzzyController(params=ControllerParameters(**switches))
    clock = [0]

    def run(n):
        k = clock[0]
        for _ in range(n):
            u = (*values[:8], values[8] + 1e-3 * math.sin(k), values[9])
            controller.outputs(u)
            controller.step(u, STEP)
            k += 1
        clock[0] = k

    report(f"FuzzyController (FLS + LQG, law {args.law}), one {STEP * 1e3:g} ms step "
           f"({args.steps} steps x {args.repeats})",
           fmu, per_step_us(run, args.steps, args.repeats), TARGET_US,
           f"setReal {len(INPUT_NAMES)}, getReal {len(OUTPUT_NAMES)}, doStep")


if __name__ == "__main__":
    main()
