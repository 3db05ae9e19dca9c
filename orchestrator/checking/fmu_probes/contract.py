"""The FMI contract under use and misuse: one probe per row of ``cosim check``'s table.

Each probe drives the FMU through fmpy's ctypes bindings as an importer would, with what it
takes from the model description (:class:`.driving.Drive`), and raises ``AssertionError``
when the FMU does not keep the contract, :class:`.driving.NotApplicable` when the FMU
declares nothing the probe could check.  It returns a short detail and, for a caller that
knows more of the FMU (the project's suite), data: what it saw.  A refused misuse must be
refused as the standard lets an FMU refuse it (a status above Warning, or an error logged),
leave a message in the log and change nothing: the run goes on bit-identical to an
undisturbed one.  Two things the standard leaves open are reported in ``data`` and the
detail, not failed: whether a refusal's message names the variable (``unnamed``), whether a
value outside the declared range is refused (``range_not_checked``).  After a call that
returned Error, FMI allows only reset, a state restore or freeInstance, so a run in which
the FMU refused with Error is not compared; a probe of runs compared bit for bit is ``n/a``
on an FMU whose two undisturbed runs differ.
"""

from __future__ import annotations

import math

import fmpy
import numpy as np
from fmpy.fmi1 import FMICallException

from . import journal
from .driving import (Drive, NotApplicable, deterministic, finite, first_different_row,
                      messages_since, refused, start_value)
from .instance import INTEGER_TYPES, REAL_TYPES, STATUS_WARNING, open_instance

#: The step of the contract probes' misuse, and the length of their runs.
MISUSE_AT, RUN_STEPS = 7, 20


def _undisturbed(drive, steps, start_values=None):
    """The outputs of an undisturbed run; ``n/a`` when two such runs differ."""
    def run_once():
        with open_instance(drive.fmu, "undisturbed") as instance:
            drive.initialize(instance, start_values)
            return drive.run(instance, steps)
    return deterministic(run_once)


def _assert_unchanged(rows, expected, what, instance=None) -> str:
    """Assert that ``rows`` equal ``expected`` bit for bit; or, where ``instance`` returned
    Error, leave them (the standard allows nothing but reset, restore or free) and say so."""
    if instance is not None and instance.returned_error():
        return "; the run after the refusals not compared (the FMU returned Error)"
    row = first_different_row(rows, expected)
    assert row is None, f"the run changed after {what}: first different row {row}"
    return ""


def _names(messages, variable) -> bool:
    """Whether ``messages`` name ``variable``: its name, its name in the component it comes
    from (``side`` for a container's ``trajectory.side``) or its value reference."""
    return any(name in messages for name in (variable.name, variable.name.rsplit(".", 1)[-1],
                                             f"value reference {variable.valueReference}",
                                             str(variable.valueReference)))


def _noted(detail, data):
    """``detail`` with what ``data`` notes (refusals that name nothing, ranges not checked)."""
    notes = [f"{len(data[key])} {text}: {', '.join(data[key][:5])}"
             for key, text in (("unnamed", "refusals name no variable"),
                               ("range_not_checked", "values outside the range taken"))
             if data.get(key)]
    return "; ".join([detail, *notes])


def life_cycle(spec):
    """Instantiate, set up, initialise, step (100 steps with the inputs), terminate, free:
    every call OK (no status or message above Warning), the outputs finite."""
    drive = Drive(spec)
    if not drive.outputs:
        raise NotApplicable("no output of a type the probes read")
    with open_instance(drive.fmu, "life_cycle") as instance:
        drive.initialize(instance)
        rows = drive.run(instance, 100)
    assert np.isfinite(rows).all(), f"non-finite outputs at step {int(np.argmin(np.isfinite(rows).all(axis=1)))}"
    logged = [m for status, _, m in instance.log if status > STATUS_WARNING]
    assert not logged, f"logged: {logged[0]}"
    return {"detail": f"{len(drive.outputs)} outputs finite over 100 steps of {drive.step:g} s"}


