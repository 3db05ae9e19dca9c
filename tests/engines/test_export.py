"""``cosim export``: the folder runs in libcosim from another working directory."""

import subprocess
import sys
import textwrap

import pytest

from flexible_robot_cosim.orchestrator.cli import main

pytest.importorskip("libcosimpy", reason="libcosimpy is not installed")

RUN_IN_LIBCOSIM = textwrap.dedent("""
    import sys
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver
    log_output_level(CosimLogLevel.ERROR)
    execution = CosimExecution.from_ssp_file(sys.argv[1], step_size=1_000_000)
    observer = CosimObserver.create_last_value()
    execution.add_observer(observer)
    plant = execution.slave_index_from_instance_name("plant")
    refs = {v.name.decode(): v.reference for v in execution.slave_variables(plant)}
    assert execution.simulate_until(200_000_000)
    print(*observer.last_real_values(plant, [refs["x_tip"], refs["y_tip"]]))
""")


def test_export_writes_everything_and_runs_in_libcosim_elsewhere(ssp_package, ssp_package3,
                                                                  tmp_path, capsys):
    build_dir = ssp_package.parent.parent
    destination = tmp_path / "export"
    assert main(["export", str(destination), "--build-dir", str(build_dir)]) == 0
    names = {p.relative_to(destination).as_posix() for p in destination.rglob("*") if p.is_file()}
    assert {"README.md", "FlexibleRobot.ssp", "fmus/Estimator.fmu", "scenarios/pid.ssv",
            "FlexibleRobot-fmi3.ssp", "fmus3/Estimator.fmu", "FlexibleRobotSystem.fmu"} <= names
    readme = (destination / "README.md").read_text()
    for needle in ("LD_PRELOAD", "PYTHONHOME", "PYTHONPATH", "pythonfmu deploy", "'scipy>=1.10'"):
        assert needle in readme
    # libcosim cannot load FMI 3.0 (libcosimpy 0.0.6): the README must not promise it.
    libcosim_row = next(line for line in readme.splitlines() if line.startswith("| libcosim"))
    fmi2_cell, fmi3_cell = libcosim_row.split("|")[2:4]
    assert fmi2_cell.strip().startswith("yes") and fmi3_cell.strip().startswith("no")
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    run = subprocess.run([sys.executable, "-c", RUN_IN_LIBCOSIM,
                          str(destination / "FlexibleRobot.ssp")],
                         cwd=elsewhere, capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr[-2000:]
    x, y = map(float, run.stdout.split()[-2:])
    assert abs(x - 6.3) < 0.1 and abs(y + 6.3) < 0.1  # near the start corner after 0.2 s


def test_export_of_one_version_holds_only_it(ssp_package3, tmp_path):
    destination = tmp_path / "export3"
    assert main(["export", str(destination), "--fmi-version", "3", "--build-dir",
                 str(ssp_package3.parent.parent)]) == 0
    assert (destination / "FlexibleRobot-fmi3.ssp").is_file()
    assert not (destination / "FlexibleRobot.ssp").exists() and not (destination / "fmus").exists()
    assert "(This folder holds FMI 3.0.)" in (destination / "README.md").read_text()


def test_export_refuses_before_the_build(tmp_path, capsys):
    assert main(["export", str(tmp_path / "out"), "--build-dir", str(tmp_path / "nothing")]) == 2
    assert "run 'cosim build' first" in capsys.readouterr().err
