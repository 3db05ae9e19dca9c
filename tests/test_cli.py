"""The ``cosim`` command line: build, simulate, errors."""

import subprocess
import sys

import numpy as np
import pytest

from flexible_robot_cosim.orchestrator.cli import main
from flexible_robot_cosim.orchestrator.master.standalone import parse_assignments


def test_parse_assignments_types_and_errors():
    assert parse_assignments(["a=1", "b=2.5", "c=true", " d = -1e-3 "]) == {
        "a": 1, "b": 2.5, "c": True, "d": -1e-3}
    assert isinstance(parse_assignments(["seed=3"])["seed"], int)
    with pytest.raises(ValueError, match="expected NAME=VALUE"):
        parse_assignments(["novalue"])
    with pytest.raises(ValueError, match="x='abc'"):
        parse_assignments(["x=abc"])


def test_build_writes_the_named_fmu(tmp_path, capsys):
    assert main(["build", "FlexibleRobot", "--build-dir", str(tmp_path)]) == 0
    assert (tmp_path / "fmus" / "FlexibleRobot.fmu").is_file()
    assert "built" in capsys.readouterr().out


def test_build_refuses_an_unknown_model(tmp_path, capsys):
    assert main(["build", "Nope", "--build-dir", str(tmp_path)]) == 2
    assert "unknown FMU Nope" in capsys.readouterr().err


def test_simulate_writes_results_and_prints_the_final_state(built_fmus, tmp_path, capsys):
    build_dir = built_fmus["FlexibleRobot"].parent.parent
    out = tmp_path / "run.csv"
    code = main(["simulate", "FlexibleRobot", "--stop-time", "0.2", "--build-dir", str(build_dir),
                 "--set", "sigma_w=0", "--set", "dtheta1_0=0.1", "--out", str(out)])
    assert code == 0
    printed = capsys.readouterr().out
    assert "200 steps" in printed and "theta1" in printed
    table = np.genfromtxt(out, delimiter=",", names=True)
    assert len(table) == 201
    # Free rotation at 0.1 rad/s for 0.2 s (no torque, no disturbance, rigid start).
    assert table["theta1"][-1] - table["theta1"][0] == pytest.approx(0.02, rel=0.05)


def test_simulate_reports_the_fmus_own_error_messages(built_fmus, capsys):
    build_dir = built_fmus["FlexibleRobot"].parent.parent
    code = main(["simulate", "FlexibleRobot", "--stop-time", "0.1", "--build-dir", str(build_dir),
                 "--set", "EI1=-5"])
    assert code == 1
    error = capsys.readouterr().err
    assert "invalid parameter EI1 = -5.0" in error and "discarded" in error


def test_simulate_refuses_an_unknown_variable(built_fmus, capsys):
    build_dir = built_fmus["FlexibleRobot"].parent.parent
    assert main(["simulate", "FlexibleRobot", "--build-dir", str(build_dir),
                 "--set", "EI3=1"]) == 2
    assert "no variable named EI3" in capsys.readouterr().err


def test_help_lists_options_with_defaults():
    result = subprocess.run([sys.executable, "-m", "flexible_robot_cosim.orchestrator", "simulate", "--help"],
                            capture_output=True, text=True, check=True)
    assert "--stop-time" in result.stdout and "default: 10.0" in result.stdout
