"""Self-contained FMUs on Windows, proved under Wine: the suite's self-contained build serves
Linux and Windows (``cosim build --self-contained``'s default); the Windows binaries (our
layer, cross-compiled with mingw-w64, in front of pythonfmu's DLL) start the bundled
embeddable CPython in a Windows C host that has no Python.

The host is the project's C host (``tests/hosts/fmi_host.c``) cross-compiled with
mingw-w64; it loads each FMU with ``LoadLibraryW`` and no flags, as the FMI Library does
(the FMU's folder is then not searched: the layer loads what it needs by full path), or as
the loader variants do.  Each module has a private ``WINEPREFIX`` in which no Windows Python
is installed.  The SquareTrajectory's arithmetic is IEEE's on both systems and no elementary
function is called, so its Windows outputs equal the Linux C host's bit for bit.  The closed
loop calls the Windows C library's and numpy's Windows builds' elementary functions (numpy
2.1.3 there, this interpreter's numpy on Linux), which round otherwise in the last bit; those
differences go round the loop, so it is compared to 1e-9 of each signal's scale, the
tolerance of the other engines' system runs (tests/README.md; measured 6.7e-14).
"""

from __future__ import annotations

import importlib.metadata
from pathlib import Path, PureWindowsPath
import shutil
import subprocess
import zipfile

import numpy as np
import pytest

from flexible_robot_cosim.orchestrator.packaging.self_contained.windows_runtime import (
    WindowsRuntime)

from tests.hosts.c_host import (RESOURCE_FORMS, Loaded, run_host, single_config,
                                system_config, wine_path)

from .conftest import MINGW, SSP_NAMES, UNDER_WINE
from .windows_python import make_windows_python

pytestmark = UNDER_WINE

VERSIONS = pytest.mark.parametrize("version", [2, 3], ids=["fmi2", "fmi3"])
FOLDERS = {2: "fmus", 3: "fmus3"}
WINDOWS = {2: "win64", 3: "x86_64-windows"}
#: A folder name as users have them: a space and letters outside ASCII.
AWKWARD = "a b/Ünïcødé ø"


@VERSIONS
def test_every_self_contained_fmu_carries_windows_binaries_and_runtime(self_contained, version):
    for model, fmu in self_contained[version].items():
        with zipfile.ZipFile(fmu) as archive:
            names = set(archive.namelist())
        platform = WINDOWS[version]
        assert {f"binaries/{platform}/{model}.dll", f"binaries/{platform}/{model}_pythonfmu.dll",
                f"binaries/{platform}/flexible_robot_rendezvous.dll",
                "resources/python-windows/python313.dll",
                "resources/python-windows/python313._pth"} <= names, model
        assert not any(n.startswith("binaries/darwin64/") for n in names), model
        assert fmu.stat().st_size <= 100e6, (model, fmu.stat().st_size)


@pytest.fixture(scope="module")
def square_on_linux(self_contained, c_hosts, tmp_path_factory):
    """The SquareTrajectory's rows in the Linux C host, by FMI version (10 steps)."""
    rows = {}
    for version in (2, 3):
        folder = tmp_path_factory.mktemp(f"square_linux{version}")
        config, _ = single_config(self_contained[version]["SquareTrajectory"], folder, {}, {}, 10)
        done = run_host(c_hosts[version], config, environment={})
        assert done.returncode == 0, done.stderr[-3000:]
        rows[version] = done.stdout.splitlines()
    return rows


LOADS = [(2, form, "plain") for form in RESOURCE_FORMS] + [
    (3, "path", "plain"), (2, "uri", "search"), (2, "uri", "dll-directory"),
    (3, "path", "dll-directory"), (2, "uri", "python-variables")]
