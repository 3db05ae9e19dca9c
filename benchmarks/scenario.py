"""Wall time of each full 42-s scenario, and the co-simulation overhead against in-process cores.

For each scenario: the run through the SSP package and the four FMUs (``run_scenario``, its
execution only: the metric ``wall_time``), and the same components' numerical cores called
in-process without FMI, in the same Gauss-Seidel order with the same parameters, noise and
step.  Overhead ratio = FMU wall time / in-process wall time.  Targets: ≤ 6 s per scenario,
ratio ≤ 1.3.

    python benchmarks/scenario.py [--ssp build/ssp/FlexibleRobot.ssp] [--stop-time 42] [SCENARIO ...]
"""

from __future__ import annotations

import argparse
from pathlib import Path
import tempfile
import time

from flexible_robot_cosim.fmus.estimator import FilterParameters, StateEstimator
from flexible_robot_cosim.fmus.flexible_robot import (OUTPUT_NAMES as PLANT_OUTPUTS,
                                                      FlexibleRobotPlant)
from flexible_robot_cosim.fmus.fuzzy_controller import ControllerParameters, FuzzyController
from flexible_robot_cosim.orchestrator.master.scenario import run_scenario
from flexible_robot_cosim.orchestrator.ssp_io.package import list_scenarios
from flexible_robot_cosim.fmus.square_trajectory import SquarePath

TARGET_WALL_S, TARGET_RATIO = 6.0, 1.3
STEP = 1e-3


def run_cores(parameters: dict, stop_time: float) -> float:
    """Seconds for the cores alone, wired as the SSD wires the FMUs (Gauss-Seidel order)."""
    plant = FlexibleRobotPlant()
    estimator = StateEstimator(settings=FilterParameters(mode=parameters["estimator.mode"]))
    controller = FuzzyController(params=ControllerParameters(
        lqg=parameters["controller.lqg"], fls=parameters["controller.fls"],
        law=parameters["controller.law"]))
    path = SquarePath()
    meas = [PLANT_OUTPUTS.index(n) for n in ("theta1_meas", "theta2_meas", "dtheta1_meas",
                                            "dtheta2_meas")]
    deflection = [PLANT_OUTPUTS.index(n) for n in ("delta1", "delta2")]
    steps = round(stop_time / STEP)
    started = time.perf_counter()
    for k in range(steps + 1):
        t = k * STEP
        reference = path.at(t)
        y = plant.outputs()
        z = tuple(y[i] for i in meas)
        x_hat = estimator.estimate(z)
        u = (*reference[:4], *x_hat[:4], y[deflection[0]], y[deflection[1]])
        tau1, tau2 = controller.outputs(u)[:2]
        if k == steps:
            break
        plant.step(tau1, tau2, STEP)
        estimator.step(z, tau1, tau2, STEP)
        controller.step(u, STEP)
    return time.perf_counter() - started


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenarios", nargs="*", help="scenario ids (default: all)")
    parser.add_argument("--ssp", type=Path, default=Path("build/ssp/FlexibleRobot.ssp"))
    parser.add_argument("--stop-time", type=float, default=42.0)
    args = parser.parse_args()
    scenarios = {s.id: s for s in list_scenarios(args.ssp)}
    ids = args.scenarios or list(scenarios)
    print("| scenario | FMUs wall [s] | real-time factor | cores in-process [s] | overhead ratio |")
    print("|---|---|---|---|---|")
    worst_wall = worst_ratio = 0.0
    with tempfile.TemporaryDirectory() as out:
        for scenario_id in ids:
            result = run_scenario(args.ssp, scenario_id, Path(out), stop_time=args.stop_time,
                                  csv_every=10, progress=False)
            wall = result.metrics["wall_time"]
            cores = run_cores(scenarios[scenario_id].parameters, args.stop_time)
            worst_wall, worst_ratio = max(worst_wall, wall), max(worst_ratio, wall / cores)
            print(f"| {scenario_id} | {wall:.2f} | {result.metrics['real_time_factor']:.1f} "
                  f"| {cores:.2f} | {wall / cores:.2f} |")
    print(f"\nworst wall time {worst_wall:.2f} s (target <= {TARGET_WALL_S:g} s: "
          f"{'met' if worst_wall <= TARGET_WALL_S else 'NOT met'}); worst overhead ratio "
          f"{worst_ratio:.2f} (target <= {TARGET_RATIO:g}: "
          f"{'met' if worst_ratio <= TARGET_RATIO else 'NOT met'})")


if __name__ == "__main__":
    main()
