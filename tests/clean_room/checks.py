"""The project's own checks of a built FMU, each in a process of its own.

What holds for any FMU (the life cycle, the FMI contract under misuse, random call
sequences) is ``cosim check``'s, which the suite runs (``fmu_probes``, the checker's probes,
are copied beside this harness); these checks know more of our FMUs: the cross-check
reference, the parameters that must be refused and the messages that say so, the seeds.

Each check takes a *spec* (a dict decoded from JSON: ``fmu`` the FMU's path, and what the
check needs: the cross-check pair ``input_csv``/``reference_csv``, ``start_values``,
``variant``, ...) and raises ``AssertionError`` when the FMU does not behave.
"""

from __future__ import annotations

import json
import math
import traceback

import numpy as np
from fmpy.fmi1 import FMICallException
from fmu_probes.driving import read_csv
from fmu_probes.instance import (STATUS_DISCARD as FMI2_STATUS_DISCARD,
                                 STATUS_ERROR as FMI2_STATUS_ERROR, input_and_output_names,
                                 open_instance)

from .comparison import assert_close_to_scale


def _drive(instance, fmu, inputs, sign=1.0):
    """Cross-check order at each tₖ: set inputs(tₖ), read outputs(tₖ), step to tₖ₊₁."""
    input_names, output_names = input_and_output_names(fmu)
    in_vr, out_vr = instance.vr(input_names), instance.vr(output_names)
    times = inputs[:, 0]
    rows = []
    for k in range(len(times)):
        if in_vr:
            instance.slave.setReal(in_vr, list(sign * inputs[k, 1:]))
        rows.append(instance.slave.getReal(out_vr))
        if k + 1 < len(times):
            instance.slave.doStep(times[k], times[k + 1] - times[k])
    return np.array(rows)


def _run_cross_check(spec, instance_name="cross_check", start_values=None):
    _, inputs = read_csv(spec["input_csv"])
    with open_instance(spec["fmu"], instance_name) as instance:
        instance.initialize({**spec["start_values"], **(start_values or {})})
        rows = _drive(instance, spec["fmu"], inputs)
    return np.column_stack([inputs[:, 0], rows])


def cross_check(spec):
    """The FMU reproduces its cross-check reference ``<Model>_ref.csv``: the pair's times
    agree, each output within ``CROSS_CHECK_TOLERANCE`` of its scale (the reason:
    :mod:`.comparison`)."""
    header, reference = read_csv(spec["reference_csv"])
    _, output_names = input_and_output_names(spec["fmu"])
    assert header == ["time", *output_names], header
    result = _run_cross_check(spec)
    np.testing.assert_array_equal(result[:, 0], reference[:, 0])
    assert_close_to_scale(result[:, 1:], reference[:, 1:], output_names)






def two_instances(spec):
    """Two instances stepped in lockstep with other parameters and inputs stay independent."""
    fmu = spec["fmu"]
    alone = _run_cross_check(spec, "alone")
    input_names, output_names = input_and_output_names(fmu)
    _, inputs = read_csv(spec["input_csv"])
    with open_instance(fmu, "first") as first, open_instance(fmu, "second") as second:
        first.initialize(spec["start_values"])
        second.initialize({**spec["start_values"], **spec["variant"]})
        in_vr, out_vr = first.vr(input_names), first.vr(output_names)
        rows = []
        for k in range(len(inputs)):
            if in_vr:
                second.slave.setReal(in_vr, list(-inputs[k, 1:]))
                first.slave.setReal(in_vr, list(inputs[k, 1:]))
            other = second.slave.getReal(out_vr)
            rows.append(first.slave.getReal(out_vr))
            if k + 1 < len(inputs):
                h = inputs[k + 1, 0] - inputs[k, 0]
                second.slave.doStep(inputs[k, 0], h)
                first.slave.doStep(inputs[k, 0], h)
    np.testing.assert_array_equal(np.array(rows), alone[:, 1:])
    assert other != rows[-1]




