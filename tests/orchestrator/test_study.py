"""``cosim study``: a small grid end to end, and a verdict against a hand-computed interval."""

import csv
import math

import numpy as np
from scipy import stats

from flexible_robot_cosim.orchestrator.cli import main
from flexible_robot_cosim.orchestrator.sweeps.study import CONDITIONS, study_tasks


def test_the_grid_holds_every_condition_on_common_seeds():
    tasks = study_tasks(3)
    assert len(tasks) == 3 * (6 * 5 + 2 * 2)
    assert len({t.key for t in tasks}) == len(tasks)
    bias = next(t for t in tasks if t.condition == "bias")
    assert bias.overrides == {"plant.seed": bias.seed, "plant.theta_bias1": 0.01,
                              "plant.theta_bias2": 0.01, "plant.bias_start": 10.0}


def test_a_small_study_end_to_end(ssp_package, tmp_path, capsys):
    out = tmp_path / "study"
    assert main(["study", "--seeds", "2", "--stop-time", "2", "--workers", "2", "--ssp",
                 str(ssp_package), "--out", str(out)]) == 0
    with open(out / "runs.csv", newline="", encoding="utf-8") as stream:
        rows = list(csv.DictReader(stream))
    assert len(rows) == 68 and all(r["status"] == "completed" for r in rows)
    summary = (out / "summary.md").read_text(encoding="utf-8")
    for label in CONDITIONS:
        assert f"## {label} (" in summary
    assert (out / "claims.png").stat().st_size > 10_000
    # "The FLAEKF is better than the EKF" in the burst condition, by hand:
    def rms(scenario):
        return {r["seed"]: float(r["rms_tracking_error"]) for r in rows
                if r["condition"] == "burst" and r["scenario"] == scenario}
    a, b = rms("lqg-flaekf"), rms("lqg-ekf")
    d = np.array([a[s] - b[s] for s in sorted(a)])
    half = stats.t.ppf(0.975, len(d) - 1) * d.std(ddof=1) / math.sqrt(len(d))
    section = summary.split("## burst (")[1].split("\n## ")[0]
    line = next(l for l in section.splitlines() if l.startswith("| The FLAEKF is better"))
    assert f"{d.mean():+.4f} m [{d.mean() - half:+.4f}, {d.mean() + half:+.4f}], n = 2" in line
    verdict = ("supported" if d.mean() + half < 0 else
               "not supported" if d.mean() - half > 0 else "inconclusive")
    assert f"| {verdict} |" in line
