"""Sweeps on a Dask LocalCluster, and the paired statistics."""


import numpy as np
import pytest

pytest.importorskip("dask.distributed", reason="dask[distributed] is not installed")

from flexible_robot_cosim.orchestrator.reporting.metrics import METRIC_NAMES  # noqa: E402
from flexible_robot_cosim.orchestrator.master.scenario import simulate_scenario  # noqa: E402
from flexible_robot_cosim.orchestrator.sweeps.sweep import (  # noqa: E402
    parse_vary, run_sweep, sweep_tasks)
from flexible_robot_cosim.orchestrator.sweeps.sweep_report import (  # noqa: E402
    claims, paired_difference, vibration_claims, write_sweep_summary)

STOP = 0.3
TIMING = {"wall_time", "real_time_factor"}


def _value(text):
    return None if text == "" else float(text)


def test_a_sweep_gives_the_metrics_of_the_same_runs_done_one_by_one(ssp_package, tmp_path):
    tasks = sweep_tasks(["baseline", "fls-lqg-flaekf"], 3)
    rows = run_sweep(ssp_package, tasks, tmp_path, stop_time=STOP, workers=2, progress=False)
    assert sorted(r["key"] for r in rows) == sorted(t.key for t in tasks)
    for row in rows:
        _, alone, _, _ = simulate_scenario(ssp_package, row["scenario"], stop_time=STOP,
                                           overrides={"plant.seed": int(row["seed"])})
        assert row["status"] == alone["status"] == "completed"
        for name in set(METRIC_NAMES) - TIMING:
            assert _value(row[name]) == alone[name], (row["key"], name)
    seeds = {r["seed"] for r in rows}
    assert seeds == {"1", "2", "3"}
    by_seed = {r["seed"]: r["rms_tracking_error"] for r in rows if r["scenario"] == "baseline"}
    assert len(set(by_seed.values())) == 3  # the seeds give different noise
    _assert_worker_records(tmp_path, tasks)


