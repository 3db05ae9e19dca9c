"""Speed-up of a sweep with 2 workers over 1: 12 runs on a Dask LocalCluster.

12 runs = fls-lqg-flaekf and baseline × 6 seeds, each ``--stop-time`` seconds long (default
10 s).  Times ``run_sweep`` end to end (cluster start, package broadcast, runs, rows), each
worker count into a fresh folder.  Target: speed-up ≥ 1.8 on the 2-core machine.

    python benchmarks/sweep.py [--ssp build/ssp/FlexibleRobot.ssp] [--stop-time 10]
"""

import argparse
from pathlib import Path
import tempfile
import time

from flexible_robot_cosim.orchestrator.sweeps.sweep import run_sweep, sweep_tasks

TARGET = 1.8


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ssp", type=Path, default=Path("build/ssp/FlexibleRobot.ssp"))
    parser.add_argument("--stop-time", type=float, default=10.0)
    args = parser.parse_args()
    tasks = sweep_tasks(["fls-lqg-flaekf", "baseline"], 6)
    seconds = {}
    for workers in (1, 2):
        with tempfile.TemporaryDirectory() as out:
            started = time.perf_counter()
            rows = run_sweep(args.ssp, tasks, Path(out), stop_time=args.stop_time,
                             workers=workers, progress=False)
            seconds[workers] = time.perf_counter() - started
            assert len(rows) == 12 and all(r["status"] == "completed" for r in rows)
        print(f"{workers} worker(s): {seconds[workers]:.1f} s for 12 runs of {args.stop_time:g} s")
    speedup = seconds[1] / seconds[2]
    print(f"speed-up {speedup:.2f} (target >= {TARGET:g}: {'met' if speedup >= TARGET else 'NOT met'})")


if __name__ == "__main__":
    main()
