"""The figures of a run drawn by plot processes: the same files as drawn in the master, a
master that never imports matplotlib, and every way a plot process can fail."""

import os
import pickle
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from flexible_robot_cosim.orchestrator.master.scenario import run_scenario
from flexible_robot_cosim.orchestrator.reporting import plot_process
from flexible_robot_cosim.orchestrator.reporting.observers import MemoryRecorder


@pytest.fixture(scope="module")
def drawn_here(ssp_package, tmp_path_factory):
    """A 1 s baseline run with its figures drawn in this process: the reference PNGs."""
    result = run_scenario(ssp_package, "baseline", tmp_path_factory.mktemp("here"),
                          stop_time=1.0, progress=False, plot_processes=False)
    return result


def _pngs(folder):
    return {name: (folder / name).read_bytes() for name in plot_process.PLOT_FILES}


def test_plot_processes_draw_the_same_files_as_the_master(drawn_here, ssp_package, tmp_path):
    result = run_scenario(ssp_package, "baseline", tmp_path, stop_time=1.0, progress=False)
    assert [f.name for f in result.files] == ["results.csv", "metrics.json",
                                             *plot_process.PLOT_FILES]
    assert _pngs(result.folder) == _pngs(drawn_here.folder)
    assert all(data.startswith(b"\x89PNG") for data in _pngs(result.folder).values())
    assert len(plot_process.start()) == len(plot_process.RUN_PARTS)


def test_a_plot_process_that_died_leaves_its_figures_to_the_master(drawn_here, ssp_package,
                                                                   tmp_path, monkeypatch):
    processes = plot_process.start()
    started = []
    monkeypatch.setattr(plot_process, "start", lambda count=2: started.append(count) or processes)
    processes[1]._child.kill()
    processes[1]._child.wait()
    result = run_scenario(ssp_package, "baseline", tmp_path, stop_time=1.0, progress=False)
    assert started == [2, 2]  # as the stepping began, and to draw
    assert not processes[1].alive and processes[0].alive
    assert _pngs(result.folder) == _pngs(drawn_here.folder)


def test_a_figure_a_plot_process_cannot_draw_raises_the_masters_error(drawn_here, tmp_path):
    missing = tmp_path / "no such folder"
    job = ("plot_run", (drawn_here.recorder, missing, "title", ("path.png",)))
    with pytest.raises(FileNotFoundError, match="no such folder"):
        plot_process.draw([job])
    assert plot_process.start(1)[0].alive  # still serving
    title = f"baseline: {drawn_here.description}"
    assert plot_process.draw([("plot_run", (drawn_here.recorder, tmp_path, title,
                                            ("torques.png",)))]) == [[tmp_path / "torques.png"]]
    assert (tmp_path / "torques.png").read_bytes() == (drawn_here.folder / "torques.png").read_bytes()


def test_without_any_plot_process_the_master_draws(drawn_here, tmp_path, monkeypatch):
    monkeypatch.setattr(plot_process, "_processes", [])
    monkeypatch.setattr(plot_process, "_owner", None)
    monkeypatch.setattr(plot_process.subprocess, "Popen", _refuse)
    files = plot_process.plot_run(drawn_here.recorder, tmp_path, f"baseline: {drawn_here.description}")
    assert [f.name for f in files] == list(plot_process.PLOT_FILES)
    assert _pngs(tmp_path) == _pngs(drawn_here.folder)


def _refuse(*args, **kwargs):
    raise OSError("no process can be started")


def test_plot_processes_have_a_process_group_of_their_own_and_the_lowest_priority():
    """Ctrl-C in a terminal signals the foreground process group: the master's, not theirs."""
    plot_process.draw([("warm_up", ())] * len(plot_process.RUN_PARTS))  # both serving
    for process in plot_process.start():
        pid = process._child.pid
        assert os.getpgid(pid) == pid != os.getpgid(0)
        assert os.getpriority(os.PRIO_PROCESS, pid) == 19


def test_a_recorder_travels_with_its_recorded_rows_only():
    recorder = MemoryRecorder()
    recorder.started(["a.x", "b.y"], 999)
    for k in range(10):
        recorder.step_complete(k, k * 1e-3, [[float(k)], [-float(k)]])
    copy = pickle.loads(pickle.dumps(recorder, protocol=pickle.HIGHEST_PROTOCOL))
    assert copy.columns == ["time", "a.x", "b.y"] and len(copy.table) == 10
    np.testing.assert_array_equal(copy.table, recorder.table)
    assert len(pickle.dumps(recorder)) < 1000 * 3 * 8 / 4


SCRIPT = """
import os, sys
from flexible_robot_cosim.orchestrator import cli
from flexible_robot_cosim.orchestrator.reporting import plot_process
code = cli.main(sys.argv[1:])
print(" ".join(sorted({m.split(".")[0] for m in sys.modules})))
print(" ".join(str(p._child.pid) for p in plot_process._processes))
sys.stdout.flush()
os._exit(code)
"""


@pytest.mark.slow
def test_ctrl_c_stops_a_cosim_run_whose_plot_processes_draw_its_figures(ssp_package, tmp_path):
    """SIGINT to the run's process group, as Ctrl-C in a terminal: the run stops with its
    files written, its figures drawn by the plot processes (the master imports neither
    matplotlib nor, in the FMUs, scikit-fuzzy), which end with the master."""
    results = tmp_path / "fls-lqg-flaekf" / "results.csv"
    run = subprocess.Popen([sys.executable, "-c", SCRIPT, "run", "fls-lqg-flaekf", "--ssp",
                            str(ssp_package), "--stop-time", "20", "--out", str(tmp_path)],
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                           start_new_session=True)
    deadline = time.monotonic() + 60
    while not (results.exists() and results.stat().st_size > 100_000):
        assert time.monotonic() < deadline and run.poll() is None, run.communicate()
        time.sleep(0.05)
    os.killpg(run.pid, signal.SIGINT)
    stdout, stderr = run.communicate(timeout=120)
    assert run.returncode == 130 and "interrupted" in stderr, stderr
    modules, pids = stdout.splitlines()[-2:]
    assert "numpy" in modules.split() and not {"matplotlib", "skfuzzy", "networkx",
                                               "PIL"} & set(modules.split())
    folder = tmp_path / "fls-lqg-flaekf"
    assert all((folder / name).stat().st_size > 10_000 for name in plot_process.PLOT_FILES)
    assert '"status": "interrupted"' in (folder / "metrics.json").read_text(encoding="utf-8")
    pids = [int(pid) for pid in pids.split()]
    assert len(pids) == len(plot_process.RUN_PARTS)
    deadline = time.monotonic() + 10
    while any(_running(pid) for pid in pids) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not any(_running(pid) for pid in pids), "plot processes outlived their master"


def _running(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat", encoding="ascii") as stat:
            return stat.read().rsplit(")", 1)[1].split()[0] != "Z"
    except FileNotFoundError:
        return False
