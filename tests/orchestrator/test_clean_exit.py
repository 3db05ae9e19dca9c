"""A Python process that ran FMUs through the master exits cleanly (a user's script of the API
ends with the interpreter's normal exit, unlike ``cosim``, which ends with ``os._exit``).

pythonfmu's and pythonfmu3's unload hook reads its interpreter guard after the C++ runtime has
freed it; now and then that aborts the process at exit (``corrupted double-linked list``, exit
-6: seen in the wheel test's API run).  valgrind shows the read every time, so the test runs
the master under valgrind: one FMU of each FMI version instantiated, initialised, freed, and
the interpreter left to exit normally.  Our FMUs' native layer drops the guard after each
instantiation (``layer.c``; the master's ``fmu_slave._drop_pythonfmu_guard`` does it for FMUs
of pythonfmu without it): with the layer's drop removed, valgrind reports the read in
``finalizePythonInterpreter``.
"""

import os
import shutil
import subprocess
import sys

import pytest

pytestmark = [pytest.mark.slow,
              pytest.mark.skipif(shutil.which("valgrind") is None,
                                 reason="needs valgrind (.ci/run installs it)")]

_LIFE_CYCLE = """
import sys
from flexible_robot_cosim.orchestrator.master.fmu_slave import FmuSlave
for path in sys.argv[1:]:
    slave = FmuSlave("trajectory", path)
    slave.instantiate()
    slave.setup(0.0)
    slave.enter_initialization()
    slave.exit_initialization()
    slave.close()
print("closed")
"""


def test_the_master_leaves_nothing_for_pythonfmus_unload_hook_to_read_after_free(
        built_fmus, built_fmus3):
    fmus = [built_fmus["SquareTrajectory"], built_fmus3["SquareTrajectory"]]
    done = subprocess.run(["valgrind", "--error-limit=no", "--undef-value-errors=no", sys.executable, "-c", _LIFE_CYCLE,
                           *map(str, fmus)], capture_output=True, text=True, timeout=600,
                          env={**os.environ, "PYTHONMALLOC": "malloc"})
    assert done.returncode == 0 and done.stdout == "closed\n", done.stderr[-3000:]
    assert "ERROR SUMMARY" in done.stderr  # valgrind ran the process
    assert ": finalizePythonInterpreter (in " not in done.stderr, done.stderr[-5000:]
