"""What a probe needs to run an FMU it knows nothing about, taken from its model description.

The inputs of step k are row k of an input table (``inputs_csv``: a header of variable names,
a first column of times that is not read) or, without one, each input's start value (0 or
false where none is declared); the communication step is the default experiment's, else
1 ms; start values of the run are ``start_values``.
"""

from __future__ import annotations

import math

import numpy as np
from fmpy.fmi1 import FMICallException

from .instance import INTEGER_TYPES, STATUS_ERROR, description_and_folder, handled


class NotApplicable(Exception):
    """The FMU declares nothing this probe could check (no fixed parameter, no FMU state...)."""


def start_value(variable):
    """The start value of ``variable`` (fmpy keeps it as text), or 0 / false without one."""
    if variable.type == "Boolean":
        return variable.start in ("true", "1")
    if variable.start is None:
        return 0 if variable.type in INTEGER_TYPES else 0.0
    return int(variable.start) if variable.type in INTEGER_TYPES else float(variable.start)


def experiment(description) -> tuple[float, float]:
    """The start time and communication step of the default experiment (0 and 1 ms where
    it declares none)."""
    declared = description.defaultExperiment
    start = (declared and declared.startTime) or 0.0
    return float(start), float((declared and declared.stepSize) or 1e-3)


def as_type(variable, value):
    """``value`` as the variable's setter takes it (an int, a bool or a float)."""
    if variable.type == "Boolean":
        return bool(value)
    return int(value) if variable.type in INTEGER_TYPES else float(value)


def read_csv(path):
    """Header names and the float table of a CSV with a header line."""
    with open(path, encoding="utf-8") as stream:
        header = stream.readline().strip().split(",")
    return header, np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)


class Drive:
    """The FMU's variables by causality, its step, its start values and input rows.

    Parameters
    ----------
    spec : dict
        ``fmu`` the FMU's path; optional ``start_values`` (name: value), ``inputs_csv``.
    """

    def __init__(self, spec: dict):
        self.fmu = spec["fmu"]
        self.description, _ = description_and_folder(self.fmu)
        variables = [v for v in self.description.modelVariables if handled(v)]
        self.variables = variables
        self.inputs = [v.name for v in variables if v.causality == "input"]
        self.outputs = [v.name for v in variables if v.causality == "output"]
        self.parameters = [v for v in variables if v.causality == "parameter"]
        self.start_time, self.step = experiment(self.description)
        self.start_values = dict(spec.get("start_values") or {})
        #: A value reference no variable has.
        self.unknown_reference = max((v.valueReference for v in
                                      self.description.modelVariables), default=-1) + 100
        self._table = None
        if spec.get("inputs_csv"):
            header, table = read_csv(spec["inputs_csv"])
            missing = [name for name in self.inputs if name not in header]
            if missing:
                raise ValueError(f"{spec['inputs_csv']} has no column {', '.join(missing)}")
            self._table = table[:, [header.index(name) for name in self.inputs]]
        self._by_name = {v.name: v for v in variables}
        self._constant = {name: start_value(self._by_name[name]) for name in self.inputs}

    def inputs_at(self, k: int) -> dict:
        """The input values of step ``k`` (the table's last row beyond its end)."""
        if self._table is None:
            return dict(self._constant)
        row = self._table[min(k, len(self._table) - 1)]
        return {name: as_type(self._by_name[name], v) for name, v in zip(self.inputs, row)}

    def time(self, k: int) -> float:
        """The communication point of step ``k``."""
        return self.start_time + k * self.step

    def initialize(self, instance, start_values=None):
        """Initialise ``instance`` at the start time with the drive's start values and ``start_values``."""
        instance.initialize({**self.start_values, **(start_values or {})},
                            start_time=self.start_time)

    def run(self, instance, steps, start=0, misuse=None):
        """Steps ``start`` .. ``start + steps - 1``: ``misuse(instance, k)``, set the inputs of
        step k, read the outputs, step; the rows of outputs read, as floats."""
        rows = []
        for k in range(start, start + steps):
            if misuse is not None:
                misuse(instance, k)
            instance.set(self.inputs_at(k))
            rows.append([float(v) for v in instance.read(self.outputs)])
            instance.slave.doStep(self.time(k), self.step)
        return np.array(rows).reshape(len(rows), len(self.outputs))


def refused(instance, call, what: str) -> str:
    """Make ``call()``, which the FMU must refuse: a status above Warning, or an error logged;
    either way a message logged.  Returns the messages of the call."""
    count = len(instance.log)
    try:
        call()
    except FMICallException as raised:
        messages = messages_since(instance, count, 0)
        assert messages, f"{what}: returned {raised.status} and logged nothing"
        return messages
    messages = messages_since(instance, count, STATUS_ERROR)
    assert messages, f"{what}: accepted (status OK and no error logged)"
    return messages


def messages_since(instance, count, minimum_status=STATUS_ERROR) -> str:
    """The messages logged since the log held ``count`` entries, of status ≥ ``minimum_status``."""
    return "\n".join(m for status, _, m in instance.log[count:] if status >= minimum_status)


def deterministic(run_once):
    """The rows ``run_once()`` gives, run twice; ``n/a`` (NotApplicable) when the two differ
    (an FMU that seeds itself from the clock cannot be compared bit for bit)."""
    first, second = run_once(), run_once()
    if not np.array_equal(first, second, equal_nan=True):
        raise NotApplicable("two undisturbed runs differ: the FMU is not deterministic")
    return first


def first_different_row(rows, expected) -> int | None:
    """The first row in which ``rows`` and ``expected`` differ, bit for bit (NaN equal to
    NaN); None where they are the same."""
    same = ((rows == expected) | (np.isnan(rows) & np.isnan(expected))).all(axis=1)
    return None if same.all() else int(np.argmin(same))


def finite(values) -> bool:
    """Whether every value is a finite number."""
    return all(math.isfinite(float(v)) for v in values)
