"""The FMI 2.0 contract under misuse: one check per row of the table in the FMU READMEs.

Every check drives the built FMU through fmpy's ctypes bindings as an importer would and
asserts three things of each misuse: the call never returns ``fmi2Fatal`` (fmpy raises for
any status above Warning, so an unexpected Error or Fatal fails the check), the FMU logs an
error naming what was refused, and nothing changed: the run goes on bit-identical to an
undisturbed one.
"""

from __future__ import annotations

import math

import numpy as np
from fmpy.fmi1 import FMICallException

from .checks import FMI2_STATUS_DISCARD, FMI2_STATUS_ERROR, _drive, read_csv
from .instance import INTEGER_TYPES, REAL_TYPES, input_and_output_names, open_instance

STEP = 1e-3


def _run(spec, instance, steps, start=0, misuse=None):
    """Drive ``steps`` cross-check steps from row ``start``; ``misuse(instance, k)`` before each."""
    fmu = spec["fmu"]
    input_names, output_names = input_and_output_names(fmu)
    _, inputs = read_csv(spec["input_csv"])
    in_vr, out_vr = instance.vr(input_names), instance.vr(output_names)
    rows = []
    for k in range(start, start + steps):
        if misuse is not None:
            misuse(instance, k)
        if in_vr:
            instance.slave.setReal(in_vr, list(inputs[k, 1:]))
        rows.append(instance.slave.getReal(out_vr))
        instance.slave.doStep(inputs[k, 0], STEP)
    return np.array(rows)


def _undisturbed(spec, steps):
    with open_instance(spec["fmu"], "undisturbed") as instance:
        instance.initialize(spec["start_values"])
        return _run(spec, instance, steps)


def _errors_since(instance, count):
    return "\n".join(m for status, _, m in instance.log[count:] if status >= FMI2_STATUS_ERROR)


def _discarded(call, what):
    try:
        call()
    except FMICallException as raised:
        assert raised.status == FMI2_STATUS_DISCARD, f"{what}: status {raised.status}"
    else:
        raise AssertionError(f"{what} was not discarded")


def _fixed_parameters(instance):
    return [v for v in instance.description.modelVariables
            if v.causality == "parameter" and v.variability == "fixed"]


def start_value(variable):
    """The start value of ``variable`` (fmpy keeps it as the model description's text)."""
    if variable.type == "Boolean":
        return variable.start in ("true", "1")
    return int(variable.start) if variable.type in INTEGER_TYPES else float(variable.start)


def _other_value(variable):
    """A valid value other than the start value."""
    start = start_value(variable)
    if variable.type == "Boolean":
        return not start
    if variable.type in INTEGER_TYPES:
        return -start if variable.name == "elbow" else start + 1
    return start * 1.5 if start else 0.5


def fixed_parameters_after_initialisation(spec):
    """Every fixed parameter, set after fmi2ExitInitializationMode to its own value and to
    another: refused with an error naming it, its value kept, the run unchanged."""
    expected = _undisturbed(spec, 30)
    with open_instance(spec["fmu"], "fixed") as instance:
        instance.initialize(spec["start_values"])
        fixed = _fixed_parameters(instance)
        assert fixed

        def misuse(instance, k):
            if k != 10:
                return
            for variable in fixed:
                getter = getattr(instance.slave, f"get{variable.type}")
                before = getter([variable.valueReference])
                for value in (before[0], _other_value(variable)):
                    count = len(instance.log)
                    instance.set({variable.name: value})
                    message = _errors_since(instance, count)
                    assert f"{variable.name} is a fixed parameter" in message, (variable.name,
                                                                                message)
                    assert getter([variable.valueReference]) == before, variable.name

        rows = _run(spec, instance, 30, misuse=misuse)
    np.testing.assert_array_equal(rows, expected)


def tunable_parameters(spec):
    """The parameters declared tunable are those of ``spec["tunable"]``; each takes a new
    value from the next step (with the start values it has an effect under), and an
    invalid value is refused with the old one kept."""
    with open_instance(spec["fmu"], "tunable") as instance:
        tunable = [v for v in instance.description.modelVariables if v.variability == "tunable"]
    assert [v.name for v in tunable] == list(spec["tunable"]), [v.name for v in tunable]
    for variable in tunable:
        case = {**spec, "start_values": {**spec["start_values"], **spec["tunable"][variable.name]}}
        expected = _undisturbed(case, 30)
        start = start_value(variable)
        with open_instance(spec["fmu"], "tuned") as instance:
            instance.initialize(case["start_values"])
            rows = _run(case, instance, 10)
            count = len(instance.log)
            instance.set({variable.name: -1.0})  # every tunable here must be >= 0
            assert f"{variable.name} = -1.0" in _errors_since(instance, count), variable.name
            assert instance.get([variable.name]) == [start]
            new = start * 1.5 + 0.1
            instance.set({variable.name: new})
            assert instance.get([variable.name]) == [new]
            rows = np.vstack([rows, _run(case, instance, 20, start=10)])
        np.testing.assert_array_equal(rows[:11], expected[:11], err_msg=variable.name)
        assert not np.array_equal(rows[11:], expected[11:]), f"{variable.name} had no effect"


