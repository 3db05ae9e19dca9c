"""Model Exchange under use and misuse: the rows of ``cosim check`` for an FMU's Model
Exchange interface, one probe per row.

The probes drive the FMU as an importer's solver does (:mod:`.solver`): initialise, iterate
the initial event, integrate in Continuous-Time Mode with ``setTime``, ``setContinuousStates``
and the derivatives, handle time, state and step events.  What they hold the FMU to: the
states it is handed are the states it has (both ways of reading them agree); its derivatives
are a function of time, states and inputs (the same arguments give the same derivatives bit
for bit, whatever the instance did before), both ways of reading them agree, and they are
the derivatives of the trajectory (a Runge-Kutta solution through them converges at the
method's order); an event nothing caused changes nothing; a call the Model Exchange state
machine does not allow, a wrong array size or a non-finite time is refused with a message, and
a reset instance then runs as a fresh one.  As in :mod:`.contract`, a probe raises
``AssertionError`` when the FMU does not keep the contract and ``NotApplicable`` when it
declares nothing the probe could check.
"""

from __future__ import annotations

import math

import fmpy
import numpy as np
from fmpy.fmi1 import FMICallException

from . import journal
from .driving import Drive, NotApplicable, deterministic, first_different_row, refused
from .instance import STATUS_WARNING, open_instance
from .solver import Model, rk4, run, start

MODEL_EXCHANGE = "ModelExchange"
#: Steps of the probes' runs, and the steps at which the events row enters an event.
RUN_STEPS, SPURIOUS_EVENTS = 100, (10, 37)


def _opened(drive, name):
    return open_instance(drive.fmu, name, interface=MODEL_EXCHANGE)


def _started(instance, drive, start_values=None):
    model = Model(instance)
    return model, start(model, drive, start_values)


def _errors(instance) -> list[str]:
    return [m for status, _, m in instance.log if status > STATUS_WARNING]


def _first_bad_row(rows) -> int:
    return int(np.argmin(np.isfinite(rows).all(axis=1)))


def life_cycle(spec):
    """Instantiate, initialise, the initial event, 100 explicit Euler steps of the default
    experiment's step with time, state and step events, terminate, free: every call OK, the
    outputs and states finite."""
    drive = Drive(spec)
    with _opened(drive, "me_life_cycle") as instance:
        model, outcome = _started(instance, drive)
        done = run(model, drive, RUN_STEPS, outcome)
    assert np.isfinite(done.rows).all(), (f"non-finite outputs or states at step "
                                          f"{_first_bad_row(done.rows)}")
    logged = _errors(instance)
    assert not logged, f"logged: {logged[0]}"
    return {"detail": f"{len(drive.outputs)} outputs and {model.states_count} states finite "
                      f"over {len(done.rows)} steps of {drive.step:g} s; events: "
                      f"{done.time_events} time, {done.state_events} state, "
                      f"{done.step_events} step",
            "data": {"steps": len(done.rows), "time_events": done.time_events,
                     "state_events": done.state_events, "step_events": done.step_events}}


def simulate_with_fmpy(spec):
    """fmpy's own ``simulate_fmu`` integrates it with CVode over 100 steps' time: every
    output finite."""
    drive = Drive(spec)
    stop = drive.start_time + RUN_STEPS * drive.step

    def step_finished(time, recorder):  # fmpy's own FMI calls: a journal line per step
        journal.write({"call": f"fmpy.simulate_fmu's step to t = {time!r}"})
        return True

    result = fmpy.simulate_fmu(drive.fmu, fmi_type=MODEL_EXCHANGE, solver="CVode",
                               start_time=drive.start_time, stop_time=stop,
                               output_interval=drive.step, start_values=drive.start_values,
                               output=drive.outputs, step_finished=step_finished)
    assert len(result) >= RUN_STEPS + 1, f"{len(result)} rows for {RUN_STEPS + 1} points"
    assert math.isclose(result["time"][-1], stop), f"ended at t = {result['time'][-1]!r}"
    bad = [name for name in drive.outputs if not np.all(np.isfinite(result[name]))]
    assert not bad, f"non-finite {', '.join(bad)}"
    return {"detail": f"CVode: {len(result)} points to t = {stop:g} s, all finite"}


def _moved(states, nominals):
    """States near ``states`` and different from them in every element."""
    return states * (1 + 1e-3) + 1e-3 * nominals


