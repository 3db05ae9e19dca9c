"""Paired comparisons of a sweep's runs and the paper's claims at 95 % (``DIR/summary.md``).

Two scenarios are compared on the runs they share: the same noise seed and the same varied
values, so each seed's noise cancels in the difference.  For every metric: the mean of the
paired differences A − B and its 95 % confidence interval (Student's t).  A claim about a
difference is *supported* when the interval lies wholly on the claimed side of zero, *not
supported* when it lies wholly on the other, and *inconclusive* when it contains zero.
"""

from __future__ import annotations

import csv
from itertools import combinations
import math
from pathlib import Path

import numpy as np
from scipy import stats

from ..reporting.adaptation_report import adaptation_section, adaptation_summary
from ..reporting.claims import VIBRATION_CLAIMS, criterion
from ..reporting.metrics import ADAPTATION_NAMES, METRIC_NAMES

#: The metrics compared pair by pair (λ and α are described per scenario instead: see
#: :mod:`..reporting.adaptation_report`).
COMPARED = [m for m in METRIC_NAMES
            if m not in ("simulated_time", "wall_time", "real_time_factor", *ADAPTATION_NAMES)]
#: "FLS+EKF ≈ FLS+FLAEKF": the difference's interval within ± this share of their mean RMS error.
EQUIVALENCE_MARGIN = 0.10


def _completed(rows):
    return [r for r in rows if r["status"] == "completed"]


def _sortable(text):
    """A varied value as ``runs.csv`` holds it, ordered by number where it is one."""
    try:
        return (0, float(text), "")
    except ValueError:
        return (1, 0.0, text)


def _condition(row, varied_names):
    return (int(row["seed"]), *(row[n] for n in varied_names))


def paired_difference(rows, a: str, b: str, metric: str, varied_names=()):
    """(mean, low, high, n) of metric(a) − metric(b) over the runs a and b share."""
    by = {s: {_condition(r, varied_names): float(r[metric]) for r in _completed(rows)
              if r["scenario"] == s and r[metric] not in ("", None)} for s in (a, b)}
    common = sorted(set(by[a]) & set(by[b]))
    d = np.array([by[a][c] - by[b][c] for c in common])
    if len(d) < 2:
        return (float(d.mean()) if len(d) else math.nan, math.nan, math.nan, len(d))
    half = stats.t.ppf(0.975, len(d) - 1) * d.std(ddof=1) / math.sqrt(len(d))
    return float(d.mean()), float(d.mean() - half), float(d.mean() + half), len(d)


def _verdict(low, high, lower_is_claimed=True):
    if not (math.isfinite(low) and math.isfinite(high)):
        return "inconclusive"
    if (high < 0) if lower_is_claimed else (low > 0):
        return "supported"
    if (low > 0) if lower_is_claimed else (high < 0):
        return "not supported"
    return "inconclusive"


def _all(verdicts):
    if all(v == "supported" for v in verdicts):
        return "supported"
    if any(v == "not supported" for v in verdicts):
        return "not supported"
    return "inconclusive"


def claims(rows, varied_names=()):
    """The paper's claims: :func:`tracking_claims`, then :func:`vibration_claims`."""
    return tracking_claims(rows, varied_names) + vibration_claims(rows, varied_names)


def vibration_claims(rows, varied_names=()):
    """The vibration claims of :data:`.claims.VIBRATION_CLAIMS` whose scenarios all
    completed and share runs that gave the claim's metric (a run shorter than a side has no
    residual deflection): (claim, test, verdict, numbers), the differences in mm."""
    present = {r["scenario"] for r in _completed(rows)}
    found = []
    for claim, metric, pairs in VIBRATION_CLAIMS:
        if not {s for pair in pairs for s in pair} <= present:
            continue
        ds = [paired_difference(rows, a, b, metric, varied_names) for a, b in pairs]
        if any(d[3] == 0 for d in ds):
            continue
        numbers = "; ".join(f"{1e3 * d[0]:+.3f} mm [{1e3 * d[1]:+.3f}, {1e3 * d[2]:+.3f}], "
                            f"n = {d[3]}" for d in ds)
        found.append((claim, criterion(metric, pairs), _all([_verdict(d[1], d[2]) for d in ds]),
                      numbers))
    return found


