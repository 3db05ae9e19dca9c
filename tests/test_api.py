"""The Python API: the same results as the command, nothing written unless asked, light to
import, typed errors."""

import csv
import os
from pathlib import Path
import subprocess
import sys

import numpy as np
import pytest

import flexible_robot_cosim as cosim
from flexible_robot_cosim.orchestrator.cli import main
from flexible_robot_cosim.orchestrator.sweeps.sweep import sweep_tasks
from flexible_robot_cosim.orchestrator.sweeps.sweep_report import claims

STOP = 0.3
TIMING = {"wall_time", "real_time_factor"}


def test_a_run_gives_the_commands_results_csv_to_the_byte(ssp_package, tmp_path, monkeypatch,
                                                          capfd):
    options = ["--stop-time", "0.5", "--csv-every", "7", "--algorithm", "jacobi", "--set",
               "controller.Kn=25"]
    assert main(["run", "fls-lqg-flaekf", "--ssp", str(ssp_package), "--out", str(tmp_path),
                 *options]) == 0
    monkeypatch.chdir(tmp_path / "fls-lqg-flaekf")  # nothing else written beside the files
    before = sorted(os.listdir())
    capfd.readouterr()
    result = cosim.run("fls-lqg-flaekf", ssp=ssp_package, stop_time=0.5, record_every=7,
                       algorithm="jacobi", overrides={"controller.Kn": 25.0})
    assert sorted(os.listdir()) == before and result.folder is None
    assert capfd.readouterr().err == ""  # no progress bar unless asked
    signals = result.signals
    # The header is written by the csv module (its line ends in CR LF), the rows in LF.
    text = ",".join(signals.dtype.names) + "\r\n" + "".join(
        ",".join(map(repr, map(float, row))) + "\n" for row in signals.tolist())
    assert text.encode() == Path("results.csv").read_bytes()
    assert len(signals) == 72  # points 0, 7, …, 497 of 500
    assert result.status == "completed" and result.error is None
    units = signals.dtype.metadata["units"]
    assert units["time"] == "s"
    assert (units["plant.theta1"], units["plant.delta1"], units["controller.tau1"]) == (
        "rad", "m", "N.m")
    assert set(units) == set(signals.dtype.names)


def test_run_all_in_memory_on_workers_gives_each_run_as_alone(ssp_package):
    alone = cosim.run("pid", ssp=ssp_package, stop_time=STOP)
    seen = []
    results = cosim.run_all(["baseline", "pid"], ssp=ssp_package, stop_time=STOP, workers=2,
                            on_result=lambda r: seen.append(r.scenario))
    assert [r.scenario for r in results] == ["baseline", "pid"]
    assert sorted(seen) == ["baseline", "pid"]
    assert all(r.folder is None and r.files == [] for r in results)
    assert results[1].signals.tobytes() == alone.signals.tobytes()
    assert results[1].metrics["rms_tracking_error"] == alone.metrics["rms_tracking_error"]


def test_the_fmi_version_picks_the_fmi3_package_and_its_runs_are_the_same(ssp_package,
                                                                          ssp_package3, build_dir):
    two = cosim.run("lqg-flaekf", build_dir=build_dir, stop_time=STOP)
    three = cosim.run("lqg-flaekf", build_dir=build_dir, fmi_version=3, stop_time=STOP)
    assert two.signals.tobytes() == three.signals.tobytes()  # bit-identical, as the README says
    assert two.units == three.units


def test_a_run_that_recorded_nothing_has_empty_signals():
    from flexible_robot_cosim.orchestrator.reporting.observers import MemoryRecorder
    failed = cosim.RunResult("pid", None, {"status": "failed"}, recorder=MemoryRecorder())
    assert failed.signals.shape == (0,) and failed.status == "failed"


def _typed(text, column):
    if column in ("key", "condition", "scenario", "status", "error"):
        return text or None
    return None if text == "" else float(text)


def test_a_sweep_equals_the_commands_runs_csv(ssp_package, tmp_path):
    from dask.distributed import LocalCluster
    with LocalCluster(n_workers=2, threads_per_worker=1, dashboard_address=":0") as cluster:
        _sweeps_of_the_command_and_the_api_agree(ssp_package, tmp_path, cluster.scheduler_address)