def seeds(spec):
    """The same seed gives a bit-identical run, another seed another one."""
    name = spec["seed_parameter"]
    first = _run_cross_check(spec, "seed_a", {name: 5})
    again = _run_cross_check(spec, "seed_b", {name: 5})
    other = _run_cross_check(spec, "seed_c", {name: 6})
    np.testing.assert_array_equal(first, again)
    assert not np.array_equal(first, other)


def bad_parameter(spec):
    """An invalid ``name = value`` is logged as an error naming both, outputs are NaN and
    every step is discarded (pythonfmu cannot return fmi2Error from
    fmi2ExitInitializationMode without corrupting the interpreter)."""
    fmu, name, value = spec["fmu"], spec["name"], spec["value"]
    _, output_names = input_and_output_names(fmu)
    with open_instance(fmu, "bad_parameter") as instance:
        instance.initialize({name: value})
        errors = instance.messages(FMI2_STATUS_ERROR)
        assert all(math.isnan(v) for v in instance.get(output_names))
        for _ in range(2):
            try:
                instance.slave.doStep(0.0, 1e-3)
            except FMICallException as raised:
                assert raised.status == FMI2_STATUS_DISCARD, raised.status
            else:
                raise AssertionError("a step with a refused parameter was not discarded")
    assert f"bad_parameter: invalid parameter {name} = {value!r}" in errors, errors
    assert f"refused: invalid parameter {name} = {value!r}" in instance.messages(FMI2_STATUS_ERROR)


def bad_parameters(spec):
    """:func:`bad_parameter` for each ``[name, value]`` of ``spec["pairs"]``, one after another
    in this process; writes ``{"name=value": "" or what failed}`` to ``spec["out"]`` (JSON)."""
    failures = {}
    for name, value in spec["pairs"]:
        try:
            bad_parameter({**spec, "name": name, "value": value})
        except Exception:  # an assertion, or an FMI call that failed: this pair's verdict
            failures[f"{name}={value!r}"] = traceback.format_exc()
        else:
            failures[f"{name}={value!r}"] = ""
    with open(spec["out"], "w", encoding="utf-8") as stream:
        json.dump(failures, stream)
    failed = [pair for pair, failure in failures.items() if failure]
    assert not failed, f"not refused as they should be: {', '.join(failed)}"


def parameter_fixed_in_initialisation(spec):
    """A refused parameter corrected while still in initialisation mode clears the refusal."""
    fmu, name, value = spec["fmu"], spec["name"], spec["value"]
    _, output_names = input_and_output_names(fmu)
    with open_instance(fmu, "corrected") as instance:
        instance.slave.setupExperiment(startTime=0.0)
        instance.slave.enterInitializationMode()
        instance.set({name: value})
        assert all(math.isnan(v) for v in instance.get(output_names))
        default = instance.variables[name].start
        instance.set({name: type(value)(default)})
        assert all(math.isfinite(v) for v in instance.get(output_names))
        instance.slave.exitInitializationMode()
        instance.slave.doStep(0.0, 1e-3)


def non_finite_input(spec):
    """A NaN or infinite input discards the step, names input and time, keeps the state."""
    fmu, bad_value = spec["fmu"], spec["bad_value"]
    input_names, output_names = input_and_output_names(fmu)
    _, inputs = read_csv(spec["input_csv"])
    for position, name in enumerate(input_names):
        with open_instance(fmu, "bad_input") as instance:
            instance.initialize()
            _drive(instance, fmu, inputs[:4])
            good = inputs[3, 1 + position]
            before = instance.get(output_names)
            instance.set({name: bad_value})
            try:
                instance.slave.doStep(inputs[3, 0], 1e-3)
            except FMICallException as raised:
                assert raised.status == FMI2_STATUS_DISCARD, raised.status
            else:
                raise AssertionError(f"a step with {name} = {bad_value!r} was not discarded")
            instance.set({name: good})  # the state before the step is kept
            assert instance.get(output_names) == before
        message = instance.messages(FMI2_STATUS_ERROR)
        assert f"input {name} = {bad_value!r}" in message, message
        assert "t = 0.003 s" in message, message




