"""The processes that draw a run's figures, started with its stepping so that their imports
overlap it.

Importing matplotlib takes about 0.35 s on this kind of machine, a tenth of a 42 s baseline
run's stepping, and drawing the five figures of a run another 0.35 s.  So the master does
neither.  When a run's stepping begins (:class:`StartsWithTheRun`, an observer), this
process's plot processes are started, ``python -m
flexible_robot_cosim.orchestrator.reporting.plot_process`` each: they import matplotlib and
:mod:`.plots` on the other core while the master steps; when the run ends, :func:`draw`
gives them the figures to draw, shared between them (:data:`RUN_PARTS`), and waits for all.

A job is a pickled ``(function of .plots, arguments)`` on a child's stdin, its answer a
pickled ``(True, what the function returned)`` or ``(False, traceback)`` on its stdout.  The
children live as long as the process that started them (each ends when its stdin closes)
and serve each of its runs: the later runs of ``cosim run all``'s workers find them ready.
Each runs in a process group of its own, so Ctrl-C in a terminal reaches the master only,
which decides what is still drawn, and at the lowest priority (nice 19), so that its
imports take only what the master leaves of the cores (in the master's session: a session
of their own would be a scheduling group of its own, which nice does not weigh against the
master's).

Whatever goes wrong with a child (it cannot start, it dies, it fails to draw), the master
draws that job itself with :mod:`.plots`, so a run never loses a figure and a real error (a
full disk) is raised as it would be without the children.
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
#: The run's figures each plot process draws: about equal drawing times (0.18 and 0.17 s
#: for a 42 s run).
RUN_PARTS = (("path.png", "tracking_error.png", "adaptation.png"), ("deflections.png", "torques.png"))


class PlotProcess:
    """One child process drawing figures with :mod:`.plots` (started at construction)."""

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

    def submit(self, function: str, arguments: tuple) -> bool:
        """Send the job ``plots.<function>(*arguments)``; False if the child cannot take it."""
        if not self.alive:
            return False
        try:
            pickle.dump((function, arguments), self._child.stdin, protocol=pickle.HIGHEST_PROTOCOL)
            self._child.stdin.flush()
            return True
        except OSError:
            self.close()
            return False

    def answer(self) -> tuple[bool, object]:
        """The submitted job's ``(done, result)``; ``(False, None)`` if the child died."""
        try:
            return pickle.load(self._child.stdout)
        except (OSError, EOFError, pickle.UnpicklingError):
            self.close()
            return False, None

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
_processes: list[PlotProcess] = []
_owner = None


def start(count: int = len(RUN_PARTS)) -> list[PlotProcess]:
    """This process's plot processes, at least ``count`` of them running (started as needed)."""
    global _owner
    with _lock:
        if _owner != os.getpid():  # a forked copy of the process that started them
            _processes.clear()
            _owner = os.getpid()
        _processes[:] = [p for p in _processes if p.alive]
        while len(_processes) < count:
            _processes.append(PlotProcess())
        return list(_processes[:count])


def draw(jobs: list[tuple[str, tuple]]) -> list:
    """Run ``plots.<function>(*arguments)`` for each ``(function, arguments)`` of ``jobs``,
    one per plot process at once, and return their results in order.

    A job its process could not draw is drawn here, raising what it raises.
    """
    processes = start(len(jobs))
    with _lock:
        sent = [process.submit(*job) for process, job in zip(processes, jobs)]
        answers = [process.answer() if was_sent else (False, None)
                   for process, was_sent in zip(processes, sent)]
    results = []
    for (function, arguments), (done, result) in zip(jobs, answers):
        if not done:
            from . import plots
            result = getattr(plots, function)(*arguments)
        results.append(result)
    return results


def plot_run(recorder, folder, title: str, in_processes: bool = True) -> list:
    """:func:`.plots.plot_run`, :data:`RUN_PARTS` drawn by a plot process each (or all of it
    in this process, without ``in_processes``)."""
    if not in_processes:
        from . import plots
        return plots.plot_run(recorder, folder, title)
    parts = draw([("plot_run", (recorder, folder, title, part)) for part in RUN_PARTS])
    drawn = {path.name: path for part in parts for path in part}
    return [drawn[name] for name in PLOT_FILES]


class StartsWithTheRun:
    """An observer starting the plot processes as the stepping begins (not earlier: the FMUs'
    initialisation would share the cores with their imports)."""

    def started(self, columns, steps):
        start()

    def step_complete(self, step, time, values):
        pass

    def finished(self, status):
        pass


def serve(source, target):
    """Answer the jobs read from ``source`` on ``target`` until ``source`` ends."""
    from . import plots  # what this process is for: imported while the master steps
    plots.warm_up()
    while True:
        try:
            function, arguments = pickle.load(source)
        except EOFError:
            return
        try:
            reply = (True, getattr(plots, function)(*arguments))
        except Exception:  # the master draws it again and raises what it finds
            reply = (False, traceback.format_exc())
        pickle.dump(reply, target, protocol=pickle.HIGHEST_PROTOCOL)
        target.flush()


if __name__ == "__main__":
    os.nice(19)
    channel = sys.stdout.buffer
    sys.stdout = sys.stderr  # whatever a library prints must not corrupt the answers
    serve(sys.stdin.buffer, channel)