def value_reference_misuse(spec):
    """fmi2SetReal on an output, fmi2Get/SetReal of an unknown value reference, a call of one
    type on a variable of another, in three instances of one process: never fatal, each
    logged, unknown reads NaN, nothing changed."""
    expected = _undisturbed(spec, 20)
    for name in ("first", "second", "third"):
        with open_instance(spec["fmu"], name) as instance:
            instance.initialize(spec["start_values"])
            _, outputs = input_and_output_names(spec["fmu"])
            unknown = max(v.valueReference for v in instance.description.modelVariables) + 100
            integer = next((v for v in instance.description.modelVariables
                            if v.type in INTEGER_TYPES), None)
            real_parameter = next(v for v in instance.description.modelVariables
                                  if v.type in REAL_TYPES and v.causality == "parameter")

            def misuse(instance, k):
                if k != 5:
                    return
                slave, count = instance.slave, len(instance.log)
                slave.setReal(instance.vr([outputs[0]]), [123.0])
                assert f"{outputs[0]} is an output" in _errors_since(instance, count)
                value = slave.getReal([unknown])
                assert math.isnan(value[0]), value
                slave.setReal([unknown], [1.0])
                slave.setInteger([real_parameter.valueReference], [1])
                assert slave.getInteger([real_parameter.valueReference]) == [0]
                if integer is not None:
                    assert math.isnan(slave.getReal([integer.valueReference])[0])
                    slave.setReal([integer.valueReference], [1.0])
                slave.setBoolean([real_parameter.valueReference], [True])
                message = _errors_since(instance, count)
                assert message.count(f"value reference {unknown}") == 2, message
                assert f"{real_parameter.name} (value reference" in message, message

            rows = _run(spec, instance, 20, misuse=misuse)
        np.testing.assert_array_equal(rows, expected)


def step_outside_step_mode(spec):
    """fmi2DoStep before fmi2ExitInitializationMode, after fmi2Terminate, and after a
    Discard that ended the run: discarded, the log naming the state."""
    with open_instance(spec["fmu"], "early") as instance:
        count = len(instance.log)
        _discarded(lambda: instance.slave.doStep(0.0, STEP), "a step before initialisation")
        assert "not initialised" in _errors_since(instance, count)
        instance.slave.setupExperiment(startTime=0.0)
        instance.slave.enterInitializationMode()
        count = len(instance.log)
        _discarded(lambda: instance.slave.doStep(0.0, STEP), "a step in initialisation mode")
        assert "in initialisation mode" in _errors_since(instance, count)
        instance.slave.exitInitializationMode()
        instance.slave.doStep(0.0, STEP)  # and the instance is still fine
    with open_instance(spec["fmu"], "late") as instance:
        instance.initialize(spec["start_values"])
        _run(spec, instance, 3)
        instance.slave.terminate()
        count = len(instance.log)
        _discarded(lambda: instance.slave.doStep(3 * STEP, STEP), "a step after fmi2Terminate")
        assert "was terminated" in _errors_since(instance, count)
    ender = spec["run_ender"]
    assert ender["inputs"] or ender["parameters"]
    with open_instance(spec["fmu"], "ended") as instance:
        instance.initialize({**spec["start_values"], **ender["parameters"]})
        instance.set(ender["inputs"])
        _discarded(lambda: instance.slave.doStep(0.0, STEP), "the run-ending step")
        instance.set({name: 0.0 for name in ender["inputs"]})
        count = len(instance.log)
        _discarded(lambda: instance.slave.doStep(0.0, STEP), "a step after the run ended")
        assert ender["reason"] in _errors_since(instance, count), _errors_since(instance, count)


