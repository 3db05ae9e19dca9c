"""The ``cosim`` command line: a layer over the Python API (:mod:`.api`)."""

from __future__ import annotations

import argparse
import os
from pathlib import Path
import sys
import warnings
import traceback

from .api import DEFAULT_BUILD_DIR, fmu_folder, scenarios
from .checking import HANG_TIMEOUT
from .errors import ConfigurationError, CosimError, OpenInputsWarning, StandaloneRunError
from .packaging import PLATFORMS
from .packaging.fmu_build import FMI_VERSIONS, FMU_SOURCES

# Each command imports what it needs when it runs (fmpy, numpy, matplotlib, scipy and dask
# take a second to import): 'cosim --help', 'list' and 'describe' start in a fraction of it.
# The commands are a layer over the Python API (.api): parse, call, print.


def _build(args) -> int:
    from .api import build
    for path in build(args.build_dir, args.models, args.self_contained, args.platforms):
        print(f"{'packed' if path.suffix == '.ssp' else 'built'} {path}")
    return 0


def _describe(args) -> int:
    from .packaging.fmu_docs import variable_table
    print(variable_table(_built_fmu(args)))
    return 0


def _built_fmu(args) -> Path:
    fmu = fmu_folder(args.build_dir, args.fmi_version) / f"{args.model}.fmu"
    if not fmu.exists():
        raise ValueError(f"{fmu} does not exist: run 'cosim build' first")
    return fmu


def _export(args) -> int:
    from .packaging.export import export
    versions = list(FMI_VERSIONS) if args.fmi_version is None else [args.fmi_version]
    files = export(args.build_dir, args.destination, versions, args.self_contained,
                   args.platforms)
    print(f"exported {len(files)} files to {args.destination} (see {args.destination / 'README.md'})")
    return 0


def _list(args) -> int:
    for scenario in scenarios(args.ssp, args.build_dir, args.fmi_version):
        print(f"{scenario.id:16} {scenario.description}")
    return 0


def _at_least_one(option: str, value: int | None):
    """Refuse a count option below 1 (None: not given)."""
    if value is not None and value < 1:
        raise ConfigurationError(f"{option} {value}: must be >= 1")


def _run(args) -> int:
    from .api import run, run_all
    from .master.standalone import parse_assignments
    _at_least_one("--csv-every", args.csv_every)
    _at_least_one("--workers", args.workers)
    options = dict(ssp=args.ssp, build_dir=args.build_dir, fmi_version=args.fmi_version,
                   overrides=parse_assignments(args.set), stop_time=args.stop_time,
                   step=args.step, algorithm=args.algorithm, real_time=args.real_time,
                   record_every=args.csv_every, out=args.out, force=args.force, progress=None)
    if args.scenario != "all":
        result = run(args.scenario, **options)
        _ran(args, result)
        return 0 if result.error is None else 1
    results = run_all(workers=args.workers, on_result=lambda result: _ran(args, result),
                      on_interrupted=lambda scenario_id: print(
                          f"{scenario_id:16} interrupted -> {args.out / scenario_id}"),
                      **options)
    summary = args.out / "summary.md"
    print(f"\nsummary written to {summary}\n")
    print(summary.read_text(encoding="utf-8").split("![")[0])
    return 1 if any(r.error is not None for r in results) else 0


def _ran(args, result):
    """Print the line of a finished run (and write its animation when asked)."""
    m = result.metrics
    if m["rms_tracking_error"] is None:
        print(f"{result.scenario:16} {m['status']:10} (nothing recorded) -> {result.folder}")
    else:
        pacing = ""
        if "missed_deadlines" in m:
            pacing = (f"; paced x{m['real_time_factor_target']:g}: {m['missed_deadlines']} of "
                      f"{m['deadlines']} deadlines missed, lateness max "
                      f"{m['lateness_max'] * 1e3:.2f} ms")
        print(f"{result.scenario:16} {m['status']:10} RMS e = {m['rms_tracking_error']:.4f} m, "
              f"max e = {m['max_tracking_error']:.4f} m, {m['wall_time']:.1f} s wall "
              f"(real-time factor {m['real_time_factor']:.1f}{pacing}) -> {result.folder}",
              flush=True)
    if result.error is not None:
        print(f"cosim: {result.scenario}: {result.error}", file=sys.stderr)
    if args.animate:
        from .reporting.animation import animate
        print(f"  animation {animate(result.folder / 'results.csv', result.folder / 'arm.gif')}")


