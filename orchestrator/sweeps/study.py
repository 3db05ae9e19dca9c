"""``cosim study``: where the paper's claims hold — a documented grid of conditions on the
sweep engine, paired statistics per condition, and a grid of verdicts.

Conditions (MODEL.md §1's fault parameters; the estimator keeps its own nominal model):

========================  ===============================================================
nominal                   MODEL.md's defaults
burst                     measurement-noise burst, factor 5, for 10 s from 10 s
bias                      both measured angles biased by 5 σθ (0.01 rad) from 10 s
payload mismatch          plant ``mp`` = 5 kg (the estimator's and controller's ``mp`` 0)
noise x0.25, noise x4     the plant's σθ and σω scaled (the estimator's assumed R not)
offset 20, offset 60      an unmodelled actuator torque from 10 s: +20 (+60) N·m at joint 1,
                          −20 (−60) N·m at joint 2 (the model wrong, the sensors good: what
                          the FLAEKF's fading memory is for)
Kn 25, Kn 100             the FLS's normalising gain (nominal Kn = 5), FLS scenarios only
========================  ===============================================================

Every condition runs ``lqg-ekf``, ``lqg-flaekf``, ``fls-lqg-ekf``, ``fls-lqg-flaekf`` and
``pid`` on the same seeds (the Kn series only the two FLS scenarios), so every comparison is
paired.  The claims are judged on the tracking error and on the tip deflections, and
:mod:`..reporting.adaptation_report` shows how the FLS and the FLAEKF acted in each condition.
"""

from __future__ import annotations

from pathlib import Path

from ..reporting.adaptation_report import adaptation_section, adaptation_summary, band_sentence
from ..reporting.metrics import DEFLECTION_DEFINITIONS
from .sweep import SweepTask
from .sweep_report import claims, worker_lines

SCENARIOS = ("lqg-ekf", "lqg-flaekf", "fls-lqg-ekf", "fls-lqg-flaekf", "pid")
FLS_SCENARIOS = ("fls-lqg-ekf", "fls-lqg-flaekf")

#: label -> (overrides, scenarios)
CONDITIONS = {
    "nominal": ({}, SCENARIOS),
    "burst": ({"plant.noise_burst_start": 10.0, "plant.noise_burst_duration": 10.0,
               "plant.noise_burst_factor": 5.0}, SCENARIOS),
    "bias": ({"plant.theta_bias1": 0.01, "plant.theta_bias2": 0.01, "plant.bias_start": 10.0},
             SCENARIOS),
    "payload mismatch": ({"plant.mp": 5.0}, SCENARIOS),
    "noise x0.25": ({"plant.sigma_theta": 0.5e-3, "plant.sigma_omega": 0.5e-2}, SCENARIOS),
    "noise x4": ({"plant.sigma_theta": 8e-3, "plant.sigma_omega": 8e-2}, SCENARIOS),
    "offset 20": ({"plant.tau_offset1": 20.0, "plant.tau_offset2": -20.0,
                   "plant.offset_start": 10.0}, SCENARIOS),
    "offset 60": ({"plant.tau_offset1": 60.0, "plant.tau_offset2": -60.0,
                   "plant.offset_start": 10.0}, SCENARIOS),
    "Kn 25": ({"controller.Kn": 25.0}, FLS_SCENARIOS),
    "Kn 100": ({"controller.Kn": 100.0}, FLS_SCENARIOS),
}

VERDICT_CODES = {"supported": 1.0, "inconclusive": 0.5, "not supported": 0.0}


def study_tasks(seeds: int) -> list[SweepTask]:
    """Every condition × its scenarios × seeds 1 … ``seeds``."""
    return [SweepTask(scenario, seed, condition=label, settings=tuple(overrides.items()))
            for label, (overrides, scenarios) in CONDITIONS.items()
            for scenario in scenarios for seed in range(1, seeds + 1)]


def condition_claims(rows) -> dict:
    """``{condition: claims(rows of that condition)}`` (the FLS-gain series also holds the
    nominal runs of the non-FLS scenarios it needs)."""
    found = {}
    for label in CONDITIONS:
        subset = [r for r in rows if r["condition"] == label]
        if label.startswith("Kn "):
            subset += [r for r in rows if r["condition"] == "nominal"
                       and r["scenario"] not in FLS_SCENARIOS]
        found[label] = claims(subset)
    return found