def simulate_with_fmpy(spec):
    """fmpy's own ``simulate_fmu`` runs 100 communication steps, inputs at their start values:
    every output finite."""
    drive = Drive(spec)
    stop = drive.start_time + 100 * drive.step
    def step_finished(time, recorder):  # fmpy's own FMI calls: a journal line per step
        journal.write({"call": f"fmpy.simulate_fmu's step to t = {time!r}"})
        return True

    result = fmpy.simulate_fmu(drive.fmu, start_time=drive.start_time, stop_time=stop,
                               step_size=drive.step, output_interval=drive.step,
                               start_values=drive.start_values, output=drive.outputs,
                               step_finished=step_finished)
    assert len(result) == 101, f"{len(result)} rows for 101 points"
    bad = [name for name in drive.outputs if not np.all(np.isfinite(result[name]))]
    assert not bad, f"non-finite {', '.join(bad)}"
    return {"detail": "101 points, all finite"}


def reset(spec):
    """After fmi2Reset (fmi3Reset) and a new initialisation, a run equals a fresh instance's
    bit for bit."""
    drive = Drive(spec)
    fresh = _undisturbed(drive, 50)
    with open_instance(drive.fmu, "reset") as instance:
        drive.initialize(instance)
        drive.run(instance, 30)
        instance.slave.reset()
        drive.initialize(instance)
        rows = drive.run(instance, 50)
    _assert_unchanged(rows, fresh, "a reset")
    return {"detail": "50 steps after the reset bit-identical to a fresh instance's"}


def repeated_instances(spec):
    """Twenty instances one after another in one process run and give the same outputs."""
    drive = Drive(spec)
    first = _undisturbed(drive, 5)
    count = spec.get("count", 20)
    for k in range(count):
        _assert_unchanged(_undisturbed(drive, 5), first, f"{k + 1} instances")
    return {"detail": f"{count + 1} instances, the same outputs"}


def life_cycle_misuse(spec):
    """fmi2DoStep before initialisation, in initialisation mode and after fmi2Terminate:
    refused and logged; after the first two the instance still initialises and steps."""
    drive = Drive(spec)
    t, h = drive.start_time, drive.step
    with open_instance(drive.fmu, "early") as instance:
        refused(instance, lambda: instance.slave.doStep(t, h), "a step before initialisation")
        instance.slave.setupExperiment(startTime=t)
        instance.slave.enterInitializationMode()
        refused(instance, lambda: instance.slave.doStep(t, h), "a step in initialisation mode")
        if not instance.returned_error():  # after Error, what follows is the FMU's business
            instance.set(drive.start_values)
            instance.slave.exitInitializationMode()
            drive.run(instance, 2)  # the instance is still fine
    with open_instance(drive.fmu, "late") as instance:
        drive.initialize(instance)
        drive.run(instance, 3)
        instance.slave.terminate()
        refused(instance, lambda: instance.slave.doStep(drive.time(3), h),
                "a step after terminate")
    return {"detail": "3 steps refused, each logged; the instance usable after the first two"}


def step_arguments(spec):
    """h = 0, h < 0, a non-finite h, or a communication point other than the FMU's own time
    (a jump ahead, a step back, NaN, the start again): refused and logged, and the run goes
    on unchanged."""
    drive = Drive(spec)
    expected = _undisturbed(drive, RUN_STEPS)

    def misuse(instance, k):
        if k != MISUSE_AT:
            return
        t, h = drive.time(k), drive.step
        for bad in (0.0, -h, math.nan, math.inf):
            refused(instance, lambda: instance.slave.doStep(t, bad), f"a step of h = {bad!r}")
        for other in (t + 100 * h, t - h, math.nan, drive.start_time):
            refused(instance, lambda: instance.slave.doStep(other, h),
                    f"a step from t = {other!r} at t = {t!r}")

    with open_instance(drive.fmu, "bad_step") as instance:
        drive.initialize(instance)
        rows = drive.run(instance, RUN_STEPS, misuse=misuse)
    note = _assert_unchanged(rows, expected, "the refused steps", instance)
    return {"detail": "8 steps refused, each logged" + (note or "; the run unchanged")}


