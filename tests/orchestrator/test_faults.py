"""Faults and bad input (issue 7): one paragraph naming what and where, nothing lost or leaked."""

import json
import signal
import subprocess
import sys
import time
import zipfile

import pytest
from hypothesis import given, settings, strategies as st

from flexible_robot_cosim.orchestrator.cli import main
from flexible_robot_cosim.orchestrator.ssp_io.package import SOURCE_FOLDER, SSD_NAME, pack_ssp
from flexible_robot_cosim.orchestrator.master.standalone import parse_assignments
from flexible_robot_cosim.orchestrator.ssp_io.system_structure import (
    SystemStructureError, read_ssv)


def _run(package, out, *extra, stop="0.05"):
    return main(["run", "baseline", "--stop-time", stop, "--ssp", str(package), "--out", str(out),
                 *extra])


def test_an_unknown_scenario_lists_the_valid_ones(ssp_package, tmp_path, capsys):
    assert main(["run", "nope", "--ssp", str(ssp_package), "--out", str(tmp_path)]) == 2
    error = capsys.readouterr().err
    assert "unknown scenario 'nope'" in error and "fls-lqg-flaekf" in error and "pid" in error


@pytest.mark.parametrize("assignment, expected", [
    ("robot.Ks=1", "'robot.Ks' is not <instance>.<parameter>"),
    ("controller.Kss=1", "controller: no parameter named 'Kss'; did you mean Ks"),
    ("estimator.mode=1.5", "estimator.mode = 1.5: expected an integer"),
    ("controller.fls=2", "controller.fls = 2: expected true or false"),
    ("plant.L1=0", "invalid parameter L1 = 0.0 must be finite and > 0"),
    ("plant.EI2=-1", "invalid parameter EI2 = -1.0 must be finite and > 0"),
    ("plant.sigma_w=-0.5", "invalid parameter sigma_w = -0.5 must be finite and >= 0"),
    ("plant.substeps=0", "invalid parameter substeps = 0 must be >= 1"),
    ("estimator.alpha_max=0.9", "invalid parameter alpha_max = 0.9 must be finite and >= 1"),
    ("controller.elbow=0", "invalid parameter elbow = 0 must be +1 or -1"),
])
def test_bad_overrides_are_refused_before_any_step(ssp_package, tmp_path, capsys, assignment,
                                                   expected):
    assert _run(ssp_package, tmp_path, "--set", assignment) == 2
    error = capsys.readouterr().err
    assert expected in error and "Traceback" not in error
    assert not (tmp_path / "baseline" / "results.csv").exists()


@pytest.mark.parametrize("options, expected", [
    (["--step", "0"], "step = 0.0 must be > 0"),
    (["--step", "0.005", "--stop-time", "0.012"], "does not divide"),
    (["--stop-time", "-1"], "must be after the start time"),
    (["--csv-every", "0"], "--csv-every 0: must be >= 1"),
])
def test_bad_experiments_are_refused(ssp_package, tmp_path, capsys, options, expected):
    assert main(["run", "baseline", "--ssp", str(ssp_package), "--out", str(tmp_path),
                 *options]) == 2
    assert expected in capsys.readouterr().err


@pytest.mark.parametrize("text, expected", [
    ("this is not XML", "cannot be read"),
    ('<?xml version="1.0"?>\n<ParameterSet xmlns="urn:wrong" version="1.0" name="x"/>',
     "not valid SSP 1.0: line 2"),
    ('<?xml version="1.0"?>\n<ssv:ParameterSet xmlns:ssv="http://ssp-standard.org/SSP1/'
     'SystemStructureParameterValues" version="1.0" name="x">\n<ssv:Parameters>\n'
     '<ssv:Parameter name="a"><ssv:Real value="fast"/></ssv:Parameter>\n</ssv:Parameters>\n'
     '</ssv:ParameterSet>', "not valid SSP 1.0: line 4"),
])
def test_a_malformed_parameter_set_names_file_and_line(tmp_path, text, expected):
    path = tmp_path / "hand-edited.ssv"
    path.write_text(text)
    with pytest.raises(SystemStructureError, match=expected) as raised:
        read_ssv(path)
    assert "hand-edited.ssv" in str(raised.value)


def _source_with(tmp_path, ssd_text):
    """A copy of the SSP sources (``ssp/``) with another SSD."""
    source = tmp_path / "source"
    (source / "scenarios").mkdir(parents=True)
    (source / SSD_NAME).write_text(ssd_text)
    for ssv in (SOURCE_FOLDER / "scenarios").glob("*.ssv"):
        (source / "scenarios" / ssv.name).write_text(ssv.read_text())
    return source


@pytest.mark.parametrize("old, new, expected", [
    ('endConnector="delta2"', 'endConnector="delta3"', "controller has no input 'delta3'"),
    ('startElement="plant" startConnector="delta1"',
     'startElement="plant" startConnector="tau1"', "plant has no output 'tau1'"),
])
def test_a_bad_connection_is_refused_naming_it(built_fmus, tmp_path, capsys, old, new, expected):
    text = (SOURCE_FOLDER / SSD_NAME).read_text()
    assert old in text
    source = _source_with(tmp_path, text.replace(old, new, 1))
    fmus = next(iter(built_fmus.values())).parent
    package = pack_ssp(fmus, tmp_path / "bad.ssp", source_folder=source)
    assert _run(package, tmp_path / "out") == 2
    assert expected in capsys.readouterr().err


