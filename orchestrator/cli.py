"""The ``cosim`` command line."""

from __future__ import annotations

import argparse
from pathlib import Path
import sys

from .fmu_build import FMU_SOURCES, build_all
from .fmu_docs import variable_table
from .standalone import StandaloneRunError, parse_assignments, simulate_alone

DEFAULT_BUILD_DIR = Path("build")


def _build(args) -> int:
    for path in build_all(args.build_dir / "fmus", args.models or None):
        print(f"built {path}")
    return 0


def _describe(args) -> int:
    print(variable_table(_built_fmu(args)))
    return 0


def _built_fmu(args) -> Path:
    fmu = args.build_dir / "fmus" / f"{args.model}.fmu"
    if not fmu.exists():
        raise ValueError(f"{fmu} does not exist: run 'cosim build' first")
    return fmu


def _simulate(args) -> int:
    fmu = _built_fmu(args)
    result, wall_time = simulate_alone(fmu, args.stop_time, args.step,
                                       parse_assignments(args.set), args.out)
    final = result[-1]
    print(f"{args.model}: {len(result) - 1} steps of {args.step:g} s to t = {final['time']:g} s "
          f"in {wall_time:.2f} s (real-time factor {final['time'] / wall_time:.1f})")
    for name in result.dtype.names[1:]:
        print(f"  {name:>14} = {final[name]: .6g}")
    if args.out is not None:
        print(f"results written to {args.out}")
    return 0


def make_parser() -> argparse.ArgumentParser:
    """The argument parser of ``cosim`` (every option with its default)."""
    formatter = argparse.ArgumentDefaultsHelpFormatter
    parser = argparse.ArgumentParser(
        prog="cosim", formatter_class=formatter,
        description="Flexible-robot co-simulation: build the FMUs and run them.")
    commands = parser.add_subparsers(dest="command", required=True)

    build = commands.add_parser("build", formatter_class=formatter,
                                help="build the FMUs into BUILD_DIR/fmus/<Model>.fmu")
    build.add_argument("models", nargs="*", metavar="MODEL",
                       help=f"FMUs to build (default: all of {', '.join(FMU_SOURCES)})")
    build.add_argument("--build-dir", type=Path, default=DEFAULT_BUILD_DIR,
                       help="root folder of the build products")
    build.set_defaults(handler=_build)

    describe = commands.add_parser("describe", formatter_class=formatter,
                                   help="print the variable table of a built FMU (Markdown)")
    describe.add_argument("model", choices=sorted(FMU_SOURCES), help="the FMU to describe")
    describe.add_argument("--build-dir", type=Path, default=DEFAULT_BUILD_DIR,
                          help="root folder of the build products")
    describe.set_defaults(handler=_describe)

    simulate = commands.add_parser("simulate", formatter_class=formatter,
                                   help="simulate one built FMU alone, inputs at their start values")
    simulate.add_argument("model", choices=sorted(FMU_SOURCES), help="the FMU to simulate")
    simulate.add_argument("--stop-time", type=float, default=10.0, help="stop time [s]")
    simulate.add_argument("--step", type=float, default=1e-3, help="communication step [s]")
    simulate.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                          help="start value of a parameter or input (repeatable)")
    simulate.add_argument("--out", type=Path, default=None, help="CSV file for the results")
    simulate.add_argument("--build-dir", type=Path, default=DEFAULT_BUILD_DIR,
                          help="root folder of the build products")
    simulate.set_defaults(handler=_simulate)
    return parser


def main(argv=None) -> int:
    """Entry point of ``cosim``; returns the exit code."""
    args = make_parser().parse_args(argv)
    try:
        return args.handler(args)
    except ValueError as error:
        print(f"cosim: error: {error}", file=sys.stderr)
        return 2
    except StandaloneRunError as error:
        print(f"cosim: {error}", file=sys.stderr)
        return 1
