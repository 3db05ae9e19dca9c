"""The process that draws a run's figures, started with its stepping so that its imports
overlap it.

Importing matplotlib takes about 0.35 s on this kind of machine, a tenth of a 42 s baseline
run's stepping, and drawing the five figures of a run another 0.35 s.  So the master does
neither.  When a run's stepping begins (:class:`StartsWithTheRun`, an observer), this
process's plot process is started, ``python -P -m
flexible_robot_cosim.orchestrator.reporting.plot_process``: it imports matplotlib and
:mod:`.plots` on another core while the master steps; when the run ends, :func:`draw`
sends it the figures to draw in parts (:data:`RUN_PARTS`), which it draws at once, the
first itself and each other one in a forked copy of itself (whose imports are done), and
waits for all.

A job is a pickled ``(working directory, list of (function of .plots, arguments))`` on the
process's stdin (it makes the calls in the master's working directory of the moment); its
answer a pickled list of ``(True, what the function returned)`` or ``(False, traceback)``
on its stdout, each message preceded by its length (8 bytes, little-endian).  The process
lives as long as the one that started it (it ends when its stdin closes) and serves each
of its runs: a serial ``cosim run all`` finds it ready.  It runs in a process group of its
own, so that Ctrl-C in a terminal reaches the master only, which decides what is still
drawn; its numerical libraries run one thread each, so that forking it is safe.  It runs
at the normal priority: at a lower one (nice 19) its import would cost the stepping less
(0.1–0.15 s of the FLAEKF scenarios'), but an unprivileged process cannot raise its
priority again to draw, and other runs keeping every core busy would starve it while its
master waits.

Whatever goes wrong with it (it cannot start, it dies, it fails to draw, it does not
answer within :data:`ANSWER_TIMEOUT`, the master is interrupted while it draws), the
master ends it and draws the figures itself with :mod:`.plots`, so a run never loses a
figure and a real error (a full disk) is raised as it would be without the process.  Where
processes cannot be forked (Windows), the master draws every figure itself.
"""

from __future__ import annotations

import os
from pathlib import Path
import pickle
import select
import struct
import subprocess
import sys
import threading
import time
import traceback

#: The files :func:`.plots.plot_run` writes into a run's folder.
PLOT_FILES = ("path.png", "tracking_error.png", "deflections.png", "torques.png", "adaptation.png")
#: The parts of a run's figures drawn at once: about equal drawing times (0.18 and 0.17 s
#: for a 42 s run).
RUN_PARTS = (("path.png", "tracking_error.png", "adaptation.png"),
             ("deflections.png", "torques.png"))
#: Seconds the master waits for an answer before it draws the figures itself (a 42 s run's
#: take 0.2 s; a process still importing matplotlib from a cold disk, a few seconds).
ANSWER_TIMEOUT = 60.0
#: Whether this platform can run plot processes (they fork to draw parts at once).
SUPPORTED = hasattr(os, "fork")

_LENGTH = struct.Struct("<Q")
#: The plot process's numerical libraries start no threads of their own.
_ONE_THREAD = {name: "1" for name in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS",
                                      "MKL_NUM_THREADS")}


class PlotProcessError(Exception):
    """The plot process did not answer as it should (the master draws instead)."""


def _wait(descriptor: int, deadline: float | None, writing: bool = False):
    """Until ``descriptor`` can be read (written); PlotProcessError after ``deadline``."""
    if deadline is None:
        return
    readable, writable = ([], [descriptor]) if writing else ([descriptor], [])
    left = deadline - time.monotonic()
    if not any(select.select(readable, writable, [], max(left, 0.0))):
        raise PlotProcessError("no answer in time")


def _send(descriptor: int, message: bytes, deadline: float | None = None):
    """Write the length of ``message`` and ``message`` to ``descriptor`` by ``deadline``."""
    data = memoryview(_LENGTH.pack(len(message)) + message)
    while data:
        _wait(descriptor, deadline, writing=True)
        try:
            data = data[os.write(descriptor, data):]
        except BlockingIOError:
            pass


def _receive(descriptor: int, size: int, deadline: float | None) -> bytes:
    """``size`` bytes from ``descriptor``, waiting until ``deadline`` (None: for ever)."""
    chunks, missing = [], size
    while missing:
        _wait(descriptor, deadline)
        chunk = os.read(descriptor, missing)
        if not chunk:
            raise PlotProcessError("the stream ended")
        chunks.append(chunk)
        missing -= len(chunk)
    return b"".join(chunks)


def _read_message(descriptor: int, deadline: float | None = None):
    (size,) = _LENGTH.unpack(_receive(descriptor, _LENGTH.size, deadline))
    return pickle.loads(_receive(descriptor, size, deadline))


