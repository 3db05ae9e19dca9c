"""FMI 3.0 twins against FMI 2.0, side by side in one run.

Per FMU: one 1 ms communication step as our master does it (one setReal/setFloat64 of every
input, one getReal/getFloat64 of every output, doStep, through fmpy's loaded functions with
preallocated arrays), FMI 2.0 and FMI 3.0 alternately, median of R timings of N steps.
Then a 42 s scenario through each SSP package (every 10th point to CSV).  Target: FMI 3.0
stepping within 1.3x FMI 2.0.

    python benchmarks/fmi3_twins.py [--build-dir build] [--steps N] [--repeats R] [--stop-time S]
"""

import argparse
from pathlib import Path
import statistics
import tempfile
import time

from flexible_robot_cosim.orchestrator.master.fmu_slave import FmuSlave
from flexible_robot_cosim.orchestrator.master.scenario import run_scenario
from flexible_robot_cosim.orchestrator.packaging.fmu_build import COSIMULATION_MODELS

TARGET_RATIO = 1.3
STEP = 1e-3
START = {"FuzzyController": {"fls": True, "lqg": True}}


def _stepper(fmu: Path, model: str):
    slave = FmuSlave("bench", fmu)
    slave.instantiate()
    slave.setup(0.0)
    slave.enter_initialization()
    slave.set_parameters(START.get(model, {}))
    slave.exit_initialization()
    clock = [0]

    def run(n):
        k = clock[0]
        inputs = slave.inputs
        for _ in range(n):
            if len(inputs):
                inputs[0] = 1e-6 * (k % 7)  # no FMU can serve its outputs from a cache
                slave.set_inputs()
            slave.get_outputs()
            slave.do_step(k * STEP, STEP)
            k += 1
        clock[0] = k
    return slave, run


def _median_us(run, steps, repeats):
    samples = []
    for _ in range(repeats):
        started = time.perf_counter()
        run(steps)
        samples.append((time.perf_counter() - started) / steps * 1e6)
    return statistics.median(samples)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--build-dir", type=Path, default=Path("build"))
    parser.add_argument("--steps", type=int, default=10_000)
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--stop-time", type=float, default=None)
    args = parser.parse_args()
    print("| FMU | FMI 2.0 [us/step] | FMI 3.0 [us/step] | ratio |")
    print("|---|---|---|---|")
    for model in COSIMULATION_MODELS:
        slaves, runs = zip(*(_stepper(args.build_dir / folder / f"{model}.fmu", model)
                             for folder in ("fmus", "fmus3")))
        samples = {0: [], 1: []}
        for _ in range(args.repeats):  # alternate, so drift hits both alike
            for version in (0, 1):
                samples[version].append(_median_us(runs[version], args.steps, 1))
        two, three = (statistics.median(samples[v]) for v in (0, 1))
        print(f"| {model} | {two:.1f} | {three:.1f} | {three / two:.2f} |")
        for slave in slaves:
            slave.close()
    print("\n| scenario | FMI 2.0 wall [s] | FMI 3.0 wall [s] | ratio | target |")
    print("|---|---|---|---|---|")
    for scenario in ("baseline", "fls-lqg-flaekf"):
        walls = []
        for name in ("FlexibleRobot.ssp", "FlexibleRobot-fmi3.ssp"):
            with tempfile.TemporaryDirectory() as out:
                result = run_scenario(args.build_dir / "ssp" / name, scenario, Path(out),
                                      stop_time=args.stop_time, csv_every=10, progress=False)
            walls.append(result.metrics["wall_time"])
        ratio = walls[1] / walls[0]
        verdict = "met" if ratio <= TARGET_RATIO else "NOT met"
        print(f"| {scenario} | {walls[0]:.2f} | {walls[1]:.2f} | {ratio:.2f} | <= {TARGET_RATIO} "
              f"{verdict} |")


if __name__ == "__main__":
    main()
