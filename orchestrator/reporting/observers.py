"""Observers of an execution: told of each communication point, they record or report.

An observer has ``started(columns, steps)``, ``step_complete(step, time, values)`` and
``finished(status)``; ``values`` holds, per slave, its outputs at that point (in the order
of ``columns`` after the time).  Recording decimation counts integer steps.
"""

from __future__ import annotations

import csv
from pathlib import Path
import subprocess
import sys

import numpy as np
from tqdm import tqdm

from .csv_process import format_rows


def _fill_row(row, time, values):
    """Write ``time`` and every slave's outputs, in column order, into the array ``row``."""
    row[0] = time
    position = 1
    for outputs in values:
        row[position:position + len(outputs)] = outputs
        position += len(outputs)


class MemoryRecorder:
    """Keeps every ``every``-th point in a preallocated numpy array (for metrics and plots);
    ``units`` maps a column to its unit where the runner knows it."""

    def __init__(self, every: int = 1):
        self.every = every
        self.columns: list[str] = []
        self.units: dict[str, str] = {}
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

    def __reduce__(self):
        # The recorded rows only, not the rows preallocated for a run that stopped early.
        return _recorded, (self.every, self.columns, self.table, self.units)


def _recorded(every: int, columns: list, table: np.ndarray, units: dict) -> MemoryRecorder:
    """A :class:`MemoryRecorder` holding ``table`` (how one is unpickled)."""
    recorder = MemoryRecorder(every)
    recorder.columns = columns
    recorder.units = units
    recorder._table = table
    recorder._rows = len(table)
    return recorder


class CsvRecorder:
    """Streams every ``every``-th point to a CSV file, through a formatting process.

    The header is written here; the rows go in blocks of ``flush_rows`` as raw float64 to a
    :mod:`.csv_process` child, which formats them on another core (each value's shortest
    round-trip ``repr``) and appends them.  The file is complete up to the last block at any
    moment, and up to the last point once :meth:`finished` returns, however the run ends.
    Where no child can be started, the rows are formatted here.

    ``source``, a :class:`MemoryRecorder` of every point told of each point before this one,
    provides the rows instead of a copy of its own.
    """

    def __init__(self, path: Path, every: int = 1, flush_rows: int = 100,
                 source: MemoryRecorder | None = None):
        if source is not None and source.every != 1:
            raise ValueError("a CsvRecorder's source must record every point")
        self.path, self.every, self.flush_rows, self.source = Path(path), every, flush_rows, source
        self._file = None
        self._writer = None
        self._block = None
        self._rows = 0
        self._next = 0  # with a source: the step of the next row to send

    def started(self, columns, steps):
        self.path.parent.mkdir(parents=True, exist_ok=True)
        with open(self.path, "w", newline="", encoding="utf-8") as header:
            csv.writer(header).writerow(["time", *columns])
        if self.source is None:
            self._block = np.empty((self.flush_rows, len(columns) + 1))
        self._rows = self._next = 0
        try:
            self._writer = subprocess.Popen(
                [sys.executable, "-I", str(Path(__file__).with_name("csv_process.py")),
                 str(self.path), str(len(columns) + 1)],
                stdin=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True)
            _widen_pipe(self._writer.stdin)
        except OSError:
            self._writer = None
            self._file = open(self.path, "a", newline="", encoding="utf-8")

    def step_complete(self, step, time, values):
        if step % self.every:
            return
        if self.source is None:
            _fill_row(self._block[self._rows], time, values)
        self._rows += 1
        if self._rows == self.flush_rows:
            self._flush()

    def _flush(self):
        if self.source is None:
            rows = self._block[:self._rows]
        else:
            rows = self.source.table[self._next::self.every]
            self._next += len(rows) * self.every
        self._rows = 0
        if not len(rows):
            return
        if self._writer is not None:
            self._writer.stdin.write(rows.tobytes())
            self._writer.stdin.flush()
        else:
            self._file.write(format_rows(rows.ravel().tolist(), rows.shape[1]))
            self._file.flush()

    def finished(self, status):
        """Write the last rows and wait for the writing process.

        Raises
        ------
        OSError
            If the writing process failed (with its message).
        """
        if self._writer is None and self._file is None:
            return
        try:
            self._flush()
        finally:
            if self._writer is not None:
                writer, self._writer = self._writer, None
                try:
                    writer.stdin.close()
                except BrokenPipeError:
                    pass
                error = writer.stderr.read().decode("utf-8", "replace").strip()
                if writer.wait() != 0:
                    raise OSError(f"writing {self.path} failed: {error}")
            else:
                self._file.close()
                self._file = None


def _widen_pipe(stream, size: int = 1 << 20):
    """Let the pipe hold up to ``size`` bytes (Linux; where refused, the default 64 kB)."""
    try:
        import fcntl
        fcntl.fcntl(stream.fileno(), getattr(fcntl, "F_SETPIPE_SZ", 1031), size)
    except (ImportError, OSError):
        pass


class ProgressBar:
    """A tqdm bar on the terminal (on stderr), updated every ``every`` steps.

    ``live``, when given, returns a dict shown after the bar (the real-time pacer's lateness).
    """

    def __init__(self, description: str, every: int = 500, disable: bool | None = None,
                 live=None):
        self.description, self.every, self.disable, self.live = description, every, disable, live
        self._bar = None

    def started(self, columns, steps):
        self._bar = tqdm(total=steps, desc=self.description, unit="step", unit_scale=True,
                         leave=False, disable=self.disable)

    def step_complete(self, step, time, values):
        if step and step % self.every == 0:
            if self.live is not None:
                self._bar.set_postfix(self.live(), refresh=False)
            self._bar.update(self.every)

    def finished(self, status):
        self._bar.close()
