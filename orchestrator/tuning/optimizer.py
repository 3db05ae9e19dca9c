"""``cosim tune``'s search: Optuna's TPE sampler asks for trials, Dask runs them.

Each trial is one Dask task per noise seed (the sweeps' :func:`..sweeps.sweep.run_task`), so
the seeds of a trial run in parallel; as many trials are in flight as the cluster has
workers, so that a worker never waits for the optimizer.  Every run is appended to
``runs.csv`` as it finishes and every trial to ``trials.csv``; a tune started again into the
same folder gives the optimizer the finished trials back (and reuses the runs of a trial that
was in flight), then goes on to ``trials`` in all.

The sampler is TPE (Optuna's ``TPESampler``: multivariate, with the constant liar for the
trials in flight; for two objectives its multi-objective form, MOTPE).  It is made again
before each trial with a seed of the tune's seed and the trial's number, so that with one
worker the trials are a function of the finished ones: an interrupted tune resumes to the
same trials as one never interrupted.  When the scenario's own values lie inside the ranges
they are trial 0, so that the paper's tuning is measured on the same seeds.
"""

from __future__ import annotations

import json
import time

from tqdm import tqdm

from ..errors import ConfigurationError
from ..sweeps.cluster import dask_client
from ..sweeps.sweep import RunsFile, SweepTask, run_task
from ..results import typed_row
from .trials import finite as _finite
from .trials import pareto_front, trial_columns, trial_row, violations

#: Random trials before TPE models the results (Optuna's default).
STARTUP_TRIALS = 10


def _sampler(seed: int, number: int):
    import optuna
    return optuna.samplers.TPESampler(seed=seed * 1_000_003 + number, multivariate=True,
                                      constant_liar=True, n_startup_trials=STARTUP_TRIALS)


class Search:
    """The Optuna study of a tune.

    Parameters
    ----------
    dimensions, objectives, constraints
        As :func:`run_tune`.
    seed : int
        The sampler's seed.
    """

    def __init__(self, dimensions, objectives, constraints, seed: int):
        import optuna
        optuna.logging.set_verbosity(optuna.logging.WARNING)
        self.dimensions, self.objectives, self.constraints = dimensions, objectives, constraints
        self.seed = seed
        self.distributions = {d.name: optuna.distributions.FloatDistribution(d.low, d.high,
                                                                             log=d.log)
                              for d in dimensions}
        self.study = optuna.create_study(directions=["minimize"] * len(objectives))

    def _result(self, row: dict):
        """(values, constraints) the study is told of a trial's row (typed).  An infeasible
        trial's values are not used: those that are missing are told as 0."""
        values = [row[m] if _finite(row[m]) else 0.0 for m in self.objectives]
        return values, violations(row, self.constraints, self.objectives)

    def restore(self, rows):
        """Tell the study the finished trials of ``trials.csv`` (text rows), by number."""
        import optuna
        for row in sorted(map(typed_row, rows), key=lambda r: r["trial"]):
            values, constraints = self._result(row)
            self.study.add_trial(optuna.trial.create_trial(
                params={d.name: row[d.name] for d in self.dimensions},
                distributions=self.distributions, values=values, constraints=constraints))

    def enqueue_paper_point(self):
        """Trial 0 is the scenario's own values, where they lie inside every range."""
        point = {d.name: d.paper_value for d in self.dimensions}
        if all(d.low <= point[d.name] <= d.high for d in self.dimensions):
            self.study.enqueue_trial(point)

    def ask(self):
        """The next trial (its number and values)."""
        self.study.sampler = _sampler(self.seed, len(self.study.trials))
        trial = self.study.ask(self.distributions)
        return trial, {d.name: trial.params[d.name] for d in self.dimensions}

    def tell(self, trial, row: dict):
        """Give the study a finished trial's row (:func:`.trials.trial_row`)."""
        values, constraints = self._result(row)
        for key, value in constraints.items():
            trial.set_constraint(key, value)
        self.study.tell(trial, values)

    def best(self) -> str:
        """The best so far, for the progress bar."""
        import optuna
        feasible = [t.values for t in self.study.get_trials(
            deepcopy=False, states=(optuna.trial.TrialState.COMPLETE,))
            if all(v <= 0.0 for v in t.constraints.values())]
        if not feasible:
            return "none feasible yet"
        if len(self.objectives) == 1:
            return f"best {self.objectives[0]} {min(v[0] for v in feasible):.5g}"
        return f"Pareto front {len(pareto_front(feasible))} trials"


