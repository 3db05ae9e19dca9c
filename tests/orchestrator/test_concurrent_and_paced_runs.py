"""cosim run all on worker processes, and runs paced against the wall clock."""

import json
import signal
import subprocess
import sys
import time

import pytest

from flexible_robot_cosim.orchestrator.cli import main
from flexible_robot_cosim.orchestrator.master.fmu_slave import FmuSlave
from flexible_robot_cosim.orchestrator.master.real_time import PACING_METRICS

SCENARIOS = ["baseline", "fls-lqg-ekf", "fls-lqg-flaekf", "lqg-ekf", "lqg-flaekf", "pid"]


def test_run_all_on_two_workers_writes_the_bytes_of_serial_runs(ssp_package, tmp_path, capsys):
    common = ["run", "all", "--ssp", str(ssp_package), "--stop-time", "0.4"]
    assert main([*common, "--out", str(tmp_path / "serial"), "--workers", "1"]) == 0
    serial = capsys.readouterr().out
    assert main([*common, "--out", str(tmp_path / "parallel"), "--workers", "2"]) == 0
    parallel = capsys.readouterr().out
    for scenario in SCENARIOS:
        assert ((tmp_path / "parallel" / scenario / "results.csv").read_bytes() ==
                (tmp_path / "serial" / scenario / "results.csv").read_bytes())
        metrics = [json.loads((tmp_path / run / scenario / "metrics.json").read_text())
                   for run in ("serial", "parallel")]
        assert metrics[0]["rms_tracking_error"] == metrics[1]["rms_tracking_error"]
        assert set(metrics[0]["timings"]) == {"load", "initialize", "stepping", "report"}
        assert f"{scenario} " in parallel
    assert serial.split("summary written")[1].replace("serial", "X").split("| wall")[0] == \
        parallel.split("summary written")[1].replace("parallel", "X").split("| wall")[0]
    assert (tmp_path / "parallel" / "figure_8.png").stat().st_size > 10_000


def test_workers_must_be_positive(ssp_package, tmp_path, capsys):
    assert main(["run", "all", "--ssp", str(ssp_package), "--out", str(tmp_path),
                 "--workers", "0"]) == 2
    assert "--workers 0: must be >= 1" in capsys.readouterr().err


def test_a_bad_override_in_a_worker_is_bad_input(ssp_package, tmp_path, capsys):
    assert main(["run", "all", "--ssp", str(ssp_package), "--out", str(tmp_path),
                 "--workers", "2", "--set", "plant.no_such=1"]) == 2
    assert "plant: no parameter named 'no_such'" in capsys.readouterr().err


@pytest.mark.slow
def test_sigint_stops_every_running_scenario_and_starts_no_other(ssp_package, tmp_path):
    out = tmp_path / "out"
    process = subprocess.Popen([sys.executable, "-m", "flexible_robot_cosim.orchestrator", "run",
                                "all", "--workers", "2", "--ssp", str(ssp_package), "--out",
                                str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                               text=True)
    first = [out / s / "results.csv" for s in SCENARIOS[:2]]
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and not all(f.exists() and f.stat().st_size > 200_000
                                                  for f in first):
        time.sleep(0.1)
    process.send_signal(signal.SIGINT)  # the parent only: it stops its workers
    stdout, stderr = process.communicate(timeout=120)
    assert process.returncode == 130, stderr
    assert "interrupted" in stderr and "Traceback" not in stderr
    for scenario in SCENARIOS[:2]:
        metrics = json.loads((out / scenario / "metrics.json").read_text())
        assert metrics["status"] == "interrupted" and 0.0 < metrics["status_time"] < 42.0
        rows = (out / scenario / "results.csv").read_text().splitlines()
        assert len(rows) == 1 + round(metrics["status_time"] / 1e-3) + 1
        assert f"{scenario:16} interrupted" in stdout
    assert not any((out / s / "metrics.json").exists() for s in SCENARIOS[2:])


@pytest.mark.slow
def test_a_paced_run_takes_its_simulated_time_and_reports_its_deadlines(ssp_package, tmp_path,
                                                                        capsys):
    assert main(["run", "baseline", "--ssp", str(ssp_package), "--out", str(tmp_path),
                 "--stop-time", "3", "--real-time"]) == 0
    assert "paced x1:" in capsys.readouterr().out
    metrics = json.loads((tmp_path / "baseline" / "metrics.json").read_text())
    stepping = metrics["timings"]["stepping"]
    assert abs(stepping - 3.0) <= 0.05 * stepping
    assert set(PACING_METRICS) <= set(metrics) and metrics["real_time_factor_target"] == 1.0
    assert metrics["deadlines"] == 3000 and 0 <= metrics["missed_deadlines"] <= 3000
    assert 0.0 <= metrics["lateness_mean"] <= metrics["lateness_max"]
    assert 0.0 <= metrics["lateness_p99"] <= metrics["lateness_max"]
    assert (metrics["missed_deadlines"] == 0) == (metrics["lateness_max"] == 0.0)


def test_a_faster_factor_takes_its_share_of_the_simulated_time(ssp_package, tmp_path):
    assert main(["run", "pid", "--ssp", str(ssp_package), "--out", str(tmp_path),
                 "--stop-time", "0.5", "--real-time", "0.5"]) == 0
    metrics = json.loads((tmp_path / "pid" / "metrics.json").read_text())
    assert metrics["real_time_factor_target"] == 0.5 and metrics["deadlines"] == 500
    assert 1.0 <= metrics["timings"]["stepping"] <= 1.0 + max(0.05, metrics["lateness_max"])


def test_an_unpaced_run_has_no_deadline_statistics(ssp_package, tmp_path):
    assert main(["run", "pid", "--ssp", str(ssp_package), "--out", str(tmp_path),
                 "--stop-time", "0.1"]) == 0
    metrics = json.loads((tmp_path / "pid" / "metrics.json").read_text())
    assert not set(PACING_METRICS) & set(metrics)


@pytest.mark.parametrize("factor", ["0", "-2", "nan"])
def test_the_factor_must_be_positive(ssp_package, tmp_path, capsys, factor):
    assert main(["run", "pid", "--ssp", str(ssp_package), "--out", str(tmp_path),
                 "--real-time", factor]) == 2
    assert f"--real-time {factor}" in capsys.readouterr().err


def test_the_master_holds_the_gil_only_for_python_fmus(built_fmus, built_fmus3, tmp_path):
    import fmpy
    for fmu in [*built_fmus.values(), *(f for m, f in built_fmus3.items() if m in built_fmus)]:
        assert FmuSlave("x", fmu)._calls.hold_gil
    description = fmpy.read_model_description(str(built_fmus["Estimator"]))
    description.generationTool = "fmu-manipulation-toolbox 1.9"
    from flexible_robot_cosim.orchestrator.master.fmu_slave import runs_python_in_caller_thread
    assert not runs_python_in_caller_thread(description)
