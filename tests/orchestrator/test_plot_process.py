"""The figures of a run drawn by its plot process: the same files as drawn in the master, a
master that never imports matplotlib, and the master drawing whenever the process fails."""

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
from flexible_robot_cosim.orchestrator.reporting import plot_process, plots
from flexible_robot_cosim.orchestrator.reporting.observers import MemoryRecorder

pytestmark = pytest.mark.skipif(not plot_process.SUPPORTED, reason="no fork on this platform")


@pytest.fixture(scope="module")
def drawn_here(ssp_package, tmp_path_factory):
    """A 1 s baseline run with its figures drawn in this process: the reference PNGs."""
    return run_scenario(ssp_package, "baseline", tmp_path_factory.mktemp("here"),
                        stop_time=1.0, progress=False, plot_separately=False)


@pytest.fixture
def master_cannot_draw(monkeypatch):
    """Whatever this process would draw raises: what is drawn, the plot process drew."""
    def refuse(*args, **kwargs):
        raise AssertionError("drawn in the master")

    for name in ("plot_run", "plot_figure_8", "warm_up"):
        monkeypatch.setattr(plots, name, refuse)


@pytest.fixture
def draws_in_the_master(monkeypatch):
    """The calls this process makes of :mod:`.plots` (made as usual)."""
    made = []
    original = plots.plot_run

    def plot_run(*args, **kwargs):
        made.append(args[3] if len(args) > 3 else "all")
        return original(*args, **kwargs)

    monkeypatch.setattr(plots, "plot_run", plot_run)
    return made


def _pngs(folder):
    return {name: (folder / name).read_bytes() for name in plot_process.PLOT_FILES}


def _title(run):
    return f"baseline: {run.description}"


def test_the_plot_process_draws_the_same_files_as_the_master(drawn_here, ssp_package, tmp_path,
                                                             master_cannot_draw):
    pid = plot_process.start().pid
    result = run_scenario(ssp_package, "baseline", tmp_path, stop_time=1.0, progress=False)
    assert [f.name for f in result.files] == ["results.csv", "metrics.json",
                                             *plot_process.PLOT_FILES]
    assert _pngs(result.folder) == _pngs(drawn_here.folder)
    assert all(data.startswith(b"\x89PNG") for data in _pngs(result.folder).values())
    assert plot_process.start().pid == pid  # the same process served the run


def test_a_relative_folder_is_the_masters_wherever_the_plot_process_started(
        drawn_here, tmp_path, monkeypatch, master_cannot_draw):
    plot_process.start()
    monkeypatch.chdir(tmp_path)
    (tmp_path / "relative").mkdir()
    files = plot_process.plot_run(drawn_here.recorder, "relative", _title(drawn_here))
    assert files == [plot_process.Path("relative") / name for name in plot_process.PLOT_FILES]
    assert _pngs(tmp_path / "relative") == _pngs(drawn_here.folder)


def test_a_plot_process_that_dies_while_drawing_leaves_the_figures_to_the_master(
        drawn_here, ssp_package, tmp_path, monkeypatch, draws_in_the_master):
    original = plot_process.PlotProcess.run

    def dies_first(self, calls, timeout=None):
        self._child.kill()
        return original(self, calls, timeout)

    monkeypatch.setattr(plot_process.PlotProcess, "run", dies_first)
    result = run_scenario(ssp_package, "baseline", tmp_path, stop_time=1.0, progress=False)
    assert draws_in_the_master == list(plot_process.RUN_PARTS)
    assert _pngs(result.folder) == _pngs(drawn_here.folder)


def test_a_plot_process_that_does_not_answer_is_ended_and_the_master_draws(
        drawn_here, tmp_path, monkeypatch, draws_in_the_master):
    process = plot_process.start()
    os.kill(process.pid, signal.SIGSTOP)
    monkeypatch.setattr(plot_process, "ANSWER_TIMEOUT", 0.5)
    began = time.monotonic()
    plot_process.plot_run(drawn_here.recorder, tmp_path, _title(drawn_here))
    assert time.monotonic() - began < 10
    assert draws_in_the_master == list(plot_process.RUN_PARTS) and not process.alive
    assert _pngs(tmp_path) == _pngs(drawn_here.folder)


