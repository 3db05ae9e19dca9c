"""A tune's trials: one trial is a set of parameter values run on the noise seeds 1..S (common
random numbers), judged by each metric's mean over the seeds with its 95 % interval; its row
in ``trials.csv``; and the Pareto front and hypervolume of a set of trials.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import stats

from .search_space import TUNABLE_METRICS

COMPLETED = "completed"
#: A failed trial's message in trials.csv, at most (the run's whole message is in runs.csv).
MESSAGE_LENGTH = 400


def trial_columns(dimensions, objectives, constraints) -> list[str]:
    """The columns of ``trials.csv``: the trial's number, status, message and feasibility;
    each dimension's value and the parameters the factors set; the 95 % interval of each
    objective and constrained metric; every metric's mean over the seeds; the runs' wall time."""
    judged = list(dict.fromkeys([*objectives, *(c.metric for c in constraints)]))
    scaled = [p for d in dimensions if d.scale for p in d.parameters]
    return ["trial", "status", "error", "feasible", *(d.name for d in dimensions), *scaled,
            *(f"{m}_{end}" for m in judged for end in ("ci_low", "ci_high")),
            *TUNABLE_METRICS, "wall_time"]


def interval(values) -> tuple[float, float, float]:
    """(mean, low, high): the mean and its 95 % interval (Student's t; NaN bounds for one
    value)."""
    values = np.asarray(values, dtype=float)
    mean = float(np.mean(values))
    if len(values) < 2:
        return mean, math.nan, math.nan
    half = float(stats.t.ppf(0.975, len(values) - 1) * np.std(values, ddof=1)
                 / math.sqrt(len(values)))
    return mean, mean - half, mean + half


def _number(value):
    """A metric of a run as float (None and empty cells as NaN)."""
    return math.nan if value in (None, "") else float(value)


def trial_row(number: int, values: dict, dimensions, runs, objectives, constraints) -> dict:
    """The row of a finished trial.

    Parameters
    ----------
    number : int
        The trial's number (0, 1, ...).
    values : dict
        ``{dimension name: value}``.
    dimensions : list of Dimension
        The search's dimensions (to write the parameters the factors set).
    runs : list of dict
        The trial's runs, one per seed (rows of ``runs.csv``).
    objectives : sequence of str
        The metrics minimised.
    constraints : sequence of Constraint
        Met by the means for the trial to be feasible.

    Returns
    -------
    dict
        :func:`trial_columns`.  A trial is ``completed`` when every run completed, and then
        feasible when every objective's mean is finite and every constraint is met; otherwise
        its status is the first failed run's (``diverged``, ``failed``) with that run's
        message, and it is infeasible.
    """
    runs = sorted(runs, key=lambda r: int(r["seed"]))
    row = {"trial": number, **values}
    for dimension in dimensions:
        if dimension.scale:
            row |= dimension.overrides(values[dimension.name])
    failed = [r for r in runs if r["status"] != COMPLETED]
    if failed:
        message = " ".join(line.strip() for line in str(failed[0].get("error") or "").splitlines())
        row |= {"status": failed[0]["status"], "feasible": False,
                "error": f"seed {failed[0]['seed']}: {message[:MESSAGE_LENGTH]}"}
    else:
        row |= {"status": COMPLETED, "error": ""}
    for metric in TUNABLE_METRICS:
        per_seed = [_number(r.get(metric)) for r in runs]
        row[metric] = math.nan if failed or not per_seed else interval(per_seed)[0]
    for metric in {*objectives, *(c.metric for c in constraints)}:
        if not failed:
            _, row[f"{metric}_ci_low"], row[f"{metric}_ci_high"] = interval(
                [_number(r.get(metric)) for r in runs])
    row["wall_time"] = sum(_number(r.get("wall_time")) for r in runs)
    if not failed:
        row["feasible"] = (all(math.isfinite(row[m]) for m in objectives)
                           and all(c.violation(row[c.metric]) <= 0.0 for c in constraints))
    return row


def finite(value) -> bool:
    """Whether ``value`` is a number other than NaN and ±inf (None is not)."""
    return value is not None and math.isfinite(value)


def violations(row: dict, constraints, objectives) -> dict:
    """Optuna's constraints of a trial (> 0: violated): that its runs completed, that they gave
    every objective, then each constraint on the means."""
    found = {"completed": 0.0 if row["status"] == COMPLETED else 1.0,
             "objectives": 0.0 if all(finite(row.get(m)) for m in objectives) else 1.0}
    for i, constraint in enumerate(constraints):
        value = row.get(constraint.metric)
        found[f"constraint {i}"] = (constraint.violation(value) if finite(value) else 1.0)
    return found


def pareto_front(points) -> np.ndarray:
    """Indices of the points no other point dominates (minimising every column), sorted by
    the first column."""
    points = np.asarray(points, dtype=float)
    if not len(points):
        return np.array([], dtype=int)
    kept = [i for i, p in enumerate(points)
            if not np.any(np.all(points <= p, axis=1) & np.any(points < p, axis=1))]
    return np.array(sorted(kept, key=lambda i: tuple(points[i])), dtype=int)


def hypervolume(points, reference) -> float:
    """The area dominated by two-objective ``points`` and bounded by ``reference`` (both
    minimised; points beyond the reference add nothing)."""
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    points = points[np.all(points < np.asarray(reference), axis=1)]
    area, ceiling = 0.0, float(reference[1])
    for x, y in points[pareto_front(points)]:
        area += (reference[0] - x) * (ceiling - y)
        ceiling = y
    return area