def _paragraph(found) -> str:
    by_claim = {}
    for label, rows in found.items():
        for claim, _, verdict, _ in rows:
            by_claim.setdefault(claim, []).append((label, verdict))
    sentences = []
    for claim, verdicts in by_claim.items():
        supported = [label for label, v in verdicts if v == "supported"]
        where = ", ".join(supported) if supported else "no condition"
        sentences.append(f"*{claim}*: supported in {where} (of {len(verdicts)}).")
    return " ".join(sentences)


def _claims_figure(found, out: Path) -> Path:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    labels = list(found)
    names = sorted({c for rows in found.values() for c, _, _, _ in rows},
                   key=lambda c: [c2 for rows in found.values() for c2, *_ in rows].index(c))
    grid = np.full((len(labels), len(names)), np.nan)
    figure, axes = plt.subplots(figsize=(2.2 * len(names) + 2, 0.6 * len(labels) + 1.5))
    for i, label in enumerate(labels):
        for claim, _, verdict, numbers in found[label]:
            j = names.index(claim)
            grid[i, j] = VERDICT_CODES[verdict]
            axes.text(j, i, numbers.split(" [")[0].split(";")[0], ha="center", va="center",
                      fontsize=7)
    axes.imshow(grid, cmap="RdYlGn", vmin=0.0, vmax=1.0, aspect="auto")
    axes.set_xticks(range(len(names)), [n.replace(" ", "\n", 2) for n in names], fontsize=7)
    axes.set_yticks(range(len(labels)), labels, fontsize=8)
    axes.set_title("claims per condition: green supported, yellow inconclusive, red not "
                   "supported (mean difference of the first pair compared)", fontsize=8)
    figure.tight_layout()
    path = out / "claims.png"
    figure.savefig(path, dpi=100)
    plt.close(figure)
    return path


def write_study_summary(rows, out: Path, seeds: int, stop_time) -> Path:
    """Write ``out/summary.md`` (verdicts and intervals per condition, a paragraph, how the FLS
    and the FLAEKF acted), ``out/claims.png`` and the figure of
    :mod:`..reporting.adaptation_report`."""
    found = condition_claims(rows)
    order = list(CONDITIONS)
    acted = adaptation_summary(
        sorted((r for r in rows if r["condition"] in CONDITIONS and r["scenario"] in SCENARIOS),
               key=lambda r: (order.index(r["condition"]), SCENARIOS.index(r["scenario"]))),
        lambda row: row["condition"])
    duration = "42 s (the SSD's)" if stop_time is None else f"{stop_time:g} s"
    lines = ["# Study: where the paper's claims hold", "",
             f"{len(rows)} runs: seeds 1..{seeds}, {duration} each, paired on common seeds; "
             "95 % intervals of the mean paired difference (Student's t) of the metric each "
             "claim names: the RMS tracking error (the tracking claims), the RMS tip "
             "deflection of both links or the residual deflection (the vibration claims). "
             f"{DEFLECTION_DEFINITIONS} Conditions in `orchestrator/sweeps/study.py`.", "",
             " ".join(filter(None, (_paragraph(found), band_sentence(acted)))), ""]
    failed = [r for r in rows if r["status"] != "completed"]
    if failed:
        lines += [f"{len(failed)} runs did not complete and are left out "
                  f"(first: `{failed[0]['key']}`: {failed[0]['status']}).", ""]
    for label, (overrides, _) in CONDITIONS.items():
        settings = ", ".join(f"`{k}` = {v:g}" for k, v in overrides.items()) or "defaults"
        lines += [f"## {label} ({settings})", "",
                  "| claim | test | verdict | mean difference [95 % CI] |", "|---|---|---|---|"]
        lines += [f"| {c} | {t} | {v} | {n} |" for c, t, v, n in found[label]]
        lines.append("")
    lines += adaptation_section(acted, out)
    lines += worker_lines(out)
    lines.append(f"![claims]({_claims_figure(found, out).name})")
    path = out / "summary.md"
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path
