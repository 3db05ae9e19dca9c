"""The process that turns a run's recorded points into the rows of ``results.csv``.

Formatting a float with its shortest round-trip ``repr`` takes about 0.5 µs; a 42 s run at
1 ms writes 1.6 million of them, 15 % of its stepping time.  So :class:`.observers.CsvRecorder`
sends the points as raw float64 blocks through a pipe to this process, which formats them on
another core (and, when a run ends however it ends, writes what it received).  It uses the
standard library only and runs isolated (``python -I``):

    python -I csv_process.py RESULTS_CSV COLUMNS

reads rows of COLUMNS float64 values from stdin until it closes and appends each as a line
(values ``repr``-formatted, comma-separated) to RESULTS_CSV, flushing after every read.
"""

from __future__ import annotations

from array import array
import sys

#: Bytes read (and lines flushed) at a time: 1000 rows of 40 columns.
_CHUNK = 1000 * 40 * 8


def format_rows(values: list, columns: int) -> str:
    """``values`` (a flat list, whole rows) as CSV lines, each ending in a newline."""
    return "".join(",".join(map(repr, values[start:start + columns])) + "\n"
                   for start in range(0, len(values), columns))


def write_rows(source, target, columns: int):
    """Append every complete row of float64 read from the binary stream ``source`` to the
    text stream ``target``, until ``source`` ends."""
    row_bytes = columns * 8
    pending = b""
    while True:
        chunk = source.read1(_CHUNK) if hasattr(source, "read1") else source.read(_CHUNK)
        if not chunk:
            break
        pending += chunk
        whole = len(pending) - len(pending) % row_bytes
        if whole:
            values = array("d")
            values.frombytes(pending[:whole])
            target.write(format_rows(values.tolist(), columns))
            target.flush()
            pending = pending[whole:]


def main(argv=None) -> int:
    path, columns = (argv or sys.argv)[1:3]
    with open(path, "a", newline="", encoding="utf-8") as target:
        write_rows(sys.stdin.buffer, target, int(columns))
    return 0


if __name__ == "__main__":
    sys.exit(main())
