"""``cosim tune-study``: could any tuning make the FLS suppress vibration, and would it then
beat the same law with a constant gain?

Four tunes on the same noise seeds, each minimising the RMS tracking error and the RMS tip
deflection (their Pareto front):

==========================  =================  =================================================
search                      scenario           varied
==========================  =================  =================================================
fls-lqg-ekf                 fls-lqg-ekf        Ks in [1, 100], Kn in [0.5, 500] (both log)
fls-lqg-flaekf              fls-lqg-flaekf     the same
constant-gain-ekf           lqg-ekf            g in [1/6, 250/3] (log): Kp, Kd scaled by g
constant-gain-flaekf        lqg-flaekf         the same
==========================  =================  =================================================

The FLS scales the control law by Ks·λ with λ in [1/6, 5/6] (the centroids of its output
sets' extremes), so over Ks in [1, 100] its gain spans [1/6, 250/3]: the constant gain g spans
the same range.  With the FLS off and Kp, Kd scaled by g, the law is the FLS's with λ frozen at
g/Ks.  Kp and Kd are not varied with the FLS: they enter only through Ks·λ·(Kp e + Kd ė),
so scaling both is Ks's job; their ratio (the damping) would be open to both laws alike.

An FLS tuning *dominates* a constant-gain tuning when, paired on the seeds, both differences
(tracking error and deflection, FLS − constant) have 95 % intervals below zero; the verdict
compares every FLS front point with every constant-gain front point of the same filter.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from pathlib import Path

import numpy as np
from scipy import stats

from ..reporting.adaptation_report import BAND
from ..reporting.metrics import DEFLECTION_DEFINITIONS, LAMBDA_SET_SHARES
from .optimizer import trial_tasks
from .trials import COMPLETED
from .tune_report import hypervolume_by_trial, pyplot, save_figure

OBJECTIVES = ("rms_tracking_error", "rms_deflection")
KS, KN = (1.0, 100.0, "log"), (0.5, 500.0, "log")
#: λ's extremes: the centroids of its lowest and highest output sets' cases, 1/6 and 5/6.
LAMBDA_RANGE = (1.0 / 6.0, 5.0 / 6.0)
GAIN = (KS[0] * LAMBDA_RANGE[0], KS[1] * LAMBDA_RANGE[1], "log")
PD_GAINS = ("controller.Kp", "controller.Kd")


@dataclass(frozen=True)
class Search:
    """One tune of the study: its folder (under ``out``), scenario and what it varies."""

    folder: str
    scenario: str
    vary: dict
    scale: dict
    fls: bool


SEARCHES = (
    Search("fls-lqg-ekf", "fls-lqg-ekf", {"controller.Ks": KS, "controller.Kn": KN}, {}, True),
    Search("fls-lqg-flaekf", "fls-lqg-flaekf", {"controller.Ks": KS, "controller.Kn": KN}, {},
           True),
    Search("constant-gain-ekf", "lqg-ekf", {}, {PD_GAINS: GAIN}, False),
    Search("constant-gain-flaekf", "lqg-flaekf", {}, {PD_GAINS: GAIN}, False),
)
#: (FLS search, constant-gain search) of the same filter.
PAIRS = (("fls-lqg-ekf", "constant-gain-ekf"), ("fls-lqg-flaekf", "constant-gain-flaekf"))


def run_searches(tune, out: Path, trials: int, constant_trials: int, seeds: int, **options):
    """Run the four tunes into ``out/<search>/`` with :func:`..api.tune`; returns
    ``{folder: TuneResult}``."""
    return {s.folder: tune(s.scenario, objectives=OBJECTIVES, vary=s.vary, scale=s.scale,
                           trials=trials if s.fls else constant_trials, seeds=seeds,
                           out=out / s.folder, **options)
            for s in SEARCHES}


def runs_by_key(result) -> dict:
    """The rows of a tune's ``runs.csv`` by their key."""
    import csv
    with open(result.folder / "runs.csv", newline="", encoding="utf-8") as stream:
        return {row["key"]: row for row in csv.DictReader(stream)}


def per_seed(result, runs: dict, trial: dict, metric: str) -> np.ndarray:
    """A trial's ``metric`` on each seed, from its tune's runs (:func:`runs_by_key`)."""
    setup = result.setup
    values = {d.name: trial[d.name] for d in setup.dimensions}
    tasks = trial_tasks(setup.scenario, setup.dimensions, values, setup.seeds, setup.settings)
    return np.array([float(runs[t.key][metric]) for t in tasks])