def setters_on_outputs_and_unknown_references(spec):
    """fmi2SetReal on an output, fmi2Get/SetReal of an unknown value reference, a getter and
    setter of one type on a variable of another: each refused and logged, in three instances
    of one process, and the run goes on unchanged."""
    drive = Drive(spec)
    expected = _undisturbed(drive, RUN_STEPS)
    variables = drive.description.modelVariables
    unknown = drive.unknown_reference
    real_outputs = [v for v in drive.variables if v.causality == "output" and v.type in REAL_TYPES]
    # FMI 2.0 numbers value references per type: a reference is "of another type" only where
    # no variable of the type asked has it.
    references = {kind: {v.valueReference for v in variables if v.type in kinds}
                  for kind, kinds in (("Real", REAL_TYPES), ("Integer", (*INTEGER_TYPES,
                                                                         "Enumeration")),
                                      ("Boolean", ("Boolean",)))}
    real = next((v for v in drive.variables if v.type in REAL_TYPES and v.causality != "output"
                 and v.valueReference not in references["Integer"] | references["Boolean"]),
                None)
    integer = next((v for v in drive.variables if v.type in INTEGER_TYPES
                    and v.valueReference not in references["Real"]), None)
    unnamed = []

    def misuse(instance, k):
        if k != MISUSE_AT:
            return
        slave = instance.slave
        if real_outputs:
            output = real_outputs[0]
            messages = refused(instance, lambda: slave.setReal([output.valueReference], [123.0]),
                               f"a set of the output {output.name}")
            if not _names(messages, output):
                unnamed.append(output.name)
        for what, call in (("a read of", lambda: slave.getReal([unknown])),
                           ("a write of", lambda: slave.setReal([unknown], [1.0]))):
            messages = refused(instance, call, f"{what} the unknown value reference {unknown}")
            if str(unknown) not in messages:
                unnamed.append(f"value reference {unknown}")
        if real is not None:
            for what, call in (("getInteger", lambda: slave.getInteger([real.valueReference])),
                               ("setInteger", lambda: slave.setInteger([real.valueReference], [1])),
                               ("setBoolean", lambda: slave.setBoolean([real.valueReference],
                                                                       [True]))):
                refused(instance, call, f"{what} on the {real.type} {real.name}")
        if integer is not None:
            refused(instance, lambda: slave.getReal([integer.valueReference]),
                    f"getReal on the {integer.type} {integer.name}")

    notes = set()
    for name in ("first", "second", "third"):
        with open_instance(drive.fmu, name) as instance:
            drive.initialize(instance)
            rows = drive.run(instance, RUN_STEPS, misuse=misuse)
        notes.add(_assert_unchanged(rows, expected, "the refused calls", instance))
    data = {"unnamed": sorted(set(unnamed))}
    return {"detail": _noted("each call refused and logged, in 3 instances"
                             + (max(notes) or "; the runs unchanged"), data), "data": data}


def _other_value(variable):
    """A value other than the start value, within the declared range where there is one."""
    start = start_value(variable)
    if variable.type == "Boolean":
        return not start
    low = None if variable.min is None else float(variable.min)
    high = None if variable.max is None else float(variable.max)
    if variable.type in INTEGER_TYPES:
        other = start + 1 if high is None or start + 1 <= high else start - 1
        return other if low is None or other >= low else start
    other = start * 1.5 + 0.1
    if high is not None and other > high:
        other = start - 0.1 * (abs(start) + 1.0)
    if low is not None and other < low:
        other = 0.5 * (start + low)
    return other


