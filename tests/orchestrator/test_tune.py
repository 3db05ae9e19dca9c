"""``cosim tune``: bad input refused before any run, the optimizer on a known optimum, a tune's
best trial run again by ``cosim run`` bit for bit, an interrupted tune resumed to the same
trials, failed trials and unmet constraints."""

import csv
import json
import math
from dataclasses import replace
from pathlib import Path
import shlex
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

pytest.importorskip("optuna", reason="optuna is not installed")

from flexible_robot_cosim.orchestrator.cli import main  # noqa: E402
from flexible_robot_cosim.orchestrator.tuning.optimizer import Search  # noqa: E402
from flexible_robot_cosim.orchestrator.tuning.search_space import parse_dimension  # noqa: E402
from flexible_robot_cosim.orchestrator.tuning.trials import (  # noqa: E402
    hypervolume, interval, pareto_front)

STOP = "0.4"
#: A tune of two parameters and two seeds (on one worker, so that its trials are reproducible).
TUNE = ["tune", "fls-lqg-ekf", "--vary", "controller.Ks=5:40:log", "--vary",
        "controller.Kn=1:100:log", "--objective", "rms_tracking_error", "--objective",
        "rms_deflection", "--seeds", "2", "--stop-time", STOP]
TRIALS = 3
#: Columns that are not a function of the trial (how long it took).
TIMING = {"wall_time", "real_time_factor"}


@pytest.fixture(scope="module")
def scheduler():
    """The address of a Dask cluster of one worker, which the tunes here share (``--scheduler``):
    its worker stays warm, so a tune does not wait for a cluster to start."""
    from dask.distributed import LocalCluster
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                      dashboard_address=":0") as cluster:
        yield cluster.scheduler_address


def _rows(path: Path) -> list[dict]:
    with open(path, newline="", encoding="utf-8") as stream:
        return list(csv.DictReader(stream))


def _trials(out: Path) -> list[dict]:
    return [{k: v for k, v in row.items() if k not in TIMING}
            for row in sorted(_rows(out / "trials.csv"), key=lambda r: int(r["trial"]))]


def _interrupted(ssp_package, out: Path, scheduler: str):
    """``cosim tune`` stopped by a Ctrl-C as soon as its first run is in ``runs.csv``; returns
    the trials it kept.  On a loaded machine the tune may finish before the signal lands
    (the check sleeps between looks): then it is tried again in a new folder."""
    for attempt in range(3):
        folder = out / str(attempt)
        child = subprocess.Popen([sys.executable, "-m", "flexible_robot_cosim.orchestrator",
                                  *TUNE, "--trials", str(TRIALS), "--scheduler", scheduler,
                                  "--ssp", str(ssp_package), "--out", str(folder)],
                                 # a Ctrl-C as in a terminal: a process started in the
                                 # background (CI's) inherits SIGINT ignored
                                 preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
                                 stdout=subprocess.DEVNULL,
                                 stderr=subprocess.PIPE, text=True)
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and child.poll() is None:
            if (folder / "runs.csv").exists() and _rows(folder / "runs.csv"):
                break
            time.sleep(0.02)
        child.send_signal(signal.SIGINT)
        code = child.wait(60)
        if code != 0:
            assert code == 130, child.stderr.read()
            assert len(_rows(folder / "runs.csv")) < 2 * TRIALS
            return folder, _trials(folder)
    pytest.fail("the tune finished three times before a Ctrl-C reached it")