#: The host's environment of each loader: FMI_HOST_LOADER (fmi_host.c), or a process whose
#: PYTHONHOME and PYTHONPATH name a folder without Python (the bundled one ignores them).
LOADERS = {"plain": {}, "search": {"FMI_HOST_LOADER": "search"},
           "dll-directory": {"FMI_HOST_LOADER": "dll-directory:C:\\windows"},
           "python-variables": {"PYTHONHOME": "C:\\windows", "PYTHONPATH": "C:\\windows"}}


@pytest.mark.parametrize("version, form, loader", LOADS, ids=["-".join(map(str, c)) for c in LOADS])
def test_in_a_folder_with_a_space_and_non_ascii_letters_every_resource_form_and_loader_works(
        self_contained, windows_hosts, wine, square_on_linux, tmp_path, version, form, loader):
    """The FMU unpacked under ``a b/Ünïcødé ø``; FMI 2.0's resource location in each form
    Windows importers send (FMI 3.0: the plain path); loaded with ``LoadLibraryW`` (plain),
    ``LoadLibraryExW`` with the default search directories only, or after
    ``SetDllDirectoryW`` to another folder, or with PYTHONHOME and PYTHONPATH set elsewhere:
    equal to the Linux C host's rows bit for bit, and the process's working folder, DLL
    directory and PATH after the instantiation as they were before the first load."""
    config, _ = single_config(self_contained[version]["SquareTrajectory"], tmp_path / AWKWARD,
                              {}, {}, 10, system="windows",
                              resource_form="uri" if form == "path" else form)
    done = wine(windows_hosts[version], wine_path(config),
                environment={**LOADERS[loader], "FMI_HOST_PROCESS_STATE": "1"})
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-3000:]
    assert done.stdout.splitlines() == square_on_linux[version]
    state = dict(line.split(": ", 1) for line in done.stderr.splitlines()
                 if line.startswith("process "))
    assert state.keys() == {"process before", "process after"}, done.stderr[-3000:]
    assert state["process after"] == state["process before"]


BROKEN = {  # what is removed: what the message names
    "resources/python-windows/python313.zip": "cannot start the bundled Python",
    "resources/python-windows/python313.dll": "cannot load the bundled Python library",
    "binaries/win64/SquareTrajectory_pythonfmu.dll": "cannot load pythonfmu's binary",
    "binaries/win64/flexible_robot_rendezvous.dll": "cannot load flexible_robot_rendezvous.dll",
    "resources/slavemodule.txt": "cannot read",
    "resources/_square_trajectory_*": "cannot import its model",  # the model's package
}


@pytest.mark.parametrize("removed", BROKEN, ids=[name.rsplit("/", 1)[1].rstrip("_*")
                                                for name in BROKEN])
def test_a_missing_dll_or_damaged_runtime_is_a_logged_failure_and_no_instance(
        self_contained, windows_hosts, wine, tmp_path, removed):
    """One file of the unpacked FMU removed: the layer names it through the logger, the
    instance is NULL, the host ends with its failed-call code (1), never a crash."""
    config, _ = single_config(self_contained[2]["SquareTrajectory"], tmp_path, {}, {}, 10,
                              system="windows")
    [unpacked] = (tmp_path / "unpacked").iterdir()
    [gone] = [path for path in unpacked.glob(removed) if not path.name.endswith("_entry.py")]
    shutil.rmtree(gone) if gone.is_dir() else gone.unlink()
    done = wine(windows_hosts[2], wine_path(config))
    assert done.returncode == 1, done.stdout[-2000:] + done.stderr[-3000:]
    assert f"SquareTrajectory (self-contained): {BROKEN[removed]}" in done.stderr, done.stderr
    assert gone.name.removesuffix("*") in done.stderr
    assert "Instantiate of alone failed" in done.stderr