def bad_step_arguments(spec):
    """h = 0, h < 0, non-finite h, or a communication point other than the FMU's own time:
    discarded with an error, and the run goes on unchanged."""
    expected = _undisturbed(spec, 20)
    bad = [(0.0, "communicationStepSize = 0.0"), (-STEP, "communicationStepSize = -0.001"),
           (math.nan, "communicationStepSize = nan"), (math.inf, "communicationStepSize = inf")]
    with open_instance(spec["fmu"], "bad_step") as instance:
        instance.initialize(spec["start_values"])

        def misuse(instance, k):
            if k != 7:
                return
            t = k * STEP
            for h, text in bad:
                count = len(instance.log)
                _discarded(lambda: instance.slave.doStep(t, h), f"h = {h}")
                assert text in _errors_since(instance, count)
            for other in (t + 0.5, t - STEP, math.nan, 0.0):
                count = len(instance.log)
                _discarded(lambda: instance.slave.doStep(other, STEP), f"t = {other}")
                assert "is not this FMU's time" in _errors_since(instance, count)

        rows = _run(spec, instance, 20, misuse=misuse)
    np.testing.assert_array_equal(rows, expected)


def variable_step_sizes(spec):
    """Communication steps of 10 ms and 100 ms (the FMU declares
    canHandleVariableCommunicationStepSize): finite outputs after 2 s; with no noise and no
    input the plant's response at 100 ms equals its response at 1 ms (it sub-steps)."""
    fmu = spec["fmu"]
    _, outputs = input_and_output_names(fmu)
    quiet = spec.get("quiet", {})
    final = {}
    for h in (1e-3, 1e-2, 1e-1):
        with open_instance(fmu, "variable_step") as instance:
            instance.initialize({**spec["start_values"], **quiet})
            steps = round(2.0 / h)
            for k in range(steps):
                instance.slave.doStep(k * h, h)
            final[h] = instance.get(outputs)
        assert all(math.isfinite(v) for v in final[h]), (h, final[h])
    if quiet:
        np.testing.assert_allclose(final[1e-1], final[1e-3], rtol=1e-9, atol=1e-12)


def fmu_state(spec):
    """fmi2GetFMUstate / SetFMUstate / Serialize / DeSerialize: rerunning from a restored
    state, in the same instance or deserialized into another, is bit-identical; a state
    that is not one is refused without a crash."""
    fmu = spec["fmu"]
    with open_instance(fmu, "original") as instance:
        instance.initialize(spec["start_values"])
        _run(spec, instance, 10)
        state = instance.slave.getFMUstate()
        serialized = instance.slave.serializeFMUstate(state)
        first = _run(spec, instance, 25, start=10)
        instance.slave.setFMUstate(state)
        again = _run(spec, instance, 25, start=10)
        instance.slave.freeFMUstate(state)
    np.testing.assert_array_equal(again, first)
    with open_instance(fmu, "restored") as other:
        restored = other.slave.deSerializeFMUstate(serialized)
        other.slave.setFMUstate(restored)
        elsewhere = _run(spec, other, 25, start=10)
        other.slave.freeFMUstate(restored)
        garbage = other.slave.deSerializeFMUstate(b"not a state")
        count = len(other.log)
        other.slave.setFMUstate(garbage)
        assert "SetFMUstate refused" in _errors_since(other, count)
        other.slave.freeFMUstate(garbage)
    np.testing.assert_array_equal(elsewhere, first)


def output_dependencies(spec):
    """Each output's declared dependencies are exactly the inputs that move it at the same
    instant: each input perturbed alone by ``dependency_step``·(1 + |value|) at three points
    of the cross-check run (a fuzzy system's min can hide an input at one point)."""
    fmu = spec["fmu"]
    inputs, outputs = input_and_output_names(fmu)
    _, table = read_csv(spec["input_csv"])
    observed = {name: set() for name in outputs}
    with open_instance(fmu, "dependencies") as instance:
        instance.initialize({**spec["start_values"], **spec.get("dependency_start", {})})
        declared = {u.variable.name: {d.name for d in (u.dependencies or [])}
                    for u in instance.description.outputs}
        done = 0
        for row in (60, 300, 600):
            _run(spec, instance, row - done, start=done)
            done = row
            base = dict(zip(inputs, table[row, 1:]))
            instance.set(base)
            reference = instance.get(outputs)
            assert all(math.isfinite(v) for v in reference), reference
            for name in inputs:
                step = spec["dependency_step"] * (1.0 + abs(base[name]))
                instance.set({name: base[name] + step})
                moved = instance.get(outputs)
                assert all(math.isfinite(v) for v in moved), (name, moved)
                for output, before, after in zip(outputs, reference, moved):
                    if after != before:
                        observed[output].add(name)
                instance.set({name: base[name]})
            assert instance.get(outputs) == reference
    assert observed == declared, {o: (observed[o], declared[o]) for o in outputs
                                  if observed[o] != declared[o]}


CHECKS = {check.__name__: check for check in (
    fixed_parameters_after_initialisation, tunable_parameters, value_reference_misuse,
    step_outside_step_mode, bad_step_arguments, variable_step_sizes, fmu_state,
    output_dependencies)}
