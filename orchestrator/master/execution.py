"""The execution: initialise the whole system, then step it at a fixed communication step.

Time is ``t0 + k·h`` from an integer step counter.  Every slave is terminated and freed
however the run ends, and the observers are told how it ended.
"""

from __future__ import annotations

from contextlib import contextmanager
import signal
import threading
import time as clock
import warnings

from .algorithm import ALGORITHMS, Wiring, initial_exchange
from ..errors import ConfigurationError, OpenInputsWarning

COMPLETED, INTERRUPTED, FAILED = "completed", "interrupted", "failed"


def step_count(start_time: float, stop_time: float, step: float) -> int:
    """Number of steps of ``step`` from ``start_time`` to ``stop_time``.

    Raises
    ------
    ConfigurationError
        If the step is not positive or does not divide the interval.
    """
    if not step > 0.0:
        raise ConfigurationError(f"step = {step!r} must be > 0")
    if not stop_time > start_time:
        raise ConfigurationError(f"stop time {stop_time!r} must be after the start time "
                                 f"{start_time!r}")
    steps = round((stop_time - start_time) / step)
    if abs(steps * step - (stop_time - start_time)) > 1e-9 * max(1.0, abs(stop_time)):
        raise ConfigurationError(f"step = {step!r} does not divide [{start_time!r}, "
                                 f"{stop_time!r}] into whole steps")
    return steps


@contextmanager
def _sigint_as_request(execution):
    """While running, SIGINT only asks the loop to stop at the next communication point.

    Most of a run is spent inside the FMUs' own Python code; a KeyboardInterrupt raised
    there would become fmi2Fatal in pythonfmu and corrupt the interpreter.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def request_stop(signum, frame):
        execution.stop_requested = True

    previous = signal.signal(signal.SIGINT, request_stop)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


class Execution:
    """Drives slaves from initialisation to the stop time.

    Parameters
    ----------
    slaves : list of FmuSlave (or compatible)
        In the system's order.
    connections : list of Connection
    start_time, stop_time, step : float
        [s]; ``step`` must divide the interval.
    algorithm : str
        ``"gauss-seidel"`` or ``"jacobi"``.
    observers : list
        See :mod:`flexible_robot_cosim.orchestrator.reporting.observers`.

    Warns
    -----
    OpenInputsWarning
        Once, on creation, naming every input no connection feeds (each keeps its start value).
    """

    def __init__(self, slaves, connections, start_time, stop_time, step,
                 algorithm="gauss-seidel", observers=()):
        if algorithm not in ALGORITHMS:
            raise ConfigurationError(f"algorithm {algorithm!r}: choose one of "
                                     f"{', '.join(ALGORITHMS)}")
        self.slaves = list(slaves)
        self.wiring = Wiring(self.slaves, connections)
        open_inputs = self.wiring.open_inputs()
        if open_inputs:
            warnings.warn(OpenInputsWarning("inputs no connection feeds, kept at their start "
                                            "values: " + ", ".join(open_inputs)), stacklevel=2)
        self.algorithm = ALGORITHMS[algorithm](self.wiring)
        self.start_time, self.stop_time, self.step = start_time, stop_time, step
        self.steps = step_count(start_time, stop_time, step)
        self.observers = list(observers)
        self.columns = [f"{s.name}.{o}" for s in self.slaves for o in s.output_names]
        self.status = None
        self.time = start_time
        #: Set (by SIGINT, or by the caller) to stop at the next communication point.
        self.stop_requested = False
        #: Wall time [s] of ``initialize`` (instantiation to the end of initialisation) and of
        #: ``stepping`` (the loop over the communication points, observers included).
        self.timings = {"initialize": 0.0, "stepping": 0.0}

    def initialize(self, parameters: dict):
        """Instantiate, apply ``{instance: {parameter: value}}``, exchange until settled, exit.

        Raises
        ------
        ConfigurationError
            For parameters of an instance that does not exist.
        """
        unknown = sorted(set(parameters) - {s.name for s in self.slaves})
        if unknown:
            raise ConfigurationError(f"no component named {', '.join(map(repr, unknown))}; "
                                     f"components: {', '.join(s.name for s in self.slaves)}")
        for slave in self.slaves:
            slave.instantiate()
            slave.setup(self.start_time, self.stop_time)
            slave.set_parameters(parameters.get(slave.name, {}))
        for slave in self.slaves:
            slave.enter_initialization()
        initial_exchange(self.wiring)
        for slave in self.slaves:
            slave.exit_initialization()

    def run(self, parameters: dict | None = None):
        """Initialise and run to the stop time; always closes the slaves and the observers.

        A stop request (SIGINT) ends the run after the current point with :attr:`status`
        ``interrupted``; no exception is raised for it.

        Raises
        ------
        FmuCallError, ConfigurationError, AlgebraicLoopError
            After clean-up, with :attr:`status` and :attr:`time` telling where it stopped.
        """
        self.status = FAILED
        started = False
        try:
            with _sigint_as_request(self):
                began = clock.perf_counter()
                self.initialize(parameters or {})
                self.timings["initialize"] = clock.perf_counter() - began
                for observer in self.observers:
                    observer.started(self.columns, self.steps)
                started = True
                began = clock.perf_counter()
                try:
                    self.status = self._loop()
                finally:
                    self.timings["stepping"] = clock.perf_counter() - began
        except KeyboardInterrupt:  # outside the main thread's handler: still a clean stop
            self.status = INTERRUPTED
        finally:
            if started:
                for observer in self.observers:
                    observer.finished(self.status)
            for slave in self.slaves:
                slave.close()

    def _loop(self) -> str:
        exchange, slaves, observers = self.algorithm.exchange, self.slaves, self.observers
        t0, h = self.start_time, self.step
        for k in range(self.steps + 1):
            self.time = t0 + k * h
            values = exchange()
            for observer in observers:
                observer.step_complete(k, self.time, values)
            if k == self.steps:
                break
            if self.stop_requested:
                return INTERRUPTED
            for slave in slaves:
                slave.do_step(self.time, h)
        return COMPLETED
