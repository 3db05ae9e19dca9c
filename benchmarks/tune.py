"""The optimizer's overhead: trials per minute of ``cosim tune`` against a sweep of the same
runs on the same workers.

Each round tunes fls-lqg-ekf over Ks and Kn for the RMS tracking error and the RMS tip
deflection (``--trials`` trials on ``--seeds`` seeds, ``--stop-time`` seconds each), then runs
exactly that tune's runs (the same parameter values and seeds) as a sweep (``run_sweep``),
each end to end into a fresh folder (cluster start, package broadcast, runs, rows) on
``--workers`` workers; tune and sweep alternate, so that the machine's drift falls on both.
Target: the tune takes at most 5 % longer than the sweep (medians over the rounds).

    python benchmarks/tune.py [--ssp build/ssp/FlexibleRobot.ssp] [--trials 20] [--seeds 2]
                              [--stop-time 10] [--workers 2] [--rounds 3]
"""

import argparse
from pathlib import Path
import statistics
import tempfile
import time

from flexible_robot_cosim.orchestrator.api import _dimensions
from flexible_robot_cosim.orchestrator.sweeps.sweep import run_sweep
from flexible_robot_cosim.orchestrator.tuning.optimizer import run_tune, trial_tasks
from flexible_robot_cosim.orchestrator.tuning.search_space import TuneSetup, checked

TARGET = 1.05
SCENARIO = "fls-lqg-ekf"


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ssp", type=Path, default=Path("build/ssp/FlexibleRobot.ssp"))
    parser.add_argument("--trials", type=int, default=20)
    parser.add_argument("--seeds", type=int, default=2)
    parser.add_argument("--stop-time", type=float, default=10.0)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args()
    dimensions = tuple(checked(args.ssp, SCENARIO, _dimensions(
        {"controller.Ks": (1.0, 100.0, "log"), "controller.Kn": (0.5, 500.0, "log")}, {}), {}))
    seconds = {"tune": [], "sweep": []}
    for round_number in range(args.rounds):
        setup = TuneSetup(SCENARIO, dimensions, ("rms_tracking_error", "rms_deflection"), (),
                          args.seeds, {}, args.stop_time, None, seed=round_number)
        with tempfile.TemporaryDirectory() as tune_out, tempfile.TemporaryDirectory() as sweep_out:
            began = time.perf_counter()
            rows = run_tune(args.ssp, setup, args.trials, Path(tune_out), args.workers)
            seconds["tune"].append(time.perf_counter() - began)
            tasks = [task for row in rows for task in trial_tasks(
                SCENARIO, dimensions, {d.name: float(row[d.name]) for d in dimensions},
                args.seeds, {})]
            began = time.perf_counter()
            runs = run_sweep(args.ssp, tasks, Path(sweep_out), stop_time=args.stop_time,
                             workers=args.workers, progress=False)
            seconds["sweep"].append(time.perf_counter() - began)
            assert len(runs) == len(tasks) == args.trials * args.seeds
        print(f"round {round_number + 1}: tune {seconds['tune'][-1]:.1f} s, sweep of its "
              f"{len(tasks)} runs {seconds['sweep'][-1]:.1f} s", flush=True)
    tune, sweep = (statistics.median(seconds[k]) for k in ("tune", "sweep"))
    ratio = tune / sweep
    print(f"{args.trials} trials x {args.seeds} seeds of {args.stop_time:g} s on "
          f"{args.workers} workers (medians of {args.rounds} rounds): tune {tune:.1f} s "
          f"({60 * args.trials / tune:.2f} trials/min), sweep {sweep:.1f} s "
          f"({60 * args.trials / sweep:.2f} trials/min); tune/sweep {ratio:.3f} (target <= "
          f"{TARGET:g}: {'met' if ratio <= TARGET else 'NOT met'})")


if __name__ == "__main__":
    main()
