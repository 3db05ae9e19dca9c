"""Monte Carlo and parameter sweeps on Dask (``dask.distributed``).

Every combination of scenario × noise seed × varied parameter values is one task: a full
co-simulation through the SSP package, run in a Dask worker (which loads the FMUs itself)
and returning its metrics.  Rows go to ``runs.csv`` as tasks finish; a sweep started again
into the same folder skips the runs already there.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass
import itertools
import math
import os
from pathlib import Path
import time

from tqdm import tqdm

from ..errors import ConfigurationError
from ..reporting.metrics import METRIC_NAMES
from ..master.extraction import stored
from ..master.scenario import simulate_scenario
from ..master.standalone import parse_value
from .cluster import dask_client

SEED_PARAMETER = "plant.seed"
STATUS_COLUMNS = ("status", "status_time", "error")


@dataclass(frozen=True)
class SweepTask:
    """One run of a sweep: a scenario, a seed of the plant's noise, and varied values; in a
    study, also the condition it runs under (a label and its fixed overrides)."""

    scenario: str
    seed: int
    varied: tuple = ()
    condition: str = ""
    settings: tuple = ()

    @property
    def key(self) -> str:
        """Identifies the run in ``runs.csv`` (for resuming)."""
        values = ";".join(f"{name}={value!r}" for name, value in self.varied)
        key = f"{self.scenario}|seed={self.seed}|{values}"
        return f"{self.condition}|{key}" if self.condition else key

    @property
    def overrides(self) -> dict:
        return {SEED_PARAMETER: self.seed, **dict(self.settings), **dict(self.varied)}


def parse_vary(assignments) -> dict:
    """``["inst.param=v1,v2", ...]`` → ``{"inst.param": [v1, v2]}`` (values typed as by --set).

    Raises
    ------
    ValueError
        For an assignment without values, or a value that is not a number or true/false.
    """
    varied = {}
    for assignment in assignments:
        name, sep, text = assignment.partition("=")
        if not sep or not name.strip() or not text.strip():
            raise ValueError(f"--vary {assignment!r}: expected INSTANCE.PARAMETER=V1,V2,...")
        varied[name.strip()] = [parse_value(name.strip(), v.strip()) for v in text.split(",")]
    if SEED_PARAMETER in varied:
        raise ValueError(f"--vary {SEED_PARAMETER}: the seeds are set with --seeds")
    return varied


def sweep_tasks(scenarios, seeds: int, varied: dict | None = None) -> list[SweepTask]:
    """Every combination, seeds 1 … ``seeds``, in a stable order."""
    if seeds < 1:
        raise ConfigurationError(f"--seeds {seeds}: must be >= 1")
    varied = varied or {}
    names = list(varied)
    combinations = list(itertools.product(*(varied[n] for n in names))) or [()]
    return [SweepTask(scenario, seed, tuple(zip(names, values)))
            for scenario in scenarios for values in combinations for seed in range(1, seeds + 1)]


#: Tasks this worker process has run.
_TASKS_RUN = [0]
#: Columns of ``workers.csv``: which worker ran a task, as its how-manieth, its memory after
#: it [MB] and how long it took [s].
WORKER_COLUMNS = ("key", "worker", "task_number", "rss_mb", "task_time")


def resident_memory_mb() -> float:
    """This process's resident set size [MB] (Linux ``/proc``; NaN elsewhere)."""
    try:
        with open("/proc/self/statm", encoding="ascii") as stream:
            return int(stream.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20
    except (OSError, ValueError, IndexError):
        return math.nan


def run_task(package: bytes, task: SweepTask, stop_time=None, step=None) -> dict:
    """Run one task (in a Dask worker); never raises: a failure is a row with its message.

    Besides the row of ``runs.csv`` it returns ``worker`` (the process id), ``task_number``,
    ``rss_mb`` and ``task_time``: see :data:`WORKER_COLUMNS`.
    """
    began = time.perf_counter()
    _TASKS_RUN[0] += 1
    row = {"key": task.key, "condition": task.condition, "scenario": task.scenario,
           "seed": task.seed, **dict(task.varied)}
    row |= _run_task(package, task, stop_time, step)
    return row | {"worker": os.getpid(), "task_number": _TASKS_RUN[0],
                  "rss_mb": resident_memory_mb(), "task_time": time.perf_counter() - began}


def _run_task(package: bytes, task: SweepTask, stop_time, step) -> dict:
    path = stored(package, ".ssp")  # one copy of the package per worker process, removed at exit
    try:
        _, metrics, _, _ = simulate_scenario(path, task.scenario, stop_time, step,
                                             overrides=task.overrides)
    except Exception as error:  # bad input or a bug: recorded, the other tasks go on
        return {"status": "failed", "error": str(error)}
    return {k: metrics.get(k) for k in (*STATUS_COLUMNS, *METRIC_NAMES)}


class RunsFile:
    """``runs.csv``: one row per finished run, appended and flushed as runs arrive (or
    another CSV of rows: ``columns``; ``holds`` names what, for the refusal of a file of
    other columns)."""

    def __init__(self, path: Path, varied_names=(), conditions: bool = False, columns=None,
                 holds: str = "sweep"):
        self.path = path
        self.columns = (list(columns) if columns is not None
                        else self.columns_of(varied_names, conditions))
        if path.exists():
            with open(path, newline="", encoding="utf-8") as stream:
                header = next(csv.reader(stream), None)
            if header != self.columns:
                raise ConfigurationError(f"{path} holds another {holds} (columns {header}); "
                                         "use another --out")
        else:
            path.parent.mkdir(parents=True, exist_ok=True)
            with open(path, "w", newline="", encoding="utf-8") as stream:
                csv.writer(stream).writerow(self.columns)

    @staticmethod
    def columns_of(varied_names=(), conditions: bool = False) -> list[str]:
        """The columns of ``runs.csv``: the run's key (a study: its condition), scenario,
        seed, varied values, status and metrics."""
        return ["key", *(["condition"] if conditions else []), "scenario", "seed",
                *varied_names, *STATUS_COLUMNS, *METRIC_NAMES]

    def rows(self) -> list[dict]:
        with open(self.path, newline="", encoding="utf-8") as stream:
            return list(csv.DictReader(stream))

    def finished(self) -> set:
        return {row["key"] for row in self.rows()}

    def append(self, row: dict):
        with open(self.path, "a", newline="", encoding="utf-8") as stream:
            csv.writer(stream).writerow(["" if row.get(c) is None else row.get(c)
                                         for c in self.columns])


def run_sweep(package: Path, tasks: list, out: Path | None, stop_time=None, step=None,
              workers: int | None = None, scheduler: str | None = None,
              progress: bool | None = None) -> list[dict]:
    """Run the tasks (those not yet in ``out/runs.csv``) on Dask; returns every row.

    Parameters
    ----------
    out : Path or None
        Where ``runs.csv`` and ``workers.csv`` are streamed (and resumed from); None keeps
        the rows in memory only.
    workers : int, optional
        Worker processes of the local cluster (default: one per core this process may use).
    scheduler : str, optional
        Address of an existing Dask scheduler; then ``workers`` is not used.
    progress : bool, optional
        Show a progress bar (default: when the terminal is interactive).

    Returns
    -------
    list of dict
        With ``out``, the rows of ``runs.csv`` as text; without, the rows as the runs gave
        them (typed, the ``runs.csv`` columns only), in the order they finished.
    """
    from dask.distributed import as_completed

    varied_names = [name for name, _ in tasks[0].varied] if tasks else []
    conditions = any(t.condition for t in tasks)
    if out is None:
        runs, workers_file, done = None, None, set()
        columns = RunsFile.columns_of(varied_names, conditions)
        kept = []
    else:
        runs = RunsFile(out / "runs.csv", varied_names, conditions)
        workers_file = RunsFile(out / "workers.csv", columns=WORKER_COLUMNS)
        done = runs.finished()
    pending = [t for t in tasks if t.key not in done]
    if pending:
        with dask_client(workers, scheduler) as client:
            payload = client.scatter(Path(package).read_bytes(), broadcast=True)
            futures = [client.submit(run_task, payload, task, stop_time, step, pure=False)
                       for task in pending]
            bar = tqdm(total=len(tasks), initial=len(tasks) - len(pending), desc="sweep",
                       unit="run", disable=None if progress is None else not progress)
            for future in as_completed(futures):
                row = future.result()
                if runs is None:
                    kept.append({c: row.get(c) for c in columns})
                else:
                    runs.append(row)
                    workers_file.append(row)
                bar.update(1)
            bar.close()
    return kept if runs is None else runs.rows()
