"""results.csv through its formatting process, and the reduction of time series for plots."""

from array import array
import csv
import io
import math
import subprocess
import sys
import time

import numpy as np
import pytest

from flexible_robot_cosim.orchestrator.reporting import csv_process, observers
from flexible_robot_cosim.orchestrator.reporting.observers import CsvRecorder, MemoryRecorder
from flexible_robot_cosim.orchestrator.reporting.plots import envelope

COLUMNS = ["a.x", "a.y", "b.z"]


def _points(count, seed=0):
    """Awkward floats (every magnitude, signed zeros, integers) as the slaves' outputs."""
    rng = np.random.default_rng(seed)
    values = rng.standard_normal((count, 3)) * 10.0 ** rng.integers(-300, 300, (count, 3))
    values[::7, 0] = -0.0
    values[::5, 2] = np.round(values[::5, 2] * 0) + 3.0
    return values


def _record(recorders, values, step=1e-3):
    for recorder in recorders:
        recorder.started(COLUMNS, len(values) - 1)
    for k, row in enumerate(values):
        for recorder in recorders:
            recorder.step_complete(k, k * step, [row[:2], row[2:]])
    for recorder in recorders:
        recorder.finished("completed")


def _expected_lines(values, every=1, step=1e-3):
    lines = ["time," + ",".join(COLUMNS)]
    for k in range(0, len(values), every):
        lines.append(",".join(repr(float(v)) for v in (k * step, *values[k])))
    return lines


@pytest.mark.parametrize("every", [1, 3])
@pytest.mark.parametrize("with_source", [False, True])
def test_the_csv_holds_every_value_exactly_through_the_writer_process(tmp_path, every,
                                                                      with_source):
    values = _points(1234)
    memory = MemoryRecorder()
    recorder = CsvRecorder(tmp_path / "r.csv", every=every, flush_rows=100,
                           source=memory if with_source else None)
    _record([memory, recorder], values)
    assert (tmp_path / "r.csv").read_text().splitlines() == _expected_lines(values, every)
    table = np.loadtxt(tmp_path / "r.csv", delimiter=",", skiprows=1)
    assert np.array_equal(table[:, 1:], values[::every])  # round trip: bit for bit


def test_without_a_writer_process_the_rows_are_the_same_bytes(tmp_path, monkeypatch):
    values = _points(321, seed=1)
    _record([CsvRecorder(tmp_path / "child.csv", flush_rows=50)], values)

    def refuse(*args, **kwargs):
        raise OSError("no processes here")

    monkeypatch.setattr(observers.subprocess, "Popen", refuse)
    _record([CsvRecorder(tmp_path / "here.csv", flush_rows=50)], values)
    assert (tmp_path / "here.csv").read_bytes() == (tmp_path / "child.csv").read_bytes()


def test_the_file_is_complete_up_to_the_last_block_while_the_run_goes_on(tmp_path):
    values = _points(250, seed=2)
    recorder = CsvRecorder(tmp_path / "r.csv", flush_rows=100)
    recorder.started(COLUMNS, len(values) - 1)
    for k in range(230):
        recorder.step_complete(k, k * 1e-3, [values[k][:2], values[k][2:]])
    deadline = 100
    while len((tmp_path / "r.csv").read_text().splitlines()) < 201 and deadline:
        deadline -= 1
        time.sleep(0.05)
    assert (tmp_path / "r.csv").read_text().splitlines() == _expected_lines(values[:200])
    recorder.finished("interrupted")
    assert (tmp_path / "r.csv").read_text().splitlines() == _expected_lines(values[:230])


def test_a_failing_writer_is_reported(tmp_path):
    recorder = CsvRecorder(tmp_path / "r.csv", flush_rows=10)
    recorder.started(COLUMNS, 100)
    (tmp_path / "r.csv").unlink()
    (tmp_path / "r.csv").mkdir()  # the child cannot append to a directory
    with pytest.raises(OSError, match="writing .*r.csv failed"):
        recorder.finished("completed")


def test_the_writer_script_is_the_csv_module_with_repr(tmp_path):
    values = _points(57, seed=3)
    script = csv_process.__file__
    path = tmp_path / "w.csv"
    path.write_text("", encoding="utf-8")
    raw = array("d", values.ravel().tolist()).tobytes()
    subprocess.run([sys.executable, "-I", script, str(path), "3"], input=raw[:-5], check=True)
    expected = io.StringIO()
    csv.writer(expected, lineterminator="\n").writerows(
        [[repr(float(v)) for v in row] for row in values[:-1]])  # the torn last row is dropped
    assert path.read_text() == expected.getvalue()


def test_the_envelope_keeps_each_buckets_extremes_and_ends():
    rng = np.random.default_rng(4)
    times = np.linspace(0.0, 42.0, 42_001)
    values = np.cumsum(rng.standard_normal(times.size))
    kept_time, kept = envelope(times, values, buckets=500)
    assert len(kept) <= 4 * 500 + 84 and np.all(np.diff(kept_time) >= 0)
    assert kept_time[0] == times[0] and kept_time[-1] == times[-1] and kept[-1] == values[-1]
    length = times.size // 500
    for bucket in range(500):
        run = values[bucket * length:(bucket + 1) * length]
        inside = kept[(kept_time >= times[bucket * length]) &
                      (kept_time <= times[(bucket + 1) * length - 1])]
        assert inside.min() == run.min() and inside.max() == run.max()
    assert set(map(float, kept)) <= set(map(float, values))
    short = np.arange(100.0)
    assert envelope(short, short, buckets=500)[1] is short
    assert not math.isnan(kept.sum())