def test_an_interrupted_tune_resumes_to_the_trials_of_one_never_interrupted_and_reruns_bit_for_bit(
        ssp_package, scheduler, tmp_path):
    tune = [*TUNE, "--trials", str(TRIALS), "--scheduler", scheduler, "--ssp", str(ssp_package)]
    reference = tmp_path / "reference"
    assert main([*tune, "--out", str(reference)]) == 0
    out, kept = _interrupted(ssp_package, tmp_path / "interrupted", scheduler)
    assert len(kept) < TRIALS
    assert main([*tune, "--out", str(out)]) == 0
    assert _trials(out) == _trials(reference)
    assert _trials(out)[:len(kept)] == kept  # kept, not redone
    assert len(_rows(out / "runs.csv")) == 2 * TRIALS  # the run in flight was not redone

    # The best trials, run again by `cosim run` on each seed, give their means bit for bit.
    best = json.loads((out / "best.json").read_text())
    assert best["trials"] == TRIALS and best["best"] and best["paper"]["trial"] == 0
    assert best["paper"]["parameters"] == {"controller.Ks": 15.0, "controller.Kn": 5.0}
    trial = best["best"][0]
    runs = []
    for seed in (1, 2):
        words = shlex.split(trial["command"])
        assert words[:5] == ["cosim", "run", "fls-lqg-ekf", "--ssp", str(ssp_package)]
        assert "plant.seed=1" in words
        words = [w.replace("plant.seed=1", f"plant.seed={seed}") for w in words]
        assert main([*words[1:], "--out", str(tmp_path / str(seed))]) == 0
        runs.append(json.loads((tmp_path / str(seed) / "fls-lqg-ekf" / "metrics.json").read_text()))
    for metric, found in trial["objectives"].items():
        assert found["mean"] == float(np.mean([r[metric] for r in runs])), metric
    for metric in ("lambda_mean", "lambda_above_band", "max_torque", "residual_deflection"):
        values = [r[metric] for r in runs]
        expected = None if None in values else float(np.mean(values))
        assert trial["metrics"][metric] == expected, metric


def test_the_optimizer_finds_the_minimum_of_a_noisy_bowl():
    """TPE (as the tune drives it) on f = (log Ks − log 7)² + (log Kn − 1.5)² + N(0, 0.01²):
    after 40 trials the best seen lies within 0.2 decades of (7, 10^1.5) in each parameter
    (measured over sampler seeds 0–7: at most 0.12)."""
    dimensions = [replace(parse_dimension("controller.Ks=1:100:log"), nominal=(15.0,)),
                  replace(parse_dimension("controller.Kn=0.5:500:log"), nominal=(5.0,))]
    search = Search(dimensions, ("rms_tracking_error",), (), seed=0)
    noise = np.random.default_rng(0)
    seen = []
    for number in range(40):
        trial, values = search.ask()
        ks, kn = values["controller.Ks"], values["controller.Kn"]
        assert 1.0 <= ks <= 100.0 and 0.5 <= kn <= 500.0
        value = ((math.log10(ks) - math.log10(7.0)) ** 2 + (math.log10(kn) - 1.5) ** 2
                 + noise.normal(0.0, 0.01))
        search.tell(trial, {"trial": number, "status": "completed", "feasible": True,
                            "rms_tracking_error": value})
        seen.append((value, ks, kn))
    _, ks, kn = min(seen)
    assert abs(math.log10(ks / 7.0)) < 0.2 and abs(math.log10(kn) - 1.5) < 0.2


def test_pareto_front_hypervolume_and_interval_against_hand_computed_values():
    points = [[1.0, 5.0], [2.0, 3.0], [3.0, 4.0], [4.0, 1.0], [2.0, 3.0]]
    assert list(pareto_front(points)) == [0, 1, 4, 3]  # equal points: neither dominates
    # reference (5, 6): rectangles 4·1 + 3·2 + 1·2 = 12
    assert hypervolume(points, [5.0, 6.0]) == pytest.approx(12.0)
    assert hypervolume([[6.0, 1.0]], [5.0, 6.0]) == 0.0
    mean, low, high = interval([1.0, 2.0, 3.0])
    assert mean == 2.0 and high - mean == pytest.approx(4.302652729911275 / math.sqrt(3))


def test_a_divergent_tuning_is_an_infeasible_row_and_an_unmet_constraint_exits_1(
        ssp_package, scheduler, tmp_path, capsys):
    out = tmp_path / "t"
    code = main(["tune", "fls-lqg-ekf", "--vary", "controller.Ks=1e5:1e6:log", "--objective",
                 "rms_tracking_error", "--constraint", "rms_tracking_error<=1e-9", "--trials",
                 "2", "--seeds", "1", "--stop-time", "0.3", "--scheduler", scheduler, "--ssp",
                 str(ssp_package), "--out", str(out)])
    captured = capsys.readouterr()
    assert code == 1
    assert "no trial is feasible: none meets rms_tracking_error<=1e-9" in captured.err
    rows = _rows(out / "trials.csv")
    assert len(rows) == 2 and all(r["feasible"] == "False" for r in rows)
    assert {r["status"] for r in rows} == {"diverged"}
    assert all("returned Discard" in r["error"] and ("the state diverged" in r["error"]
                                                     or "is not finite" in r["error"])
               for r in rows)
    summary = (out / "summary.md").read_text()
    assert "No trial is feasible" in summary and "did not complete" in summary