def fixed_parameters(spec):
    """Every fixed parameter, set after initialisation to its own value and to another:
    refused with an error naming it, its value kept, the run unchanged."""
    drive = Drive(spec)
    fixed = [v for v in drive.parameters if v.variability == "fixed"]
    if not fixed:
        raise NotApplicable("no fixed parameter")
    expected = _undisturbed(drive, RUN_STEPS)
    unnamed = []

    def misuse(instance, k):
        if k != MISUSE_AT:
            return
        for variable in fixed:
            before = instance.read([variable.name])
            for value in (before[0], _other_value(variable)):
                messages = refused(instance, lambda: instance.set({variable.name: value}),
                                   f"a set of the fixed parameter {variable.name} = {value!r}")
                if not _names(messages, variable):
                    unnamed.append(variable.name)
                assert instance.read([variable.name]) == before, (
                    f"the fixed parameter {variable.name} took {value!r}")

    with open_instance(drive.fmu, "fixed") as instance:
        drive.initialize(instance)
        rows = drive.run(instance, RUN_STEPS, misuse=misuse)
    note = _assert_unchanged(rows, expected, "the refused sets", instance)
    data = {"unnamed": sorted(set(unnamed))}
    return {"detail": _noted(f"{len(fixed)} fixed parameters refused" + note, data),
            "data": data}


def tunable_parameters(spec):
    """Every tunable parameter, set in step mode to another value within its range: taken
    (no error, read back), nothing before the next step changed.  A value below a declared
    minimum, in another instance: refused with the old value kept, or (which the standard
    allows) taken, which ``range_not_checked`` notes.  ``without_effect`` names those whose
    change moved no output within 40 steps (with these start values and inputs)."""
    drive = Drive(spec)
    tunable = [v for v in drive.parameters if v.variability == "tunable"]
    if not tunable:
        raise NotApplicable("no tunable parameter")
    expected = _undisturbed(drive, 3 * RUN_STEPS)
    without_effect, range_not_checked = [], []
    for variable in tunable:
        with open_instance(drive.fmu, "tuned") as instance:
            drive.initialize(instance)
            rows = drive.run(instance, RUN_STEPS)
            new = _other_value(variable)
            count = len(instance.log)
            instance.set({variable.name: new})
            assert not messages_since(instance, count), (
                f"{variable.name} = {new!r} refused: {messages_since(instance, count)}")
            assert instance.read([variable.name]) == [new], f"{variable.name} did not take {new!r}"
            rows = np.vstack([rows, drive.run(instance, 2 * RUN_STEPS, start=RUN_STEPS)])
        _assert_unchanged(rows[:RUN_STEPS], expected[:RUN_STEPS],
                          f"a set of {variable.name}, before the next step")
        if np.array_equal(rows, expected, equal_nan=True):
            without_effect.append(variable.name)
        if variable.min is not None and variable.type in REAL_TYPES:
            outside = float(variable.min) - 1.0 - abs(float(variable.min))
            with open_instance(drive.fmu, "outside") as instance:
                drive.initialize(instance)
                drive.run(instance, 2)
                before = instance.read([variable.name])
                try:
                    refused(instance, lambda: instance.set({variable.name: outside}),
                            f"{variable.name} = {outside!r}, below its minimum {variable.min}")
                except AssertionError:
                    range_not_checked.append(variable.name)
                else:
                    assert instance.read([variable.name]) == before, (
                        f"{variable.name} took {outside!r}, below its minimum, and said it refused")
    data = {"without_effect": without_effect, "range_not_checked": range_not_checked}
    detail = f"{len(tunable)} tunable parameters taken" + (
        f"; no effect seen of {', '.join(without_effect)}" if without_effect else "")
    return {"detail": _noted(detail, data), "data": data}


