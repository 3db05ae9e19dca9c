"""What a run, a sweep, a study and a tune give back: :class:`RunResult`, :class:`SweepResult`
and :class:`TuneResult`.

The recorded signals and the sweep's runs are numpy structured arrays (one named field per
column, units in ``dtype.metadata["units"]`` and :attr:`RunResult.units`); ``to_pandas()``
gives a DataFrame where pandas is installed (``pip install 'flexible-robot-cosim[pandas]'``).
numpy is imported when a result is made into an array, not before.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

#: The columns of ``runs.csv`` that hold text; every other column is a number.
TEXT_COLUMNS = ("key", "condition", "scenario", "status", "error")


def _data_frame(array, units: dict):
    try:
        import pandas
    except ImportError:
        raise ImportError("to_pandas() needs pandas: pip install "
                          "'flexible-robot-cosim[pandas]' (or pandas)") from None
    frame = pandas.DataFrame(array)
    frame.attrs["units"] = dict(units)
    return frame


@dataclass
class RunResult:
    """One scenario run: its recorded signals, metrics and status.

    Attributes
    ----------
    scenario : str
        The scenario's id.
    folder : Path or None
        Where ``results.csv``, ``metrics.json`` and the plots were written; None for a run
        kept in memory (no ``out`` given).
    metrics : dict
        MODEL.md §6's metrics and the others of ``orchestrator/reporting/metrics.py`` (SI
        units; None where a metric could not be computed), ``status`` and, for a run that
        did not complete, ``status_time`` [s] and ``error``.
    error : CosimError or None
        Why the run stopped early (an FMU discarded a step or failed).
    files : list of Path
        The files written.
    recorder : MemoryRecorder or None
        Every communication point of the run.
    description : str
        The scenario's description.
    record_every : int
        :attr:`signals` holds every ``record_every``-th point (``results.csv``'s rows).
    """

    scenario: str
    folder: Path | None
    metrics: dict
    error: Exception | None = None
    files: list = field(default_factory=list)
    recorder: object = None
    description: str = ""
    record_every: int = 1

    @property
    def status(self) -> str:
        """``completed``, ``diverged``, ``failed`` or ``interrupted``."""
        return self.metrics["status"]

    @property
    def units(self) -> dict:
        """``{column: unit}`` of :attr:`signals`, from the FMUs' model descriptions (``s`` for
        ``time``; ``""`` for a variable that declares none)."""
        return {} if self.recorder is None else dict(self.recorder.units)

    @property
    def signals(self):
        """The recorded points as a numpy structured array.

        Returns
        -------
        numpy.ndarray
            A new array: one float64 field per column of ``results.csv`` (``time`` [s], then
            ``instance.variable`` in the FMUs' units), one element per recorded point (every
            :attr:`record_every`-th communication point); the units are also in
            ``signals.dtype.metadata["units"]``.  Empty for a run that failed before its
            first point.
        """
        import numpy as np

        columns = [] if self.recorder is None else self.recorder.columns
        dtype = np.dtype([(c, "f8") for c in columns], metadata={"units": self.units})
        if not columns or not len(self.recorder.table):
            return np.empty(0, dtype=dtype)
        table = self.recorder.table[::self.record_every].copy()
        return table.view(dtype).reshape(len(table))

    def to_pandas(self):
        """:attr:`signals` as a ``pandas.DataFrame``.

        Returns
        -------
        pandas.DataFrame
            One row per recorded point; the units in ``frame.attrs["units"]``.

        Raises
        ------
        ImportError
            Where pandas is not installed.
        """
        return _data_frame(self.signals, self.units)


def typed_row(row: dict) -> dict:
    """A row of ``runs.csv`` or ``trials.csv`` (text) with its values typed: numbers as float
    (``seed``, ``task_number`` and ``trial`` as int), ``true``/``false`` as bool, empty cells as None."""
    typed = {}
    for name, value in row.items():
        if not isinstance(value, str) or name in TEXT_COLUMNS:
            typed[name] = None if value == "" else value
        elif value == "":
            typed[name] = None
        elif value in ("True", "False", "true", "false"):
            typed[name] = value.lower() == "true"
        elif name in ("seed", "task_number", "trial"):
            typed[name] = int(value)
        else:
            typed[name] = float(value)
    return typed


@dataclass
class SweepResult:
    """The runs of a sweep or a study, and the paper's claims judged on them.

    Attributes
    ----------
    runs : list of dict
        One per run of the call, in task order, the columns of ``runs.csv`` typed as
        :func:`typed_row` types them (the same with and without ``out``): ``key``,
        ``scenario``, ``seed``, the varied parameters (a study: ``condition``), the status,
        ``status_time`` [s], ``error`` and every metric (SI units, see the README's metrics
        tables; None where it could not be computed).
    columns : list of str
        The columns, in the order of ``runs.csv``.
    claims : list or dict
        A sweep: ``(claim, test, verdict, numbers)`` of the tracking and vibration claims; a
        study: ``{condition: those}``.
    folder : Path or None
        Where ``runs.csv``, ``summary.md`` and the figures were written; None when kept in
        memory.
    """

    runs: list
    columns: list
    claims: object
    folder: Path | None = None

    @property
    def table(self):
        """:attr:`runs` as a numpy structured array.

        Returns
        -------
        numpy.ndarray
            One element per run; text columns (:data:`TEXT_COLUMNS`) as unicode strings,
            every other column as float64 (NaN where None).
        """
        import numpy as np

        def cell(run, column):
            value = run.get(column)
            if column in TEXT_COLUMNS:
                return "" if value is None else str(value)
            return np.nan if value is None else float(value)

        widths = {c: max([1, *(len(cell(r, c)) for r in self.runs)]) for c in self.columns
                  if c in TEXT_COLUMNS}
        dtype = np.dtype([(c, f"U{widths[c]}" if c in TEXT_COLUMNS else "f8")
                          for c in self.columns])
        return np.array([tuple(cell(r, c) for c in self.columns) for r in self.runs], dtype=dtype)

    def to_pandas(self):
        """:attr:`table` as a ``pandas.DataFrame``.

        Returns
        -------
        pandas.DataFrame
            One row per run.

        Raises
        ------
        ImportError
            Where pandas is not installed.
        """
        return _data_frame(self.table, {})


@dataclass
class TuneResult:
    """The trials of a tune and its best.

    Attributes
    ----------
    trials : list of dict
        One per trial, in trial order, the columns of ``trials.csv`` typed: ``trial`` (int),
        ``status``, ``error``, ``feasible`` (bool), each dimension's value, the parameters the
        factors set, the objectives' and constrained metrics' 95 % intervals
        (``<metric>_ci_low``, ``<metric>_ci_high``), every metric's mean over the seeds and
        ``wall_time`` (None where a value is missing).
    best : list of dict
        The feasible trial of the lowest mean (one objective) or the Pareto front of the
        means (two), as in ``trials``; empty when no trial is feasible.
    paper : dict or None
        Trial 0 when it ran the scenario's own values (inside every range).
    setup : TuneSetup
        What was searched, for what, on which seeds.
    folder : Path or None
        Where ``trials.csv``, ``runs.csv``, ``best.json``, ``summary.md`` and the figures
        were written; None when kept in memory.
    """

    trials: list
    best: list
    paper: dict | None
    setup: object
    folder: Path | None = None
