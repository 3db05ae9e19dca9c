"""A host that is not a Python program: a C importer, compiled here, runs the FMUs alone and
in the closed loop under exactly the environment the export README tells users to set."""

import csv
from pathlib import Path
import sys
import sysconfig

import fmpy
import numpy as np
import pytest

from flexible_robot_cosim.orchestrator.packaging.export import export, python_environment
from flexible_robot_cosim.orchestrator.master.scenario import run_scenario

from .c_host import run_host, single_config, system_config

#: Constant inputs of each FMU alone (the trajectory has none).
HELD = {"FlexibleRobot": {"tau1": 20.0, "tau2": -5.0},
        "Estimator": {"theta1_meas": -0.92, "theta2_meas": 0.29, "dtheta1_meas": 0.01,
                      "dtheta2_meas": -0.02, "tau1": 3.0, "tau2": -1.0},
        "FuzzyController": {"x_ref": 6.3, "y_ref": -6.2, "vx_ref": 0.01, "vy_ref": 0.2,
                            "theta1_hat": -0.93, "theta2_hat": 0.28, "dtheta1_hat": 0.01,
                            "dtheta2_hat": -0.01, "delta1": 0.3, "delta2": -0.2},
        "SquareTrajectory": {}}
START = {"FuzzyController": {"fls": True, "lqg": True}}


@pytest.fixture
def host(c_hosts):
    return c_hosts[2]


def _table(stdout):
    return np.array([[float(v) for v in line.split(",")] for line in stdout.splitlines()])


@pytest.mark.parametrize("version", [2, 3], ids=["fmi2", "fmi3"])
@pytest.mark.parametrize("model", sorted(HELD))
def test_each_fmu_alone_in_the_c_host_equals_fmpy(c_hosts, fmus_by_version, tmp_path, model,
                                                  version):
    fmu = fmus_by_version[version][model]
    config, outputs = single_config(fmu, tmp_path, START.get(model, {}), HELD[model], 500)
    result = run_host(c_hosts[version], config)
    assert result.returncode == 0, result.stderr
    ours = _table(result.stdout)
    reference = fmpy.simulate_fmu(str(fmu), stop_time=0.5, step_size=1e-3, output_interval=1e-3,
                                  start_values={**START.get(model, {}), **HELD[model]})
    expected = np.column_stack([reference[name] for name in outputs])
    assert ours.shape == (501, 1 + len(outputs))
    np.testing.assert_allclose(ours[:, 1:], expected, rtol=1e-12, atol=1e-14)


@pytest.mark.parametrize("version", [2, 3], ids=["fmi2", "fmi3"])
def test_the_closed_loop_in_the_c_host_is_bit_identical_to_our_jacobi_master(
        c_hosts, ssp_package, ssp_package3, tmp_path, version):
    """The four FMUs, the SSD's connections and the baseline's parameters, Jacobi, 1 ms, 2 s:
    every output of every FMU equal to `cosim run baseline --algorithm jacobi --stop-time 2`
    (FMI 3.0: the same with `--fmi-version 3`)."""
    ssp_package = {2: ssp_package, 3: ssp_package3}[version]
    config, columns = system_config(ssp_package, "baseline", tmp_path, 2.0)
    result = run_host(c_hosts[version], config)
    assert result.returncode == 0, result.stderr
    ours = _table(result.stdout)
    assert ours.shape == (2001, 1 + len(columns))
    run_scenario(ssp_package, "baseline", tmp_path / "master", stop_time=2.0, algorithm="jacobi",
                 progress=False)
    with open(tmp_path / "master" / "baseline" / "results.csv", encoding="utf-8") as stream:
        rows = list(csv.DictReader(stream))
    compared = [name for name in columns if name in rows[0]]
    assert len(compared) >= 20, compared
    for name in compared:
        master = np.array([float(row[name]) for row in rows])
        np.testing.assert_array_equal(ours[:, 1 + columns.index(name)], master, err_msg=name)


#: What a user sees without each variable of the export README (its troubleshooting list):
#: (variable, value instead of the README's, FMU, text in the output or None for success).
WITHOUT = [
    ("LD_PRELOAD", None, "FlexibleRobot", "no Python in this process"),
    ("PYTHONPATH", None, "Estimator", "No module named 'numpy'"),
    # This interpreter finds its prefix beside libpython (measured): PYTHONHOME unset works...
    ("PYTHONHOME", None, "FlexibleRobot", None),
    # ...and a wrong one stops the interpreter before any module loads.
    ("PYTHONHOME", "/nonexistent", "FlexibleRobot", "No module named 'encodings'"),
]


def _home_of_the_standard_library_only(folder: Path) -> Path:
    """A ``PYTHONHOME`` with this interpreter's standard library and an empty site-packages.

    Without ``PYTHONPATH`` the embedded interpreter still sees its home's own site-packages,
    which may hold numpy (this machine's does): this home shows what a user whose
    interpreter lacks the FMUs' packages sees.
    """
    stdlib = Path(sysconfig.get_paths()["stdlib"])
    home = folder / "home"
    library = home / stdlib.relative_to(sys.base_prefix)
    library.mkdir(parents=True)
    for entry in stdlib.iterdir():
        if entry.name != "site-packages":
            (library / entry.name).symlink_to(entry)
    (library / "site-packages").mkdir()
    return home


@pytest.mark.parametrize("variable, value, model, message", WITHOUT,
                         ids=[f"{v}={x or 'unset'}" for v, x, _, _ in WITHOUT])
def test_without_each_variable_the_host_shows_what_the_readme_names(host, built_fmus, tmp_path,
                                                                     variable, value, model,
                                                                     message):
    config, _ = single_config(built_fmus[model], tmp_path, {}, {}, 2)
    environment = {k: v for k, v in python_environment().items() if k != variable}
    if value is not None:
        environment[variable] = value
    if variable == "PYTHONPATH":
        environment["PYTHONHOME"] = str(_home_of_the_standard_library_only(tmp_path))
    result = run_host(host, config, environment)
    if message is None:
        assert result.returncode == 0, result.stderr
    else:
        assert result.returncode != 0
        assert message in result.stdout + result.stderr, result.stderr[-2000:]


def test_the_export_readme_tells_what_the_host_does_and_what_each_failure_means(ssp_package,
                                                                                ssp_package3,
                                                                                tmp_path):
    export(ssp_package.parent.parent, tmp_path)
    readme = (tmp_path / "README.md").read_text(encoding="utf-8")
    for variable, value in python_environment().items():
        assert f"export {variable}={value}" in readme
    assert "Nothing beyond the FMI functions needs to be called" in readme
    for _, _, _, message in WITHOUT:
        if message is not None:
            assert message in readme, message
