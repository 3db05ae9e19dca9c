"""The ``cosim`` command line: build, simulate, errors."""

import argparse
import re
import subprocess
import sys

import numpy as np
import pytest

from flexible_robot_cosim.orchestrator.cli import main, make_parser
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


def test_after_simulate_in_a_process_fmpy_still_logs_for_the_next_fmu(built_fmus, tmp_path):
    """``cosim simulate`` gives fmpy a logger of its own for one run; fmpy keeps it in one
    global of the process, which the next FMU instantiated with fmpy's defaults logs
    through. In a child process (a crash must not end the suite): a run of ``cosim
    simulate``, then an FMU whose initialisation logs (a refused parameter) in plain fmpy:
    fmpy prints the message, and nothing calls freed memory."""
    build_dir = built_fmus["FlexibleRobot"].parent.parent
    script = f"""
import gc
import fmpy
from flexible_robot_cosim.orchestrator.cli import main
assert main(["simulate", "FlexibleRobot", "--stop-time", "0.01", "--build-dir", {str(build_dir)!r},
             "--out", {str(tmp_path / "run.csv")!r}]) == 0
gc.collect()
try:
    fmpy.simulate_fmu({str(built_fmus["FlexibleRobot"])!r}, stop_time=0.01, step_size=1e-3,
                      debug_logging=True, start_values={{"L1": -1.0}})
except Exception as error:
    print("refused:", type(error).__name__)
"""
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 0, (done.returncode, done.stdout[-2000:], done.stderr[-2000:])
    assert "invalid parameter L1" in done.stdout and "refused:" in done.stdout, done.stdout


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


def _help_entries():
    """(command, option, its entry of ``cosim COMMAND --help`` on one line) of every option of
    ``cosim`` and of its subcommands that has a default to show."""
    parser = make_parser()
    commands = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    parsers = {"cosim": parser} | {f"cosim {name}": sub for name, sub in commands.choices.items()}
    for command, each in parsers.items():
        for action in each._actions:
            has_default = action.option_strings or action.nargs in ("?", "*")
            if not has_default or action.default is argparse.SUPPRESS or action.required:
                continue  # a required positional or option, -h, the subcommands
            formatter = each.formatter_class(prog=each.prog, width=1000)
            formatter.add_argument(action)
            yield command, action.dest, " ".join(formatter.format_help().split())


def test_help_shows_every_default_once_and_in_words():
    entries = list(_help_entries())
    assert {command for command, _, _ in entries} >= {"cosim", "cosim run", "cosim sweep"}
    wrong = [f"{command} {option}: {entry}" for command, option, entry in entries
             if len(re.findall(r"\(default\b|\bdefault:", entry)) != 1
             or entry.count("(default: ") != 1
             or "(default: None)" in entry or "(default: [])" in entry]
    assert not wrong, "\n".join(wrong)


def _modules_after(argv) -> set:
    """Top-level packages imported by ``cosim ARGV`` in a fresh interpreter."""
    script = ("import sys\nfrom flexible_robot_cosim.orchestrator.cli import main\n"
              "try:\n    main(sys.argv[1:])\nexcept SystemExit:\n    pass\n"
              "print(' '.join(sorted({m.split('.')[0] for m in sys.modules})))")
    done = subprocess.run([sys.executable, "-c", script, *argv], capture_output=True, text=True,
                          check=True)
    return set(done.stdout.split())


HEAVY = {"matplotlib", "scipy", "dask", "distributed", "skfuzzy", "tqdm", "pythonfmu"}


def test_help_list_and_describe_import_only_what_they_need(build_dir, ssp_package):
    assert not _modules_after(["--help"]) & (HEAVY | {"fmpy", "numpy", "lxml"})
    listed = _modules_after(["list", "--ssp", str(ssp_package)])
    assert "lxml" in listed and not listed & (HEAVY | {"fmpy", "numpy"})
    described = _modules_after(["describe", "Estimator", "--build-dir", str(build_dir)])
    assert "fmpy" in described and not described & HEAVY


@pytest.mark.parametrize("content, problem", [
    ({"SystemStructure.ssd": "<x/>"}, "SystemStructure.ssd: not valid SSP 1.0"),
    ({"a.ssv": "<x/>"}, "holds no SystemStructure.ssd"),
    (None, "cannot be read as an SSP package"),
    ("no scenario", "holds no scenario"),
])
def test_list_refuses_a_package_it_cannot_read(ssp_package, tmp_path, capsys, content, problem):
    import zipfile
    package = tmp_path / "bad.ssp"
    if content is None:
        package.write_text("not a zip", encoding="utf-8")
    elif content == "no scenario":
        with zipfile.ZipFile(ssp_package) as source, zipfile.ZipFile(package, "w") as target:
            for name in source.namelist():
                if not name.endswith(".ssv"):
                    target.writestr(name, source.read(name))
    else:
        with zipfile.ZipFile(package, "w") as target:
            for name, text in content.items():
                target.writestr(name, text)
    assert main(["list", "--ssp", str(package)]) == 2
    captured = capsys.readouterr()
    assert captured.out == "" and f"{package}: {problem}" in captured.err
