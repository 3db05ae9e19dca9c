"""Cost of one 1 ms communication step of the Estimator in FLAEKF mode.

Through fmpy: set the four measurements and two torques, get the ten outputs in one
``getReal`` (the measurement update, by direct feedthrough), ``doStep`` (the prediction).
A measurement changes every step, as in a run.  Core alone:
``StateEstimator.estimate`` plus ``step``.  Target: ≤ 50 µs through fmpy.

    python benchmarks/estimator_step.py [--steps N] [--repeats R] [--mode 2]
"""

import argparse
import math

from flexible_robot_cosim.fmus.estimator import OUTPUT_NAMES, FilterParameters, StateEstimator
from step_timing import STEP, per_step_us, report, time_fmu_step

TARGET_US = 50.0
MEASUREMENTS = ("theta1_meas", "theta2_meas", "dtheta1_meas", "dtheta2_meas")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=20_000, help="steps per timing")
    parser.add_argument("--repeats", type=int, default=5, help="timings (best and median shown)")
    parser.add_argument("--mode", type=int, default=2, help="0 none, 1 EKF, 2 FLAEKF")
    args = parser.parse_args()
    # A measurement that differs at every step, and plausible torques.
    z = (-0.9263, 0.2841, 0.013, -0.021)
    inputs = dict(zip(MEASUREMENTS, z)) | {"tau1": 3.0, "tau2": -1.0}
    fmu = time_fmu_step("Estimator", inputs, OUTPUT_NAMES, args.steps, args.repeats,
                        start_values={"mode": args.mode}, varying="theta1_meas")
    estimator = StateEstimator(settings=FilterParameters(mode=args.mode))
    clock = [0]

    def run(n):
        k = clock[0]
        for _ in range(n):
            zk = (z[0] + 1e-4 * math.sin(k), z[1], z[2], z[3])
            estimator.estimate(zk)
            estimator.step(zk, 3.0, -1.0, STEP)
            k += 1
        clock[0] = k

    report(f"Estimator (mode {args.mode}), one {STEP * 1e3:g} ms step "
           f"({args.steps} steps x {args.repeats})",
           fmu, per_step_us(run, args.steps, args.repeats), TARGET_US,
           f"setReal 6, getReal {len(OUTPUT_NAMES)}, doStep")


if __name__ == "__main__":
    main()