def _animate(args) -> int:
    from .reporting.animation import animate
    out = args.out or args.results_dir / "arm.gif"
    print(f"wrote {animate(args.results_dir / 'results.csv', out, args.fps, args.exaggerate)}")
    return 0


def _sweep(args) -> int:
    from .api import sweep
    from .sweeps.sweep import parse_vary
    _at_least_one("--workers", args.workers)
    scenario_ids = [s.strip() for s in args.scenarios.split(",") if s.strip()]
    result = sweep(scenario_ids, seeds=args.seeds, vary=parse_vary(args.vary), ssp=args.ssp,
                   build_dir=args.build_dir, fmi_version=args.fmi_version,
                   stop_time=args.stop_time, step=args.step, workers=args.workers,
                   scheduler=args.scheduler, out=args.out, progress=None)
    summary = args.out / "summary.md"
    print(f"{len(result.runs)} runs in {args.out / 'runs.csv'}; summary written to {summary}\n")
    print(summary.read_text(encoding="utf-8").split("## Every pair")[0])
    return 0


def _study(args) -> int:
    from .api import study
    _at_least_one("--workers", args.workers)
    result = study(seeds=args.seeds, ssp=args.ssp, build_dir=args.build_dir,
                   fmi_version=args.fmi_version, stop_time=args.stop_time,
                   workers=args.workers, scheduler=args.scheduler, out=args.out, progress=None)
    summary = args.out / "summary.md"
    print(f"{len(result.runs)} runs in {args.out / 'runs.csv'}; summary written to {summary}\n")
    print(summary.read_text(encoding="utf-8").split("\n## ")[0])
    return 0


def _tune(args) -> int:
    from .api import tune
    from .master.standalone import parse_assignments
    from .tuning.search_space import parse_dimension
    _at_least_one("--workers", args.workers)
    dimensions = {"vary": [parse_dimension(text) for text in args.vary],
                  "scale": [parse_dimension(text, scale=True) for text in args.scale]}
    names = [p for found in dimensions.values() for d in found for p in d.parameters]
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise ValueError(f"{', '.join(twice)} is varied twice")
    result = tune(args.scenario, objectives=args.objective,
                  vary={d.name: (d.low, d.high, "log" if d.log else "linear")
                        for d in dimensions["vary"]},
                  scale={d.parameters: (d.low, d.high, "log" if d.log else "linear")
                         for d in dimensions["scale"]},
                  constraints=args.constraint, trials=args.trials, seeds=args.seeds,
                  overrides=parse_assignments(args.set), ssp=args.ssp,
                  build_dir=args.build_dir, fmi_version=args.fmi_version,
                  stop_time=args.stop_time, step=args.step, workers=args.workers,
                  scheduler=args.scheduler, out=args.out, seed=args.sampler_seed,
                  progress=None)
    summary = args.out / "summary.md"
    print(f"{len(result.trials)} trials in {args.out / 'trials.csv'}; summary written to "
          f"{summary}\n")
    print(summary.read_text(encoding="utf-8").split("![")[0])
    if not result.best:
        unmet = ", ".join(args.constraint)
        print(f"cosim: no trial is feasible{': none meets ' + unmet if unmet else ''}",
              file=sys.stderr)
        return 1
    return 0


