"""A lean FMU whose requirement is missing, in the native importers (issue 26, point 3): the
C host, and ecos through ecospy. fmpy's part is in test_self_contained.py (a venv holding fmpy
alone, so without scipy). No fmpy can run where numpy is missing, because fmpy requires
numpy. So numpy's absence is tested here, in the C host.

Each venv is a real ``python -m venv`` holding only what is named, and the fixture checks
that it lacks the module. This machine's Python has numpy and scipy in its own
site-packages, and PYTHONHOME puts that folder on ``sys.path`` after PYTHONPATH. So the C
host gets the export README's LD_PRELOAD, PYTHONPATH at the venv's site-packages, and as
PYTHONHOME that Python's home less its site-packages (symlinks to the rest). That is a
machine whose Python lacks the module.

What the importers do. The C host gets a NULL instance and exits 1, on both FMI versions,
with the FMU's log naming the module. ecos 0.7.2, the newest ecospy, does not look at what
``fmi2Instantiate`` or ``fmi3InstantiateCoSimulation`` returned: it passes the NULL instance
to the FMU at ``init`` and dies of SIGSEGV. It gives the FMU a logger that drops every
message, so nothing names the module. Through ``proxyfmu``, ecos dies too, in the thread
that waits for the proxy process, once that process has exited 1. Those tests pin these
crashes, so that they fail when ecos changes.
"""

from __future__ import annotations

import ctypes.util
from importlib.metadata import requires, version
import importlib.util
import json
from pathlib import Path
import shutil
import signal
import subprocess
import sys
import sysconfig
import uuid

import pytest

from flexible_robot_cosim.orchestrator.packaging.export import python_environment
from tests.clean_room_venv import clean_environment, make_venv
from tests.hosts.c_host import run_host, single_config
from tests.hosts.test_c_host import HELD, START
from tests.shared_artefacts import artefact, made_once

VERSIONS = pytest.mark.parametrize("version", [2, 3], ids=["fmi2", "fmi3"])
#: A missing module and a lean FMU that needs it (resources/requirements.txt).
MISSING = pytest.mark.parametrize("missing, model", [("scipy", "FuzzyController"),
                                                     ("numpy", "Estimator")],
                                  ids=["scipy", "numpy"])
#: Seconds after which an ecospy process counts as hung (``run_host`` allows the C host 600).
TIMEOUT = 120

HAS_ECOSPY = importlib.util.find_spec("ecospy") is not None
needs_cc = pytest.mark.skipif(not (shutil.which("gcc") or shutil.which("cc")),
                              reason="the C host needs gcc (.ci/run installs it)")
needs_ecospy = pytest.mark.skipif(
    ctypes.util.find_library("tbb") is None or not HAS_ECOSPY,
    reason="needs ecospy and Debian's libtbb12 (.ci/run installs it)")


def _site_packages(venv: Path) -> Path:
    return next((venv / "lib").glob("python3*/site-packages"))


def _venv(tmp_path_factory, name: str, packages: list[str], lacking: str) -> Path:
    """A fresh venv holding ``packages`` (from PyPI), made once per run, checked to lack
    ``lacking``."""
    venv = made_once(tmp_path_factory, name, lambda f: make_venv(f / "venv", packages)) / "venv"
    python = venv / "bin" / "python"
    lacks = subprocess.run([str(python), "-c", f"import {lacking}"], env=clean_environment(),
                           capture_output=True)
    assert lacks.returncode != 0, f"the venv has {lacking}"
    return venv


@artefact
def lacking_scipy(tmp_path_factory):
    """A venv with numpy and, where this process has it, ecospy, both at this process's
    versions. It has no scipy: ecospy requires nothing."""
    packages = [f"numpy=={version('numpy')}",
                *([f"ecospy=={version('ecospy')}"] if HAS_ECOSPY else [])]
    return _venv(tmp_path_factory, "lacking_scipy", packages, "scipy")


@artefact
def lacking_numpy(tmp_path_factory):
    """A bare venv: pip and nothing else."""
    return _venv(tmp_path_factory, "lacking_numpy", [], "numpy")


@pytest.fixture(scope="module")
def python_home(tmp_path_factory):
    """This machine's Python home without its site-packages: its standard library and
    extension modules, linked entry by entry."""
    home = tmp_path_factory.mktemp("python_home")
    stdlib = Path(sysconfig.get_path("stdlib"))
    linked = home / stdlib.relative_to(sys.base_prefix)
    linked.mkdir(parents=True)
    for entry in stdlib.iterdir():
        if entry.name != "site-packages":
            (linked / entry.name).symlink_to(entry)
    return home


def _native_environment(python_home: Path, venv: Path, lacking: str) -> dict:
    """A native host's three variables: the export README's LD_PRELOAD, PYTHONHOME at
    ``python_home`` and PYTHONPATH at ``venv``'s site-packages, checked to lack ``lacking``."""
    environment = {**python_environment(), "PYTHONHOME": str(python_home),
                   "PYTHONPATH": str(_site_packages(venv))}
    lacks = subprocess.run(["env", "-i", *(f"{k}={v}" for k, v in environment.items()),
                            sys._base_executable, "-c", f"import {lacking}"],
                           capture_output=True)
    assert lacks.returncode != 0, f"the host's Python has {lacking}"
    return environment