def continuous_states(spec):
    """The state vector after initialisation is the state variables' values; states set
    with setContinuousStates are read back bit for bit, as the vector and as the variables;
    the nominals are positive and finite; FMI 3.0: fmi3GetNumberOfContinuousStates is the
    model description's number."""
    drive = Drive(spec)
    with _opened(drive, "me_continuous_states") as instance:
        model, _ = _started(instance, drive)
        if not model.states_count:
            raise NotApplicable("no continuous states")
        if instance.fmi_version == 3:
            counted = instance.slave.getNumberOfContinuousStates()
            assert counted == model.states_count, (
                f"fmi3GetNumberOfContinuousStates is {counted}; the model description "
                f"declares {model.states_count}")
        initial = model.states()
        named = np.array(instance.get(model.state_names))
        assert np.array_equal(initial, named), (
            f"the state vector {initial.tolist()} is not the state variables' values "
            f"{named.tolist()}")
        nominals = model.nominals()
        assert np.all(np.isfinite(nominals) & (nominals > 0)), f"nominals {nominals.tolist()}"
        moved = _moved(initial, nominals)
        model.set_states(moved)
        back, named = model.states(), np.array(instance.get(model.state_names))
        assert np.array_equal(back, moved), (
            f"set {moved.tolist()}, read back {back.tolist()}")
        assert np.array_equal(named, moved), (
            f"set {moved.tolist()}, the state variables read {named.tolist()}")
    return {"detail": f"{model.states_count} states: set and read back bit for bit"}


#: The Runge-Kutta steps of the convergence check, and its span in default-experiment steps.
RK4_STEPS, RK4_SPAN = (4, 8, 16), 10
#: Below this (relative to the states' nominals) the difference of two solutions is
#: round-off: the method is exact for the model.
ROUND_OFF = 1e-11
#: The least ratio of successive differences: RK4's is 2**4; below 2**3 the derivatives are
#: not those of the solution (a lagging or stale evaluation gives about 2).
ORDER_RATIO = 8.0


def derivatives(spec):
    """The derivative vector is the derivative variables' values; it is a function of time,
    states and inputs (the same arguments in another order, and in a fresh instance, give it
    bit for bit); and the states an RK4 solver integrates through it converge at RK4's order
    (the differences of solutions with 4, 8 and 16 steps fall by at least 8 per halving)."""
    drive = Drive(spec)
    with _opened(drive, "me_derivatives") as instance:
        model, _ = _started(instance, drive)
        if not model.states_count:
            raise NotApplicable("no continuous states")
        t0, x0, nominals = drive.start_time, model.states(), model.nominals()
        x1 = _moved(x0, nominals)
        at = {}
        for name, x in (("x0", x0), ("x1", x1), ("x0 again", x0)):
            model.set_time(t0)
            model.set_states(x)
            at[name] = model.derivatives()
            named = np.array(instance.get(model.derivative_names))
            assert np.array_equal(at[name], named), (
                f"at {name} the derivative vector {at[name].tolist()} is not the derivative "
                f"variables' values {named.tolist()}")
        assert np.array_equal(at["x0"], at["x0 again"]), (
            f"the derivatives at the same time and states differ: {at['x0'].tolist()}, then "
            f"{at['x0 again'].tolist()}")
        with _opened(drive, "me_derivatives_fresh") as fresh:
            other, _ = _started(fresh, drive)
            other.set_time(t0)
            other.set_states(x1)
            again = other.derivatives()
        assert np.array_equal(at["x1"], again), (
            f"at the same time, states and inputs a fresh instance's derivatives are "
            f"{again.tolist()}, this one's {at['x1'].tolist()}")
        span = RK4_SPAN * drive.step
        solutions = [rk4(model, t0, x1, span, n) for n in RK4_STEPS]  # x1: moving
    differences = [float(np.max(np.abs(a - b) / nominals))
                   for a, b in zip(solutions, solutions[1:])]
    assert np.all(np.isfinite(solutions)), "the RK4 solutions are not finite"
    if differences[0] <= ROUND_OFF * (1 + float(np.max(np.abs(x1) / nominals))):
        how = "RK4 exact to round-off"
    else:
        ratio = differences[0] / max(differences[1], 1e-300)
        assert ratio >= ORDER_RATIO, (
            f"RK4 with {RK4_STEPS} steps over {span:g} s: the differences fall by "
            f"{ratio:.3g} per halving (order {math.log2(ratio):.2f}; RK4's is 4): the "
            f"derivatives are not those of the states")
        how = f"RK4 converges at order {math.log2(ratio):.2f}"
    return {"detail": f"{model.states_count} derivatives: a function of t, x, u; {how}",
            "data": {"differences": differences}}


def _undisturbed(drive, steps):
    """The rows of an undisturbed run; ``n/a`` when two such runs differ."""
    def run_once():
        with _opened(drive, "undisturbed") as instance:
            model, outcome = _started(instance, drive)
            return run(model, drive, steps, outcome).rows
    return deterministic(run_once)


