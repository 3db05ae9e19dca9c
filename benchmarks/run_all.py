"""``cosim run all`` one scenario after another (``--workers 1``) and on one worker per core,
side by side in one invocation, each a fresh process as a user runs it.

Reported: each wall time, the sum of the runs' own times (``wall_time`` of their metrics),
wall / sum, the concurrent wall against the serial one, and whether every results.csv is the
same bytes.  Target: concurrent wall ≤ 0.6 × the sum of the runs' own times (on 2 cores).

    python benchmarks/run_all.py [--stop-time 42] [--workers N]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
import shutil
import subprocess
import sys
import tempfile
import time

TARGET = 0.6


def run_all(out: Path, stop_time: float, workers: int | None) -> tuple[float, dict]:
    cosim = shutil.which("cosim", path=str(Path(sys.executable).parent)) or "cosim"
    command = [cosim, "run", "all", "--out", str(out), "--stop-time", str(stop_time)]
    if workers is not None:
        command += ["--workers", str(workers)]
    started = time.perf_counter()
    subprocess.run(command, check=True, stdout=subprocess.DEVNULL)
    wall = time.perf_counter() - started
    runs = {folder.name: json.loads((folder / "metrics.json").read_text())
            for folder in sorted(out.iterdir()) if (folder / "metrics.json").exists()}
    return wall, runs


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--stop-time", type=float, default=42.0)
    parser.add_argument("--workers", type=int, default=None,
                        help="of the concurrent run (default: cosim's, one per core)")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as folder:
        serial_wall, serial = run_all(Path(folder) / "serial", args.stop_time, 1)
        wall, runs = run_all(Path(folder) / "concurrent", args.stop_time, args.workers)
        same = all((Path(folder) / "serial" / s / "results.csv").read_bytes() ==
                   (Path(folder) / "concurrent" / s / "results.csv").read_bytes() for s in runs)
    own = sum(m["wall_time"] for m in runs.values())
    serial_own = sum(m["wall_time"] for m in serial.values())
    print(f"cosim run all, {len(runs)} scenarios of {args.stop_time:g} s:")
    print(f"  one after another: {serial_wall:6.1f} s wall (runs' own times {serial_own:.1f} s)")
    print(f"  concurrently:      {wall:6.1f} s wall (runs' own times {own:.1f} s)")
    print(f"  concurrent wall / sum of its runs' own times = {wall / own:.2f}   target <= "
          f"{TARGET} -> {'met' if wall / own <= TARGET else 'NOT met'}")
    print(f"  concurrent wall / serial runs' own times     = {wall / serial_own:.2f}")
    print(f"  concurrent wall / serial wall                = {wall / serial_wall:.2f}")
    print(f"  every results.csv the same bytes: {same}")


if __name__ == "__main__":
    main()
