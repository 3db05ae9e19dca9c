"""The project as a user installs it: a wheel (not editable) in a fresh venv, used from
another directory."""

import json
from pathlib import Path
import shutil
import subprocess
import sys
import zipfile

import pytest

from tests.clean_room_venv import clean_environment, make_venv

ROOT = Path(__file__).resolve().parents[2]
NAMESPACE = "flexible_robot_cosim"


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    """The wheel built from a copy of the checkout (so no build/ lands in the work tree)."""
    folder = tmp_path_factory.mktemp("wheel")
    source = folder / "source"
    shutil.copytree(ROOT, source, ignore=shutil.ignore_patterns(
        ".git", ".venv", "build", "results", "sweep", "__pycache__", "*.egg-info", ".pytest_cache",
        ".hypothesis"))
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--quiet", "--no-deps", "-w",
                    str(folder / "dist"), str(source)], check=True, env=clean_environment(),
                   capture_output=True)
    wheel, = (folder / "dist").glob("*.whl")
    return wheel


def test_the_wheel_holds_one_namespace_with_every_module_and_the_data(wheel):
    with zipfile.ZipFile(wheel) as archive:
        names = archive.namelist()
    tops = {name.split("/")[0] for name in names}
    assert tops == {NAMESPACE, next(t for t in tops if t.endswith(".dist-info"))}
    expected = {f"{NAMESPACE}/{path.relative_to(ROOT)}" for top in ("orchestrator", "fmus", "ssp")
                for path in (ROOT / top).rglob("*")
                if path.is_file() and "__pycache__" not in path.parts}
    expected.add(f"{NAMESPACE}/__init__.py")  # the Python API
    assert expected <= set(names), sorted(expected - set(names))


@pytest.mark.slow
def test_the_installed_wheel_builds_lists_and_runs_from_another_directory(wheel, tmp_path,
                                                                          ssp_package):
    venv = tmp_path / "venv"
    make_venv(venv, [wheel])
    work = tmp_path / "elsewhere"
    work.mkdir()

    def cosim(*args):
        result = subprocess.run([str(venv / "bin" / "cosim"), *args], cwd=work,
                                env=clean_environment(), capture_output=True, text=True)
        assert result.returncode == 0, f"cosim {' '.join(args)}:\n{result.stdout}\n{result.stderr}"
        return result.stdout

    assert "packed" in cosim("build", "--build-dir", "out")
    assert (work / "out" / "ssp" / "FlexibleRobot.ssp").is_file()
    listed = cosim("list", "--build-dir", "out")
    assert {line.split()[0] for line in listed.splitlines()} == {
        "baseline", "lqg-ekf", "lqg-flaekf", "fls-lqg-ekf", "fls-lqg-flaekf", "pid"}
    cosim("run", "baseline", "--stop-time", "1", "--build-dir", "out", "--out", "results")
    metrics = json.loads((work / "results" / "baseline" / "metrics.json").read_text())
    assert metrics["status"] == "completed" and metrics["simulated_time"] == 1.0
    # The same run from the checkout's own build gives the same numbers, bit for bit.
    here = subprocess.run([sys.executable, "-m", "flexible_robot_cosim.orchestrator", "run",
                           "baseline", "--stop-time", "1", "--ssp", str(ssp_package), "--out",
                           str(tmp_path / "here")], capture_output=True, text=True)
    assert here.returncode == 0, here.stderr
    assert ((work / "results" / "baseline" / "results.csv").read_bytes()
            == (tmp_path / "here" / "baseline" / "results.csv").read_bytes())
    # The Python API from the wheel: the same run, the same numbers.
    api = subprocess.run([str(venv / "bin" / "python"), "-c",
                          "import flexible_robot_cosim as cosim; "
                          "r = cosim.run('baseline', stop_time=1.0, build_dir='out'); "
                          "print(r.status, repr(r.metrics['rms_tracking_error']))"],
                         cwd=work, env=clean_environment(), capture_output=True, text=True)
    assert api.returncode == 0, api.stderr
    assert api.stdout.split() == ["completed", repr(metrics["rms_tracking_error"])]
    # cosim check from the wheel: its probes ship in the package, the checkout is not there.
    checked = cosim("check", "out/fmus3/SquareTrajectory.fmu", "--sequences", "5", "--json",
                    "check.json", "--only", "xml_schema", "--only", "fmu_state", "--only",
                    "sequences")
    assert "every row holds" in checked, checked
    rows = json.loads((work / "check.json").read_text())["rows"]
    assert {row["check"] for row in rows} >= {"xml_schema", "fmu_state", "sequences"}
