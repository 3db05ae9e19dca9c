"""``cosim study``: a small grid end to end, and a verdict against a hand-computed interval."""

import csv
import math

import numpy as np
from scipy import stats

from flexible_robot_cosim.orchestrator.cli import main
from flexible_robot_cosim.orchestrator.sweeps.study import CONDITIONS, study_tasks


def test_the_grid_holds_every_condition_on_common_seeds():
    tasks = study_tasks(3)
    assert len(tasks) == 3 * (8 * 5 + 2 * 2)
    assert len({t.key for t in tasks}) == len(tasks)
    bias = next(t for t in tasks if t.condition == "bias")
    assert bias.overrides == {"plant.seed": bias.seed, "plant.theta_bias1": 0.01,
                              "plant.theta_bias2": 0.01, "plant.bias_start": 10.0}
    for label, torque in (("offset 20", 20.0), ("offset 60", 60.0)):
        offset = [t for t in tasks if t.condition == label]
        assert sorted({t.scenario for t in offset}) == sorted(
            ["lqg-ekf", "lqg-flaekf", "fls-lqg-ekf", "fls-lqg-flaekf", "pid"])
        assert offset[0].overrides == {"plant.seed": offset[0].seed, "plant.tau_offset1": torque,
                                       "plant.tau_offset2": -torque, "plant.offset_start": 10.0}


def test_a_small_study_end_to_end(ssp_package, tmp_path, capsys):
    """88 runs of 0.5 s: every condition, its claims, its figures (the faults that start at
    10 s do not act yet; the grid test above checks their overrides)."""
    out = tmp_path / "study"
    assert main(["study", "--seeds", "2", "--stop-time", "0.5", "--workers", "2", "--ssp",
                 str(ssp_package), "--out", str(out)]) == 0
    with open(out / "runs.csv", newline="", encoding="utf-8") as stream:
        rows = list(csv.DictReader(stream))
    assert len(rows) == 88 and all(r["status"] == "completed" for r in rows)
    assert {r["condition"] for r in rows} >= {"offset 20", "offset 60"}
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
    _assert_vibration_and_adaptation(rows, summary, out)


def _assert_vibration_and_adaptation(rows, summary, out):
    """The vibration claims in every condition, one of them by hand; λ's row of Kn 100."""
    for label in CONDITIONS:
        section = summary.split(f"## {label} (")[1].split("\n## ")[0]
        assert "| FLS lowers the RMS tip deflection | fls-lqg-ekf − lqg-ekf < 0 and " in section
    section = summary.split("## noise x4 (")[1].split("\n## ")[0]
    line = next(l for l in section.splitlines() if l.startswith("| FLS lowers the RMS tip"))
    verdicts = []
    for a, b in (("fls-lqg-ekf", "lqg-ekf"), ("fls-lqg-flaekf", "lqg-flaekf")):
        first, second = ({r["seed"]: float(r["rms_deflection"]) for r in rows
                          if r["condition"] == "noise x4" and r["scenario"] == s} for s in (a, b))
        d = np.array([first[s] - second[s] for s in sorted(first)])
        half = stats.t.ppf(0.975, len(d) - 1) * d.std(ddof=1) / math.sqrt(len(d))
        assert (f"{1e3 * d.mean():+.3f} mm [{1e3 * (d.mean() - half):+.3f}, "
                f"{1e3 * (d.mean() + half):+.3f}], n = 2") in line
        verdicts.append("supported" if d.mean() + half < 0 else
                        "not supported" if d.mean() - half > 0 else "inconclusive")
    verdict = ("supported" if set(verdicts) == {"supported"} else
               "not supported" if "not supported" in verdicts else "inconclusive")
    assert f"| {verdict} |" in line
    acted = summary.split("## How the FLS and the FLAEKF acted")[1]
    kn = [r for r in rows if r["condition"] == "Kn 100" and r["scenario"] == "fls-lqg-ekf"]
    mean = np.mean([float(r["lambda_mean"]) for r in kn])
    highest = max(float(r["lambda_max"]) for r in kn)
    assert f"| Kn 100 | fls-lqg-ekf | 2 | {mean:.3f} | [0.167, {highest:.3f}] |" in acted
    assert not any(f"| {label} | lqg-ekf |" in acted for label in CONDITIONS)  # neither acts
    assert (out / "adaptation_distributions.png").stat().st_size > 10_000
