"""The process that draws a run's figures, started with its stepping so that its imports
overlap it.

Importing matplotlib takes about 0.35 s on this kind of machine, a tenth of a 42 s baseline
run's stepping, and drawing the five figures of a run another 0.35 s.  So the master does
neither.  When a run's stepping begins (:class:`StartsWithTheRun`, an observer), this
process's plot process is started, ``python -m
flexible_robot_cosim.orchestrator.reporting.plot_process``: it imports matplotlib and
:mod:`.plots` on the other core while the master steps; when the run ends, :func:`draw`
sends it the figures to draw in parts (:data:`RUN_PARTS`), which it draws at once, the
first itself and each other one in a forked copy of itself (whose imports are done), and
waits for all.

A job is a pickled list of ``(function of .plots, arguments)`` on the process's stdin; its
answer a pickled list of ``(True, what the function returned)`` or ``(False, traceback)``
on its stdout.  The process lives as long as the one that started it (it ends when its
stdin closes) and serves each of its runs: a serial ``cosim run all`` finds it ready.  It
runs in a process group of its own, so that Ctrl-C in a terminal reaches the master only,
which decides what is still drawn, and at the lowest priority (nice 19), so that its
imports take only what the master leaves of the cores (in the master's session: a session
of its own would be a scheduling group of its own, which nice does not weigh against the
master's).

Whatever goes wrong with it (it cannot start, it dies, it fails to draw), the master draws
the part itself with :mod:`.plots`, so a run never loses a figure and a real error (a full
disk) is raised as it would be without the process.
"""

from __future__ import annotations

import os
import pickle
import subprocess
import sys
import threading
import traceback

#: The files :func:`.plots.plot_run` writes into a run's folder.
PLOT_FILES = ("path.png", "tracking_error.png", "deflections.png", "torques.png", "adaptation.png")
#: The parts of a run's figures drawn at once: about equal drawing times (0.18 and 0.17 s
#: for a 42 s run).
RUN_PARTS = (("path.png", "tracking_error.png", "adaptation.png"),
             ("deflections.png", "torques.png"))


class PlotProcess:
    """The child process drawing figures with :mod:`.plots` (started at construction)."""

    def __init__(self):
        try:
            self._child = subprocess.Popen([sys.executable, "-m", __spec__.name],
                                           stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                           process_group=0)
        except OSError:
            self._child = None

    @property
    def alive(self) -> bool:
        """True while the child runs."""
        return self._child is not None and self._child.poll() is None

    def submit(self, calls: list[tuple[str, tuple]]) -> bool:
        """Send the job ``plots.<function>(*arguments)`` for each ``(function, arguments)``
        of ``calls``; False if the child cannot take it."""
        if not self.alive:
            return False
        try:
            job = pickle.dumps(calls, protocol=pickle.HIGHEST_PROTOCOL)
        except Exception:  # not a job a process can be sent: drawn here, where it fails anew
            return False
        try:
            self._child.stdin.write(job)
            self._child.stdin.flush()
            return True
        except OSError:
            self.close()
            return False

    def answer(self) -> list | None:
        """The submitted job's ``(done, result)`` of each call; None if the child died."""
        try:
            return pickle.load(self._child.stdout)
        except (OSError, EOFError, pickle.UnpicklingError):
            self.close()
            return None

    def close(self):
        """End the child (after the job it is drawing)."""
        if self._child is not None:
            for stream in (self._child.stdin, self._child.stdout):
                try:
                    stream.close()
                except OSError:
                    pass
            self._child.wait()
            self._child = None


_lock = threading.Lock()
_process: PlotProcess | None = None
_owner = None


def start() -> PlotProcess:
    """This process's plot process, started if it does not run (or runs for the process
    this one was forked from)."""
    global _process, _owner
    with _lock:
        if _process is None or _owner != os.getpid() or not _process.alive:
            _process, _owner = PlotProcess(), os.getpid()
        return _process


def draw(calls: list[tuple[str, tuple]]) -> list:
    """Run ``plots.<function>(*arguments)`` for each ``(function, arguments)`` of ``calls``,
    all at once in the plot process, and return their results in order.

    A call the plot process could not make is made here, raising what it raises.
    """
    process = start()
    with _lock:
        answers = process.answer() if process.submit(calls) else None
    if answers is None:
        answers = [(False, None)] * len(calls)
    results = []
    for (function, arguments), (done, result) in zip(calls, answers):
        if not done:
            from . import plots
            result = getattr(plots, function)(*arguments)
        results.append(result)
    return results


def plot_run(recorder, folder, title: str, separately: bool = True) -> list:
    """:func:`.plots.plot_run`, its :data:`RUN_PARTS` drawn at once by the plot process (or
    all of it in this process, without ``separately``)."""
    if not separately:
        from . import plots
        return plots.plot_run(recorder, folder, title)
    parts = draw([("plot_run", (recorder, folder, title, part)) for part in RUN_PARTS])
    drawn = {path.name: path for part in parts for path in part}
    return [drawn[name] for name in PLOT_FILES]


class StartsWithTheRun:
    """An observer starting the plot process as the stepping begins (not earlier: the FMUs'
    initialisation would share the cores with its imports)."""

    def started(self, columns, steps):
        start()

    def step_complete(self, step, time, values):
        pass

    def finished(self, status):
        pass


def _answer(plots, function: str, arguments: tuple) -> tuple[bool, object]:
    try:
        return True, getattr(plots, function)(*arguments)
    except Exception:  # the master makes the call again and raises what it finds
        return False, traceback.format_exc()


def _answers(plots, calls: list) -> list:
    """Each call's answer: the first made here, each other one at once in a forked copy."""
    if not hasattr(os, "fork"):
        return [_answer(plots, *call) for call in calls]
    forks = []
    for call in calls[1:]:
        read, write = os.pipe()
        pid = os.fork()
        if pid == 0:
            os.close(read)
            with os.fdopen(write, "wb") as target:
                pickle.dump(_answer(plots, *call), target, protocol=pickle.HIGHEST_PROTOCOL)
            os._exit(0)
        os.close(write)
        forks.append((pid, read))
    answers = [_answer(plots, *call) for call in calls[:1]]
    for pid, read in forks:
        with os.fdopen(read, "rb") as source:
            try:
                answers.append(pickle.load(source))
            except EOFError:
                answers.append((False, "the forked copy drawing it ended without an answer"))
        os.waitpid(pid, 0)
    return answers


def serve(source, target):
    """Answer the jobs read from ``source`` on ``target`` until ``source`` ends."""
    from . import plots  # what this process is for: imported while the master steps
    plots.warm_up()
    while True:
        try:
            calls = pickle.load(source)
        except EOFError:
            return
        pickle.dump(_answers(plots, calls), target, protocol=pickle.HIGHEST_PROTOCOL)
        target.flush()


if __name__ == "__main__":
    os.nice(19)
    channel = sys.stdout.buffer
    sys.stdout = sys.stderr  # whatever a library prints must not corrupt the answers
    serve(sys.stdin.buffer, channel)
