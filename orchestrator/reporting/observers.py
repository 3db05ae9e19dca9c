"""Observers of an execution: told of each communication point, they record or report.

An observer has ``started(columns, steps)``, ``step_complete(step, time, values)`` and
``finished(status)``; ``values`` holds, per slave, its outputs at that point (in the order
of ``columns`` after the time).  Recording decimation counts integer steps.
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
from tqdm import tqdm


def _fill_row(row, time, values):
    """Write ``time`` and every slave's outputs, in column order, into the array ``row``."""
    row[0] = time
    position = 1
    for outputs in values:
        row[position:position + len(outputs)] = outputs
        position += len(outputs)


class MemoryRecorder:
    """Keeps every ``every``-th point in a preallocated numpy array (for metrics and plots)."""

    def __init__(self, every: int = 1):
        self.every = every
        self.columns: list[str] = []
        self._table = None
        self._rows = 0

    def started(self, columns, steps):
        self.columns = ["time", *columns]
        self._table = np.empty((steps // self.every + 1, len(self.columns)))
        self._rows = 0

    def step_complete(self, step, time, values):
        if step % self.every:
            return
        _fill_row(self._table[self._rows], time, values)
        self._rows += 1

    def finished(self, status):
        pass

    @property
    def table(self) -> np.ndarray:
        """The recorded rows so far, one column per name of :attr:`columns`."""
        if self._table is None:
            return np.empty((0, len(self.columns)))
        return self._table[:self._rows]

    def column(self, name: str) -> np.ndarray:
        return self.table[:, self.columns.index(name)]


class CsvRecorder:
    """Streams every ``every``-th point to a CSV file, flushing each ``flush_rows`` rows.

    The file is complete up to the last flushed point at any moment, and up to the last
    point when the run ends, however it ends.
    """

    def __init__(self, path: Path, every: int = 1, flush_rows: int = 1000):
        self.path, self.every, self.flush_rows = Path(path), every, flush_rows
        self._file = None
        self._block = None
        self._rows = 0

    def started(self, columns, steps):
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._file = open(self.path, "w", newline="", encoding="utf-8")
        csv.writer(self._file).writerow(["time", *columns])
        self._block = np.empty((self.flush_rows, len(columns) + 1))
        self._rows = 0

    def step_complete(self, step, time, values):
        if step % self.every:
            return
        _fill_row(self._block[self._rows], time, values)
        self._rows += 1
        if self._rows == self.flush_rows:
            self._flush()

    def _flush(self):
        """Write the buffered rows (shortest round-trip repr of each value) and flush."""
        lines = [",".join(map(repr, row)) for row in self._block[:self._rows].tolist()]
        if lines:
            self._file.write("\n".join(lines) + "\n")
        self._rows = 0
        self._file.flush()

    def finished(self, status):
        if self._file is not None:
            self._flush()
            self._file.close()
            self._file = None


class ProgressBar:
    """A tqdm bar on the terminal (on stderr), updated every ``every`` steps."""

    def __init__(self, description: str, every: int = 500, disable: bool | None = None):
        self.description, self.every, self.disable = description, every, disable
        self._bar = None

    def started(self, columns, steps):
        self._bar = tqdm(total=steps, desc=self.description, unit="step", unit_scale=True,
                         leave=False, disable=self.disable)

    def step_complete(self, step, time, values):
        if step and step % self.every == 0:
            self._bar.update(self.every)

    def finished(self, status):
        self._bar.close()