def _tune_study(args) -> int:
    from .api import tune_study
    _at_least_one("--workers", args.workers)
    results = tune_study(trials=args.trials, constant_trials=args.constant_trials,
                         seeds=args.seeds, ssp=args.ssp, build_dir=args.build_dir,
                         fmi_version=args.fmi_version, stop_time=args.stop_time,
                         workers=args.workers, scheduler=args.scheduler, out=args.out,
                         progress=None)
    summary = args.out / "summary.md"
    print(f"{sum(len(r.trials) for r in results.values())} trials in {args.out}; summary "
          f"written to {summary}\n")
    print(summary.read_text(encoding="utf-8").split("## The Pareto fronts")[0])
    return 0


def _simulate(args) -> int:
    from .master.standalone import parse_assignments, simulate_alone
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


def _check(args) -> int:
    from tqdm import tqdm

    from .checking.report import markdown, write_json
    from .checking.runner import CheckOptions, check_fmus
    from .master.standalone import parse_assignments
    _at_least_one("--jobs", args.jobs)
    if args.sequences < 0:
        raise ValueError(f"--sequences {args.sequences}: must be 0 or more")
    options = CheckOptions(sequences=args.sequences, seed=args.seed,
                           start_values=parse_assignments(args.set),
                           inputs_csv=str(args.inputs) if args.inputs else None,
                           python=str(args.python) if args.python else None,
                           hang_timeout=args.timeout, jobs=args.jobs or os.cpu_count() or 1,
                           checks=tuple(args.only) or None)
    with tqdm(desc="cosim check", unit="row", file=sys.stderr, disable=None,
              leave=False) as bar:
        rows = check_fmus(args.fmus, options, progress=lambda row: bar.update())
    print(markdown(rows), end="")
    if args.json is not None:
        write_json(rows, args.json)
    return 0 if all(row.passed for row in rows) else 1


class _DefaultsOnceFormatter(argparse.ArgumentDefaultsHelpFormatter):
    """Appends "(default: VALUE)" to an option's help unless the help states its default itself
    (an option whose default is None says what that means, e.g. "(default: one per core)")."""

    def _get_help_string(self, action):
        if "(default:" in (action.help or "") or action.required:
            return action.help
        return super()._get_help_string(action)


