"""A long-lived process stays clean: 20 runs in one worker (benchmarks/soak.py has 1,000).

Whatever a run leaves behind (a ``sys.path`` entry, a module, a file descriptor, a thread, a
temporary folder) shows as a difference between run 10 and run 20."""

import json
from pathlib import Path
import subprocess
import sys

import pytest

SOAK = Path(__file__).parents[2] / "benchmarks" / "soak.py"


@pytest.mark.slow
def test_twenty_runs_leave_no_trace_in_the_worker(ssp_package):
    done = subprocess.run([sys.executable, str(SOAK), "--runs", "20", "--ssp", str(ssp_package),
                           "--json"], capture_output=True, text=True, check=True, timeout=600)
    found = {int(k): v for k, v in json.loads(done.stdout).items()}
    assert sorted(found) == [1, 10, 20]
    tenth, last = found[10], found[20]
    for measure in ("sys_path", "sys_modules", "file_descriptors", "threads", "temp_entries"):
        assert last[measure] == tenth[measure], measure
    assert tenth["sys_path"] == found[1]["sys_path"]  # not even the first run leaves an entry
    assert tenth["temp_entries"] == 4  # one folder per FMU, reused by every run
    assert last["rss_mb"] <= 1.10 * tenth["rss_mb"]