def _sweeps_of_the_command_and_the_api_agree(ssp_package, tmp_path, scheduler):
    """The three sweeps share one cluster (``--scheduler``), so that none waits for its own to
    start."""
    assert main(["sweep", "lqg-ekf,lqg-flaekf", "--seeds", "2", "--vary",
                 "controller.Ks=10,15", "--stop-time", str(STOP), "--scheduler", scheduler,
                 "--ssp", str(ssp_package), "--out", str(tmp_path)]) == 0
    with open(tmp_path / "runs.csv", newline="", encoding="utf-8") as stream:
        written = {row["key"]: row for row in csv.DictReader(stream)}
    result = cosim.sweep(["lqg-ekf", "lqg-flaekf"], seeds=2, vary={"controller.Ks": [10, 15]},
                         stop_time=STOP, scheduler=scheduler, ssp=ssp_package)
    assert result.folder is None and len(result.runs) == len(written) == 8
    assert [r["key"] for r in result.runs] == [t.key for t in sweep_tasks(
        ["lqg-ekf", "lqg-flaekf"], 2, {"controller.Ks": [10, 15]})]  # in task order
    assert result.columns == list(next(iter(written.values())))
    for run in result.runs:
        row = written[run["key"]]
        for column in result.columns:
            if column not in TIMING:
                expected = _typed(row[column], column)
                assert (float(run[column]) if isinstance(expected, float) else run[column]) \
                    == expected, (run["key"], column)
    table = result.table
    assert list(table.dtype.names) == result.columns and len(table) == 8
    assert np.all(table["seed"] >= 1) and np.all(np.isnan(table["lambda_mean"]))  # no FLS
    assert result.claims == claims(list(written.values()), ["controller.Ks"])
    assert [c for c, *_ in result.claims] == ["The FLAEKF is better than the EKF"]
    # With out=, the rows come back from runs.csv, typed the same.
    kept = cosim.sweep(["lqg-ekf", "lqg-flaekf"], seeds=2, vary={"controller.Ks": [10, 15]},
                       stop_time=STOP, scheduler=scheduler, ssp=ssp_package,
                       out=tmp_path / "api")
    assert kept.folder == tmp_path / "api" and (kept.folder / "summary.md").exists()
    untimed = [{k: v for k, v in r.items() if k not in TIMING} for r in result.runs]
    assert [{k: v for k, v in r.items() if k not in TIMING} for r in kept.runs] == untimed
    assert isinstance(kept.runs[0]["controller.Ks"], float) and kept.runs[0]["seed"] == 1


def test_importing_the_package_imports_nothing_heavy():
    probe = ("import sys, flexible_robot_cosim; "
             "print(sorted(m for m in ('numpy', 'scipy', 'matplotlib', 'dask', 'fmpy', 'pandas') "
             "if m in sys.modules))")
    found = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True,
                           check=True)
    assert found.stdout.strip() == "[]"


def test_errors_are_the_packages_typed_exceptions(ssp_package, tmp_path):
    with pytest.raises(cosim.ConfigurationError, match="unknown scenario 'nope'; known: .*pid"):
        cosim.run("nope", ssp=ssp_package)
    with pytest.raises(cosim.ConfigurationError, match="record_every = 0: must be >= 1"):
        cosim.run("pid", ssp=ssp_package, record_every=0)
    with pytest.raises(cosim.ConfigurationError, match="does not exist: run 'cosim build'"):
        cosim.run("pid", build_dir=tmp_path)
    with pytest.raises(cosim.ConfigurationError, match="controller: no parameter named 'Kx'"):
        cosim.run("pid", ssp=ssp_package, overrides={"controller.Kx": 1.0}, stop_time=STOP)
    diverged = cosim.run("baseline", ssp=ssp_package, stop_time=2.0,
                         overrides={"plant.Ja1": 0.0, "plant.Ja2": 0.0})
    assert diverged.status == "diverged" and isinstance(diverged.error, cosim.FmuDiscard)
    assert issubclass(cosim.FmuDiscard, cosim.CosimError)


def test_to_pandas_gives_the_signals_with_their_units(ssp_package, monkeypatch):
    pandas = pytest.importorskip("pandas")
    result = cosim.run("lqg-ekf", ssp=ssp_package, stop_time=STOP, record_every=10)
    frame = result.to_pandas()
    assert isinstance(frame, pandas.DataFrame) and list(frame.columns) == list(
        result.signals.dtype.names)
    np.testing.assert_array_equal(frame["plant.x_tip"].to_numpy(), result.signals["plant.x_tip"])
    assert frame.attrs["units"]["plant.x_tip"] == "m"
    monkeypatch.setitem(sys.modules, "pandas", None)  # as where pandas is not installed
    with pytest.raises(ImportError, match=r"flexible-robot-cosim\[pandas\]"):
        result.to_pandas()
