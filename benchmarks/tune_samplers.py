"""Which optimizer suits a noisy co-simulation objective: Optuna's TPE (what ``cosim tune``
uses), Optuna's NSGA-II, scipy's ``differential_evolution`` and random search, at the same
budget of trials on the same objective.

The objective is the tune's: fls-lqg-ekf over Ks in [1, 100] and Kn in [0.5, 500] (both log),
each trial the mean over seeds 1..``--seeds`` of ``--stop-time`` s runs.  One objective: the
RMS tracking error, the best trial's mean after ``--trials`` trials.  Two objectives (with the
RMS tip deflection): the hypervolume of the feasible means, against the worst mean any method
found.  Every method is run with ``--replicates`` seeds of its own; trials are evaluated two
at a time (the cluster's workers), as the tune keeps as many in flight.  DE has no
two-objective form and is left out there.

    python benchmarks/tune_samplers.py [--ssp build/ssp/FlexibleRobot.ssp] [--trials 24]
                                       [--seeds 2] [--stop-time 3] [--replicates 5]

About 10 minutes on 2 cores with the defaults.
"""

import argparse
import math
from pathlib import Path
import statistics

import numpy as np
import optuna
from scipy.optimize import differential_evolution

from flexible_robot_cosim.orchestrator.api import _dimensions
from flexible_robot_cosim.orchestrator.sweeps.cluster import dask_client
from flexible_robot_cosim.orchestrator.sweeps.sweep import run_sweep
from flexible_robot_cosim.orchestrator.tuning.optimizer import Search, trial_tasks
from flexible_robot_cosim.orchestrator.tuning.search_space import checked
from flexible_robot_cosim.orchestrator.tuning.trials import hypervolume, trial_row

SCENARIO = "fls-lqg-ekf"
OBJECTIVES = ("rms_tracking_error", "rms_deflection")
BATCH = 2


class Evaluator:
    """Trial means of parameter points, by sweeps on one cluster."""

    def __init__(self, args, dimensions, address):
        self.args, self.dimensions, self.address = args, dimensions, address

    def __call__(self, points, objectives):
        tasks = {i: trial_tasks(SCENARIO, self.dimensions, p, self.args.seeds, {})
                 for i, p in enumerate(points)}
        rows = run_sweep(self.args.ssp, [t for ts in tasks.values() for t in ts], None,
                         stop_time=self.args.stop_time, scheduler=self.address, progress=False)
        by_key = {r["key"]: r for r in rows}
        return [trial_row(i, p, self.dimensions, [by_key[t.key] for t in tasks[i]], objectives,
                          ()) for i, p in enumerate(points)]


def _optuna(evaluate, dimensions, objectives, trials, seed, kind):
    search = Search(dimensions, objectives, (), seed)
    if kind != "tpe":  # the same study, another sampler
        sampler = (optuna.samplers.NSGAIISampler(seed=seed, population_size=8) if kind == "nsga2"
                   else optuna.samplers.RandomSampler(seed=seed))
        search.ask = lambda: _asked(search, sampler)
    found = []
    while len(found) < trials:
        asked = [search.ask() for _ in range(min(BATCH, trials - len(found)))]
        rows = evaluate([values for _, values in asked], objectives)
        for (trial, _), row in zip(asked, rows):
            row["trial"] = trial.number
            search.tell(trial, row)
            found.append(row)
    return found


def _asked(search, sampler):
    search.study.sampler = sampler
    trial = search.study.ask(search.distributions)
    return trial, dict(trial.params)


def _differential_evolution(evaluate, dimensions, objective, trials, seed):
    found = []
    bounds = [(math.log10(d.low), math.log10(d.high)) for d in dimensions]

    def points(xs):
        return [{d.name: 10.0 ** x for d, x in zip(dimensions, row)} for row in xs]

    def in_batches(function, xs):
        xs = list(xs)
        rows = evaluate(points(xs), (objective,))
        found.extend(rows)
        return [r[objective] if r["feasible"] else 1e3 for r in rows]

    population = 4  # × 2 dimensions = 8 a generation: 3 generations in 24 trials
    differential_evolution(lambda x: 0.0, bounds, popsize=population,
                           maxiter=max(0, trials // (population * len(dimensions)) - 1),
                           seed=seed, polish=False, updating="deferred", workers=in_batches,
                           init="latinhypercube")
    return found[:trials]


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ssp", type=Path, default=Path("build/ssp/FlexibleRobot.ssp"))
    parser.add_argument("--trials", type=int, default=24)
    parser.add_argument("--seeds", type=int, default=2)
    parser.add_argument("--stop-time", type=float, default=3.0)
    parser.add_argument("--replicates", type=int, default=5)
    args = parser.parse_args()
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    dimensions = checked(args.ssp, SCENARIO, _dimensions(
        {"controller.Ks": (1.0, 100.0, "log"), "controller.Kn": (0.5, 500.0, "log")}, {}), {})
    with dask_client(BATCH) as client:
        evaluate = Evaluator(args, dimensions, client.scheduler.address)
        single = {}
        for kind in ("tpe", "nsga2", "de", "random"):
            for seed in range(args.replicates):
                rows = (_differential_evolution(evaluate, dimensions, OBJECTIVES[0], args.trials,
                                                seed) if kind == "de" else
                        _optuna(evaluate, dimensions, OBJECTIVES[:1], args.trials, seed, kind))
                best = min(r[OBJECTIVES[0]] for r in rows if r["feasible"])
                single.setdefault(kind, []).append(best)
                print(f"one objective, {kind}, seed {seed}: best {best:.6f} m", flush=True)
        double = {}
        for kind in ("tpe", "nsga2", "random"):
            for seed in range(args.replicates):
                rows = _optuna(evaluate, dimensions, OBJECTIVES, args.trials, seed, kind)
                double.setdefault(kind, []).append(
                    [[r[m] for m in OBJECTIVES] for r in rows if r["feasible"]])
                print(f"two objectives, {kind}, seed {seed}: {len(rows)} trials", flush=True)
    reference = np.max([p for runs in double.values() for points in runs for p in points], axis=0)
    print(f"\n{args.trials} trials of {args.seeds} seeds x {args.stop_time:g} s, "
          f"{args.replicates} replicates each")
    print("| method | best RMS tracking error [mm] (median, worst) | hypervolume [mm²] "
          "(median, worst) |\n|---|---|---|")
    for kind in ("tpe", "nsga2", "de", "random"):
        volumes = [1e6 * hypervolume(points, reference) for points in double.get(kind, [])]
        best = single[kind]
        print(f"| {kind} | {1e3 * statistics.median(best):.3f}, {1e3 * max(best):.3f} | "
              + (f"{statistics.median(volumes):.4f}, {min(volumes):.4f} |" if volumes else "– |"))


if __name__ == "__main__":
    main()
