"""``cosim check`` itself: it fails an FMU that is broken, names the row, survives an FMU that
crashes or hangs, and classifies every row of an FMU it knows nothing about.

Every FMU here is a mutant of a built one, or a do-nothing FMU in C; the probes run in the
clean room (``--python``), so the bundled code of each FMU is what runs.  The conformance
suite (``tests/conformance``) runs the same checker on the FMUs as built.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import fmpy
import pytest

from flexible_robot_cosim.orchestrator.checking.isolation import child_environment, probes_root
from flexible_robot_cosim.orchestrator.packaging.fmu_build import bundled_package

from .mutants import cosim_check, model_class, rewritten, with_entry_code, without_the_layer

PROJECT_NAMES = ("flexible_robot_cosim", "fmus", "orchestrator")


def _with_do_step(fmu: Path, destination: Path, body: str) -> Path:
    """``fmu`` (FMI 2.0) whose model class's do_step is replaced, in its entry module, by one
    whose body is ``body`` (``original`` is the do_step it replaces)."""
    model = model_class(fmu)
    return with_entry_code(fmu, destination, f"import math, os, signal, time\n"
                           f"original = globals().setdefault('original', {model}.do_step)\n"
                           f"def _mutant_do_step(self, current_time, step_size):\n"
                           f"    {body}\n"
                           f"{model}.do_step = _mutant_do_step")


def test_the_probes_run_where_nothing_of_the_project_is_importable(clean_room, tmp_path):
    """The probe processes' sys.path in the clean room: fmu_probes and nothing else that
    could stand in for an FMU's bundled code, or for the checker itself."""
    names = (*PROJECT_NAMES, "runner", "isolation", "static")
    probe = ("import importlib.util, json; print(json.dumps([n for n in %r "
             "if importlib.util.find_spec(n)] + [importlib.util.find_spec('fmu_probes') is None]))"
             % (names,))
    done = subprocess.run([str(clean_room.python), "-c", probe], capture_output=True, text=True,
                          env=child_environment(tmp_path / "journal", probes_root(tmp_path)),
                          cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout) == [False]


def test_a_conforming_fmu_passes_with_exit_0_and_every_row_in_the_table(built_fmus, clean_room,
                                                                         tmp_path):
    code, rows, output = cosim_check([built_fmus["SquareTrajectory"]], clean_room, tmp_path,
                                     "--sequences", "10", "--seed", "3")
    assert code == 0, output
    assert {row["verdict"] for row in rows.values()} <= {"holds", "n/a"}
    assert "every row holds" in output and "| fixed parameters after initialisation" in output
    assert rows["sequences"]["data"]["sequences"] >= 10


def test_an_fmu_missing_a_bundled_module_fails_naming_the_rows(built_fmus, clean_room, tmp_path):
    fmu = built_fmus["FlexibleRobot"]
    module = f"resources/{bundled_package(fmu)}/flexible_robot/mode_shape.py"
    broken = rewritten(fmu, tmp_path / "FlexibleRobot.fmu",
                        lambda name, data: None if name == module else data)
    code, rows, output = cosim_check([broken], clean_room, tmp_path, "--sequences", "5")
    assert code == 1, output
    assert rows["life_cycle"]["verdict"] == "fails"
    assert "Failed to instantiate" in rows["life_cycle"]["detail"], rows["life_cycle"]
    assert "| life cycle: instantiate, initialise, step, terminate, free | **fails** |" in output
    assert rows["fmpy_validation"]["verdict"] == "holds"  # the description is still fine