def test_a_truncated_standard_library_is_a_logged_failure_not_an_abort(
        self_contained, windows_hosts, wine, tmp_path):
    """``python313.zip`` cut to half (present, so the file checks pass): the embeddable
    CPython's start would abort the process on it; the layer finds the zip's directory
    missing first, names the zip, and the instance is NULL."""
    config, _ = single_config(self_contained[2]["SquareTrajectory"], tmp_path, {}, {}, 10,
                              system="windows")
    [unpacked] = (tmp_path / "unpacked").iterdir()
    standard_library = unpacked / "resources" / "python-windows" / "python313.zip"
    data = standard_library.read_bytes()
    standard_library.write_bytes(data[:len(data) // 2])
    done = wine(windows_hosts[2], wine_path(config))
    assert done.returncode == 1, done.stdout[-2000:] + done.stderr[-3000:]
    assert "python313.zip is damaged (not a whole zip)" in done.stderr, done.stderr[-3000:]
    assert "Instantiate of alone failed" in done.stderr


def _table(stdout: str) -> np.ndarray:
    return np.array([[float(v) for v in row.split(",")] for row in stdout.splitlines()])


def assert_equal_to_the_method(theirs: np.ndarray, ours: np.ndarray, columns) -> None:
    """Every signal within 1e-9 of its scale (the module's documentation says why)."""
    assert theirs.shape == ours.shape
    scale = np.maximum(np.abs(ours).max(axis=0), 1e-300)
    worst = (np.abs(theirs - ours) / scale).max(axis=0)
    assert worst.max() <= 1e-9, dict(zip(["k", *columns], worst.tolist()))


@VERSIONS
def test_the_closed_loop_of_the_windows_binaries_under_wine_equals_the_linux_c_hosts(
        self_contained_dir, windows_hosts, c_hosts, wine, tmp_path, version):
    """fls-lqg-flaekf (every FMU at work), 0.5 s, all four FMUs' Windows binaries in one
    Windows C host, against the Linux C host on the same FMUs."""
    package = self_contained_dir / "ssp" / SSP_NAMES[version]
    config, _ = system_config(package, "fls-lqg-flaekf", tmp_path, 0.5, system="windows")
    windows = wine(windows_hosts[version], wine_path(config))
    assert windows.returncode == 0, windows.stderr[-3000:]
    config, columns = system_config(package, "fls-lqg-flaekf", tmp_path, 0.5)  # same files
    linux = run_host(c_hosts[version], config, environment={})
    assert linux.returncode == 0, linux.stderr[-3000:]
    theirs, ours = _table(windows.stdout), _table(linux.stdout)
    assert ours.shape == (501, len(columns) + 1)
    assert_equal_to_the_method(theirs, ours, columns)


def test_the_system_fmu_under_wine_equals_the_linux_c_hosts_run(
        self_contained_export, windows_hosts, c_hosts, wine, tmp_path):
    """fmucontainer's Windows container (``binaries/win64``) steps the four embedded FMUs'
    Windows binaries, which start the container's one Windows runtime: 0.2 s of the SSD's
    default parameters, against the same FMU in the Linux C host."""
    system = self_contained_export / "FlexibleRobotSystem.fmu"
    with zipfile.ZipFile(system) as archive:
        names = set(archive.namelist())
    assert {"binaries/win64/FlexibleRobotSystem.dll",
            "resources/python-windows/python313.dll"} <= names
    config, columns = single_config(system, tmp_path, {}, {}, 200, system="windows")
    windows = wine(windows_hosts[2], wine_path(config))
    assert windows.returncode == 0, windows.stderr[-3000:]
    config, _ = single_config(system, tmp_path, {}, {}, 200)  # the same files
    linux = run_host(c_hosts[2], config, environment={})
    assert linux.returncode == 0, linux.stderr[-3000:]
    assert_equal_to_the_method(_table(windows.stdout), _table(linux.stdout), columns)


@pytest.fixture(scope="module")
def libcosim_driver(tmp_path_factory):
    """``tests/hosts/libcosim_driver.c`` cross-compiled and linked against the ``cosimc.dll``
    of libcosimpy's win_amd64 wheel (of the version installed here; from PyPI into the
    Windows runtime's cache once), which lies beside it."""
    version = importlib.metadata.version("libcosimpy")
    wheel = WindowsRuntime.in_cache().download(
        f"libcosimpy {version}'s Windows wheel (cosimc.dll)",
        ["--platform", "win_amd64", "--only-binary", ":all:", f"libcosimpy=={version}"],
        f"libcosimpy-{version}-*win_amd64.whl")
    folder = tmp_path_factory.mktemp("libcosim")
    with zipfile.ZipFile(wheel) as archive:
        (folder / "cosimc.dll").write_bytes(archive.read("libcosimpy/libcosimc/cosimc.dll"))
    driver = folder / "libcosim_driver.exe"
    subprocess.run([MINGW, "-O2", "-Wall", "-Werror", "-o", str(driver),
                    str(Path(__file__).parents[1] / "hosts" / "libcosim_driver.c"),
                    str(folder / "cosimc.dll")], check=True, capture_output=True, text=True)
    return driver


def test_libcosim_on_windows_runs_the_self_contained_ssp_as_the_linux_c_host_does(
        self_contained_dir, libcosim_driver, c_hosts, wine, tmp_path):
    """libcosim's cosimc.dll (a native engine no one here wrote; FMI 2.0 only: it refuses
    FMI 3.0 FMUs) reads the FMI 2.0 self-contained SSP, unpacks it and steps the FMUs'
    Windows binaries with its Jacobi algorithm: 0.2 s of the SSD's default parameter set (the
    baseline), against the Linux C host (Jacobi too) on the same package, signal by signal."""
    package = self_contained_dir / "ssp" / SSP_NAMES[2]
    done = wine(libcosim_driver, wine_path(package), "0.2", "0.001")
    temporary = Path(wine.prefix) / "drive_c" / "users"
    for left in temporary.glob("*/Temp/libcosim_*"):  # its FMUs stay loaded: 550 MB a run
        shutil.rmtree(left, ignore_errors=True)
    assert done.returncode == 0, done.stderr[-3000:]
    header, *rows = done.stdout.splitlines()
    config, columns = system_config(package, "baseline", tmp_path, 0.2)
    linux = run_host(c_hosts[2], config, environment={})
    assert linux.returncode == 0, linux.stderr[-3000:]
    names = header.split(",")[1:]
    assert sorted(names) == sorted(columns)
    theirs = _table("\n".join(rows))
    order = [0] + [1 + names.index(c) for c in columns]
    assert_equal_to_the_method(theirs[:, order], _table(linux.stdout), columns)


MODELS = ("SquareTrajectory", "FlexibleRobot", "Estimator", "FuzzyController")
FMPY_STEPS = 100


@pytest.fixture
def fmpy_on_windows(self_contained, wine, tmp_path_factory):
    """FMPy in a Windows Python under Wine (:mod:`.windows_python`: numpy, no scipy), one
    process, on each co-simulation FMU of both versions unpacked: ``{(version, model):
    (FMPy's result, the folder the FMU is unpacked under)}``."""
    folder = tmp_path_factory.mktemp("fmpy_windows")
    (folder / "python").mkdir()
    python = make_windows_python(folder / "python", WindowsRuntime.in_cache())
    cases = [(version, model) for version in (2, 3) for model in MODELS]
    unpacked = {case: folder / f"fmi{case[0]}" / case[1] for case in cases}
    folders = [Loaded(self_contained[version][model], "alone",
                      unpacked[version, model] / "unpacked").folder for version, model in cases]
    (folder / "out").mkdir()
    done = wine(python, wine_path(python.with_name("script.py")), wine_path(folder / "out"),
                repr(FMPY_STEPS * 1e-3), "0.001", *map(wine_path, folders),
                environment={"PYTHONLEGACYWINDOWSSTDIO": "1"})  # Wine 8's console (FMI-NOTES)
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-3000:]
    assert "resources\\python-windows\\site-packages" in done.stdout.replace("/", "\\"), \
        done.stdout  # the controller's scipy: offered by its FMU to a host without one
    return {case: (np.load(folder / "out" / f"{i}.npy"), unpacked[case])
            for i, case in enumerate(cases)}


def test_fmpy_in_a_windows_python_under_wine_equals_the_linux_c_host(
        fmpy_on_windows, self_contained, c_hosts):
    """The host-Python path: the layer keeps the host's interpreter and numpy, and offers the
    FMU's bundled packages it lacks; each co-simulation FMU, FMI 2.0 and 3.0, 0.1 s at the
    start values, against the Linux C host on the same unpacked files (one test: FMPy ran
    them all in one Windows process, which one pytest worker makes)."""
    for (version, model), (result, folder) in fmpy_on_windows.items():
        config, outputs = single_config(self_contained[version][model], folder, {}, {},
                                        FMPY_STEPS)
        linux = run_host(c_hosts[version], config, environment={})
        assert linux.returncode == 0, (version, model, linux.stderr[-3000:])
        theirs = np.column_stack([np.arange(len(result))] + [result[name] for name in outputs])
        assert_equal_to_the_method(theirs, _table(linux.stdout),
                                   [f"fmi{version} {model}.{name}" for name in outputs])


@pytest.fixture(scope="module")
def windows_stress_host(tmp_path_factory):
    """``tests/hosts/stress_host.c`` (FMI 2.0) cross-compiled for Windows."""
    executable = tmp_path_factory.mktemp("windows_stress") / "stress2_host.exe"
    subprocess.run([MINGW, "-O2", "-Wall", "-Werror", "-DFMI_VERSION=2", "-static", "-o",
                    str(executable), str(Path(__file__).parents[1] / "hosts" / "stress_host.c"),
                    "-lpthread", "-lpsapi"], check=True, capture_output=True, text=True)
    return executable


def _stress_arguments(fmu: Path, folder: Path) -> list[str]:
    """The stress host's four arguments of ``fmu`` unpacked under ``folder``, Windows' way."""
    loaded = Loaded(fmu, "stress", folder)
    identifier = loaded.description.coSimulation.modelIdentifier
    resources = PureWindowsPath(wine_path(loaded.folder / "resources"))
    return [wine_path(loaded.folder / "binaries" / "win64" / f"{identifier}.dll"),
            loaded.description.guid, resources.as_uri(),
            ",".join(str(loaded.variables[name].valueReference) for name in loaded.outputs)]


def _stress_lines(done) -> dict:
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-3000:]
    return dict(line.split(": ", 1) for line in done.stdout.splitlines())