def tracking_claims(rows, varied_names=()):
    """MODEL.md §5's claims on the RMS tracking error: (claim, test, verdict, numbers)."""
    present = {r["scenario"] for r in _completed(rows)}
    diff = lambda a, b: paired_difference(rows, a, b, "rms_tracking_error", varied_names)
    fmt = lambda d: f"{d[0]:+.4f} m [{d[1]:+.4f}, {d[2]:+.4f}], n = {d[3]}"
    found = []

    def need(*ids):
        return set(ids) <= present

    if need("baseline", "lqg-ekf", "lqg-flaekf"):
        ds = [diff("lqg-ekf", "baseline"), diff("lqg-flaekf", "baseline")]
        found.append(("Filtering alone improves tracking", "lqg-ekf − baseline < 0 and "
                      "lqg-flaekf − baseline < 0", _all([_verdict(d[1], d[2]) for d in ds]),
                      "; ".join(map(fmt, ds))))
    if need("lqg-ekf", "lqg-flaekf"):
        d = diff("lqg-flaekf", "lqg-ekf")
        found.append(("The FLAEKF is better than the EKF", "lqg-flaekf − lqg-ekf < 0",
                      _verdict(d[1], d[2]), fmt(d)))
    if need("lqg-ekf", "lqg-flaekf", "fls-lqg-ekf", "fls-lqg-flaekf"):
        ds = [diff("fls-lqg-ekf", "lqg-ekf"), diff("fls-lqg-flaekf", "lqg-flaekf")]
        found.append(("FLS vibration suppression improves tracking",
                      "fls-lqg-ekf − lqg-ekf < 0 and fls-lqg-flaekf − lqg-flaekf < 0",
                      _all([_verdict(d[1], d[2]) for d in ds]), "; ".join(map(fmt, ds))))
        d = diff("fls-lqg-ekf", "fls-lqg-flaekf")
        scale = np.mean([float(r["rms_tracking_error"]) for r in _completed(rows)
                         if r["scenario"] in ("fls-lqg-ekf", "fls-lqg-flaekf")])
        margin = EQUIVALENCE_MARGIN * scale
        if math.isfinite(d[1]) and -margin < d[1] and d[2] < margin:
            verdict = "supported"
        elif math.isfinite(d[1]) and (d[1] > margin or d[2] < -margin):
            verdict = "not supported"
        else:
            verdict = "inconclusive"
        found.append(("With FLS the filter hardly matters (FLS+EKF ≈ FLS+FLAEKF)",
                      f"interval of fls-lqg-ekf − fls-lqg-flaekf within ±{margin:.4f} m "
                      f"({EQUIVALENCE_MARGIN:.0%} of their mean)", verdict, fmt(d)))
    if need("pid", "fls-lqg-ekf", "fls-lqg-flaekf"):
        ds = [diff("fls-lqg-ekf", "pid"), diff("fls-lqg-flaekf", "pid")]
        found.append(("FLS beats classical PID", "fls-lqg-ekf − pid < 0 and fls-lqg-flaekf − pid < 0",
                      _all([_verdict(d[1], d[2]) for d in ds]), "; ".join(map(fmt, ds))))
    return found


def _box_plots(rows, scenarios, out: Path) -> list[Path]:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    files = []
    for metric in COMPARED:
        data = [[float(r[metric]) for r in _completed(rows)
                 if r["scenario"] == s and r[metric] not in ("", None)] for s in scenarios]
        if not any(data):
            continue
        figure, axes = plt.subplots(figsize=(7, 3.5))
        axes.boxplot(data, tick_labels=scenarios)
        axes.set_ylabel(metric)
        axes.tick_params(axis="x", labelrotation=20, labelsize=8)
        axes.grid(alpha=0.3)
        figure.tight_layout()
        path = out / f"box_{metric}.png"
        figure.savefig(path, dpi=100)
        plt.close(figure)
        files.append(path)
    return files