class PlotProcess:
    """The child process drawing figures with :mod:`.plots`, started at construction.

    Raises
    ------
    OSError
        If the process cannot be started.
    """

    def __init__(self):
        self._child = subprocess.Popen(
            [sys.executable, "-P", "-m", __spec__.name], stdin=subprocess.PIPE,
            stdout=subprocess.PIPE, bufsize=0, process_group=0,
            env={**os.environ, **_ONE_THREAD})
        os.set_blocking(self._child.stdin.fileno(), False)  # a stopped child must not block it

    @property
    def pid(self) -> int:
        """The child's process id."""
        return self._child.pid

    @property
    def alive(self) -> bool:
        """True while the child runs."""
        return self._child.poll() is None

    def run(self, calls: list[tuple[str, tuple]], timeout: float | None = None) -> list:
        """Have the child make ``plots.<function>(*arguments)`` for each ``(function,
        arguments)`` of ``calls`` at once.

        Returns
        -------
        list of (bool, object)
            Per call, ``(True, its result)`` or ``(False, the child's traceback)``.

        Raises
        ------
        PlotProcessError
            If the child cannot take the job or does not answer it within ``timeout``
            seconds (default :data:`ANSWER_TIMEOUT`).  The child is ended then, as on any
            exception (an interruption included): its answer would match no job.
        """
        deadline = time.monotonic() + (ANSWER_TIMEOUT if timeout is None else timeout)
        try:
            job = pickle.dumps((os.getcwd(), calls), protocol=pickle.HIGHEST_PROTOCOL)
            _send(self._child.stdin.fileno(), job, deadline)
            answers = _read_message(self._child.stdout.fileno(), deadline)
            if not isinstance(answers, list) or len(answers) != len(calls):
                raise PlotProcessError(f"an answer of {len(calls)} calls expected")
            return answers
        except PlotProcessError:
            self.close(kill=True)
            raise
        except Exception as error:
            self.close(kill=True)
            raise PlotProcessError(f"{type(error).__name__}: {error}") from error
        except BaseException:  # an interruption
            self.close(kill=True)
            raise

    def close(self, kill: bool = False):
        """End the child: at once with ``kill``, else after the job it is drawing."""
        if kill and self.alive:
            self._child.kill()
        self.close_pipes()
        self._child.wait()

    def close_pipes(self):
        """Close this end of the pipes to the child (it ends when it reads their end)."""
        for stream in (self._child.stdin, self._child.stdout):
            try:
                stream.close()
            except OSError:
                pass


_lock = threading.Lock()
_process: PlotProcess | None = None


def _forget_after_fork():
    """In a forked copy of this process: the plot process is the original's, not its own."""
    global _lock, _process
    _lock = threading.Lock()
    if _process is not None:
        _process.close_pipes()
        _process = None


if SUPPORTED:
    os.register_at_fork(after_in_child=_forget_after_fork)


def start() -> PlotProcess | None:
    """This process's plot process, started if it does not run.

    Returns
    -------
    PlotProcess or None
        None where plot processes are not :data:`SUPPORTED` or none can be started.
    """
    global _process
    if not SUPPORTED:
        return None
    with _lock:
        if _process is not None and not _process.alive:
            _process.close()
            _process = None
        if _process is None:
            try:
                _process = PlotProcess()
            except OSError:
                return None
        return _process


def draw(calls: list[tuple[str, tuple]]) -> list:
    """Make ``plots.<function>(*arguments)`` for each ``(function, arguments)`` of ``calls``,
    all at once in the plot process.

    Returns
    -------
    list
        The results, in the order of ``calls``.

    Raises
    ------
    Exception
        What a call raises when it is made in this process: each call the plot process
        could not make is made here.
    """
    answers = [(False, None)] * len(calls)
    process = start()
    if process is not None:
        with _lock:
            try:
                answers = process.run(calls)
            except PlotProcessError:
                pass
    results = []
    for (function, arguments), (done, result) in zip(calls, answers):
        if not done:
            from . import plots
            result = getattr(plots, function)(*arguments)
        results.append(result)
    return results


def plot_run(recorder, folder: Path, title: str, separately: bool = True) -> list[Path]:
    """:func:`.plots.plot_run` of all :data:`PLOT_FILES`, drawn by the plot process.

    Parameters
    ----------
    recorder : MemoryRecorder
        The run's points.
    folder : Path
        Where the figures are written.
    title : str
        Each figure's title.
    separately : bool
        Draw the :data:`RUN_PARTS` at once in the plot process (else all here).

    Returns
    -------
    list of Path
        ``folder / name`` of each of :data:`PLOT_FILES`.
    """
    if not separately:
        from . import plots
        return plots.plot_run(recorder, folder, title)
    folder = Path(folder)
    draw([("plot_run", (recorder, folder, title, part)) for part in RUN_PARTS])
    return [folder / name for name in PLOT_FILES]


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
    """Each call's answer: the first made here, each other one at once in a forked copy of
    this process (here, after the others, where a copy cannot be forked)."""
    answers = [None] * len(calls)
    forks, here = [], [0] if calls else []
    for index in range(1, len(calls)):
        try:
            read, write = os.pipe()
            pid = os.fork()
        except OSError:
            here.append(index)
            continue
        if pid == 0:
            try:
                os.close(read)
                with os.fdopen(write, "wb") as target:
                    target.write(pickle.dumps(_answer(plots, *calls[index]),
                                              protocol=pickle.HIGHEST_PROTOCOL))
            finally:
                os._exit(0)
        os.close(write)
        forks.append((index, pid, read))
    for index in here:
        answers[index] = _answer(plots, *calls[index])
    for index, pid, read in forks:
        with os.fdopen(read, "rb") as source:
            try:
                answers[index] = pickle.loads(source.read())
            except Exception:
                answers[index] = (False, "the forked copy drawing it ended without an answer")
        os.waitpid(pid, 0)
    return answers


def serve(source: int, target: int):
    """Answer each job read from the descriptor ``source`` on the descriptor ``target``,
    until ``source`` ends or the master stops reading."""
    from . import plots  # what this process is for: imported while the master steps
    plots.warm_up()
    while True:
        try:
            directory, calls = _read_message(source)
        except PlotProcessError:  # the master closed the pipe
            return
        os.chdir(directory)
        try:
            _send(target, pickle.dumps(_answers(plots, calls), protocol=pickle.HIGHEST_PROTOCOL))
        except OSError:  # the master is gone
            return


if __name__ == "__main__":
    # The answers go to a private copy of stdout; whatever a library prints, from Python or
    # from C, goes to stderr.
    channel = os.dup(1)
    os.dup2(2, 1)
    sys.stdout = sys.stderr
    serve(0, channel)