def events(spec):
    """The initial event iteration ends without asking to terminate; the event indicators
    are finite; an event nothing caused (entered at two steps) changes nothing: the run goes
    on bit-identical to an undisturbed one."""
    drive = Drive(spec)
    expected = _undisturbed(drive, RUN_STEPS)
    with _opened(drive, "me_events") as instance:
        model, outcome = _started(instance, drive)
        indicators = model.indicators()
        assert np.all(np.isfinite(indicators)), f"event indicators {indicators.tolist()}"
        done = run(model, drive, RUN_STEPS, outcome, events_at=SPURIOUS_EVENTS)
    assert not done.terminated, "the FMU asked to terminate after an event nothing caused"
    row = first_different_row(done.rows, expected)
    assert row is None, (f"an event nothing caused changed the run: first different row "
                         f"{row} (events at steps {SPURIOUS_EVENTS})")
    return {"detail": f"initial event in {outcome.iterations} iteration(s); "
                      f"{model.indicators_count} indicators finite; events at steps "
                      f"{', '.join(map(str, SPURIOUS_EVENTS))} change nothing"}


def _misuses(model: Model):
    """``{state: [(what, call)]}``: the calls the Model Exchange state machine does not allow
    in each state, wrong sizes and non-finite times; each must be refused."""
    n, nz = model.states_count, model.indicators_count
    zeros = np.zeros(n)
    shared = [("fmiSetContinuousStates", lambda: model.set_states(zeros)),
              ("fmiCompletedIntegratorStep", model.completed_step)]
    return {
        "Instantiated": [("fmiSetTime", lambda: model.set_time(0.0)),
                         ("fmiGetDerivatives", model.derivatives),
                         ("fmiEnterEventMode", model.enter_event_mode),
                         ("fmiEnterContinuousTimeMode", model.enter_continuous_time_mode),
                         ("fmiNewDiscreteStates / fmi3UpdateDiscreteStates",
                          model.update_discrete_states), *shared],
        "Initialization Mode": [("fmiEnterContinuousTimeMode",
                                 model.enter_continuous_time_mode),
                                ("fmiEnterEventMode", model.enter_event_mode), *shared],
        "Event Mode": shared,
        "Continuous-Time Mode": [
            ("fmiNewDiscreteStates / fmi3UpdateDiscreteStates", model.update_discrete_states),
            ("fmiEnterContinuousTimeMode", model.enter_continuous_time_mode),
            ("fmiEnterInitializationMode", model.instance.slave.enterInitializationMode),
            ("fmiExitInitializationMode", model.instance.slave.exitInitializationMode),
            ("fmiSetTime(NaN)", lambda: model.set_time(math.nan)),
            ("fmiSetTime(inf)", lambda: model.set_time(math.inf)),
            (f"fmiSetContinuousStates of {n + 1} states",
             lambda: model.set_states(np.zeros(n + 1))),
            (f"fmiGetContinuousStates of {max(n - 1, 0)} states",
             lambda: model.states(max(n - 1, 0)) if n else model.states(1)),
            (f"fmiGetDerivatives of {n + 1} states", lambda: model.derivatives(n + 1)),
            (f"fmiGetEventIndicators of {nz + 1} indicators",
             lambda: model.indicators(nz + 1))],
    }


def _reach(model, drive, state):
    """Bring a fresh or reset instance to ``state``."""
    if state == "Instantiated":
        return
    slave = model.instance.slave
    slave.setupExperiment(startTime=drive.start_time)
    slave.enterInitializationMode()
    if state == "Initialization Mode":
        return
    slave.exitInitializationMode()
    if state == "Event Mode":
        return
    model.event_iteration()
    model.enter_continuous_time_mode()


def misuse(spec):
    """Every call the Model Exchange state machine does not allow in Instantiated,
    Initialization, Event and Continuous-Time Mode, wrong array sizes and non-finite times,
    each on the instance brought to its state: refused with a message; after each, a reset;
    after them all, a run equal to a fresh instance's bit for bit."""
    drive = Drive(spec)
    expected = _undisturbed(drive, RUN_STEPS // 5)
    count = 0
    with _opened(drive, "me_misuse") as instance:
        model = Model(instance)
        for state, calls in _misuses(model).items():
            for what, call in calls:
                _reach(model, drive, state)
                journal.write({"misuse": f"{what} in {state}"})
                refused(instance, call, f"{what} in {state}")
                count += 1
                instance.slave.reset()
        model, outcome = _started(instance, drive)
        rows = run(model, drive, RUN_STEPS // 5, outcome).rows
    row = first_different_row(rows, expected)
    assert row is None, (f"after the refusals and a reset the run differs from a fresh "
                         f"instance's: first different row {row}")
    return {"detail": f"{count} misuses in 4 states refused, each with a message; then reset, "
                      f"a run as a fresh one's"}


PROBES = {
    "me_life_cycle": (life_cycle, "Model Exchange life cycle through an explicit solver, "
                                  "with events"),
    "me_simulate_with_fmpy": (simulate_with_fmpy, "fmpy.simulate_fmu integrates it (CVode)"),
    "me_continuous_states": (continuous_states, "continuous states: set and read back"),
    "me_derivatives": (derivatives, "derivatives: a function of t, x, u; RK4 converges at "
                                    "its order"),
    "me_events": (events, "event iteration; an event nothing caused changes nothing"),
    "me_misuse": (misuse, "Model Exchange state machine, sizes, times under misuse: refused"),
}