def make_parser() -> argparse.ArgumentParser:
    """The argument parser of ``cosim`` (every option with its default)."""
    formatter = _DefaultsOnceFormatter
    parser = argparse.ArgumentParser(
        prog="cosim", formatter_class=formatter,
        description="Flexible-robot co-simulation: build the FMUs and run them. Exit codes: 0 "
                    "done, 1 a run stopped early (its results are kept), 2 bad input, 130 "
                    "interrupted.")
    parser.add_argument("--debug", action="store_true",
                        help="show the Python traceback of an error")
    commands = parser.add_subparsers(dest="command", required=True)

    def add_version_option(command, default=2):
        command.add_argument("--fmi-version", type=int, choices=sorted(FMI_VERSIONS),
                             default=default,
                             help="the FMUs of FMI 2.0 (BUILD_DIR/fmus) or FMI 3.0 "
                                  "(BUILD_DIR/fmus3)" + ("" if default else " (default: both)"))

    build = commands.add_parser("build", formatter_class=formatter,
                                help="build the FMUs, FMI 2.0 into BUILD_DIR/fmus/<Model>.fmu and "
                                     "FMI 3.0 into BUILD_DIR/fmus3/<Model>.fmu, and, when all are "
                                     "built, the SSP packages BUILD_DIR/ssp/FlexibleRobot.ssp "
                                     "(FMI 2.0) and FlexibleRobot-fmi3.ssp (FMI 3.0)")
    build.add_argument("models", nargs="*", metavar="MODEL",
                       help=f"FMUs to build (default: all of {', '.join(FMU_SOURCES)})")
    build.add_argument("--build-dir", type=Path, default=DEFAULT_BUILD_DIR,
                       help="root folder of the build products")
    build.add_argument("--self-contained", action="store_true",
                       help="FMUs that bring their own Python (this interpreter's library, "
                            "standard library and the FMU's packages, for x86-64 Linux): "
                            "they run in any FMI tool with nothing installed (default: lean "
                            "FMUs that run in the importer's Python)")
    add_platforms_option(build)
    build.set_defaults(handler=_build)

    describe = commands.add_parser("describe", formatter_class=formatter,
                                   help="print the variable table of a built FMU (Markdown)")
    describe.add_argument("model", choices=sorted(FMU_SOURCES), help="the FMU to describe")
    describe.add_argument("--build-dir", type=Path, default=DEFAULT_BUILD_DIR,
                          help="root folder of the build products")
    add_version_option(describe)
    describe.set_defaults(handler=_describe)

    def add_package_option(command):
        command.add_argument("--ssp", type=Path, default=None,
                             help="the SSP package (default: BUILD_DIR/ssp/FlexibleRobot.ssp, "
                                  "or FlexibleRobot-fmi3.ssp with --fmi-version 3)")
        command.add_argument("--build-dir", type=Path, default=DEFAULT_BUILD_DIR,
                             help="root folder of the build products")
        add_version_option(command)

    def add_dask_options(command, seeds=10, per="combination"):
        command.add_argument("--seeds", type=int, default=seeds,
                             help=f"noise seeds 1..N per {per}")
        command.add_argument("--workers", type=int, default=None,
                             help="worker processes of the local Dask cluster (default: one per "
                                  "core)")
        command.add_argument("--scheduler", default=None, metavar="ADDRESS",
                             help="run on an existing Dask scheduler (e.g. tcp://host:8786) "
                                  "instead (default: a local cluster of --workers processes)")
        command.add_argument("--stop-time", type=float, default=None,
                             help="stop time [s] (default: the SSD's default experiment, 42 s)")

    exporting = commands.add_parser("export", formatter_class=formatter,
                                    help="write the FMUs, the SSP, the parameter sets and a README "
                                         "on running them in other tools into DIR")
    exporting.add_argument("destination", type=Path, metavar="DIR", help="the folder to write")
    exporting.add_argument("--build-dir", type=Path, default=DEFAULT_BUILD_DIR,
                           help="root folder of the build products")
    add_version_option(exporting, default=None)
    exporting.add_argument("--self-contained", action="store_true",
                           help="export self-contained FMUs, made from the build's lean ones "
                                "(see 'cosim build --self-contained'); a build of "
                                "self-contained FMUs is exported as such either way")
    add_platforms_option(exporting)
    exporting.set_defaults(handler=_export)

    listing = commands.add_parser("list", formatter_class=formatter,
                                  help="list the scenarios of the SSP package")
    add_package_option(listing)
    listing.set_defaults(handler=_list)

    run = commands.add_parser("run", formatter_class=formatter,
                              help="run a scenario (or all) through the four FMUs")
    run.add_argument("scenario", help="a scenario id (see 'cosim list') or 'all'")
    run.add_argument("--stop-time", type=float, default=None,
                     help="stop time [s] (default: the SSD's default experiment, 42 s)")
    run.add_argument("--step", type=float, default=None,
                     help="communication step [s] (default: the SSD's, 1 ms)")
    run.add_argument("--algorithm", choices=["gauss-seidel", "jacobi"], default="gauss-seidel",
                     help="exchange ordering")
    run.add_argument("--set", action="append", default=[], metavar="INSTANCE.PARAMETER=VALUE",
                     help="override a parameter after the scenario's; repeatable (default: "
                          "none)")
    run.add_argument("--out", type=Path, default=Path("results"),
                     help="results folder; a run writes OUT/<scenario>/")
    run.add_argument("--csv-every", type=int, default=1,
                     help="write every N-th communication point to results.csv (metrics use all)")
    run.add_argument("--force", action="store_true",
                     help="replace the results of an earlier run in OUT (otherwise refused)")
    run.add_argument("--workers", type=int, default=None,
                     help="with 'all': scenarios run at once, each in a worker process (default: "
                          "one per core; 1 runs them one after another in this process)")
    run.add_argument("--real-time", type=float, nargs="?", const=1.0, default=None,
                     metavar="FACTOR",
                     help="pace the run so that simulated time advances FACTOR times as fast as "
                          "the wall clock (FACTOR 1 when omitted); metrics.json gains the "
                          "deadline statistics, see README (default: not paced, as fast as "
                          "it runs)")
    run.add_argument("--animate", action="store_true",
                     help="also write OUT/<scenario>/arm.gif (see 'cosim animate'; needs every "
                          "point in results.csv)")
    add_package_option(run)
    run.set_defaults(handler=_run)

    sweep = commands.add_parser("sweep", formatter_class=formatter,
                                help="Monte Carlo and parameter sweeps on Dask, with paired "
                                     "statistics of the paper's claims")
    sweep.add_argument("scenarios", metavar="SCENARIO[,SCENARIO...]",
                       help="comma-separated scenario ids")
    sweep.add_argument("--vary", action="append", default=[], metavar="INSTANCE.PARAMETER=V1,V2",
                       help="values to sweep; repeatable, every combination is run (default: "
                            "none, only the seeds vary)")
    add_dask_options(sweep)
    sweep.add_argument("--step", type=float, default=None,
                       help="communication step [s] (default: the SSD's, 1 ms)")
    sweep.add_argument("--out", type=Path, default=Path("sweep"),
                       help="folder of runs.csv (resumed when present), summary.md, box plots, "
                            "adaptation_distributions.png")
    add_package_option(sweep)
    sweep.set_defaults(handler=_sweep)

    study = commands.add_parser("study", formatter_class=formatter,
                                help="where the paper's claims hold: conditions (noise burst, "
                                     "angle bias, payload mismatch, noise x0.25 and x4, "
                                     "actuator torque offset 20 and 60 N.m, FLS gain) x "
                                     "scenarios x seeds on Dask, verdicts of the tracking and "
                                     "vibration claims per condition, how the FLS and the "
                                     "FLAEKF acted")
    add_dask_options(study)
    study.add_argument("--out", type=Path, default=Path("study"),
                       help="folder of runs.csv (resumed when present), summary.md, claims.png, "
                            "adaptation_distributions.png")
    add_package_option(study)
    study.set_defaults(handler=_study)

    tuning = commands.add_parser(
        "tune", formatter_class=formatter,
        help="search tunable parameters of a scenario for the lowest metrics on Dask "
             "(Optuna's TPE), every trial on the same noise seeds; trials.csv, best.json, "
             "summary.md and figures in OUT")
    tuning.add_argument("scenario", help="a scenario id (see 'cosim list')")
    tuning.add_argument("--vary", action="append", default=[],
                        metavar="INSTANCE.PARAMETER=LO:HI[:log]",
                        help="a tunable Real parameter and its range (':log': searched on a "
                             "logarithmic scale); repeatable (default: none)")
    tuning.add_argument("--scale", action="append", default=[],
                        metavar="INSTANCE.A,INSTANCE.B=LO:HI[:log]",
                        help="one factor g in [LO, HI] multiplying the scenario's values of "
                             "these tunable parameters together (e.g. "
                             "controller.Kp,controller.Kd=0.2:20:log: the PD gains scaled "
                             "by g); repeatable (default: none)")
    tuning.add_argument("--objective", action="append", required=True, metavar="METRIC",
                        help="a metric to minimise (a key of metrics.json, e.g. "
                             "rms_tracking_error); give two for their Pareto front")
    tuning.add_argument("--constraint", action="append", default=[],
                        metavar="METRIC<=VALUE",
                        help="a bound on a metric's mean over the seeds (<= or >=); a tune "
                             "in which no trial meets it exits 1; repeatable (default: none)")
    tuning.add_argument("--trials", type=int, default=50,
                        help="trials in all (those already in OUT/trials.csv count)")
    add_dask_options(tuning, seeds=5, per="trial (the same for every trial)")
    tuning.add_argument("--step", type=float, default=None,
                        help="communication step [s] (default: the SSD's, 1 ms)")
    tuning.add_argument("--set", action="append", default=[], metavar="INSTANCE.PARAMETER=VALUE",
                        help="a parameter for every run, after the scenario's; repeatable "
                             "(default: none)")
    tuning.add_argument("--sampler-seed", type=int, default=0,
                        help="seed of the optimizer's random choices")
    tuning.add_argument("--out", type=Path, required=True,
                        help="folder of tune.json, trials.csv and runs.csv (resumed when "
                             "present), best.json, summary.md and the figures")
    add_package_option(tuning)
    tuning.set_defaults(handler=_tune)

    tune_study = commands.add_parser(
        "tune-study", formatter_class=formatter,
        help="could any tuning make the FLS suppress vibration? Pareto fronts of RMS tracking "
             "error against RMS tip deflection for fls-lqg-ekf and fls-lqg-flaekf over Ks, Kn, "
             "against the same laws with a constant gain, on the same seeds; verdicts at 95 %%")
    tune_study.add_argument("--trials", type=int, default=100,
                            help="trials of each FLS search (resumed when OUT holds some)")
    tune_study.add_argument("--constant-trials", type=int, default=25,
                            help="trials of each constant-gain search")
    add_dask_options(tune_study, seeds=3, per="trial (the same for every trial)")
    tune_study.add_argument("--out", type=Path, default=Path("tune"),
                            help="folder of the four tunes (OUT/<search>/), summary.md, "
                                 "fronts.png, hypervolume.png")
    add_package_option(tune_study)
    tune_study.set_defaults(handler=_tune_study)

    animating = commands.add_parser("animate", formatter_class=formatter,
                                    help="animate the arm of a run from RESULTS_DIR/results.csv "
                                         "as a GIF (links along their mode shapes, deflections "
                                         "magnified, reference, tip trace, t, lambda, alpha)")
    animating.add_argument("results_dir", type=Path, metavar="RESULTS_DIR",
                           help="a scenario's results folder (OUT/<scenario>)")
    animating.add_argument("--out", type=Path, default=None,
                           help="the GIF to write (default: RESULTS_DIR/arm.gif)")
    animating.add_argument("--fps", type=float, default=20.0,
                           help="frames per second, one per 1/fps s of simulated time")
    animating.add_argument("--exaggerate", type=float, default=10.0,
                           help="magnification K of the links' transverse deflections")
    animating.set_defaults(handler=_animate)

    simulate = commands.add_parser("simulate", formatter_class=formatter,
                                   help="simulate one built FMU alone, inputs at their start values")
    simulate.add_argument("model", choices=sorted(FMU_SOURCES), help="the FMU to simulate")
    simulate.add_argument("--stop-time", type=float, default=10.0, help="stop time [s]")
    simulate.add_argument("--step", type=float, default=1e-3, help="communication step [s]")
    simulate.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                          help="start value of a parameter or input; repeatable (default: "
                               "none, the FMU's start values)")
    simulate.add_argument("--out", type=Path, default=None,
                          help="CSV file for the results (default: none, only the final state "
                               "is printed)")
    simulate.add_argument("--build-dir", type=Path, default=DEFAULT_BUILD_DIR,
                          help="root folder of the build products")
    add_version_option(simulate)
    simulate.set_defaults(handler=_simulate)

    checking = commands.add_parser(
        "check", formatter_class=formatter,
        help="the conformance suite on any FMI 2.0 or 3.0 FMU, co-simulation or Model "
             "Exchange: static checks, the FMI contract under misuse and random call "
             "sequences, each probe in a process of its own; a Markdown table (exit 0: every "
             "row holds, 1: not)")
    checking.add_argument("fmus", nargs="+", type=Path, metavar="FMU", help="the FMUs to check")
    checking.add_argument("--json", type=Path, default=None, metavar="FILE",
                          help="also write the rows as JSON to FILE (default: none)")
    checking.add_argument("--sequences", type=int, default=100, metavar="N",
                          help="random call sequences per FMU (0: none)")
    checking.add_argument("--seed", type=int, default=0, help="seed of the call sequences")
    checking.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                          help="start value of the contract probes' runs, for each FMU that "
                               "has NAME; repeatable (the call sequences use the FMUs' own) "
                               "(default: none, the FMUs' start values)")
    checking.add_argument("--inputs", type=Path, default=None, metavar="CSV",
                          help="input values of the probes' runs, one row per step (a header "
                               "of variable names; the first column, time, is not read) "
                               "(default: the inputs' start values)")
    checking.add_argument("--python", type=Path, default=None,
                          help="the Python of the probe processes, e.g. a venv an FMU is to "
                               "run in; it needs fmpy and hypothesis (default: this one)")
    checking.add_argument("--timeout", type=float, default=HANG_TIMEOUT, metavar="SECONDS",
                          help="a probe that gives no answer for this long is killed and its "
                               "row is 'hung'")
    checking.add_argument("--jobs", type=int, default=None,
                          help="probe processes at a time (default: one per core)")
    checking.add_argument("--only", action="append", default=[], metavar="CHECK",
                          help="run only this row (its key, as in the JSON; an unknown key "
                               "is refused with the list); repeatable (default: every row)")
    checking.set_defaults(handler=_check)
    return parser


