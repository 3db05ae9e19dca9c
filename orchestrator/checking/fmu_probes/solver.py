"""The importer's side of Model Exchange: a model's states, derivatives and events as an
integrator sees them, and the integrators the Model Exchange probes run.

:class:`Model` gives a Model Exchange :class:`.instance.Instance` of either FMI version one set
of calls (FMI 2.0's ``fmi2GetDerivatives`` and ``fmi2NewDiscreteStates`` are FMI 3.0's
``fmi3GetContinuousStateDerivatives`` and ``fmi3UpdateDiscreteStates``); every call goes
through the instance's journal.  An array the FMU fills is always at least as long as the
model's own count, so an FMU that ignores a size argument writes into memory of ours, never
past it.  :func:`run` is a fixed-step explicit Euler integrator with the event handling of
FMI's pseudo-code (time events, state events from sign changes of the event indicators,
step events from ``completedIntegratorStep``), as FMPy's and the standard's examples do.
"""

from __future__ import annotations

from ctypes import POINTER, c_double
from dataclasses import dataclass

import numpy as np

from .driving import Drive

#: Event iterations after which an event is taken not to converge.
MAX_EVENT_ITERATIONS = 100


def _pointer(array: np.ndarray):
    return array.ctypes.data_as(POINTER(c_double))


@dataclass
class EventOutcome:
    """What the event iteration at one instant ended with."""

    terminate: bool = False
    values_changed: bool = False
    next_time: float | None = None
    iterations: int = 0


class Model:
    """A Model Exchange instance as the importer's solver calls it.

    Parameters
    ----------
    instance : Instance
        Instantiated with ``interface="ModelExchange"``.

    Attributes
    ----------
    states_count, indicators_count : int
        The numbers of continuous states and event indicators the model description declares.
    state_names, derivative_names : list of str
        The states and their derivatives, in the order of the state vector.
    """

    def __init__(self, instance):
        self.instance, self.slave = instance, instance.slave
        description = instance.description
        self.states_count = len(description.derivatives)
        self.indicators_count = int(description.numberOfEventIndicators or 0)
        self.derivative_names = [d.variable.name for d in description.derivatives]
        self.state_names = [d.variable.derivative.name for d in description.derivatives]

    def _filled(self, method: str, count: int | None, declared: int) -> np.ndarray:
        count = declared if count is None else count
        values = np.zeros(max(count, declared) + 1)
        getattr(self.slave, method)(_pointer(values), count)
        return values[:count].copy()

    def states(self, count: int | None = None) -> np.ndarray:
        """fmiGetContinuousStates of ``count`` states (default: the model's number)."""
        return self._filled("getContinuousStates", count, self.states_count)

    def derivatives(self, count: int | None = None) -> np.ndarray:
        """fmi2GetDerivatives / fmi3GetContinuousStateDerivatives."""
        method = "getDerivatives" if self.instance.fmi_version == 2 else \
            "getContinuousStateDerivatives"
        return self._filled(method, count, self.states_count)

    def indicators(self, count: int | None = None) -> np.ndarray:
        """fmiGetEventIndicators."""
        return self._filled("getEventIndicators", count, self.indicators_count)

    def nominals(self) -> np.ndarray:
        """fmiGetNominalsOfContinuousStates."""
        return self._filled("getNominalsOfContinuousStates", None, self.states_count)

    def set_states(self, values, count: int | None = None) -> None:
        """fmiSetContinuousStates of ``values`` (``count``: the size argument handed)."""
        values = np.array(values, dtype=float)
        given = np.zeros(max(len(values), self.states_count) + 1)
        given[:len(values)] = values
        self.slave.setContinuousStates(_pointer(given), len(values) if count is None else count)

    def set_time(self, time: float) -> None:
        self.slave.setTime(time)

    def enter_event_mode(self) -> None:
        self.slave.enterEventMode()

    def enter_continuous_time_mode(self) -> None:
        self.slave.enterContinuousTimeMode()

    def update_discrete_states(self) -> tuple:
        """One fmi2NewDiscreteStates / fmi3UpdateDiscreteStates: (update needed, terminate,
        nominals changed, values changed, next time defined, next time)."""
        if self.instance.fmi_version == 2:
            return self.slave.newDiscreteStates()
        return self.slave.updateDiscreteStates()

    def completed_step(self) -> tuple[bool, bool]:
        """fmiCompletedIntegratorStep: (enter event mode, terminate)."""
        return tuple(bool(v) for v in self.slave.completedIntegratorStep(False))

    def event_iteration(self) -> EventOutcome:
        """Update the discrete states until the FMU needs no more (in Event Mode)."""
        outcome = EventOutcome()
        for outcome.iterations in range(1, MAX_EVENT_ITERATIONS + 1):
            needed, terminate, _, changed, defined, next_time = self.update_discrete_states()
            outcome.terminate |= bool(terminate)
            outcome.values_changed |= bool(changed)
            outcome.next_time = float(next_time) if defined else None
            if not needed or terminate:
                return outcome
        raise AssertionError(f"the event iteration did not end in {MAX_EVENT_ITERATIONS} "
                             "iterations")