def worker_lines(out: Path, window: int = 10) -> list[str]:
    """The ``## Workers`` section from ``out/workers.csv``: per worker process, its memory
    and task times at the start and at the end (the medians of its first and last
    ``window`` tasks), so a worker slowing down or growing over a long sweep shows."""
    path = out / "workers.csv"
    if not path.exists():
        return []
    with open(path, newline="", encoding="utf-8") as stream:
        rows = list(csv.DictReader(stream))
    by_worker = {}
    for row in rows:
        by_worker.setdefault(row["worker"], []).append(row)
    lines = ["## Workers", "",
             f"Memory (resident set) after a task and the task's wall time, medians of each "
             f"worker's first and last {window} tasks (`workers.csv` has every task).", "",
             "| worker (pid) | tasks | memory first [MB] | memory last [MB] | "
             "task time first [s] | task time last [s] |", "|---|---|---|---|---|---|"]

    def median(subset, column):
        return float(np.median([float(r[column]) for r in subset]))

    for worker, tasks in by_worker.items():
        tasks.sort(key=lambda r: int(r["task_number"]))
        size = min(window, max(1, len(tasks) // 2))
        first, last = tasks[:size], tasks[-size:]
        lines.append(f"| {worker} | {len(tasks)} | {median(first, 'rss_mb'):.1f} | "
                     f"{median(last, 'rss_mb'):.1f} | {median(first, 'task_time'):.3f} | "
                     f"{median(last, 'task_time'):.3f} |")
    return lines + [""]


def write_sweep_summary(rows, out: Path, varied_names=()) -> Path:
    """Write ``out/summary.md`` (paired comparisons, claims, how the FLS and the FLAEKF acted),
    ``out/box_<metric>.png`` and the figure of
    :mod:`..reporting.adaptation_report`."""
    scenarios = sorted({r["scenario"] for r in rows})
    counts = {s: sum(r["scenario"] == s for r in rows) for s in scenarios}
    completed = {s: sum(r["scenario"] == s for r in _completed(rows)) for s in scenarios}
    lines = ["# Sweep: paired comparisons on common seeds", "",
             "| scenario | runs | completed |", "|---|---|---|"]
    lines += [f"| {s} | {counts[s]} | {completed[s]} |" for s in scenarios]
    failed = [r for r in rows if r["status"] != "completed"]
    if failed:
        lines += ["", "Runs that did not complete (left out of the comparisons):", ""]
        lines += [f"- `{r['key']}`: {r['status']}: {r['error'].splitlines()[0] if r['error'] else ''}"
                  for r in failed]
    for title, found in (("tracking claims (MODEL.md §5)", tracking_claims(rows, varied_names)),
                         ("vibration claims", vibration_claims(rows, varied_names))):
        lines += ["", f"## The paper's {title} at 95 %", "",
                  "| claim | test | verdict | mean difference [95 % CI] |", "|---|---|---|---|"]
        lines += [f"| {c} | {t} | {v} | {n} |" for c, t, v, n in found]
    lines += ["", "## Every pair, every metric: mean of A − B [95 % CI] (n paired runs)", ""]
    for a, b in combinations(scenarios, 2):
        lines += [f"### {a} − {b}", "", "| metric | mean | 95 % CI | n |", "|---|---|---|---|"]
        for metric in COMPARED:
            mean, low, high, n = paired_difference(rows, a, b, metric, varied_names)
            lines.append(f"| {metric} | {mean:+.4g} | [{low:+.4g}, {high:+.4g}] | {n} |")
        lines.append("")
    lines += adaptation_section(adaptation_summary(
        sorted(rows, key=lambda r: (*(_sortable(r[n]) for n in varied_names),
                                    scenarios.index(r["scenario"]))),
        lambda row: ", ".join(f"{n} = {row[n]}" for n in varied_names) or "all runs"),
        out, "varied values")
    lines += worker_lines(out)
    lines += [f"![{m}](box_{m}.png)" for m in COMPARED]
    _box_plots(rows, scenarios, out)
    path = out / "summary.md"
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path