def trial_tasks(scenario, dimensions, values, seeds, settings) -> list[SweepTask]:
    """The runs of a trial: one per seed, with the parameters its values set."""
    overrides = {}
    for dimension in dimensions:
        overrides |= dimension.overrides(values[dimension.name])
    return [SweepTask(scenario, seed, tuple(overrides.items()), settings=tuple(settings.items()))
            for seed in range(1, seeds + 1)]


def workers_of(client) -> int:
    """The worker threads of a Dask cluster (each runs one task at a time)."""
    return max(1, sum(client.nthreads().values()))


def claim_tune_folder(out, setup) -> None:
    """Write ``out/tune.json`` (the setup), or check that the tune in ``out`` has this setup.

    Raises
    ------
    ConfigurationError
        If ``out`` holds a tune of another setup (resuming it would mix two searches).
    """
    path = out / "tune.json"
    wanted = setup.as_json()
    if path.exists():
        found = json.loads(path.read_text(encoding="utf-8"))
        differ = sorted(k for k in wanted.keys() | found.keys() if wanted.get(k) != found.get(k))
        if differ:
            raise ConfigurationError(f"{out} holds a tune of another setup (it differs in "
                                     f"{', '.join(differ)}); use another --out")
    else:
        out.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(wanted, indent=2) + "\n", encoding="utf-8")


def run_tune(package, setup, trials: int, out, workers=None, scheduler=None,
             progress=None) -> list[dict]:
    """Run a tune (the trials not yet in ``out/trials.csv``) on Dask; returns every trial's
    row (text, as ``trials.csv`` holds it).

    Parameters
    ----------
    package : Path
        The SSP package.
    setup : TuneSetup
        What is searched, for what, on which seeds (checked).
    trials : int
        Trials in all (those already in ``trials.csv`` count).
    out : Path
        The folder of ``tune.json``, ``trials.csv`` and ``runs.csv`` (resumed when present).
    workers, scheduler, progress
        As :func:`..sweeps.sweep.run_sweep`.
    """
    from dask.distributed import as_completed

    dimensions, objectives, constraints = setup.dimensions, setup.objectives, setup.constraints
    scenario, seeds = setup.scenario, setup.seeds
    claim_tune_folder(out, setup)
    trials_file = RunsFile(out / "trials.csv", columns=trial_columns(dimensions, objectives,
                                                                     constraints), holds="tune")
    parameters = [p for d in dimensions for p in d.parameters]
    runs_file = RunsFile(out / "runs.csv", parameters)
    search = Search(dimensions, objectives, constraints, setup.seed)
    finished = trials_file.rows()
    search.restore(finished)
    if not finished:
        search.enqueue_paper_point()
    ran = {row["key"]: row for row in runs_file.rows()}
    if len(finished) >= trials:
        return finished
    bar = tqdm(total=trials, initial=len(finished), desc=f"tune {scenario}", unit="trial",
               disable=None if progress is None else not progress)
    began, done_here = time.perf_counter(), 0
    with dask_client(workers, scheduler) as client:
        payload = client.scatter(package.read_bytes(), broadcast=True)
        in_flight, owner, flow = {}, {}, as_completed()
        asked = len(finished)

        def finish(number):
            nonlocal done_here
            trial, values, runs = in_flight.pop(number)
            row = trial_row(number, values, dimensions, runs, objectives, constraints)
            search.tell(trial, row)
            trials_file.append(row)
            done_here += 1
            rate = 60.0 * done_here / max(time.perf_counter() - began, 1e-9)
            bar.set_postfix_str(f"{search.best()}, {rate:.2f} trials/min", refresh=False)
            bar.update(1)

        def refill():
            nonlocal asked
            while asked < trials and len(in_flight) < workers_of(client):
                trial, values = search.ask()
                asked += 1
                tasks = trial_tasks(scenario, dimensions, values, seeds, setup.settings)
                in_flight[trial.number] = (trial, values, [ran[t.key] for t in tasks
                                                           if t.key in ran])
                for task in tasks:
                    if task.key not in ran:
                        future = client.submit(run_task, payload, task, setup.stop_time, setup.step,
                                               pure=False, priority=-trial.number)
                        owner[future.key] = trial.number
                        flow.add(future)
                if len(in_flight[trial.number][2]) == seeds:  # every run was done before
                    finish(trial.number)

        refill()
        for future in flow:
            row = future.result()
            runs_file.append(row)
            number = owner.pop(future.key)
            runs = in_flight[number][2]
            runs.append({k: "" if v is None else str(v) for k, v in row.items()})
            if len(runs) == seeds:
                finish(number)
            refill()
    bar.close()
    return trials_file.rows()