BAD_INPUT = [
    (["--vary", "controller.Kx=1:2"], "unknown parameter 'controller.Kx'"),
    (["--vary", "nobody.Ks=1:2"], "unknown parameter 'nobody.Ks'"),
    (["--vary", "controller.q_theta=1:200"], "controller.q_theta is a fixed Real parameter"),
    (["--vary", "controller.fls=0:1"], "controller.fls is a fixed Boolean parameter"),
    (["--vary", "plant.seed=1:9"], "plant.seed: the noise seeds are set with --seeds"),
    (["--vary", "controller.Ks=20:10"], "LO = 20 must be below HI = 10"),
    (["--vary", "controller.Ks=5:5"], "LO = 5 must be below HI = 5"),
    (["--vary", "controller.Kn=0:10:log"], "a logarithmic range needs LO > 0 (LO = 0)"),
    (["--vary", "controller.Kn=-1:10:log"], "a logarithmic range needs LO > 0 (LO = -1)"),
    (["--vary", "controller.Ks=1:x"], "'x' is not a number"),
    (["--vary", "controller.Ks=1:10:ln"], "expected INSTANCE.PARAMETER=LO:HI[:log]"),
    (["--vary", "controller.Ks=1:10", "--set", "controller.Ks=3"],
     "controller.Ks is both varied and set with --set"),
    (["--vary", "controller.Ks=1:10", "--vary", "controller.Ks=2:3"],
     "controller.Ks is varied twice"),
    (["--scale", "controller.Kp,plant.tau_offset1=1:2"], "plant.tau_offset1 is a fixed"),
    (["--objective", "rms_tracking_eror"], "--objective rms_tracking_eror: unknown metric"),
    (["--objective", "wall_time"], "--objective wall_time: unknown metric"),
    (["--objective", "rms_deflection", "--objective", "rms_torque", "--objective",
      "max_torque"], "one or two different metrics"),
    (["--objective", "rms_deflection", "--objective", "rms_deflection"],
     "one or two different metrics"),
    (["--constraint", "rms_deflection<0.01"], "expected METRIC<=VALUE or METRIC>=VALUE"),
    (["--constraint", "rms_deflectio<=0.01"], "--constraint rms_deflectio: unknown metric"),
    (["--constraint", "rms_deflection<=abc"], "'abc' is not a number"),
    (["--trials", "0"], "trials = 0: must be >= 1"),
    (["--workers", "0"], "--workers 0: must be >= 1"),
    (["--seeds", "0"], "seeds = 0: must be >= 1"),
]


@pytest.mark.parametrize("extra, message", BAD_INPUT, ids=[m for _, m in BAD_INPUT])
def test_bad_input_is_refused_before_any_run(ssp_package, tmp_path, capsys, extra, message):
    base = ["tune", "fls-lqg-ekf", "--objective", "rms_tracking_error", "--ssp",
            str(ssp_package), "--out", str(tmp_path / "t"), "--stop-time", "0.01",
            "--workers", "1"]  # a short run, should a case not be refused
    if not any(e in extra for e in ("--vary", "--scale")):
        base += ["--vary", "controller.Ks=1:10"]
    if "--objective" in extra:
        base.remove("rms_tracking_error")
        base.remove("--objective")
    if "--trials" not in extra:
        base += ["--trials", "1"]
    assert main(base + extra) == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "t" / "runs.csv").exists()


def test_a_folder_of_another_tune_is_refused(ssp_package, tmp_path, capsys):
    from flexible_robot_cosim.orchestrator.tuning.optimizer import claim_tune_folder
    from flexible_robot_cosim.orchestrator.tuning.search_space import TuneSetup, checked
    dimensions = checked(ssp_package, "fls-lqg-ekf",
                         [parse_dimension("controller.Ks=5:40:log")], {})
    claim_tune_folder(tmp_path, TuneSetup("fls-lqg-ekf", tuple(dimensions),
                                          ("rms_tracking_error",), (), 2, {}, 0.4))
    assert main(["tune", "fls-lqg-ekf", "--vary", "controller.Ks=5:41:log", "--objective",
                 "rms_tracking_error", "--seeds", "2", "--stop-time", "0.4", "--ssp",
                 str(ssp_package), "--out", str(tmp_path)]) == 2
    assert "holds a tune of another setup (it differs in dimensions)" in capsys.readouterr().err
    assert not (tmp_path / "runs.csv").exists()