def paired(a: np.ndarray, b: np.ndarray, confidence: float = 0.95):
    """(mean, low, high) of a − b, paired by seed (Student's t)."""
    d = a - b
    half = stats.t.ppf(0.5 + confidence / 2, len(d) - 1) * d.std(ddof=1) / math.sqrt(len(d))
    return float(d.mean()), float(d.mean() - half), float(d.mean() + half)


def dominance(fls, constant, confidence: float = 0.95) -> list[dict]:
    """Every (FLS front point, constant-gain front point) pair with the paired differences of
    both objectives and who dominates at ``confidence`` (``"FLS"``, ``"constant"`` or
    ``""``)."""
    values = {}
    for result in (fls, constant):
        runs = runs_by_key(result)
        for trial in result.best:
            values[(id(result), trial["trial"])] = [per_seed(result, runs, trial, m)
                                                    for m in OBJECTIVES]
    found = []
    for p in fls.best:
        for c in constant.best:
            ds = [paired(a, b, confidence) for a, b in zip(values[(id(fls), p["trial"])],
                                                           values[(id(constant), c["trial"])])]
            winner = ("FLS" if all(d[2] < 0 for d in ds) else
                      "constant" if all(d[1] > 0 for d in ds) else "")
            found.append({"fls": p, "constant": c, "differences": ds, "winner": winner})
    return found


def _gain(trial) -> float:
    return trial[f"scale({','.join(PD_GAINS)})"]


def _figure(results, out: Path) -> Path:
    figure, axes = pyplot().subplots(1, len(PAIRS), figsize=(6 * len(PAIRS), 5))
    for axis, (fls_name, constant_name) in zip(axes, PAIRS):
        for name, colour in ((fls_name, "tab:blue"), (constant_name, "tab:orange")):
            result = results[name]
            feasible = [t for t in result.trials if t["feasible"]]
            axis.plot([t[OBJECTIVES[0]] for t in feasible], [t[OBJECTIVES[1]] for t in feasible],
                      ".", color=colour, alpha=0.3)
            front = result.best
            axis.plot([t[OBJECTIVES[0]] for t in front], [t[OBJECTIVES[1]] for t in front],
                      "o-", color=colour, label=f"{name}: Pareto front")
            paper = result.paper
            if paper is not None and paper["feasible"]:
                axis.plot(paper[OBJECTIVES[0]], paper[OBJECTIVES[1]], "*" if name == fls_name
                          else "s", ms=14, color=colour, markeredgecolor="k",
                          label=f"{result.setup.scenario} as the paper tunes it")
        axis.set_xlabel("RMS tracking error [m] (mean over the seeds)")
        axis.set_ylabel("RMS tip deflection [m]")
        axis.set_xscale("log")
        axis.set_yscale("log")
        axis.grid(alpha=0.3, which="both")
        axis.legend(fontsize=7)
    return save_figure(figure, out, "fronts.png")


def _references(results) -> dict:
    """Per pair, the hypervolume's reference point: the worst feasible mean of each objective
    over both searches."""
    found = {}
    for pair in PAIRS:
        points = [[t[m] for m in OBJECTIVES] for name in pair for t in results[name].trials
                  if t["feasible"]]
        for name in pair:
            found[name] = np.max(points, axis=0)
    return found


def _hypervolume_figure(results, references, out: Path) -> Path:
    figure, axes = pyplot().subplots(1, len(PAIRS), figsize=(6 * len(PAIRS), 3.5))
    for axis, pair in zip(axes, PAIRS):
        for name in pair:
            trials = results[name].trials
            axis.plot([t["trial"] + 1 for t in trials],
                      hypervolume_by_trial(trials, OBJECTIVES, references[name]), label=name)
        axis.set_xlabel("trials")
        axis.set_ylabel("hypervolume [m²]")
        axis.grid(alpha=0.3)
        axis.legend(fontsize=7)
    return save_figure(figure, out, "hypervolume.png")


def _millimetres(value) -> str:
    return "–" if value is None or not math.isfinite(value) else f"{1e3 * value:.2f}"


def _front_table(result, trials=None) -> list[str]:
    dims = result.setup.dimensions
    shares = list(LAMBDA_SET_SHARES.values())
    head = ["trial", *(d.name for d in dims), "RMS e [mm]", "RMS δ [mm]", "residual δ [mm]"]
    if result.setup.scenario.startswith("fls"):
        head += ["λ mean", "time above 1/4", *(f"{s.split('_')[1].upper()} fires" for s in shares)]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for t in result.best if trials is None else trials:
        cells = [str(t["trial"]), *(f"{t[d.name]:.4g}" for d in dims),
                 *(_millimetres(t[m]) for m in (*OBJECTIVES, "residual_deflection"))]
        if result.setup.scenario.startswith("fls"):
            cells += [f"{t['lambda_mean']:.3f}", f"{t['lambda_above_band']:.0%}",
                      *(f"{t[s]:.0%}" for s in shares)]
        lines.append("| " + " | ".join(cells) + " |")
    return lines