def builds_side_by_side(spec):
    """Two builds of SquareTrajectory, the second with its square's half side halved in the
    code, stepped together in one process: the first traces the 12.6 m square (its start
    corner at (6.3, -6.3)), the second, exactly, the same path scaled by 1/2."""
    original, halved = spec["fmus"]
    _, outputs = input_and_output_names(original)
    with open_instance(original, "original") as a, open_instance(halved, "halved") as b:
        a.initialize()
        b.initialize()
        assert a.get(["x_ref", "y_ref"]) == [6.3, -6.3]
        vr = a.vr(outputs)
        for k in range(200):
            ya, yb = a.slave.getReal(vr), b.slave.getReal(vr)
            assert yb == [0.5 * v for v in ya], (k, ya, yb)
            a.slave.doStep(k * 0.05, 0.05)
            b.slave.doStep(k * 0.05, 0.05)
    assert ya != [6.3, -6.3, 0.0, 0.0, 0.0, 0.0]  # it moved


def ssp_in_libcosim(spec):
    """libcosim runs the SSP package with its default parameter set for ``stop_time`` at 1 ms
    and writes the time series of ``variables`` (``instance.variable``) to ``out`` (.npz)."""
    from libcosimpy.CosimEnums import CosimVariableType
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimObserver import CosimObserver

    step_ns = 1_000_000
    execution = CosimExecution.from_ssp_file(spec["ssp"], step_size=step_ns)
    steps = round(spec["stop_time"] * 1e9 / step_ns)
    observer = CosimObserver.create_time_series(buffer_size=steps + 10)
    execution.add_observer(observer)
    series = {}
    for name in spec["variables"]:
        instance, variable = name.split(".")
        index = execution.slave_index_from_instance_name(instance)
        reference = next(v.reference for v in execution.slave_variables(index)
                         if v.name.decode() == variable)
        observer.start_time_series(index, reference, CosimVariableType.REAL)
        series[name] = (index, reference)
    assert execution.simulate_until(round(spec["stop_time"] * 1e9))
    columns = {}
    for name, (index, reference) in series.items():
        times, _, values = observer.time_series_real_samples(index, reference, from_step=0,
                                                             sample_count=steps + 5)
        columns["time"], columns[name] = np.array(times) / 1e9, np.array(values)
        assert np.all(np.isfinite(columns[name])), name
    assert len(columns["time"]) >= steps, len(columns["time"])
    np.savez(spec["out"], **columns)


def run_ended(spec):
    """A step the model cannot complete (``run_ender``'s inputs or parameters) is discarded
    and ends the run: a later step is discarded, its message naming why (``reason``)."""
    ender = spec["run_ender"]
    assert ender["inputs"] or ender["parameters"]
    with open_instance(spec["fmu"], "ended") as instance:
        instance.initialize({**spec["start_values"], **ender["parameters"]})
        instance.set(ender["inputs"])
        for what in ("the run-ending step", "a step after the run ended"):
            count = len(instance.log)
            try:
                instance.slave.doStep(0.0, 1e-3)
            except FMICallException as raised:
                assert raised.status == FMI2_STATUS_DISCARD, (what, raised.status)
            else:
                raise AssertionError(f"{what} was not discarded")
            instance.set({name: 0.0 for name in ender["inputs"]})
    errors = "\n".join(m for status, _, m in instance.log[count:] if status >= FMI2_STATUS_ERROR)
    assert ender["reason"] in errors, errors


CHECKS = {check.__name__: check for check in (
    cross_check, two_instances, seeds, bad_parameter, bad_parameters,
    parameter_fixed_in_initialisation,
    non_finite_input, run_ended, builds_side_by_side, ssp_in_libcosim)}
