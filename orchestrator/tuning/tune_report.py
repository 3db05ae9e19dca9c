"""What a tune writes besides its trials: ``best.json``, ``summary.md`` and the figures
(objective against trial, response surface, Pareto front and hypervolume), the scenario's own
tuning (the paper's point, trial 0) marked on each."""

from __future__ import annotations

import json
from pathlib import Path
import shlex

import numpy as np

from ..reporting.metrics import METRIC_NAMES
from ..sweeps.sweep import SEED_PARAMETER
from ..results import typed_row
from .trials import COMPLETED, finite, hypervolume, pareto_front

FIGURES = ("objective_vs_trial.png", "response_surface.png", "pareto_front.png",
           "hypervolume.png")
#: The tune's outputs besides trials.csv and runs.csv (replaced at each call).
OUTPUTS = ("best.json", "summary.md", *FIGURES)


def typed_trials(rows) -> list[dict]:
    """Rows of ``trials.csv`` typed as :func:`..results.typed_row` types them, in trial
    order."""
    return sorted(map(typed_row, rows), key=lambda t: t["trial"])


def _finite(value) -> float | None:
    return value if finite(value) else None


def is_paper_point(trial: dict, dimensions) -> bool:
    """Whether ``trial`` ran the scenario's own values."""
    return all(trial[d.name] == d.paper_value for d in dimensions)


def paper_trial(trials, dimensions) -> dict | None:
    """Trial 0 when it is the scenario's own tuning, else None."""
    return next((t for t in trials[:1] if is_paper_point(t, dimensions)), None)


def best_trials(trials, objectives) -> list[dict]:
    """The feasible trial of the lowest mean (one objective), or the feasible trials on the
    Pareto front of the means (two), by the first objective."""
    feasible = [t for t in trials if t["feasible"]]
    if not feasible:
        return []
    if len(objectives) == 1:
        return [min(feasible, key=lambda t: (t[objectives[0]], t["trial"]))]
    front = pareto_front([[t[m] for m in objectives] for t in feasible])
    return [feasible[i] for i in front]


def run_command(scenario: str, trial: dict, dimensions, settings: dict, stop_time, package,
                seed: int = 1) -> str:
    """The ``cosim run`` command that runs ``trial`` of a tune of ``package`` on noise seed
    ``seed``."""
    words = ["cosim", "run", scenario, "--ssp", str(package)]
    for name, value in {**settings, **parameters_of(trial, dimensions),
                        SEED_PARAMETER: seed}.items():
        words += ["--set", f"{name}={value!r}"]
    if stop_time is not None:
        words += ["--stop-time", repr(stop_time)]
    return shlex.join(words)


def parameters_of(trial: dict, dimensions) -> dict:
    """``{instance.parameter: value}`` the trial set."""
    found = {}
    for dimension in dimensions:
        for name in dimension.parameters:
            found[name] = trial[name]
    return found


def _entry(trial, tune, package) -> dict:
    return {"trial": trial["trial"],
            "parameters": parameters_of(trial, tune.dimensions),
            "dimensions": {d.name: trial[d.name] for d in tune.dimensions},
            "objectives": {m: {"mean": trial[m], "ci_low": _finite(trial[f"{m}_ci_low"]),
                               "ci_high": _finite(trial[f"{m}_ci_high"])}
                           for m in tune.objectives},
            "metrics": {m: _finite(trial.get(m)) for m in METRIC_NAMES if m in trial},
            "command": run_command(tune.scenario, trial, tune.dimensions, tune.settings,
                                   tune.stop_time, package)}


def write_best(trials, tune, out: Path, package) -> Path:
    """``out/best.json``: the tune, its best trials (:func:`best_trials`) and the paper's
    point, each with its parameters, objectives and their 95 % intervals, every metric's
    mean (λ's and α's statistics among them) and the ``cosim run`` command of seed 1."""
    paper = paper_trial(trials, tune.dimensions)
    document = {"scenario": tune.scenario, "objectives": list(tune.objectives),
                "constraints": [str(c) for c in tune.constraints], "seeds": tune.seeds,
                "stop_time": tune.stop_time, "set": tune.settings, "trials": len(trials),
                "feasible": sum(t["feasible"] for t in trials),
                "best": [_entry(t, tune, package) for t in best_trials(trials, tune.objectives)],
                "paper": None if paper is None else _entry(paper, tune, package)}
    path = out / "best.json"
    path.write_text(json.dumps(document, indent=2) + "\n", encoding="utf-8")
    return path


