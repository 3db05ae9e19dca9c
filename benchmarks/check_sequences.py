"""cosim check's random call sequences on the four FMUs × both FMI versions and the Model
Exchange plant: counts and time.

Per FMU and version: N sequences (default 2,000, up to 40 calls each, seeded) in one probe
process through ``cosim check``'s runner, as ``cosim check FMU --only sequences`` runs them
(``--only me_sequences`` on the Model Exchange plant, FMI 3.0);
prints the sequences and calls made, the refusals (each must come with a message), the
sequences that ended in Fatal, and the verdict (holds, fails, crashed, hung) with its time.
Target: 0 crashes, 0 hangs, 0 unlogged refusals.

    python benchmarks/check_sequences.py [--build-dir build] [--sequences N] [--seed S] [--jobs J]
"""

import argparse
from pathlib import Path
import time

from flexible_robot_cosim.orchestrator.checking.runner import (
    MODEL_EXCHANGE_SEQUENCES, SEQUENCES, CheckOptions, check_fmus)
from flexible_robot_cosim.orchestrator.packaging.fmu_build import COSIMULATION_MODELS


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--build-dir", type=Path, default=Path("build"))
    parser.add_argument("--sequences", type=int, default=2000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--jobs", type=int, default=2)
    args = parser.parse_args()
    fmus = [args.build_dir / folder / f"{model}.fmu" for folder in ("fmus", "fmus3")
            for model in COSIMULATION_MODELS] + [args.build_dir / "fmus3" / "FlexibleRobotME.fmu"]
    missing = [str(fmu) for fmu in fmus if not fmu.exists()]
    if missing:
        raise SystemExit(f"missing {', '.join(missing)}: run 'cosim build' first")
    options = CheckOptions(sequences=args.sequences, seed=args.seed, jobs=args.jobs,
                           checks=(SEQUENCES, MODEL_EXCHANGE_SEQUENCES))
    started = time.perf_counter()
    rows = check_fmus(fmus, options)
    wall = time.perf_counter() - started
    print(f"{args.sequences} sequences per FMU and version, seed {args.seed}, "
          f"{args.jobs} probe processes at a time\n")
    print("| FMU | sequences | calls | refused (each logged) | ended in Fatal | verdict | s |")
    print("|---|---:|---:|---:|---:|---|---:|")
    for row in rows:
        data = row.data
        print(f"| {Path(row.fmu).parent.name}/{Path(row.fmu).name} | {data.get('sequences', '-')} "
              f"| {data.get('calls', '-')} | {data.get('refused', '-')} | {data.get('fatal', '-')} "
              f"| {row.verdict}{'' if row.passed else ': ' + row.detail[:200]} "
              f"| {row.seconds:.0f} |")
    bad = {v: sum(row.verdict == v for row in rows) for v in ("fails", "crashed", "hung")}
    print(f"\n{sum(r.data.get('sequences', 0) for r in rows)} sequences in {wall:.0f} s: "
          f"{bad['crashed']} crashed, {bad['hung']} hung, {bad['fails']} failed "
          "(target 0 of each)")


if __name__ == "__main__":
    main()
