"""How the FLS and the FLAEKF acted: aggregation over runs, the band exits, the figure."""

import pytest

from flexible_robot_cosim.orchestrator.reporting.adaptation_report import (
    FIGURE, adaptation_figure, adaptation_lines, adaptation_summary, band_exits)


def _row(condition, scenario, seed, lam=None, above=None, shares=None, alpha=None):
    row = {"condition": condition, "scenario": scenario, "seed": str(seed), "status": "completed"}
    names = ("lambda_mean", "lambda_min", "lambda_max", "lambda_above_band", "lambda_zero_share",
             "lambda_pm_share", "lambda_pmax_share", "alpha_mean", "alpha_min", "alpha_max")
    values = [*(lam or ("",) * 3), above if above is not None else "", *(shares or ("",) * 3),
              *(alpha or ("",) * 3)]
    return row | {n: str(v) for n, v in zip(names, values)}


ROWS = [_row("nominal", "fls-lqg-ekf", 1, (0.19, 1 / 6, 0.22), 0.0, (1.0, 0.0, 0.0)),
        _row("nominal", "fls-lqg-ekf", 2, (0.21, 1 / 6, 0.24), 0.02, (1.0, 0.0, 0.0)),
        _row("nominal", "lqg-flaekf", 1, alpha=(1.06, 1.05, 1.14)),
        _row("nominal", "lqg-flaekf", 2, alpha=(1.08, 1.04, 1.12)),
        _row("Kn 100", "fls-lqg-ekf", 1, (0.43, 1 / 6, 0.52), 0.93, (0.45, 0.55, 0.0)),
        _row("Kn 100", "fls-lqg-ekf", 2, (0.41, 1 / 6, 0.50), 0.91, (0.47, 0.53, 0.0)),
        _row("nominal", "lqg-ekf", 1),  # neither acts: no row
        {**_row("Kn 100", "fls-lqg-ekf", 3, (0.9, 0.1, 0.99), 1.0, (0, 0, 1)), "status": "failed"}]


def test_statistics_are_the_means_and_extremes_over_the_completed_runs():
    summary = adaptation_summary(ROWS, lambda row: row["condition"])
    assert list(summary) == [("nominal", "fls-lqg-ekf"), ("nominal", "lqg-flaekf"),
                             ("Kn 100", "fls-lqg-ekf")]
    kn = summary[("Kn 100", "fls-lqg-ekf")]
    assert kn["runs"] == 2  # the failed run left out
    assert (kn["lambda_mean"], kn["lambda_min"], kn["lambda_max"]) == pytest.approx(
        (0.42, 1 / 6, 0.52))
    assert (kn["lambda_above_band"], kn["lambda_zero_share"], kn["lambda_pm_share"]) == \
        pytest.approx((0.92, 0.46, 0.54))
    flaekf = summary[("nominal", "lqg-flaekf")]
    assert "lambda_mean" not in flaekf
    assert (flaekf["alpha_mean"], flaekf["alpha_min"], flaekf["alpha_max"]) == pytest.approx(
        (1.07, 1.04, 1.14))
    assert band_exits(summary) == {"Kn 100": [("fls-lqg-ekf", pytest.approx(0.92))]}


def test_the_section_names_the_conditions_that_drive_lambda_out_and_the_figure_is_drawn(tmp_path):
    summary = adaptation_summary(ROWS, lambda row: row["condition"])
    text = "\n".join(adaptation_lines(summary))
    assert "| Kn 100 | fls-lqg-ekf | 2 | 0.420 | [0.167, 0.520] | 92.0% | 46.0% / 54.0% / 0.0% " \
           "| – | – |" in text
    assert "| nominal | lqg-flaekf | 2 | – | – | – | – | 1.070 | [1.040, 1.140] |" in text
    assert "the share given) in: Kn 100 (fls-lqg-ekf 92%)." in text
    assert adaptation_figure(summary, tmp_path) == tmp_path / FIGURE
    assert (tmp_path / FIGURE).stat().st_size > 10_000
    quiet = adaptation_summary([r for r in ROWS if r["condition"] == "nominal"],
                               lambda row: row["condition"])
    assert "stays in its nominal band [1/6, 1/4] everywhere" in "\n".join(adaptation_lines(quiet))
    assert adaptation_lines({}) == [] and adaptation_figure({}, tmp_path) is None