def nadir(trials, objectives) -> np.ndarray:
    """The hypervolume's reference point: the worst mean of each objective over the feasible
    trials."""
    return np.max([[t[m] for m in objectives] for t in trials if t["feasible"]], axis=0)


def hypervolume_by_trial(trials, objectives, reference) -> np.ndarray:
    """The hypervolume of the feasible trials among the first n, for n = 1 … len(trials)."""
    points, found = [], []
    for trial in trials:
        if trial["feasible"]:
            points.append([trial[m] for m in objectives])
        found.append(hypervolume(points, reference) if points else 0.0)
    return np.array(found)


def pyplot():
    """matplotlib's pyplot, drawing to files (Agg)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def _mark_paper(axes, x, y, label="paper's tuning (trial 0)"):
    axes.plot(x, y, marker="*", markersize=16, color="tab:red", markeredgecolor="k",
              linestyle="none", label=label, zorder=5)


def _errors(trials, metric):
    means = np.array([t[metric] for t in trials])
    low = np.array([t[f"{metric}_ci_low"] if t[f"{metric}_ci_low"] is not None else np.nan
                    for t in trials])
    high = np.array([t[f"{metric}_ci_high"] if t[f"{metric}_ci_high"] is not None else np.nan
                     for t in trials])
    return means, np.nan_to_num(np.vstack([means - low, high - means]))


def _objective_figure(trials, tune, out):
    plt = pyplot()
    feasible = [t for t in trials if t["feasible"]]
    paper = paper_trial(trials, tune.dimensions)
    figure, axes = plt.subplots(len(tune.objectives), 1, squeeze=False,
                                figsize=(7, 3 * len(tune.objectives)))
    for axis, metric in zip(axes[:, 0], tune.objectives):
        means, errors = _errors(feasible, metric)
        axis.errorbar([t["trial"] for t in feasible], means, yerr=errors, fmt="o", ms=3,
                      color="tab:blue", alpha=0.6, label="trial: mean, 95 % interval")
        if len(tune.objectives) == 1 and feasible:
            best = np.minimum.accumulate(means)
            axis.step([t["trial"] for t in feasible], best, where="post", color="k",
                      label="best so far")
        failed = [t["trial"] for t in trials if not t["feasible"]]
        if failed and feasible:
            axis.plot(failed, [max(means)] * len(failed), "x", color="tab:gray",
                      label="infeasible or failed")
        if paper is not None and paper["feasible"]:
            _mark_paper(axis, paper["trial"], paper[metric])
        axis.set_ylabel(metric)
        axis.grid(alpha=0.3)
        axis.legend(fontsize=7)
    axes[-1, 0].set_xlabel("trial")
    return save_figure(figure, out, FIGURES[0])


def save_figure(figure, out: Path, name: str) -> Path:
    """Save ``figure`` as ``out/name`` (laid out, 100 dpi), close it; returns the path."""
    figure.tight_layout()
    path = out / name
    figure.savefig(path, dpi=100)
    pyplot().close(figure)
    return path


def _surface_figure(trials, tune, out):
    plt = pyplot()
    feasible = [t for t in trials if t["feasible"]]
    metric = tune.objectives[0]
    paper = paper_trial(trials, tune.dimensions)
    figure, axis = plt.subplots(figsize=(6.5, 5))
    x_dim = tune.dimensions[0]
    x = np.array([t[x_dim.name] for t in feasible])
    z = np.array([t[metric] for t in feasible])
    if len(tune.dimensions) == 1:
        order = np.argsort(x)
        axis.plot(x[order], z[order], "o-", ms=3)
        axis.set_ylabel(metric)
        if paper is not None and paper["feasible"]:
            _mark_paper(axis, paper[x_dim.name], paper[metric])
    else:
        y_dim = tune.dimensions[1]
        y = np.array([t[y_dim.name] for t in feasible])
        tx = np.log10(x) if x_dim.log else x
        ty = np.log10(y) if y_dim.log else y
        if len(feasible) >= 6:
            import matplotlib.tri as mtri
            try:
                grid = mtri.Triangulation(tx, ty)
                shown = axis.tricontourf(mtri.Triangulation(x, y, grid.triangles), z, levels=14,
                                         cmap="viridis", alpha=0.8)
                figure.colorbar(shown, ax=axis, label=f"{metric} (mean over the seeds)")
            except (RuntimeError, ValueError):  # collinear points: the scatter alone
                pass
        axis.scatter(x, y, c=z, cmap="viridis", edgecolors="k", s=18, label="trials")
        axis.set_ylabel(y_dim.name)
        axis.set_yscale("log" if y_dim.log else "linear")
        if paper is not None:
            _mark_paper(axis, paper[x_dim.name], paper[y_dim.name])
    axis.set_xscale("log" if x_dim.log else "linear")
    axis.set_xlabel(x_dim.name)
    axis.set_title(f"{tune.scenario}: {metric}", fontsize=9)
    axis.legend(fontsize=7)
    return save_figure(figure, out, FIGURES[1])


def _pareto_figure(trials, tune, out):
    plt = pyplot()
    a, b = tune.objectives
    feasible = [t for t in trials if t["feasible"]]
    front = best_trials(trials, tune.objectives)
    paper = paper_trial(trials, tune.dimensions)
    figure, axis = plt.subplots(figsize=(6.5, 5))
    axis.plot([t[a] for t in feasible], [t[b] for t in feasible], "o", color="tab:gray",
              ms=3, alpha=0.5, label="feasible trials")
    xs, x_errors = _errors(front, a)
    ys, y_errors = _errors(front, b)
    axis.errorbar(xs, ys, xerr=x_errors, yerr=y_errors, fmt="o-", ms=4, color="tab:blue",
                  label="Pareto front (means, 95 % intervals)")
    if paper is not None and paper["feasible"]:
        _mark_paper(axis, paper[a], paper[b])
    axis.set_xlabel(a)
    axis.set_ylabel(b)
    axis.set_title(f"{tune.scenario}: {len(front)} trials on the front", fontsize=9)
    axis.grid(alpha=0.3)
    axis.legend(fontsize=7)
    return save_figure(figure, out, FIGURES[2])


def _hypervolume_figure(trials, tune, out, reference):
    plt = pyplot()
    figure, axis = plt.subplots(figsize=(6.5, 3.5))
    axis.plot([t["trial"] for t in trials], hypervolume_by_trial(trials, tune.objectives,
                                                                 reference))
    axis.set_xlabel("trial")
    axis.set_ylabel("hypervolume")
    axis.set_title("hypervolume of the feasible trials so far (reference: the worst feasible "
                   "mean of each objective)", fontsize=8)
    axis.grid(alpha=0.3)
    return save_figure(figure, out, FIGURES[3])


def _fmt(trial, metric) -> str:
    mean, low, high = trial[metric], trial.get(f"{metric}_ci_low"), trial.get(f"{metric}_ci_high")
    if _finite(mean) is None:
        return "–"
    if _finite(low) is None or _finite(high) is None:
        return f"{mean:.5g}"
    return f"{mean:.5g} [{low:.5g}, {high:.5g}]"


def trial_table(trials, tune, extra=("residual_deflection", "lambda_above_band")) -> list[str]:
    """A Markdown table of ``trials``: number, dimensions, objectives with their intervals
    and the ``extra`` metrics' means."""
    extra = [m for m in extra if m not in tune.objectives]
    lines = ["| trial | " + " | ".join(d.name for d in tune.dimensions) + " | "
             + " | ".join(f"{m} [95 % CI]" for m in tune.objectives) + " | "
             + " | ".join(extra) + " |",
             "|" + "---|" * (1 + len(tune.dimensions) + len(tune.objectives) + len(extra))]
    for trial in trials:
        cells = [str(trial["trial"]), *(f"{trial[d.name]:.4g}" for d in tune.dimensions),
                 *(_fmt(trial, m) for m in tune.objectives),
                 *(f"{trial[m]:.4g}" if _finite(trial.get(m)) is not None else "–"
                   for m in extra)]
        lines.append("| " + " | ".join(cells) + " |")
    return lines