def _assert_worker_records(out, tasks):
    """workers.csv: every task with its worker, number, memory and time; the summary's
    Workers section: one row per worker, its task count and first/last medians."""
    import csv
    with open(out / "workers.csv", newline="", encoding="utf-8") as stream:
        records = list(csv.DictReader(stream))
    assert sorted(r["key"] for r in records) == sorted(t.key for t in tasks)
    by_worker = {}
    for record in records:
        by_worker.setdefault(record["worker"], []).append(int(record["task_number"]))
        assert 50.0 < float(record["rss_mb"]) < 4000.0 and float(record["task_time"]) > 0.0
    assert 1 <= len(by_worker) <= 2
    for numbers in by_worker.values():
        assert sorted(numbers) == list(range(1, len(numbers) + 1))  # each counts its own tasks
    section = write_sweep_summary(list(csv.DictReader(open(out / "runs.csv"))), out).read_text(
        encoding="utf-8").split("## Workers")[1].split("\n## ")[0]
    lines = [l for l in section.splitlines() if l.startswith("| ") and not l.startswith("| worker")]
    assert sorted(l.split(" | ")[0][2:] for l in lines) == sorted(by_worker)
    for line in lines:
        cells = line.strip("| ").split(" | ")
        mine = sorted((r for r in records if r["worker"] == cells[0]),
                      key=lambda r: int(r["task_number"]))
        size = min(10, max(1, len(mine) // 2))
        assert int(cells[1]) == len(mine)
        for column, first, last, printed in (("rss_mb", cells[2], cells[3], 0.05),
                                             ("task_time", cells[4], cells[5], 5e-4)):
            assert float(first) == pytest.approx(float(np.median(
                [float(r[column]) for r in mine[:size]])), abs=printed * 1.01)
            assert float(last) == pytest.approx(float(np.median(
                [float(r[column]) for r in mine[-size:]])), abs=printed * 1.01)


def test_an_interrupted_sweep_resumes_without_redoing_finished_runs(ssp_package, tmp_path):
    tasks = sweep_tasks(["baseline"], 4)
    run_sweep(ssp_package, tasks[:2], tmp_path, stop_time=STOP, workers=1, progress=False)
    first_two = (tmp_path / "runs.csv").read_text()
    rows = run_sweep(ssp_package, tasks, tmp_path, stop_time=STOP, workers=2, progress=False)
    assert (tmp_path / "runs.csv").read_text().startswith(first_two)  # appended, not redone
    assert sorted(r["key"] for r in rows) == sorted(t.key for t in tasks)
    assert len(rows) == 4


def test_failing_tasks_are_recorded_with_their_message_and_the_others_go_on(ssp_package, tmp_path):
    varied = parse_vary(["controller.Ks=15,1e5", "plant.L1=4.5,-1"])
    tasks = sweep_tasks(["fls-lqg-ekf"], 1, varied)
    rows = {(r["controller.Ks"], r["plant.L1"]): r
            for r in run_sweep(ssp_package, tasks, tmp_path, stop_time=STOP, workers=2,
                               progress=False)}
    assert rows[("15", "4.5")]["status"] == "completed"
    diverged = rows[("100000.0", "4.5")]
    assert diverged["status"] == "diverged" and "the state diverged" in diverged["error"]
    assert 0.0 < float(diverged["status_time"]) < STOP
    refused = rows[("15", "-1")]
    assert refused["status"] == "failed" and "invalid parameter L1 = -1" in refused["error"]
    summary = write_sweep_summary(list(rows.values()), tmp_path, list(varied)).read_text()
    assert "did not complete" in summary and "diverged" in summary


def test_parse_vary_types_values_and_refuses_bad_ones():
    assert parse_vary(["controller.Ks=5,10", "controller.fls=true,false"]) == {
        "controller.Ks": [5, 10], "controller.fls": [True, False]}
    with pytest.raises(ValueError, match="expected INSTANCE.PARAMETER=V1,V2"):
        parse_vary(["controller.Ks="])
    with pytest.raises(ValueError, match="not a number"):
        parse_vary(["controller.Ks=5,fast"])
    with pytest.raises(ValueError, match="--seeds"):
        parse_vary(["plant.seed=1,2"])


def _rows(values_by_scenario):
    return [{"key": f"{s}|{i}", "scenario": s, "seed": str(i + 1), "status": "completed",
             "rms_tracking_error": str(v)} for s, values in values_by_scenario.items()
            for i, v in enumerate(values)]


def test_paired_difference_is_the_mean_and_t_interval_of_the_differences():
    a = [0.10, 0.12, 0.11, 0.13, 0.09]
    b = [0.15, 0.16, 0.18, 0.14, 0.17]
    mean, low, high, n = paired_difference(_rows({"x": a, "y": b}), "x", "y",
                                           "rms_tracking_error")
    d = [p - q for p, q in zip(a, b)]
    expected_mean = sum(d) / 5
    sd = (sum((x - expected_mean) ** 2 for x in d) / 4) ** 0.5
    half = 2.7764451051977987 * sd / 5**0.5  # t(0.975, 4)
    assert (mean, low, high, n) == pytest.approx((expected_mean, expected_mean - half,
                                                  expected_mean + half, 5), rel=1e-12)


def test_claim_verdicts_follow_the_intervals():
    values = {"baseline": [0.20, 0.21, 0.19, 0.22], "lqg-ekf": [0.10, 0.11, 0.12, 0.10],
              "lqg-flaekf": [0.105, 0.108, 0.125, 0.10]}
    verdicts = {c: v for c, _, v, _ in claims(_rows(values))}
    assert verdicts["Filtering alone improves tracking"] == "supported"
    assert verdicts["The FLAEKF is better than the EKF"] in ("not supported", "inconclusive")
    values["lqg-flaekf"] = [0.12, 0.13, 0.14, 0.13]
    assert {c: v for c, _, v, _ in claims(_rows(values))}[
        "The FLAEKF is better than the EKF"] == "not supported"


def _deflection_rows(rms, residual):
    """Rows of five seeds: per scenario its RMS and residual deflections [m]."""
    return [{"key": f"{s}|{i}", "scenario": s, "seed": str(i + 1), "status": "completed",
             "rms_tracking_error": "0.1", "rms_deflection": str(rms[s][i]),
             "residual_deflection": str(residual[s][i])} for s in rms for i in range(5)]


def test_vibration_verdicts_follow_hand_computed_paired_intervals():
    rms = {"lqg-ekf": [0.0170, 0.0175, 0.0172, 0.0178, 0.0171],
           "lqg-flaekf": [0.0210, 0.0205, 0.0212, 0.0208, 0.0211],
           "fls-lqg-ekf": [0.0160, 0.0166, 0.0163, 0.0168, 0.0161],
           "fls-lqg-flaekf": [0.0200, 0.0197, 0.0203, 0.0199, 0.0204]}
    # Residual: lower with the FLS on seeds 1-3, higher on 4-5 (an interval across zero).
    residual = {"lqg-ekf": [0.010, 0.011, 0.012, 0.010, 0.011],
                "lqg-flaekf": [0.013, 0.012, 0.014, 0.013, 0.012],
                "fls-lqg-ekf": [0.009, 0.010, 0.011, 0.013, 0.014],
                "fls-lqg-flaekf": [0.012, 0.011, 0.013, 0.016, 0.015]}
    found = {c: (t, v, n) for c, t, v, n in vibration_claims(_deflection_rows(rms, residual))}

    def interval(a, b, values):
        d = [p - q for p, q in zip(values[a], values[b])]
        mean = sum(d) / 5
        half = 2.7764451051977987 * (sum((x - mean) ** 2 for x in d) / 4) ** 0.5 / 5**0.5
        return mean, mean - half, mean + half

    test, verdict, numbers = found["FLS lowers the RMS tip deflection"]
    assert test == ("fls-lqg-ekf − lqg-ekf < 0 and fls-lqg-flaekf − lqg-flaekf < 0 "
                    "(RMS tip deflection)")
    first = interval("fls-lqg-ekf", "lqg-ekf", rms)
    assert first[2] < 0 and interval("fls-lqg-flaekf", "lqg-flaekf", rms)[2] < 0
    assert verdict == "supported"
    assert numbers.startswith(f"{1e3 * first[0]:+.3f} mm [{1e3 * first[1]:+.3f}, "
                              f"{1e3 * first[2]:+.3f}], n = 5; ")
    low, high = interval("fls-lqg-ekf", "lqg-ekf", residual)[1:]
    assert low < 0 < high
    assert found["FLS lowers the residual deflection"][1] == "inconclusive"
    # fls-lqg-flaekf against lqg-ekf: about +3 mm, wholly above zero.
    assert interval("fls-lqg-flaekf", "lqg-ekf", rms)[1] > 0
    assert found["FLS suppresses vibration more than filtering does"][1] == "not supported"
    del rms["lqg-flaekf"], residual["lqg-flaekf"]
    assert vibration_claims(_deflection_rows(rms, residual)) == []  # a scenario missing
