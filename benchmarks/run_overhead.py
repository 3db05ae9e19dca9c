"""What a 42 s run costs outside its stepping loop, and what results.csv costs inside it.

Each run is ``cosim run SCENARIO`` in a fresh process, as a user runs it.  Outside stepping
= the process's wall time − the loop's (``timings.stepping`` of metrics.json): interpreter
start-up, imports, FMU loading, initialisation, metrics, plots, files.  The CSV's cost =
the loop's time writing every point − the loop's time writing none (``--csv-every`` beyond
the run).  The plot process's worth: the same run with its figures drawn in the master
(``run_scenario(plot_separately=False)``, otherwise ``cosim run`` itself), whole process
wall times side by side, since the plot process's imports share the cores with the
stepping.  Runs alternated ``--repeats`` times, medians.  Targets: outside ≤ 25 % of
stepping; results.csv at every point ≤ 10 % of stepping.

    python benchmarks/run_overhead.py [SCENARIO ...] [--stop-time 42] [--repeats 3]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

OUTSIDE_TARGET, CSV_TARGET = 0.25, 0.10

#: ``cosim`` with every run's figures drawn in the master, not by its plot process.
DRAWN_IN_THE_MASTER = """
import functools, sys
from flexible_robot_cosim.orchestrator import cli
from flexible_robot_cosim.orchestrator.master import scenario
scenario.run_scenario = functools.partial(scenario.run_scenario, plot_separately=False)
sys.argv[0] = "cosim"
cli.entry()
"""


def run(scenario: str, out: Path, stop_time: float, csv_every: int, separately=True):
    cosim = shutil.which("cosim", path=str(Path(sys.executable).parent)) or "cosim"
    command = [cosim] if separately else [sys.executable, "-c", DRAWN_IN_THE_MASTER]
    started = time.perf_counter()
    subprocess.run([*command, "run", scenario, "--out", str(out), "--force", "--stop-time",
                    str(stop_time), "--csv-every", str(csv_every)], check=True,
                   stdout=subprocess.DEVNULL)
    wall = time.perf_counter() - started
    return wall, json.loads((out / scenario / "metrics.json").read_text())["timings"]


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenarios", nargs="*", default=["baseline", "fls-lqg-flaekf"])
    parser.add_argument("--stop-time", type=float, default=42.0)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    steps = round(args.stop_time / 1e-3)
    with tempfile.TemporaryDirectory() as folder:
        for scenario in args.scenarios:
            full, none, here = [], [], []
            for _ in range(args.repeats):
                full.append(run(scenario, Path(folder), args.stop_time, 1))
                none.append(run(scenario, Path(folder), args.stop_time, steps + 1))
                here.append(run(scenario, Path(folder), args.stop_time, 1, separately=False))
            wall = statistics.median(w for w, _ in full)
            stepping = statistics.median(t["stepping"] for _, t in full)
            bare = statistics.median(t["stepping"] for _, t in none)
            parts = {k: statistics.median(t[k] for _, t in full)
                     for k in ("load", "initialize", "report")}
            outside = wall - stepping
            rest = outside - sum(parts.values())
            print(f"{scenario}, {args.stop_time:g} s, median of {args.repeats}:")
            print(f"  process wall {wall:.2f} s, stepping {stepping:.2f} s, outside stepping "
                  f"{outside:.2f} s = {outside / stepping:.0%} of stepping   target <= "
                  f"{OUTSIDE_TARGET:.0%} -> {'met' if outside / stepping <= OUTSIDE_TARGET else 'NOT met'}")
            print(f"    start-up and imports {rest:.2f} s, loading the FMUs {parts['load']:.2f} s, "
                  f"initialisation {parts['initialize']:.2f} s, metrics/plots/files "
                  f"{parts['report']:.2f} s")
            wall_here = statistics.median(w for w, _ in here)
            stepping_here = statistics.median(t["stepping"] for _, t in here)
            print(f"  figures drawn in the master instead: process wall {wall_here:.2f} s, stepping "
                  f"{stepping_here:.2f} s, outside {wall_here - stepping_here:.2f} s = "
                  f"{(wall_here - stepping_here) / stepping_here:.0%}; the plot process saves "
                  f"{wall_here - wall:.2f} s of the process wall ({(wall_here - wall) / wall_here:.1%})")
            cost = (stepping - bare) / bare
            print(f"  stepping with results.csv at every point {stepping:.2f} s, without {bare:.2f} s"
                  f": the CSV costs {cost:+.1%} of stepping   target <= {CSV_TARGET:.0%} -> "
                  f"{'met' if cost <= CSV_TARGET else 'NOT met'}")


if __name__ == "__main__":
    main()
