"""How the FLS and the FLAEKF acted: λ's and α's distributions per group of runs (a study's
condition, a sweep's varied values) and scenario, as a Markdown section (``summary.md`` of
``cosim run all``, ``sweep`` and ``study``) and a figure (:data:`FIGURE`, sweep and study).

Per group and scenario, over its completed runs: the mean of the runs' mean λ, the lowest and
highest λ of any run, the mean time share above λ's nominal band and the mean time share each
of the FLS's output sets fires most strongly (:func:`.metrics.adaptation_metrics`);
the same for α where the FLAEKF runs.  A group *drives λ out of its band* when a scenario's λ
spends more than :data:`BAND_EXIT_SHARE` of the time above it.
"""

from __future__ import annotations

from fractions import Fraction
from pathlib import Path

import numpy as np

from .metrics import LAMBDA_BAND, LAMBDA_SET_SHARES

FIGURE = "adaptation_distributions.png"
#: λ above its nominal band for more than this share of the time: the group drives it out.
BAND_EXIT_SHARE = 0.05


#: λ's nominal band as fractions: 1/6 and 1/4.
LOW, HIGH = (Fraction(v).limit_denominator(100) for v in LAMBDA_BAND)
#: λ's nominal band as the summaries write it: [1/6, 1/4].
BAND = f"[{LOW}, {HIGH}]"
#: "above 1/4".
ABOVE = f"above {HIGH}"


def _values(rows, metric):
    return [float(r[metric]) for r in rows if r.get(metric) not in ("", None)]


def adaptation_summary(rows, group) -> dict:
    """``{(group label, scenario): statistics}`` for the completed runs with λ or α.

    Parameters
    ----------
    rows : list of dict
        Rows of ``runs.csv`` (or runs' metrics: ``status``, ``scenario`` and the metrics).
    group : callable
        A row's group label (``row["condition"]`` in a study).

    Returns
    -------
    dict
        In the rows' order of groups and scenarios; statistics ``runs``, and where the FLS
        acted ``lambda_mean``, ``lambda_min``, ``lambda_max``, ``lambda_above_band`` and the
        set shares of :data:`.metrics.LAMBDA_SET_SHARES`, where the FLAEKF ran ``alpha_mean``,
        ``alpha_min``, ``alpha_max``.
    """
    grouped = {}
    for row in rows:
        if row["status"] == "completed":
            grouped.setdefault((group(row), row["scenario"]), []).append(row)
    found = {}
    for key, subset in grouped.items():
        statistics = {"runs": len(subset)}
        for name, reduce in (("lambda_mean", np.mean), ("lambda_min", np.min),
                             ("lambda_max", np.max), ("lambda_above_band", np.mean),
                             *((share, np.mean) for share in LAMBDA_SET_SHARES.values()),
                             ("alpha_mean", np.mean), ("alpha_min", np.min),
                             ("alpha_max", np.max)):
            values = _values(subset, name)
            if values:
                statistics[name] = float(reduce(values))
        if len(statistics) > 1:
            found[key] = statistics
    return found


def band_exits(summary: dict) -> dict:
    """``{group label: [(scenario, share above the band), ...]}`` where λ leaves its band."""
    exits = {}
    for (label, scenario), statistics in summary.items():
        share = statistics.get("lambda_above_band")
        if share is not None and share > BAND_EXIT_SHARE:
            exits.setdefault(label, []).append((scenario, share))
    return exits


def _range(statistics, name):
    if f"{name}_mean" not in statistics:
        return "–", "–"
    return (f"{statistics[f'{name}_mean']:.3f}",
            f"[{statistics[f'{name}_min']:.3f}, {statistics[f'{name}_max']:.3f}]")


def adaptation_lines(summary: dict, group_title: str | None = "condition") -> list[str]:
    """The Markdown section: a table per group and scenario, and which groups drive λ out
    of its nominal band (the table without a group column for ``group_title`` None)."""
    if not summary:
        return []
    sets = " / ".join(LAMBDA_SET_SHARES)
    lines = ["## How the FLS and the FLAEKF acted", "",
             f"Over the completed runs of each row: λ's mean (of the runs' means) and range "
             f"(lowest and highest of any run); the time λ spends above its nominal band "
             f"{BAND} (from λ(0, 0) = {LOW}, no deflection, to {HIGH}, where its output sets "
             f"ZERO and PM cross; inside it the FLS scales the control law by a gain between "
             f"Ks/{LOW.denominator} and Ks/{HIGH.denominator}); the time share each of the "
             f"FLS's output sets ({sets}) fires most strongly, recomputed from the deflections "
             "with the run's Kn by the FMU's rule base; α's mean and range where the FLAEKF "
             "runs (α = 1 is the EKF).", "",
             ("" if group_title is None else f"| {group_title} ") + "| scenario | runs | λ mean "
             f"| λ range | λ {ABOVE} | strongest set {sets} | α mean | α range |",
             "|---|---|---|---|---|---|---|---|" + ("" if group_title is None else "---|")]
    for (label, scenario), statistics in summary.items():
        lam_mean, lam_range = _range(statistics, "lambda")
        above = (f"{statistics['lambda_above_band']:.1%}" if "lambda_above_band" in statistics
                 else "–")
        shares = (" / ".join(f"{statistics[s]:.1%}" for s in LAMBDA_SET_SHARES.values())
                  if "lambda_mean" in statistics else "–")
        alpha_mean, alpha_range = _range(statistics, "alpha")
        lines.append(("" if group_title is None else f"| {label} ") + f"| {scenario} | "
                     f"{statistics['runs']} | {lam_mean} | {lam_range} | {above} | {shares} | "
                     f"{alpha_mean} | {alpha_range} |")
    sentence = band_sentence(summary, group_title is not None)
    return lines + ([] if sentence is None else ["", sentence]) + [""]