def _convergence(result, reference) -> str:
    volumes = hypervolume_by_trial(result.trials, OBJECTIVES, reference)
    n = len(volumes)
    if not n or volumes[-1] <= 0:
        return f"{result.folder.name}: no hypervolume"
    marks = sorted({max(1, n // 2), max(1, 3 * n // 4), n})
    return (f"{result.folder.name}: " + ", ".join(f"{volumes[k - 1] / volumes[-1]:.1%} after {k}"
                                                   for k in marks))


def write_study_summary(results, out: Path, seeds: int, stop_time) -> Path:
    """Write ``out/summary.md``, ``out/fronts.png`` and ``out/hypervolume.png``."""
    references = _references(results)
    duration = "42 s (the SSD's)" if stop_time is None else f"{stop_time:g} s"
    counts = ", ".join(f"{name} {len(r.trials)}" for name, r in results.items())
    lines = ["# Could any tuning make the FLS suppress vibration?", "",
             f"Four tunes (`orchestrator/tuning/vibration_study.py`), each minimising the RMS "
             f"tracking error and the RMS tip deflection, every trial on noise seeds 1..{seeds}, "
             f"{duration} per run; trials: {counts}. The FLS searches vary Ks in "
             f"[{KS[0]:g}, {KS[1]:g}] and Kn in [{KN[0]:g}, {KN[1]:g}]; the constant-gain "
             f"searches run the same laws with the FLS off and Kp, Kd scaled by g in "
             f"[{GAIN[0]:.4g}, {GAIN[1]:.4g}], the range of the FLS's gain Ks·λ. "
             f"{DEFLECTION_DEFINITIONS}", ""]
    verdicts = []
    for fls_name, constant_name in PAIRS:
        fls, constant = results[fls_name], results[constant_name]
        if not fls.best or not constant.best:
            verdicts.append(f"**{fls_name}**: a search found no feasible trial.")
            continue
        pairs = dominance(fls, constant)
        strict = dominance(fls, constant, 1.0 - 0.05 / len(pairs))
        fls_wins = [p for p in pairs if p["winner"] == "FLS"]
        constant_wins = [p for p in pairs if p["winner"] == "constant"]
        strict_fls = [p for p in strict if p["winner"] == "FLS"]
        where = "; ".join(
            f"trial {p['fls']['trial']} (Ks = {p['fls']['controller.Ks']:.3g}, Kn = "
            f"{p['fls']['controller.Kn']:.3g}) over g = {_gain(p['constant']):.3g} "
            f"(ΔRMS e {1e3 * p['differences'][0][0]:+.2f} mm, ΔRMS δ "
            f"{1e3 * p['differences'][1][0]:+.2f} mm)" for p in fls_wins[:6])
        verdicts.append(
            f"**{fls_name} against {constant_name}**: of the {len(pairs)} pairs of front points, "
            f"the FLS tuning dominates the constant gain (both paired 95 % intervals below "
            f"zero) in {len(fls_wins)}" + (f": {where}" if fls_wins else "")
            + f"; the constant gain dominates the FLS tuning in {len(constant_wins)}. With "
            f"Bonferroni's correction over the {len(pairs)} pairs, the FLS dominates in "
            f"{len(strict_fls)}.")
    lines += ["## Verdict at 95 %", "", *(f"- {v}" for v in verdicts), ""]
    lines += ["## The Pareto fronts (means over the seeds)", "",
              f"λ's nominal band is {BAND}; \"time above 1/4\" is the time λ spends above it, "
              "and "
              "each output set's column the time share it fires most strongly.", ""]
    for name, result in results.items():
        paper = result.paper
        lines += [f"### {name} (`{result.setup.scenario}`)", "", *_front_table(result), ""]
        if paper is not None:
            lines += ["As the paper tunes it (trial 0):", "", *_front_table(result, [paper]), ""]
    lines += ["## Convergence", "",
              "Hypervolume of each search's feasible means (reference: the worst feasible mean "
              "of each objective over the two searches of a filter), as a share of its final "
              "value: " + "; ".join(_convergence(r, references[n]) for n, r in results.items())
              + ".", ""]
    failed = {n: sum(t["status"] != COMPLETED for t in r.trials) for n, r in results.items()}
    if any(failed.values()):
        lines += ["Trials that did not complete (infeasible): " + ", ".join(
            f"{n} {k}" for n, k in failed.items()) + ".", ""]
    lines += [f"![fronts]({_figure(results, out).name})",
              f"![hypervolume]({_hypervolume_figure(results, references, out).name})"]
    path = out / "summary.md"
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path
