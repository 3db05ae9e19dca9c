"""Start-up of the commands a user types first: ``cosim --help``, ``cosim list``,
``cosim describe``, and ``import flexible_robot_cosim`` (the Python API), each a fresh process
(best and median of ``--repeats``).  Target: ≤ 0.3 s.

    python benchmarks/cli_startup.py [--build-dir build] [--repeats 7]
"""

from __future__ import annotations

import argparse
from pathlib import Path
import shutil
import statistics
import subprocess
import sys
import time

TARGET_S = 0.3


def timed(command, repeats: int):
    samples = []
    for _ in range(repeats):
        started = time.perf_counter()
        subprocess.run(command, check=True, stdout=subprocess.DEVNULL)
        samples.append(time.perf_counter() - started)
    return min(samples), statistics.median(samples)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--build-dir", type=Path, default=Path("build"))
    parser.add_argument("--repeats", type=int, default=7)
    args = parser.parse_args()
    cosim = shutil.which("cosim", path=str(Path(sys.executable).parent)) or "cosim"
    commands = {"cosim --help": [cosim, "--help"],
                "cosim list": [cosim, "list", "--build-dir", str(args.build_dir)],
                "cosim describe Estimator": [cosim, "describe", "Estimator", "--build-dir",
                                             str(args.build_dir)],
                "import flexible_robot_cosim": [sys.executable, "-c",
                                                "import flexible_robot_cosim"],
                "python -c pass (the interpreter alone)": [sys.executable, "-c", "pass"]}
    print(f"start-up, {args.repeats} fresh processes each (target <= {TARGET_S} s):")
    for label, command in commands.items():
        best, median = timed(command, args.repeats)
        verdict = "" if label.startswith("python") else \
            ("  met" if median <= TARGET_S else "  NOT met")
        print(f"  {label:40} best {best:5.3f} s, median {median:5.3f} s{verdict}")


if __name__ == "__main__":
    main()
