"""Several scenarios at once (``cosim run all``): one worker process per core, one progress bar.

Each scenario runs exactly as it does alone (:func:`.scenario.run_scenario`, in a worker
process of its own interpreter, FMUs loaded there), so its results are the same bytes.  The
workers report their progress through a queue; the parent draws one bar over the steps of
every run and prints each run's line as it ends; a warning a run issues (an input left open)
is issued again in the parent.  Ctrl-C (SIGINT) stops every running
scenario at its next communication point, with its results written, and starts no other.
"""

from __future__ import annotations

from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from contextlib import contextmanager
import multiprocessing
import os
import queue
import signal
import threading
import warnings

from tqdm import tqdm

from ..errors import CosimError

#: Communication points between two progress reports of a worker.
REPORT_EVERY = 500

# In a worker process: where to report progress, and the parent's stop request.
_worker = {}


def default_workers() -> int:
    """One worker per core this process may use."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        return os.cpu_count() or 1


class _QueueProgress:
    """An observer reporting the steps done since its last report to the parent, and ending
    the run at a communication point once the parent asks the workers to stop."""

    def __init__(self, reports, stop):
        self.reports, self.stop = reports, stop
        self._reported = 0

    def started(self, columns, steps):
        self.reports.put(("progress", 0, steps))

    def step_complete(self, step, time, values):
        if step and step % REPORT_EVERY == 0:
            self.reports.put(("progress", step - self._reported, None))
            self._reported = step
            if self.stop.is_set():
                raise KeyboardInterrupt  # Execution.run ends the run cleanly at this point

    def finished(self, status):
        pass


def _start_worker(reports, stop):
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent decides when runs stop
    _worker.update(reports=reports, stop=stop)

    def forward(message, category, filename, lineno, file=None, line=None):
        reports.put(("warning", str(message), category))

    warnings.showwarning = forward


def _run_in_worker(package, scenario_id, out, options):
    from .scenario import run_scenario  # here, not in the parent: its workers start at once
    if _worker["stop"].is_set():
        return None  # queued before the stop request (the pool queues one beyond its workers)
    progress = _QueueProgress(_worker["reports"], _worker["stop"])
    try:
        return run_scenario(package, scenario_id, out, progress=False, force=True,
                            observers=[progress], plot_separately=False, **options)
    except KeyboardInterrupt:
        return scenario_id  # interrupted at a communication point, its files written


@contextmanager
def _sigint_sets(event):
    """While inside, SIGINT (in the main thread) sets ``event`` instead of raising."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, lambda signum, frame: event.set())
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


def run_concurrently(package, scenario_ids, out, workers: int, on_result=None,
                     progress: bool | None = None, on_start=None, **options) -> tuple[list, list]:
    """Run ``scenario_ids`` of ``package`` into ``out/<id>/`` on ``workers`` processes.

    Parameters
    ----------
    package, out : Path
        As :func:`.scenario.run_scenario`.
    scenario_ids : list of str
        Started in this order as workers become free.
    workers : int
        Worker processes (at most one per scenario is started).
    on_result : callable, optional
        Called with each :class:`.scenario.RunResult` as its run ends.
    progress : bool, optional
        Show the combined bar (default: when the terminal is interactive).
    on_start : callable, optional
        Called once the runs are submitted, while the workers start: the caller's own
        preparations (importing what its summary needs) overlap their start-up.
    **options
        ``stop_time, step, algorithm, overrides, csv_every, real_time`` of ``run_scenario``.

    Returns
    -------
    (list of RunResult, list of str)
        The results in the order of ``scenario_ids`` of the runs that ended (completed or
        not), and the scenarios interrupted (their files written up to where they stopped).
        After an interruption, scenarios not started are not run.

    Raises
    ------
    ConfigurationError
        From the first run that refused its input (the others are still waited for).
    """
    context = multiprocessing.get_context("spawn")  # a fresh interpreter: no FMU state shared
    reports, stop = context.Queue(), context.Event()
    results, interrupted, failure = {}, [], None
    with _sigint_sets(stop), ProcessPoolExecutor(min(workers, len(scenario_ids)), context,
                                                 initializer=_start_worker,
                                                 initargs=(reports, stop)) as pool:
        pending = {pool.submit(_run_in_worker, package, scenario_id, out, options): scenario_id
                   for scenario_id in scenario_ids}
        if on_start is not None:
            on_start()
        bar = tqdm(total=0, desc=f"{len(scenario_ids)} scenarios", unit="step", unit_scale=True,
                   leave=False, disable=None if progress is None else not progress)
        try:
            while pending:
                if stop.is_set():
                    for future in pending:
                        future.cancel()
                done, _ = wait(pending, timeout=0.2, return_when=FIRST_COMPLETED)
                _drain(reports, bar)
                for future in done:
                    scenario_id = pending.pop(future)
                    if future.cancelled():
                        continue
                    try:
                        result = future.result()
                    except ValueError as error:  # bad input: report the first, stop the rest
                        failure = failure or error
                        stop.set()
                        continue
                    except BrokenProcessPool:
                        raise CosimError(f"{scenario_id}: its worker process ended abruptly "
                                         "(run it alone to see why)") from None
                    if result is None:  # not started: the stop came first
                        continue
                    if isinstance(result, str):
                        interrupted.append(result)
                    else:
                        results[scenario_id] = result
                        if on_result is not None:
                            bar.clear()
                            on_result(result)
        finally:
            bar.close()
    if failure is not None:
        raise failure
    return [results[s] for s in scenario_ids if s in results], interrupted


def _drain(reports, bar):
    """Apply every report waiting in the queue: progress to the combined bar, warnings
    issued again here."""
    while True:
        try:
            kind, value, detail = reports.get_nowait()
        except queue.Empty:
            return
        if kind == "warning":
            warnings.warn(value, detail, stacklevel=1)
            continue
        if detail is not None:
            bar.total += detail
            bar.refresh()
        bar.update(value)
