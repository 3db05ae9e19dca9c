"""The figures of a run drawn by its plot process: the same files as drawn in the master, a
master that never imports matplotlib, and every way the plot process can fail."""

import os
import pickle
import signal
import subprocess
import sys
import time
from types import SimpleNamespace

import numpy as np
import pytest

from flexible_robot_cosim.orchestrator.master.scenario import run_scenario
from flexible_robot_cosim.orchestrator.reporting import plot_process
from flexible_robot_cosim.orchestrator.reporting.observers import MemoryRecorder


@pytest.fixture(scope="module")
def drawn_here(ssp_package, tmp_path_factory):
    """A 1 s baseline run with its figures drawn in this process: the reference PNGs."""
    result = run_scenario(ssp_package, "baseline", tmp_path_factory.mktemp("here"),
                          stop_time=1.0, progress=False, plot_separately=False)
    return result


def _pngs(folder):
    return {name: (folder / name).read_bytes() for name in plot_process.PLOT_FILES}


def test_the_plot_process_draws_the_same_files_as_the_master(drawn_here, ssp_package, tmp_path):
    result = run_scenario(ssp_package, "baseline", tmp_path, stop_time=1.0, progress=False)
    assert [f.name for f in result.files] == ["results.csv", "metrics.json",
                                             *plot_process.PLOT_FILES]
    assert _pngs(result.folder) == _pngs(drawn_here.folder)
    assert all(data.startswith(b"\x89PNG") for data in _pngs(result.folder).values())
    assert plot_process.start().alive


def test_a_plot_process_that_died_leaves_the_figures_to_the_master(drawn_here, ssp_package,
                                                                    tmp_path, monkeypatch):
    process = plot_process.start()
    started = []
    monkeypatch.setattr(plot_process, "start", lambda: started.append(1) or process)
    process._child.kill()
    process._child.wait()
    result = run_scenario(ssp_package, "baseline", tmp_path, stop_time=1.0, progress=False)
    assert len(started) == 2 and not process.alive  # as the stepping began, and to draw
    assert _pngs(result.folder) == _pngs(drawn_here.folder)


def test_a_forked_copy_that_ends_without_an_answer_leaves_its_part_to_the_master():
    figures = SimpleNamespace(square=lambda x: x * x, end=lambda: os._exit(3))
    answers = plot_process._answers(figures, [("square", (3,)), ("end", ()), ("square", (4,))])
    assert answers[0] == (True, 9) and answers[2] == (True, 16)
    assert answers[1][0] is False and "without an answer" in answers[1][1]
    failed = plot_process._answers(figures, [("square", ("x",))])
    assert failed[0][0] is False and "TypeError" in failed[0][1]


def test_a_figure_a_plot_process_cannot_draw_raises_the_masters_error(drawn_here, tmp_path):
    missing = tmp_path / "no such folder"
    job = ("plot_run", (drawn_here.recorder, missing, "title", ("path.png",)))
    with pytest.raises(FileNotFoundError, match="no such folder"):
        plot_process.draw([job])
    assert plot_process.start().alive  # still serving
    title = f"baseline: {drawn_here.description}"
    assert plot_process.draw([("plot_run", (drawn_here.recorder, tmp_path, title,
                                            ("torques.png",)))]) == [[tmp_path / "torques.png"]]
    assert ((tmp_path / "torques.png").read_bytes()
            == (drawn_here.folder / "torques.png").read_bytes())


def test_without_any_plot_process_the_master_draws(drawn_here, tmp_path, monkeypatch):
    monkeypatch.setattr(plot_process, "_process", None)
    monkeypatch.setattr(plot_process.subprocess, "Popen", _refuse)
    files = plot_process.plot_run(drawn_here.recorder, tmp_path,
                                  f"baseline: {drawn_here.description}")
    assert [f.name for f in files] == list(plot_process.PLOT_FILES)
    assert _pngs(tmp_path) == _pngs(drawn_here.folder)


def _refuse(*args, **kwargs):
    raise OSError("no process can be started")


def test_the_plot_process_has_a_process_group_of_its_own_and_the_lowest_priority():
    """Ctrl-C in a terminal signals the foreground process group: the master's, not its."""
    plot_process.draw([("warm_up", ())])  # serving
    pid = plot_process.start()._child.pid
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
print(plot_process._process._child.pid)
sys.stdout.flush()
os._exit(code)
"""


@pytest.mark.slow
def test_ctrl_c_stops_a_cosim_run_whose_plot_process_draws_its_figures(ssp_package, tmp_path):
    """SIGINT to the run's process group, as Ctrl-C in a terminal: the run stops with its
    files written, its figures drawn by the plot process (the master imports neither
    matplotlib nor, in the FMUs, scikit-fuzzy), which ends with the master."""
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
    modules, pid = stdout.splitlines()[-2:]
    assert "numpy" in modules.split() and not {"matplotlib", "skfuzzy", "networkx",
                                               "PIL"} & set(modules.split())
    folder = tmp_path / "fls-lqg-flaekf"
    assert all((folder / name).stat().st_size > 10_000 for name in plot_process.PLOT_FILES)
    assert '"status": "interrupted"' in (folder / "metrics.json").read_text(encoding="utf-8")
    deadline = time.monotonic() + 10
    while _running(int(pid)) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not _running(int(pid)), "the plot process outlived its master"


def _running(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat", encoding="ascii") as stat:
            return stat.read().rsplit(")", 1)[1].split()[0] != "Z"
    except FileNotFoundError:
        return False