def start(model: Model, drive: Drive, start_values=None) -> EventOutcome:
    """Initialise, iterate the initial event, enter Continuous-Time Mode."""
    drive.initialize(model.instance, start_values)
    outcome = model.event_iteration()
    assert not outcome.terminate, "the FMU asked to terminate at the initial event"
    model.enter_continuous_time_mode()
    return outcome


def continuous_inputs(drive: Drive) -> list[str]:
    """The inputs an importer sets in Continuous-Time Mode (continuous ones); the others
    keep their initial values."""
    by_name = {v.name: v for v in drive.variables}
    return [name for name in drive.inputs if by_name[name].variability == "continuous"]


@dataclass
class Run:
    """A run of :func:`run`: a row per step of the outputs then the states, and the events."""

    rows: np.ndarray
    time_events: int = 0
    state_events: int = 0
    step_events: int = 0
    event_iterations: int = 0
    terminated: bool = False


def _crossed(before: np.ndarray, after: np.ndarray) -> bool:
    return bool(np.any((before > 0) != (after > 0)))


def run(model: Model, drive: Drive, steps: int, outcome: EventOutcome, events_at=()) -> Run:
    """``steps`` explicit Euler steps of the drive's step from the start time, from
    Continuous-Time Mode; ``outcome``, the last event iteration's.  At each step in
    ``events_at`` an event is entered that nothing caused (an importer may: a step event of
    its own, another FMU's event)."""
    instance, inputs = model.instance, continuous_inputs(drive)
    result = Run(rows=np.zeros((0, len(drive.outputs) + model.states_count)))
    rows, t, next_time = [], drive.start_time, outcome.next_time
    indicators = model.indicators()
    for k in range(steps):
        instance.set({name: value for name, value in drive.inputs_at(k).items()
                      if name in inputs})
        states = model.states()
        rows.append([*map(float, instance.read(drive.outputs)), *states])
        reached = t + drive.step
        timed = next_time is not None and next_time <= reached
        if timed:
            reached = next_time
        derivatives = model.derivatives()
        model.set_time(reached)
        model.set_states(states + (reached - t) * derivatives)
        t = reached
        after = model.indicators()
        step_event, terminate = model.completed_step()
        crossed = _crossed(indicators, after)
        if terminate:
            result.terminated = True
            break
        if timed or crossed or step_event or k in events_at:
            result.time_events += timed
            result.state_events += crossed
            result.step_events += step_event
            model.enter_event_mode()
            outcome = model.event_iteration()
            result.event_iterations += outcome.iterations
            if outcome.terminate:
                result.terminated = True
                break
            model.enter_continuous_time_mode()
            next_time = outcome.next_time
            after = model.indicators()
        indicators = after
    result.rows = np.array(rows).reshape(len(rows), result.rows.shape[1])
    return result


def rk4(model: Model, time: float, states: np.ndarray, span: float, steps: int) -> np.ndarray:
    """The states after ``span`` from ``states`` at ``time``, by ``steps`` classical
    Runge-Kutta steps through the FMU's derivatives (in Continuous-Time Mode)."""
    h, x = span / steps, np.array(states, dtype=float)

    def f(at, values):
        model.set_time(at)
        model.set_states(values)
        return model.derivatives()

    for i in range(steps):
        t = time + i * h
        k1 = f(t, x)
        k2 = f(t + h / 2, x + h / 2 * k1)
        k3 = f(t + h / 2, x + h / 2 * k2)
        k4 = f(t + h, x + h * k3)
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return x