def test_an_output_declared_fixed_fails_the_static_checks(built_fmus, clean_room, tmp_path):
    """variability="fixed" on an output is not FMI 2.0: fmu-manipulation-toolbox says so."""
    def fix_an_output(name, data):
        if name != "modelDescription.xml":
            return data
        assert b'causality="output" variability="continuous"' in data
        return data.replace(b'causality="output" variability="continuous"',
                            b'causality="output" variability="fixed"', 1)

    broken = rewritten(built_fmus["SquareTrajectory"], tmp_path / "SquareTrajectory.fmu",
                        fix_an_output)
    code, rows, output = cosim_check([broken], clean_room, tmp_path, "--sequences", "0")
    assert code == 1, output
    assert rows["fmu_manipulation_toolbox"]["verdict"] == "fails", rows["fmu_manipulation_toolbox"]
    assert "| fmu-manipulation-toolbox's checker | **fails** |" in output


def test_a_slave_that_raises_in_do_step_fails_the_life_cycle(built_fmus, clean_room, tmp_path):
    """pythonfmu turns the exception into fmi2Fatal: the life cycle fails naming it."""
    broken = _with_do_step(built_fmus["SquareTrajectory"], tmp_path / "SquareTrajectory.fmu",
                           "raise RuntimeError('mutant')")
    code, rows, output = cosim_check([broken], clean_room, tmp_path, "--sequences", "0",
                                     "--only", "life_cycle", "--only", "reset")
    assert code == 1, output
    assert set(rows) == {"life_cycle", "reset"}
    for row in rows.values():
        assert row["verdict"] == "fails" and "fmi2DoStep" in row["detail"], row


@pytest.mark.slow
def test_a_crash_in_a_call_sequence_is_a_row_with_its_minimal_sequence(built_fmus, clean_room,
                                                                         tmp_path):
    """A do_step that kills its process on a NaN step: the sequences row says SIGSEGV in
    fmi2DoStep, and the sequence read back from the journal shrinks, by replays, to the one
    call that does it; the other rows are unharmed."""
    broken = _with_do_step(built_fmus["SquareTrajectory"], tmp_path / "SquareTrajectory.fmu",
                           "os.kill(os.getpid(), signal.SIGSEGV) if math.isnan(step_size) "
                           "else None; return original(self, current_time, step_size)")
    code, rows, output = cosim_check([broken], clean_room, tmp_path, "--sequences", "200",
                                     "--only", "sequences", "--only", "life_cycle")
    assert code == 1, output
    assert rows["life_cycle"]["verdict"] == "holds"
    row = rows["sequences"]
    assert row["verdict"] == "crashed" and row["detail"].startswith("SIGSEGV in fmi2DoStep"), row
    [call] = row["data"]["sequence"]
    assert call["f"] == "doStep" and call["h"] == "nan", call  # JSON has no NaN: a string


@pytest.mark.slow
def test_a_hang_is_a_row_naming_the_call(built_fmus, clean_room, tmp_path):
    broken = _with_do_step(built_fmus["SquareTrajectory"], tmp_path / "SquareTrajectory.fmu",
                           "time.sleep(3600) if math.isnan(step_size) else None; "
                           "return original(self, current_time, step_size)")
    code, rows, output = cosim_check([broken], clean_room, tmp_path, "--only",
                                     "step_arguments", "--timeout", "5")
    assert code == 1, output
    row = rows["step_arguments"]
    assert row["verdict"] == "hung", row
    assert row["detail"].startswith("no answer in 5 s in fmi2DoStep"), row


