"""Soak: is a long-lived worker as fast and as small at its 1,000th run as at its first?

Part 1: ``--runs`` short runs (``simulate_scenario``, ``--scenario`` for ``--stop-time`` s) one
after another in one fresh worker process with a temporary folder of its own.  At runs 1, 10,
100, 1,000 (those within ``--runs``) it reports the resident memory, ``sys.path`` length,
``sys.modules`` count, open file descriptors, threads, entries in its temporary folder, and
the median run time of the five runs up to that one.  Targets: none more than 10 % above its
value at run 10 (memory and run time may fall: a worker warming up is not a worker wearing
out); ``sys.path`` and the file descriptors exactly equal.

Part 2 (unless ``--sweep-tasks 0``): a sweep of ``--sweep-tasks`` such runs on a LocalCluster
of 2 workers; prints the sweep summary's Workers section (memory and task time at the start
and at the end of each worker).

    python benchmarks/soak.py [--runs 1000] [--sweep-tasks 200] [--json]

``--json`` prints part 1's checkpoints as one JSON object instead (the test of 20 runs uses it).
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path
import statistics
import subprocess
import sys
import tempfile
import time

CHECKPOINTS = (1, 10, 100, 1000)
TOLERANCE = 0.10
EXACT = ("sys_path", "file_descriptors")


def _snapshot(times: list, folder: Path) -> dict:
    from flexible_robot_cosim.orchestrator.sweeps.sweep import resident_memory_mb
    return {"rss_mb": resident_memory_mb(), "sys_path": len(sys.path),
            "sys_modules": len(sys.modules), "file_descriptors": len(os.listdir("/proc/self/fd")),
            "threads": len(os.listdir("/proc/self/task")),
            "temp_entries": len(os.listdir(folder)),
            "run_time": statistics.median(times[-5:])}


def worker(runs: int, package: Path, scenario: str, stop_time: float) -> dict:
    """Part 1 in this process: ``{run: snapshot}`` at the checkpoints and at the last run."""
    from flexible_robot_cosim.orchestrator.master.scenario import simulate_scenario
    folder = Path(tempfile.gettempdir())
    marks = {k for k in CHECKPOINTS if k <= runs} | {runs}
    found, times = {}, []
    for run in range(1, runs + 1):
        started = time.perf_counter()
        _, metrics, error, _ = simulate_scenario(package, scenario, stop_time)
        times.append(time.perf_counter() - started)
        if error is not None or metrics["status"] != "completed":
            raise RuntimeError(f"run {run}: {metrics['status']}: {error}")
        if run in marks:
            found[run] = _snapshot(times, folder)
    return found


def run_worker(runs: int, package: Path, scenario: str, stop_time: float) -> dict:
    """Part 1 in a fresh process with a temporary folder of its own."""
    with tempfile.TemporaryDirectory() as folder:
        done = subprocess.run(
            [sys.executable, __file__, "--worker", "--runs", str(runs), "--ssp", str(package),
             "--scenario", scenario, "--stop-time", str(stop_time)],
            env={**os.environ, "TMPDIR": folder}, capture_output=True, text=True, check=True)
    return {int(k): v for k, v in json.loads(done.stdout.splitlines()[-1]).items()}


def verdicts(found: dict) -> dict:
    """``{measure: (holds, largest relative growth from run 10)}`` over the later checkpoints
    (for the exact measures, the largest change either way)."""
    base = found.get(10)
    if base is None:
        return {}
    result = {}
    for measure, reference in base.items():
        changes = [(snapshot[measure] - reference) / reference if reference else
                   snapshot[measure] for run, snapshot in found.items() if run >= 10]
        if measure in EXACT:
            worst = max(map(abs, changes))
            result[measure] = (worst == 0, worst)
        else:
            worst = max(changes)
            result[measure] = (worst <= TOLERANCE, worst)
    return result


def sweep(package: Path, scenario: str, stop_time: float, tasks: int) -> list[str]:
    from flexible_robot_cosim.orchestrator.sweeps.sweep import run_sweep, sweep_tasks
    from flexible_robot_cosim.orchestrator.sweeps.sweep_report import worker_lines
    with tempfile.TemporaryDirectory() as out:
        started = time.perf_counter()
        rows = run_sweep(package, sweep_tasks([scenario], tasks), Path(out), stop_time,
                         workers=2, progress=False)
        wall = time.perf_counter() - started
        lines = worker_lines(Path(out))
    failed = sum(r["status"] != "completed" for r in rows)
    return [f"sweep of {len(rows)} runs on a LocalCluster of 2 workers: {wall:.1f} s, "
            f"{failed} not completed", *lines]


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=1000)
    parser.add_argument("--ssp", type=Path, default=Path("build/ssp/FlexibleRobot.ssp"))
    parser.add_argument("--scenario", default="fls-lqg-flaekf")
    parser.add_argument("--stop-time", type=float, default=0.2)
    parser.add_argument("--sweep-tasks", type=int, default=200)
    parser.add_argument("--json", action="store_true", help="part 1 only, as JSON")
    parser.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    package = args.ssp.resolve()
    if args.worker:
        print(json.dumps(worker(args.runs, package, args.scenario, args.stop_time)))
        sys.stdout.flush()
        os._exit(0)  # the soak is over; pythonfmu's interpreter teardown is not measured
    found = run_worker(args.runs, package, args.scenario, args.stop_time)
    if args.json:
        print(json.dumps(found))
        return
    measures = list(next(iter(found.values())))
    print(f"soak: {args.runs} runs of {args.scenario} for {args.stop_time:g} s in one worker "
          "process")
    print("| run | " + " | ".join(measures) + " |")
    print("|---|" + "---|" * len(measures))
    for run, snapshot in sorted(found.items()):
        print(f"| {run} | " + " | ".join(f"{snapshot[m]:.3g}" for m in measures) + " |")
    for measure, (holds, worst) in verdicts(found).items():
        rule = "exactly equal" if measure in EXACT else f"at most {TOLERANCE:.0%} above"
        print(f"  {measure}: largest change from run 10 {worst:+.1%} (target {rule}) -> "
              f"{'met' if holds else 'NOT met'}")
    if args.sweep_tasks:
        print("\n".join(sweep(package, args.scenario, args.stop_time, args.sweep_tasks)))


if __name__ == "__main__":
    main()