def _platforms(text: str) -> tuple[str, ...]:
    chosen = tuple(p.strip() for p in text.split(",") if p.strip())
    unknown = [p for p in chosen if p not in PLATFORMS]
    if unknown or "linux" not in chosen:
        raise argparse.ArgumentTypeError(
            f"{text!r}: a comma-separated list of linux and windows, with linux")
    return chosen


def add_platforms_option(parser) -> None:
    """``--platforms``, of the self-contained FMUs."""
    parser.add_argument("--platforms", type=_platforms, default=PLATFORMS, metavar="LIST",
                        help="with --self-contained: the platforms each FMU serves, "
                             "'linux,windows' or 'linux' (Windows: the embeddable CPython and "
                             "Windows wheels from PyPI, cached in ~/.cache/flexible-robot-cosim; "
                             "needs mingw-w64, Debian's gcc-mingw-w64-x86-64) "
                             "(default: linux,windows)")


def main(argv=None) -> int:
    """Entry point of ``cosim``; returns the exit code (see ``cosim --help``)."""
    args = make_parser().parse_args(argv)
    try:
        with warnings.catch_warnings():
            warnings.showwarning = _warning_printer()
            return args.handler(args)
    except KeyboardInterrupt:
        _report(args, "interrupted: the results so far are kept")
        return 130
    except ValueError as error:  # bad input, ConfigurationError included
        _report(args, f"error: {error}")
        return 2
    except (StandaloneRunError, CosimError) as error:
        _report(args, str(error))
        return 1
    except Exception as error:  # a bug: say so in one paragraph, the traceback with --debug
        _report(args, f"internal error: {type(error).__name__}: {error} "
                      "(run with --debug for the traceback)")
        return 1