def fmu_state(spec):
    """fmi2GetFMUstate / SetFMUstate (and Serialize / DeSerialize where declared): rerunning
    from a restored state, in the same instance or deserialized into another, is
    bit-identical; bytes that are no state are refused, logged, without a crash."""
    drive = Drive(spec)
    capabilities = drive.description.coSimulation
    if not capabilities.canGetAndSetFMUstate:
        raise NotApplicable("canGetAndSetFMUstate is not declared")
    with open_instance(drive.fmu, "original") as instance:
        drive.initialize(instance)
        drive.run(instance, 10)
        state = instance.slave.getFMUstate()
        serialized = (instance.slave.serializeFMUstate(state)
                      if capabilities.canSerializeFMUstate else None)
        first = drive.run(instance, 25, start=10)
        instance.slave.setFMUstate(state)
        again = drive.run(instance, 25, start=10)
        instance.slave.freeFMUstate(state)
    _assert_unchanged(again, first, "restoring the state")
    if serialized is None:
        return {"detail": "get and set; canSerializeFMUstate is not declared"}
    with open_instance(drive.fmu, "restored") as other:
        restored = other.slave.deSerializeFMUstate(serialized)
        other.slave.setFMUstate(restored)
        elsewhere = drive.run(other, 25, start=10)
        other.slave.freeFMUstate(restored)

        def garbage():
            state = other.slave.deSerializeFMUstate(b"not a state")
            try:
                other.slave.setFMUstate(state)
            finally:
                other.slave.freeFMUstate(state)

        refused(other, garbage, "bytes that are not a state")
    _assert_unchanged(elsewhere, first, "restoring the serialized state in another instance")
    return {"detail": f"round trips bit-identical; the state is {len(serialized)} bytes"}


#: An instance name holding printf directives (no %n: a formatting importer would write memory).
DIRECTIVES_NAME = "probe %s%s%s%s%s%s %d %x %%"


def instance_name_with_directives(spec):
    """An instance named with printf directives (``%s``, ``%d``): no crash, and a message
    that carries the name carries it as text.  FMI 2.0's logger takes a format; an FMU that
    passes its text as one makes a formatting importer (fmpy's own logger) read arguments
    that are not there."""
    drive = Drive(spec)
    unknown = drive.unknown_reference
    with open_instance(drive.fmu, DIRECTIVES_NAME) as instance:
        drive.initialize(instance)
        try:
            instance.slave.getReal([unknown])  # a refusal, where the FMU refuses it, is logged
        except FMICallException:
            pass
        drive.run(instance, 2)
    carried = [m for _, _, m in instance.log if "probe " in m]
    mangled = [m for m in carried if DIRECTIVES_NAME not in m]
    assert not mangled, f"the name was formatted: {mangled[0]!r}"
    return {"detail": f"the name carried as text ({len(carried)} messages)" if carried
            else "no message names the instance"}


#: Relative sizes of the input perturbations that find the output dependencies: a fuzzy
#: system's min, or a largest-residual selection, can hide a small one.
PERTURBATIONS = (0.05, 1.0)


def _within(variable, value):
    """``value`` clamped to the variable's declared range."""
    if variable.max is not None:
        value = min(value, float(variable.max))
    return value if variable.min is None else max(value, float(variable.min))