def test_fmpy_requires_numpy_so_only_a_native_host_can_lack_it():
    """``pip show fmpy`` lists numpy under Requires, so a venv with fmpy always has numpy.
    The C host's test below covers numpy's absence instead."""
    unconditional = [r for r in requires("fmpy") if ";" not in r]
    assert any(r.lower().startswith("numpy") for r in unconditional), unconditional


@needs_cc
@VERSIONS
@MISSING
def test_in_the_c_host_a_missing_requirement_is_logged_and_gives_no_instance_exit_1(
        c_hosts, python_home, fmus_by_version, tmp_path, request, missing, model, version):
    """The lean FMU is given the venv that lacks the module. The FMU logs the missing module
    and returns a NULL instance. The host reports the failed instantiation and exits 1: no
    signal, nothing stepped."""
    venv = request.getfixturevalue(f"lacking_{missing}")
    config, _ = single_config(fmus_by_version[version][model], tmp_path,
                              START.get(model, {}), HELD[model], 10)
    result = run_host(c_hosts[version], config, _native_environment(python_home, venv, missing))
    assert result.returncode == 1, (result.returncode, result.stderr[-3000:])
    assert f"No module named '{missing}'" in result.stderr, result.stderr[-3000:]
    assert "Instantiate of alone failed" in result.stderr, result.stderr[-3000:]
    assert result.stdout == "", result.stdout[-2000:]


_IN_ECOS = """
import json, os, sys
from ecospy import EcosSimulation, EcosSimulationStructure
os.environ.update(json.loads(sys.argv[3]))  # what the proxy process inherits
structure = EcosSimulationStructure()
structure.add_model(sys.argv[2], sys.argv[1])
try:
    simulation = EcosSimulation(structure=structure, step_size=1e-3)
    print("created", flush=True)
    print("initialised:", simulation.init(0.0), flush=True)
    simulation.step(1)
    print("stepped", flush=True)
except Exception as error:
    print("refused:", error, flush=True)
"""


@needs_ecospy
@VERSIONS
@pytest.mark.parametrize("proxied", [False, True], ids=["in_process", "proxyfmu"])
def test_ecos_0_7_2_calls_the_null_instance_of_a_lean_fmu_without_scipy_and_dies(
        lacking_scipy, python_home, fmus_by_version, tmp_path, version, proxied):
    """The lean FuzzyController, in ecospy, in the venv that lacks scipy. The issue asks for
    an exception or an error status. ecos gives neither: the child process dies of a signal.

    In process, it dies inside ``init``: ecos calls ``fmi2SetupExperiment`` or
    ``fmi3EnterInitializationMode`` on the NULL instance. Through ``proxyfmu``, the proxy
    process gets the NULL instance and exits 1. ``init`` may still return True, and ecos dies
    in the thread that waited for the proxy, of SIGSEGV or, as the threads race, of SIGABRT
    (an uncaught ``std::future_error``, "Promise already satisfied"). ecos's current source
    throws "Failed to instantiate fmi2 slave!" at the NULL instance, but 0.7.2 has no such
    check.

    The child's PATH is as with that venv activated. An interpreter embedded without a
    program name looks for ``python3`` on PATH, and when it finds a venv's, it adds that
    venv's site-packages whatever PYTHONHOME and PYTHONPATH say. With the test process's
    venv on PATH, the proxy found scipy."""
    fmu = fmus_by_version[version]["FuzzyController"]
    instance = f"controller{uuid.uuid4().hex[:12]}"  # the proxy's socket: /tmp/<instance>_<id>
    proxy_environment = {}
    uri = str(fmu)
    if proxied:  # ecos runs ./proxyfmu; the wheel installs it without the executable bit
        shutil.copyfile(_site_packages(lacking_scipy) / "ecospy" / "binaries" / "proxyfmu",
                        tmp_path / "proxyfmu")
        (tmp_path / "proxyfmu").chmod(0o755)
        uri = f"proxyfmu://localhost?file={fmu}"
        proxy_environment = _native_environment(python_home, lacking_scipy, "scipy")
    try:
        done = subprocess.run([str(lacking_scipy / "bin" / "python"), "-c", _IN_ECOS, uri,
                               instance, json.dumps(proxy_environment)], cwd=tmp_path,
                              env={**clean_environment(), "TMPDIR": str(tmp_path),
                                   "PATH": f"{lacking_scipy / 'bin'}:/usr/bin:/bin"},
                              capture_output=True, text=True, timeout=TIMEOUT)
    finally:
        for socket in Path("/tmp").glob(f"{instance}_*"):
            socket.unlink()
    output = done.stdout + done.stderr
    died = {-signal.SIGSEGV, -signal.SIGABRT} if proxied else {-signal.SIGSEGV}
    assert done.returncode in died, (
        f"ecos no longer crashes (exit {done.returncode}): assert the issue's requirement "
        f"instead (an error naming scipy, no signal)\n{output[-3000:]}")
    if proxied:
        assert "returned with status 1. Unable to bind" in output, output[-3000:]
    else:
        assert done.stdout.endswith("created\n"), output[-3000:]
