"""``cosim build`` in a process that has run FMUs: the FMUs it writes are whole.

pythonfmu and pythonfmu3 bundle a copy of themselves (without binaries) in each FMU's
``resources/``; running an FMU imports that copy, and a builder imported from it afterwards
wrote FMI 3.0 FMUs without any binary (seen in the suite after an FMI 3.0 run in the same
worker).  The check runs in a fresh process of its own, so that this one's modules stay as
they are.
"""

import json
import subprocess
import sys

_RUN_THEN_BUILD = """
import json, sys, zipfile
from pathlib import Path
from flexible_robot_cosim.orchestrator.master.fmu_slave import FmuSlave
from flexible_robot_cosim.orchestrator.packaging.fmu_build import FMU_SOURCES, build_fmu
out = {"ran_from": {}, "binaries": {}}
for version, path in ((2, sys.argv[1]), (3, sys.argv[2])):
    slave = FmuSlave("trajectory", path)
    slave.instantiate()
    slave.close()
    package = {2: "pythonfmu", 3: "pythonfmu3"}[version]
    out["ran_from"][version] = sys.modules[package].__file__
for version in (2, 3):
    built = build_fmu(FMU_SOURCES["SquareTrajectory"], Path(sys.argv[3]) / str(version),
                      fmi_version=version)
    with zipfile.ZipFile(built) as archive:
        out["binaries"][version] = sorted(n for n in archive.namelist()
                                          if n.startswith("binaries/"))
out["after"] = {version: sys.modules[package].__file__
                for version, package in ((2, "pythonfmu"), (3, "pythonfmu3"))}
print(json.dumps(out))
"""


def test_fmus_built_after_fmus_ran_in_the_process_carry_their_binaries(built_fmus, built_fmus3,
                                                                       tmp_path):
    done = subprocess.run([sys.executable, "-c", _RUN_THEN_BUILD,
                           str(built_fmus["SquareTrajectory"]),
                           str(built_fmus3["SquareTrajectory"]), str(tmp_path)],
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-3000:]
    out = json.loads(done.stdout.splitlines()[-1])
    for version in ("2", "3"):  # the run imported the FMU's own copy: the case to be handled
        assert "/resources/" in out["ran_from"][version], out["ran_from"]
        assert out["after"][version] == out["ran_from"][version]  # and it is there again
    for version, linux, windows in (("2", "linux64", "win64"),
                                    ("3", "x86_64-linux", "x86_64-windows")):
        # the native layer, pythonfmu's binary behind it, the rendezvous; pythonfmu's Windows one
        assert out["binaries"][version] == [
            f"binaries/{linux}/SquareTrajectory.so", f"binaries/{linux}/SquareTrajectory_pythonfmu.so",
            f"binaries/{linux}/flexible_robot_rendezvous.so",
            f"binaries/{windows}/SquareTrajectory.dll"], out["binaries"]