def output_dependencies(spec):
    """Each output moves at the same instant only with the inputs it declares as its
    dependencies: each Real input perturbed alone at three points of the run by 5 % and
    100 % of (1 + |value|).  ``data`` holds what moved what (a declaration may name more)."""
    drive = Drive(spec)
    by_name = {v.name: v for v in drive.variables}
    real_inputs = [name for name in drive.inputs if by_name[name].type in REAL_TYPES]
    if not real_inputs:
        raise NotApplicable("no Real input")
    observed = {name: set() for name in drive.outputs}
    declared = {}
    with open_instance(drive.fmu, "dependencies") as instance:
        drive.initialize(instance)
        for unknown in drive.description.outputs:
            names = unknown.dependencies
            declared[unknown.variable.name] = (None if names is None
                                               else {d.name for d in names})
        done = 0
        for row in (60, 300, 600):
            drive.run(instance, row - done, start=done)
            done = row
            base = drive.inputs_at(row)
            instance.set(base)
            reference = instance.read(drive.outputs)
            for name in real_inputs:
                for size in PERTURBATIONS:
                    instance.set({name: _within(by_name[name],
                                                base[name] + size * (1.0 + abs(base[name])))})
                    moved = instance.read(drive.outputs)
                    for output, before, after in zip(drive.outputs, reference, moved):
                        if after != before and not (after != after and before != before):
                            observed[output].add(name)
                instance.set({name: base[name]})
            assert instance.read(drive.outputs) == reference or not finite(reference), (
                "the outputs did not come back with the inputs")
    undeclared = {o: sorted(observed[o] - declared[o]) for o in drive.outputs
                  if declared.get(o) is not None and observed[o] - declared[o]}
    assert not undeclared, "undeclared dependencies: " + "; ".join(
        f"{o} on {', '.join(names)}" for o, names in undeclared.items())
    seen = sum(map(len, observed.values()))
    return {"detail": f"{seen} dependencies seen, none undeclared",
            "data": {"observed": {o: sorted(v) for o, v in observed.items()},
                     "declared": {o: None if v is None else sorted(v)
                                  for o, v in declared.items()}}}


def variable_step_sizes(spec):
    """Where canHandleVariableCommunicationStepSize is declared: 2000 steps' worth of time at
    the step, 10 and 100 times the step, inputs held at their first values: finite outputs.
    ``data`` holds the final outputs at each step size."""
    drive = Drive(spec)
    if not drive.description.coSimulation.canHandleVariableCommunicationStepSize:
        raise NotApplicable("canHandleVariableCommunicationStepSize is not declared")
    if not drive.outputs:
        raise NotApplicable("no output of a type the probes read")
    duration = 2000 * drive.step
    final = {}
    for factor in (1, 10, 100):
        h = factor * drive.step
        with open_instance(drive.fmu, "variable_step") as instance:
            drive.initialize(instance)
            instance.set(drive.inputs_at(0))
            for k in range(round(duration / h)):
                instance.slave.doStep(drive.start_time + k * h, h)
            final[repr(h)] = [float(v) for v in instance.read(drive.outputs)]
        assert finite(final[repr(h)]), f"non-finite outputs after steps of {h:g} s"
    return {"detail": f"steps of {', '.join(final)} s over {duration:g} s",
            "data": {"final": final, "outputs": drive.outputs}}


#: The probes in the order of the table, each with the row's title.
PROBES = {
    "life_cycle": (life_cycle, "life cycle: instantiate, initialise, step, terminate, free"),
    "simulate_with_fmpy": (simulate_with_fmpy, "fmpy.simulate_fmu runs it"),
    "reset": (reset, "a reset instance runs as a fresh one"),
    "repeated_instances": (repeated_instances, "20 instances in turn give the same outputs"),
    "life_cycle_misuse": (life_cycle_misuse,
                          "a step before initialisation, in it, after terminate: refused"),
    "step_arguments": (step_arguments, "step sizes ≤ 0 or not finite, time jumps: refused"),
    "setters_on_outputs_and_unknown_references": (
        setters_on_outputs_and_unknown_references,
        "a set of an output, unknown value references, wrong types: refused"),
    "instance_name_with_directives": (instance_name_with_directives,
                                      "an instance name with printf directives: logged as text"),
    "fixed_parameters": (fixed_parameters, "fixed parameters after initialisation: refused"),
    "tunable_parameters": (tunable_parameters, "tunable parameters in step mode: taken"),
    "fmu_state": (fmu_state, "FMU state: round trip, serialization into a second instance"),
    "output_dependencies": (output_dependencies,
                            "declared output dependencies, by perturbation"),
    "variable_step_sizes": (variable_step_sizes, "variable communication step sizes"),
}