def test_four_fmus_first_instantiated_at_once_in_threads_equal_their_runs_one_by_one(
        self_contained, windows_stress_host, wine, tmp_path):
    """The rendezvous on Windows: the process's first instantiations of the four FMUs in four
    threads released together start one bundled interpreter, and each run equals its run
    one after another in the same host, bit for bit."""
    arguments = [a for model in MODELS
                 for a in _stress_arguments(self_contained[2][model], tmp_path)]
    apart = _stress_lines(wine(windows_stress_host, "apart", "20", "4", *arguments))
    together = _stress_lines(wine(windows_stress_host, "together", "20", "4", *arguments))
    assert "NULL" not in apart.values() and list(together.values()) == list(apart.values())


def test_thread_states_of_ended_threads_are_freed_on_windows(
        self_contained, windows_stress_host, wine, tmp_path):
    """2,000 short-lived threads, each one FMI call: the layer's thread states are freed at
    thread end (a fiber-local slot's callback), so the working set grows by at most 1 MB
    after the first tenth (a state kept per thread: about 1.4 kB each)."""
    arguments = _stress_arguments(self_contained[2]["SquareTrajectory"], tmp_path)
    done = wine(windows_stress_host, "churn", "2000", *arguments)
    resident = [int(value) for value in _stress_lines(done).values()]
    assert len(resident) == 10 and resident[-1] - resident[0] <= 1024, resident