def write_tune_report(rows, tune, out: Path, package) -> Path:
    """Write ``out/best.json``, ``out/summary.md`` and the figures of :data:`FIGURES` that
    apply (the Pareto front and hypervolume for two objectives) of a tune of ``package``;
    returns the summary's path."""
    trials = typed_trials(rows)
    write_best(trials, tune, out, package)
    feasible = [t for t in trials if t["feasible"]]
    failed = [t for t in trials if t["status"] != COMPLETED]
    duration = "the SSD's stop time (42 s)" if tune.stop_time is None else f"{tune.stop_time:g} s"
    ranges = ", ".join(f"`{d.name}` in [{d.low:g}, {d.high:g}]{' (log)' if d.log else ''}"
                       for d in tune.dimensions)
    lines = [f"# Tune of {tune.scenario}", "",
             f"Minimising {' and '.join(f'`{m}`' for m in tune.objectives)} over {ranges}"
             + (f", subject to {', '.join(f'`{c}`' for c in tune.constraints)}"
                if tune.constraints else "")
             + (f", with {', '.join(f'`{k}` = {v!r}' for k, v in tune.settings.items())}"
                if tune.settings else "") + ". "
             f"Each trial runs noise seeds 1..{tune.seeds} (the same for every trial), "
             f"{duration} each; its value is the mean over the seeds, with the 95 % interval "
             "of the mean (Student's t). Optuna's TPE sampler, seed "
             f"{tune.seed}.", "",
             f"{len(trials)} trials: {len(feasible)} feasible, "
             f"{len(trials) - len(feasible) - len(failed)} completed but infeasible, "
             f"{len(failed)} did not complete.", ""]
    best = best_trials(trials, tune.objectives)
    paper = paper_trial(trials, tune.dimensions)
    if not best:
        unmet = ", ".join(map(str, tune.constraints))
        lines += ["**No trial is feasible**" + (f": none meets {unmet}." if unmet else "."), ""]
    else:
        title = "Best trial" if len(tune.objectives) == 1 else "The Pareto front (means)"
        lines += [f"## {title}", "", *trial_table(best, tune), ""]
        lines += [f"Run trial {best[0]['trial']} again (seed 1; every trial's command is in "
                  "`best.json`): `" + run_command(tune.scenario, best[0], tune.dimensions,
                                                  tune.settings, tune.stop_time, package)
                  + "`", ""]
    if paper is not None:
        lines += ["## The paper's tuning (trial 0)", "", *trial_table([paper], tune), ""]
    figures = [_objective_figure(trials, tune, out)] if feasible else []
    if feasible:
        figures.append(_surface_figure(trials, tune, out))
    if len(tune.objectives) == 2 and feasible:
        reference = nadir(trials, tune.objectives)
        figures += [_pareto_figure(trials, tune, out),
                    _hypervolume_figure(trials, tune, out, reference)]
        volumes = hypervolume_by_trial(trials, tune.objectives, reference)
        marks = sorted({max(1, len(trials) * k // 4) for k in (1, 2, 3, 4)})
        lines += ["## Convergence", "",
                  "Hypervolume of the feasible means (reference: the worst feasible mean of each "
                  "objective), after n trials: "
                  + ", ".join(f"{n}: {volumes[n - 1]:.4g}" for n in marks) + ".", ""]
    if failed:
        lines += ["## Trials that did not complete (infeasible; the search went on)", ""]
        lines += [f"- trial {t['trial']}: {t['status']}: {t['error']}" for t in failed[:10]]
        if len(failed) > 10:
            lines.append(f"- … and {len(failed) - 10} more (`trials.csv`)")
        lines.append("")
    lines += [f"![{p.stem}]({p.name})" for p in figures]
    path = out / "summary.md"
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path