@pytest.mark.skipif(shutil.which("gcc") is None, reason="needs gcc")
def test_an_fmu_in_c_that_refuses_nothing_is_checked_row_by_row(built_fmus, clean_room, tmp_path):
    """benchmarks/native_null_fmu.c under the plant's model description: it accepts every
    misuse and logs nothing.  The checker completes and classifies every row."""
    fmu = built_fmus["FlexibleRobot"]
    headers = Path(fmpy.__file__).parent / "c-code"
    source = Path(__file__).parents[2] / "benchmarks" / "native_null_fmu.c"
    binary = tmp_path / "FlexibleRobot.so"
    subprocess.run(["gcc", "-shared", "-fPIC", "-O2", f"-I{headers}", "-o", str(binary),
                    str(source)], check=True)
    null = tmp_path / "null" / "FlexibleRobot.fmu"
    null.parent.mkdir()
    with zipfile.ZipFile(fmu) as original, zipfile.ZipFile(null, "w") as target:
        target.writestr("modelDescription.xml", original.read("modelDescription.xml"))
        target.write(binary, "binaries/linux64/FlexibleRobot.so")
    code, rows, output = cosim_check([null], clean_room, tmp_path, "--sequences", "20")
    assert code == 1, output
    assert rows["life_cycle"]["verdict"] == "holds"
    assert rows["fixed_parameters"]["verdict"] == "fails"
    assert "accepted" in rows["fixed_parameters"]["detail"]
    assert rows["sequences"]["verdict"] == "fails"
    assert "logged nothing" in rows["sequences"]["detail"]
    assert all(row["verdict"] in ("holds", "n/a", "fails") for row in rows.values()), rows


HOSTING = ["concurrent_instantiation", "resource_forms", "awkward_folder", "unload_and_reload",
           "thread_churn"]


def test_the_rows_of_what_real_hosts_do_hold_on_ours_and_show_pythonfmus_binary_alone(
        built_fmus, clean_room, tmp_path):
    """Every resource form, a folder with a space and non-ASCII letters: pythonfmu's own
    binary crashes in fmi2Instantiate (it decodes only %20 and strips only "file://"); with
    our layer in front of it every row holds."""
    code, rows, out = cosim_check([built_fmus["FlexibleRobot"]], clean_room, tmp_path,
                                  *(f"--only={name}" for name in HOSTING))
    assert code == 0 and all(rows[name]["verdict"] == "holds" for name in HOSTING), out
    (tmp_path / "bare").mkdir()
    bare = without_the_layer(built_fmus["FlexibleRobot"], tmp_path / "bare" / "FlexibleRobot.fmu")
    code, rows, out = cosim_check([bare], clean_room, tmp_path / "bare",
                                  "--only=resource_forms", "--only=awkward_folder")
    assert code == 1, out
    assert rows["resource_forms"]["verdict"] == "crashed", rows["resource_forms"]
    assert "fmi2Instantiate" in rows["resource_forms"]["detail"]
    assert rows["awkward_folder"]["verdict"] == "crashed", rows["awkward_folder"]


def _probes_of(checker: int) -> list[int]:
    """The processes started by the checker ``checker`` (their environment names it)."""
    found = []
    for environ in Path("/proc").glob("[0-9]*/environ"):
        try:
            if f"FMU_CHECK_PARENT={checker}\0".encode() in environ.read_bytes():
                found.append(int(environ.parent.name))
        except OSError:  # ended meanwhile, or not ours to read
            pass
    return found


@pytest.mark.parametrize("how", ["SIGTERM", "SIGKILL"])
def test_a_killed_checker_leaves_no_probe_running(built_fmus, clean_room, tmp_path, how):
    """A probe runs in a session of its own (a terminal's Ctrl-C does not reach it): it dies
    with its checker however the checker ends (before: a probe kept a core busy for 100
    minutes after an interrupted run)."""
    import signal
    import time
    checker = subprocess.Popen([sys.executable, "-m", "flexible_robot_cosim.orchestrator", "check",
                                str(built_fmus["SquareTrajectory"]), "--python",
                                str(clean_room.python), "--sequences", "100000", "--only",
                                "sequences"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 60
        while not _probes_of(checker.pid) and time.monotonic() < deadline:
            time.sleep(0.1)
        probes = _probes_of(checker.pid)
        assert probes, "no probe started"
        checker.send_signal(getattr(signal, how))
        checker.wait(timeout=30)
        deadline = time.monotonic() + 10
        while _probes_of(checker.pid) and time.monotonic() < deadline:
            time.sleep(0.1)
        assert not _probes_of(checker.pid), f"probes {_probes_of(checker.pid)} outlived the checker"
    finally:
        if checker.poll() is None:
            checker.kill()