def entry():
    """The ``cosim`` command: :func:`main`, then an exit without interpreter finalisation.

    Every result is written, every FMU instance freed and every file closed when
    :func:`main` returns; what is left is tearing down the modules (0.15 s with numpy, scipy and
    matplotlib loaded) and pythonfmu's embedded interpreter state, which now and then aborts a
    process at exit (FMI-NOTES; seen as ``corrupted double-linked list``, exit -6, after a
    successful run).  So the exit code is returned at once after removing the unpacked FMUs
    and flushing stdout and stderr.
    """
    code = main()
    extraction = sys.modules.get(f"{__package__}.master.extraction")
    if extraction is not None:  # FMUs were unpacked
        extraction.remove_extractions()
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)


def _warning_printer():
    """``warnings.showwarning`` printing the master's warnings as ``cosim: warning: ...`` once
    each (``run all`` issues one per scenario), others as Python does."""
    shown, python = set(), warnings.showwarning

    def show(message, category, filename, lineno, file=None, line=None):
        if not issubclass(category, OpenInputsWarning):
            return python(message, category, filename, lineno, file, line)
        if str(message) not in shown:
            shown.add(str(message))
            print(f"cosim: warning: {message}", file=sys.stderr, flush=True)

    return show


def _report(args, message: str):
    if args.debug:
        traceback.print_exc()
    print(f"cosim: {message}", file=sys.stderr)