def _fake_tune(folder: Path, scenario, dimension, points):
    """A TuneResult whose trials are ``points`` ({value: per-seed (e, δ)}), with their runs
    in ``folder/runs.csv`` under the keys the tune gives them."""
    from flexible_robot_cosim.orchestrator.results import TuneResult
    from flexible_robot_cosim.orchestrator.tuning.optimizer import trial_tasks
    from flexible_robot_cosim.orchestrator.tuning.search_space import TuneSetup
    from flexible_robot_cosim.orchestrator.tuning.vibration_study import OBJECTIVES
    setup = TuneSetup(scenario, (dimension,), OBJECTIVES, (), 3, {})
    folder.mkdir()
    trials = []
    with open(folder / "runs.csv", "w", newline="", encoding="utf-8") as stream:
        writer = csv.writer(stream)
        writer.writerow(["key", *OBJECTIVES])
        for number, (value, per_seed) in enumerate(points.items()):
            tasks = trial_tasks(scenario, setup.dimensions, {dimension.name: value}, 3, {})
            for task, (e, d) in zip(tasks, per_seed):
                writer.writerow([task.key, e, d])
            means = np.mean(per_seed, axis=0)
            trials.append({"trial": number, dimension.name: value, "feasible": True,
                           OBJECTIVES[0]: means[0], OBJECTIVES[1]: means[1]})
    return TuneResult(trials, trials, None, setup, folder)


def test_dominance_follows_the_paired_intervals_of_both_objectives(tmp_path):
    from flexible_robot_cosim.orchestrator.tuning.vibration_study import dominance
    ks = replace(parse_dimension("controller.Ks=1:100"), nominal=(15.0,))
    gain = replace(parse_dimension("controller.Kp,controller.Kd=0.1:10", scale=True),
                   nominal=(150.79, 17.364))
    # FLS trial 0 beats constant trial 0 on both (seed noise common to both, so the paired
    # differences are exact: -1 and -2 mm on every seed); FLS trial 1 is better in one
    # objective only; constant trial 1 beats FLS trial 1 on both.
    seeds = np.array([0.0, 0.003, -0.002])
    fls = _fake_tune(tmp_path / "fls", "fls-lqg-ekf", ks, {
        20.0: [(0.050 + s, 0.010 + s) for s in seeds],
        40.0: [(0.045 + s, 0.030 + s) for s in seeds]})
    constant = _fake_tune(tmp_path / "constant", "lqg-ekf", gain, {
        1.0: [(0.051 + s, 0.012 + s) for s in seeds],
        2.0: [(0.044 + s, 0.029 + s) for s in seeds]})
    found = {(p["fls"]["trial"], p["constant"]["trial"]): p for p in dominance(fls, constant)}
    assert found[(0, 0)]["winner"] == "FLS"
    assert found[(0, 0)]["differences"][0][0] == pytest.approx(-0.001)
    assert found[(0, 0)]["differences"][1][0] == pytest.approx(-0.002)
    assert found[(1, 0)]["winner"] == ""  # better tracking, worse deflection
    assert found[(1, 1)]["winner"] == "constant"
    assert found[(0, 1)]["winner"] == ""


def test_a_trial_without_its_objective_is_infeasible_and_a_tune_of_such_trials_resumes(
        ssp_package, scheduler, tmp_path, capsys):
    """0.3 s ends no side of the square, so no run has a residual deflection: the trials
    complete, infeasible, and a tune started again from them goes on (Optuna refuses NaN
    values, so they are told as constraint violations)."""
    tune = ["tune", "fls-lqg-ekf", "--vary", "controller.Ks=5:40", "--objective",
            "residual_deflection", "--seeds", "1", "--stop-time", "0.3", "--scheduler",
            scheduler, "--ssp", str(ssp_package), "--out", str(tmp_path)]
    assert main([*tune, "--trials", "2"]) == 1
    assert main([*tune, "--trials", "3"]) == 1
    assert "cosim: no trial is feasible" in capsys.readouterr().err
    rows = _rows(tmp_path / "trials.csv")
    assert [r["trial"] for r in rows] == ["0", "1", "2"]
    assert all(r["status"] == "completed" and r["feasible"] == "False"
               and r["residual_deflection"] == "nan" for r in rows)