def test_an_fmu_missing_from_the_package_is_named(ssp_package, tmp_path, capsys):
    broken = tmp_path / "missing.ssp"
    with zipfile.ZipFile(ssp_package) as source, zipfile.ZipFile(broken, "w") as target:
        for item in source.infolist():
            if item.filename != "resources/Estimator.fmu":
                target.writestr(item, source.read(item.filename))
    assert _run(broken, tmp_path / "out") == 2
    assert "component estimator: its FMU Estimator.fmu is missing from the SSP package" in \
        capsys.readouterr().err


def test_a_divergent_run_keeps_every_step_before_it(ssp_package, tmp_path, capsys):
    code = main(["run", "fls-lqg-ekf", "--stop-time", "5", "--ssp", str(ssp_package), "--out",
                 str(tmp_path), "--set", "controller.Ks=1e5"])
    assert code == 1
    error = capsys.readouterr().err
    assert "plant: fmi2DoStep at t = " in error and "the state diverged" in error
    metrics = json.loads((tmp_path / "fls-lqg-ekf" / "metrics.json").read_text())
    assert metrics["status"] == "diverged" and metrics["status_time"] < 5.0
    rows = (tmp_path / "fls-lqg-ekf" / "results.csv").read_text().splitlines()
    assert len(rows) == 1 + round(metrics["status_time"] / 1e-3) + 1  # header, t0 … t_fault


def test_sigint_stops_the_run_keeps_the_results_and_exits_130(ssp_package, tmp_path):
    out = tmp_path / "out"
    process = subprocess.Popen([sys.executable, "-m", "flexible_robot_cosim.orchestrator", "run", "baseline",
                                "--ssp", str(ssp_package), "--out", str(out)],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    csv = out / "baseline" / "results.csv"
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and (not csv.exists() or csv.stat().st_size < 200_000):
        time.sleep(0.1)
    process.send_signal(signal.SIGINT)
    _, stderr = process.communicate(timeout=120)
    assert process.returncode == 130, stderr
    assert "interrupted" in stderr and "Traceback" not in stderr
    metrics = json.loads((out / "baseline" / "metrics.json").read_text())
    assert metrics["status"] == "interrupted" and 0.0 < metrics["status_time"] < 42.0
    rows = csv.read_text().splitlines()
    assert len(rows) == 1 + round(metrics["status_time"] / 1e-3) + 1


def test_an_unwritable_output_is_refused_before_any_step(ssp_package, tmp_path, capsys):
    blocker = tmp_path / "a-file"
    blocker.write_text("")
    assert _run(ssp_package, blocker / "sub") == 2
    assert f"cannot write results to {blocker / 'sub' / 'baseline'}" in capsys.readouterr().err


def test_a_second_run_into_the_same_folder_needs_force(ssp_package, tmp_path, capsys):
    assert _run(ssp_package, tmp_path) == 0
    first = (tmp_path / "baseline" / "metrics.json").read_text()
    assert _run(ssp_package, tmp_path) == 2
    error = capsys.readouterr().err
    assert "already holds results" in error and "--force" in error
    assert (tmp_path / "baseline" / "metrics.json").read_text() == first
    assert _run(ssp_package, tmp_path, "--force", stop="0.02") == 0
    assert json.loads((tmp_path / "baseline" / "metrics.json").read_text())["simulated_time"] == 0.02


def test_an_internal_error_is_one_paragraph_and_debug_shows_the_traceback(ssp_package,
                                                                           monkeypatch, capsys):
    import flexible_robot_cosim.orchestrator.ssp_io.package as package

    def broken(package):
        raise KeyError("surprise")

    monkeypatch.setattr(package, "list_scenarios", broken)
    assert main(["list", "--ssp", str(ssp_package)]) == 1
    error = capsys.readouterr().err
    assert "internal error: KeyError: 'surprise'" in error and "Traceback" not in error
    assert main(["--debug", "list", "--ssp", str(ssp_package)]) == 1
    assert "Traceback" in capsys.readouterr().err


@settings(max_examples=300, deadline=None)
@given(st.lists(st.text(max_size=30), max_size=4))
def test_the_set_parser_raises_only_value_error(assignments):
    try:
        values = parse_assignments(assignments)
    except ValueError:
        return
    assert all(isinstance(v, (int, float, bool)) for v in values.values())


@settings(max_examples=150, deadline=None)
@given(st.one_of(st.text(max_size=200), st.builds(
    lambda name, value: ('<?xml version="1.0"?><ssv:ParameterSet xmlns:ssv="http://ssp-standard.org/'
                         'SSP1/SystemStructureParameterValues" version="1.0" name="s"><ssv:Parameters>'
                         f'<ssv:Parameter name="{name}"><ssv:Real value="{value}"/></ssv:Parameter>'
                         '</ssv:Parameters></ssv:ParameterSet>'),
    st.text(max_size=10), st.text(max_size=10))))
def test_the_ssv_reader_raises_only_its_documented_error(tmp_path_factory, text):
    path = tmp_path_factory.mktemp("ssv") / "fuzz.ssv"
    path.write_text(text, encoding="utf-8", errors="surrogatepass")
    try:
        name, _, parameters = read_ssv(path)
    except SystemStructureError:
        return
    assert name == "s" and all(isinstance(v, float) for v in parameters.values())