def test_an_interruption_while_it_draws_ends_the_plot_process(drawn_here, tmp_path, monkeypatch):
    """Its answer would belong to a job nobody waits for: the next job goes to a new one."""
    process = plot_process.start()
    original = plot_process._read_message

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(plot_process, "_read_message", interrupted)
    with pytest.raises(KeyboardInterrupt):
        plot_process.plot_run(drawn_here.recorder, tmp_path, _title(drawn_here))
    assert not process.alive
    monkeypatch.setattr(plot_process, "_read_message", original)
    job = ("plot_run", (drawn_here.recorder, tmp_path, _title(drawn_here), ("torques.png",)))
    assert plot_process.draw([job]) == [[tmp_path / "torques.png"]]
    assert plot_process.start().pid != process.pid


def test_a_figure_the_plot_process_cannot_draw_raises_the_masters_error(drawn_here, tmp_path):
    pid = plot_process.start().pid
    job = ("plot_run", (drawn_here.recorder, tmp_path / "no such folder", "t", ("path.png",)))
    with pytest.raises(FileNotFoundError, match="no such folder"):
        plot_process.draw([job])
    assert plot_process.start().pid == pid  # still serving


@pytest.mark.parametrize("unavailable", ["cannot start", "not supported"])
def test_without_a_plot_process_the_master_draws(drawn_here, tmp_path, monkeypatch,
                                                draws_in_the_master, unavailable):
    def refuse(*args, **kwargs):
        raise OSError("no process can be started")

    monkeypatch.setattr(plot_process, "_process", None)
    if unavailable == "cannot start":
        monkeypatch.setattr(plot_process.subprocess, "Popen", refuse)
    else:
        monkeypatch.setattr(plot_process, "SUPPORTED", False)
    files = plot_process.plot_run(drawn_here.recorder, tmp_path, _title(drawn_here))
    assert [f.name for f in files] == list(plot_process.PLOT_FILES)
    assert draws_in_the_master == list(plot_process.RUN_PARTS)
    assert _pngs(tmp_path) == _pngs(drawn_here.folder)


def test_a_forked_copy_that_ends_without_an_answer_leaves_its_part_to_the_master():
    figures = SimpleNamespace(square=lambda x: x * x, end=lambda: os._exit(3))
    answers = plot_process._answers(figures, [("square", (3,)), ("end", ()), ("square", (4,))])
    assert answers[0] == (True, 9) and answers[2] == (True, 16)
    assert answers[1][0] is False and "without an answer" in answers[1][1]
    failed = plot_process._answers(figures, [("square", ("x",))])
    assert failed[0][0] is False and "TypeError" in failed[0][1]


def test_the_plot_process_has_a_process_group_of_its_own_and_one_thread(master_cannot_draw):
    """Ctrl-C in a terminal signals the foreground process group: the master's, not its;
    a single thread can be forked safely."""
    plot_process.draw([("warm_up", ())])  # serving: its imports are done
    pid = plot_process.start().pid
    assert os.getpgid(pid) == pid != os.getpgid(0)
    with open(f"/proc/{pid}/status", encoding="ascii") as status:
        assert "Threads:\t1\n" in status.read()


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
print(plot_process._process.pid)
sys.stdout.flush()
os._exit(code)
"""


@pytest.mark.slow
def test_ctrl_c_stops_a_cosim_run_whose_plot_process_draws_its_figures(ssp_package, tmp_path):
    """SIGINT to the run's process group, as Ctrl-C in a terminal: the run stops with its
    files written, its figures drawn by the plot process (the master imports neither
    matplotlib nor, in the FMUs, scikit-fuzzy), which ends with the master."""
    folder = tmp_path / "fls-lqg-flaekf"
    run = subprocess.Popen([sys.executable, "-c", SCRIPT, "run", "fls-lqg-flaekf", "--ssp",
                            str(ssp_package), "--stop-time", "20", "--out", str(tmp_path)],
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                           start_new_session=True)
    deadline = time.monotonic() + 60
    while not ((folder / "results.csv").exists()
               and (folder / "results.csv").stat().st_size > 100_000):
        assert time.monotonic() < deadline and run.poll() is None, run.communicate()
        time.sleep(0.05)
    os.killpg(run.pid, signal.SIGINT)
    stdout, stderr = run.communicate(timeout=120)
    assert run.returncode == 130 and "interrupted" in stderr, stderr
    modules, pid = stdout.splitlines()[-2:]
    assert "numpy" in modules.split() and not {"matplotlib", "skfuzzy", "networkx",
                                               "PIL"} & set(modules.split())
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
