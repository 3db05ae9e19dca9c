"""The FMI 3.0 twins through our master: the same algorithm, bit-identical numbers."""

import pytest

from flexible_robot_cosim.orchestrator.cli import main
from flexible_robot_cosim.orchestrator.master.scenario import run_scenario
from tests.long_forms import long_form, short_or_long


def _recorded(package, scenario, folder, stop_time, algorithm="gauss-seidel"):
    result = run_scenario(package, scenario, folder, stop_time=stop_time, algorithm=algorithm,
                          progress=False)
    assert result.metrics["status"] == "completed"
    return (folder / scenario / "results.csv").read_bytes()


@pytest.mark.parametrize("scenario, algorithm", [("lqg-flaekf", "gauss-seidel"),
                                                 ("pid", "jacobi")])
def test_one_second_through_fmi3_is_bit_identical_to_fmi2(ssp_package, ssp_package3, tmp_path,
                                                          scenario, algorithm):
    two = _recorded(ssp_package, scenario, tmp_path / "fmi2", 1.0, algorithm)
    three = _recorded(ssp_package3, scenario, tmp_path / "fmi3", 1.0, algorithm)
    assert two == three


@pytest.mark.slow
@long_form
@pytest.mark.parametrize("scenario", ["baseline", "fls-lqg-flaekf"])
def test_a_longer_run_through_fmi3_is_bit_identical_to_fmi2(ssp_package, ssp_package3, tmp_path,
                                                            scenario):
    """Every recorded variable, every step of 3 s (of the full 42 s in the long form)."""
    stop_time = short_or_long(3.0, None)
    assert (_recorded(ssp_package, scenario, tmp_path / "fmi2", stop_time)
            == _recorded(ssp_package3, scenario, tmp_path / "fmi3", stop_time))


def test_cosim_run_takes_the_fmi3_package_by_version(ssp_package3, tmp_path, capsys):
    build_dir = ssp_package3.parent.parent
    assert main(["run", "baseline", "--stop-time", "0.05", "--fmi-version", "3", "--build-dir",
                 str(build_dir), "--out", str(tmp_path)]) == 0
    assert "baseline         completed" in capsys.readouterr().out
    assert main(["list", "--fmi-version", "3", "--build-dir", str(build_dir)]) == 0
    assert "fls-lqg-flaekf" in capsys.readouterr().out


def test_a_refused_parameter_in_fmi3_is_bad_input_naming_it(ssp_package3, tmp_path, capsys):
    code = main(["run", "baseline", "--stop-time", "0.01", "--ssp", str(ssp_package3), "--out",
                 str(tmp_path), "--set", "plant.L1=0"])
    assert code == 2
    assert "plant: invalid parameter L1 = 0.0 must be finite and > 0" in capsys.readouterr().err


def test_simulate_and_describe_an_fmi3_fmu(built_fmus3, capsys):
    build_dir = built_fmus3["FlexibleRobot"].parent.parent
    assert main(["describe", "SquareTrajectory", "--fmi-version", "3", "--build-dir",
                 str(build_dir)]) == 0
    assert "| `time` | independent | continuous | Float64 |" in capsys.readouterr().out
    assert main(["simulate", "FlexibleRobot", "--fmi-version", "3", "--stop-time", "0.2",
                 "--build-dir", str(build_dir), "--set", "sigma_w=0", "--set",
                 "dtheta1_0=0.1"]) == 0
    assert "200 steps" in capsys.readouterr().out
    assert main(["simulate", "FlexibleRobot", "--fmi-version", "3", "--stop-time", "0.1",
                 "--build-dir", str(build_dir), "--set", "EI1=-5"]) == 1
    assert "invalid parameter EI1 = -5.0" in capsys.readouterr().err