def band_sentence(summary: dict, by_group: bool = True) -> str | None:
    """Which groups drive λ out of its nominal band, in a sentence (None without an FLS)."""
    if not any("lambda_mean" in statistics for statistics in summary.values()):
        return None
    exits = band_exits(summary)
    if exits:
        where = "; ".join((f"{label} (" if by_group else "") + ", ".join(
            f"{s} {share:.0%}" for s, share in found) + (")" if by_group else "")
            for label, found in exits.items())
        return (f"λ leaves its nominal band {BAND} ({ABOVE} for more than "
                f"{BAND_EXIT_SHARE:.0%} of the time; the share given) in: {where}. Elsewhere "
                "it stays inside: the FLS acts as an almost constant gain.")
    return (f"λ stays in its nominal band {BAND} everywhere ({ABOVE} for at most "
            f"{BAND_EXIT_SHARE:.0%} of the time): the FLS acts as an almost constant gain.")


def adaptation_section(summary: dict, out: Path, group_title: str = "condition") -> list[str]:
    """:func:`adaptation_lines` and, drawn into ``out``, the figure (:func:`adaptation_figure`)."""
    lines = adaptation_lines(summary, group_title)
    if adaptation_figure(summary, out) is not None:
        lines += [f"![how the FLS and the FLAEKF acted]({FIGURE})", ""]
    return lines


#: Colours of the FLS's output sets in the figure (apart from the scenarios' C0, C1, …).
SET_COLOURS = ("0.8", "#f2c14e", "#d1495b")


def adaptation_figure(summary: dict, out: Path) -> Path | None:
    """``out/`` :data:`FIGURE`: per group (a row), λ's mean and range against its nominal band,
    the time shares of the FLS's strongest output set, α's mean and range; None when no run
    had an FLS or an FLAEKF."""
    if not summary:
        return None
    import matplotlib
    matplotlib.use("Agg")
    from matplotlib.patches import Patch
    import matplotlib.pyplot as plt

    labels = list(dict.fromkeys(label for label, _ in summary))
    scenarios = list(dict.fromkeys(scenario for _, scenario in summary))
    colours = {s: f"C{i}" for i, s in enumerate(scenarios)}

    def acting(name):
        return [s for s in scenarios if any(name in v for (_, s2), v in summary.items() if s2 == s)]

    lam, alpha = acting("lambda_mean"), acting("alpha_mean")

    def row(label, scenario, among):
        """A row's y: the group's line, the scenarios side by side around it."""
        spread = 0.6 / len(among)
        return labels.index(label) + spread * (among.index(scenario) - (len(among) - 1) / 2)

    figure, (left, middle, right) = plt.subplots(
        1, 3, figsize=(13, 0.6 * len(labels) + 2.2), sharey=True,
        gridspec_kw={"width_ratios": (1.2, 1.0, 1.0)})
    left.axvspan(*LAMBDA_BAND, color="0.9")
    for (label, scenario), stats in summary.items():
        if "lambda_mean" in stats:
            y = row(label, scenario, lam)
            left.plot([stats["lambda_min"], stats["lambda_max"]], [y, y], color=colours[scenario],
                      lw=2)
            left.plot(stats["lambda_mean"], y, "o", color=colours[scenario], ms=5)
            start = 0.0
            for share, colour in zip(LAMBDA_SET_SHARES.values(), SET_COLOURS):
                middle.barh(y, stats[share], left=start, height=0.55 / len(lam), color=colour,
                            edgecolor=colours[scenario], lw=1.5)
                if stats[share] >= 0.1:
                    middle.text(start + stats[share] / 2, y, f"{stats[share]:.0%}", ha="center",
                                va="center", fontsize=7)
                start += stats[share]
        if "alpha_mean" in stats:
            y = row(label, scenario, alpha)
            right.plot([stats["alpha_min"], stats["alpha_max"]], [y, y], color=colours[scenario],
                       lw=2)
            right.plot(stats["alpha_mean"], y, "o", color=colours[scenario], ms=5)
    left.set_title("FLS λ: mean (dot) and range (line)", fontsize=9)
    middle.set_title("time share of the FLS's most strongly firing output set", fontsize=9)
    right.set_title("FLAEKF α: mean (dot) and range (line)", fontsize=9)
    left.set_xlabel("λ")
    middle.set_xlabel("share of the time")
    middle.set_xlim(0.0, 1.0)
    right.set_xlabel("α")
    left.set_yticks(range(len(labels)), labels, fontsize=8)
    left.invert_yaxis()
    for axes in (left, middle, right):
        axes.grid(axis="x", alpha=0.3)
    handles = [plt.Line2D([], [], color=colours[s], lw=2, marker="o", label=s) for s in scenarios]
    handles += [Patch(color="0.9", label=f"λ's nominal band {BAND}")]
    handles += [Patch(facecolor=c, edgecolor="0.3", label=f"output set {term}")
                for term, c in zip(LAMBDA_SET_SHARES, SET_COLOURS)]
    columns = min(len(handles), 5)
    figure.legend(handles=handles, loc="lower center", ncol=columns, fontsize=8, frameon=False)
    legend_rows = -(-len(handles) // columns)
    figure.tight_layout(rect=(0, (0.15 + 0.22 * legend_rows) / figure.get_figheight(), 1, 1))
    path = out / FIGURE
    figure.savefig(path, dpi=100)
    plt.close(figure)
    return path
