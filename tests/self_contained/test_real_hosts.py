"""What real hosts do with our FMUs besides running them one at a time, in a C importer of
our own (``stress_host.c``): first instantiations in several threads at once, every
resource-location form, a folder with a space and non-ASCII letters, an activated venv on
PATH, a host that links another libpython, thread churn, unload and reload from new folders.
Self-contained FMUs run under ``env -i`` with nothing set; lean ones under the export
README's three variables.  Each property is checked against the same FMU's runs one after
another in the same host (bit for bit), so that a race or a wrong path shows as a difference,
a NULL instance or a signal.
"""

from __future__ import annotations

import glob
from pathlib import Path
import subprocess
import sys
import sysconfig

import fmpy
import pytest

from flexible_robot_cosim.orchestrator.packaging.export import python_environment
from flexible_robot_cosim.orchestrator.packaging.native_layer import LINUX_PLATFORMS

from tests.clean_room_venv import clean_environment
from tests.hosts.c_host import compile_host
from tests.long_forms import long_form, short_or_long
from tests.shared_artefacts import artefact, made_once

pytestmark = pytest.mark.slow

VERSIONS = pytest.mark.parametrize("version", [2, 3], ids=["fmi2", "fmi3"])
STRESS_SOURCE = Path(__file__).parent.parent / "hosts" / "stress_host.c"
#: A folder name with a space and letters outside ASCII, as users' folders have, and the
#: triple quote that once broke out of the Python source the layer built from paths.
AWKWARD = "unpacked zoë ü '''"
#: Processes of the concurrent first instantiation (each a first one): 100 in ``make bench``.
REPETITIONS = short_or_long(3, 100)


@artefact
def stress_hosts(tmp_path_factory):
    """``stress_host.c`` compiled for FMI 2.0 and for FMI 3.0, by version."""
    folder = made_once(tmp_path_factory, "stress_hosts", lambda folder: [
        compile_host(folder, version, STRESS_SOURCE) for version in (2, 3)])
    return {version: folder / f"stress{version}_host" for version in (2, 3)}


class Unpacked:
    """An FMU unpacked into ``folder/name``, as the host is given it."""

    def __init__(self, fmu: Path, folder: Path):
        description = fmpy.read_model_description(str(fmu))
        self.version = int(description.fmiVersion[0])
        self.root = folder / fmu.stem
        self.root.parent.mkdir(parents=True, exist_ok=True)
        fmpy.extract(str(fmu), str(self.root))
        identifier = description.coSimulation.modelIdentifier
        self.relative = f"binaries/{LINUX_PLATFORMS[self.version]}/{identifier}.so"
        self.token = description.guid if self.version == 2 else description.instantiationToken
        self.outputs = ",".join(str(v.valueReference) for v in description.modelVariables
                                if v.causality == "output" and v.type in ("Real", "Float64"))

    def resource(self, root: Path | None = None) -> str:
        """The plain resource location: FMI 2.0's file URI, FMI 3.0's path with its '/'."""
        resources = (root or self.root) / "resources"
        return resources.as_uri() if self.version == 2 else f"{resources}/"

    def arguments(self, resource: str | None = None) -> list[str]:
        return [str(self.root / self.relative), self.token,
                self.resource() if resource is None else resource, self.outputs]


def _host(executable, *arguments, environment=None, preload=None):
    """The host under ``env -i`` (plus ``environment``); its completed process."""
    command = [str(executable), *(["--preload", str(preload)] if preload else []),
               *map(str, arguments)]
    variables = [f"{k}={v}" for k, v in (environment or {}).items()]
    return subprocess.run(["env", "-i", *variables, *command], capture_output=True, text=True,
                          timeout=600)


def _lines(done) -> dict:
    """``{label: values}`` of the host's output; the host must have exited 0."""
    assert done.returncode == 0, (done.returncode, done.stderr[-3000:])
    return dict(line.split(": ", 1) for line in done.stdout.splitlines())


def _values(lines: dict) -> list:
    assert "NULL" not in lines.values(), lines
    return list(lines.values())


@long_form
@VERSIONS
@pytest.mark.parametrize("count", [2, 4])
def test_different_fmus_first_instantiated_at_once_in_threads_equal_their_runs_one_by_one(
        stress_hosts, self_contained, tmp_path, version, count):
    """Each process's first instantiations, of ``count`` FMUs in ``count`` threads released
    together (before the fix: SIGSEGV in 5 runs of 5, two libpythons started)."""
    models = ["SquareTrajectory", "FlexibleRobot", "Estimator", "FuzzyController"][:count]
    fmus = [Unpacked(self_contained[version][m], tmp_path) for m in models]
    arguments = [a for fmu in fmus for a in fmu.arguments()]
    apart = _values(_lines(_host(stress_hosts[version], "apart", 20, count, *arguments)))
    for _ in range(REPETITIONS):
        together = _lines(_host(stress_hosts[version], "together", 20, count, *arguments))
        assert _values(together) == apart


@VERSIONS
def test_eight_threads_instantiating_one_fmu_at_once_each_get_a_valid_instance(
        stress_hosts, self_contained, tmp_path, version):
    """Eight instances of one FMU made at once, stepped at once (before: NULL for the second,
    ``NameError: _fmu_import_entry``)."""
    fmu = Unpacked(self_contained[version]["FlexibleRobot"], tmp_path)
    alone = _values(_lines(_host(stress_hosts[version], "apart", 50, 1, *fmu.arguments())))
    threads = _values(_lines(_host(stress_hosts[version], "threads", 50, 8, *fmu.arguments())))
    assert threads == alone * 8


def _forms(fmu: Unpacked) -> list:
    """Every resource-location form the standard allows for ``fmu``'s folder."""
    resources = fmu.root / "resources"
    if fmu.version == 3:  # a path, with or without its trailing separator, or none at all
        return [f"{resources}/", str(resources), f"{resources}//", "(null)", ""]
    raw = str(resources)
    return [resources.as_uri(),               # percent-encoded UTF-8 and %20, as FMPy writes
            f"file://{raw}", f"file:{raw}", f"file://localhost{raw}", f"{resources.as_uri()}/",
            resources.as_uri().replace("/", "%2F").replace("file:%2F%2F%2F", "file:///"),
            "(null)"]


@VERSIONS
@pytest.mark.parametrize("kind", ["lean", "self_contained"])
def test_every_resource_location_form_in_a_folder_with_a_space_non_ascii_letters_and_quotes(
        stress_hosts, self_contained, fmus_by_version, tmp_path, version, kind):
    """Each form gives the plain form's values (before: SIGSEGV for ``file:/p`` and
    ``file://localhost/p``, lean FMUs too, and for ``%2F`` or percent-encoded UTF-8;
    NULL with ``UnicodeEncodeError`` for the non-ASCII folder)."""
    fmu = {"lean": fmus_by_version, "self_contained": self_contained}[kind][version]
    unpacked = Unpacked(fmu["FlexibleRobot"], tmp_path / AWKWARD)
    environment = python_environment() if kind == "lean" else {}
    plain = _values(_lines(_host(stress_hosts[version], "forms", 20, *unpacked.arguments("x"),
                                 unpacked.resource(), environment=environment)))
    forms = _forms(unpacked)
    done = _lines(_host(stress_hosts[version], "forms", 20, *unpacked.arguments("x"), *forms,
                        environment=environment))
    assert _values(done) == plain * len(forms), dict(zip(forms, done.values()))


def test_an_activated_venv_on_path_reaches_nothing_of_the_bundled_python(
        stress_hosts, self_contained, tmp_path):
    """A venv's ``bin`` first on PATH, its ``.pth`` file would write a file (before: it ran,
    and ``sys.prefix`` was the venv)."""
    venv, witness = tmp_path / "venv", tmp_path / "pth_ran"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True)
    site = Path(glob.glob(str(venv / "lib" / "python3*" / "site-packages"))[0])
    (site / "witness.pth").write_text(f"import pathlib; pathlib.Path({str(witness)!r})"
                                      ".write_text('ran')\n", encoding="utf-8")
    subprocess.run([str(venv / "bin" / "python"), "-c", "pass"], check=True)
    assert witness.exists()  # the .pth runs where that venv's Python starts
    witness.unlink()
    fmu = Unpacked(self_contained[2]["FlexibleRobot"], tmp_path)
    activated = {"PATH": f"{venv / 'bin'}:/usr/bin:/bin", "VIRTUAL_ENV": str(venv)}
    plain = _values(_lines(_host(stress_hosts[2], "apart", 20, 1, *fmu.arguments())))
    assert _values(_lines(_host(stress_hosts[2], "apart", 20, 1, *fmu.arguments(),
                                environment=activated))) == plain
    assert not witness.exists()


def _another_libpython() -> Path:
    """A libpython of another version than this one where the machine has one, else this
    interpreter's own (not the copy a self-contained FMU loads)."""
    here = Path(sysconfig.get_config_var("LIBDIR")) / sysconfig.get_config_var("INSTSONAME")
    mine = f"libpython{sys.version_info.major}.{sys.version_info.minor}."
    others = [Path(p) for pattern in ("/usr/lib/x86_64-linux-gnu/libpython3.*.so.1.0",
                                      str(Path.home() / ".pyenv/versions/3.*/lib/libpython3.*.so.1.0"))
              for p in sorted(glob.glob(pattern)) if mine not in p]
    return others[0] if others else here


@VERSIONS
def test_a_host_that_links_a_libpython_without_starting_it_is_refused_naming_both_versions(
        stress_hosts, self_contained, tmp_path, version):
    """(before: SIGSEGV with a 3.12 host; with a 3.11 host its own later start crashed)"""
    library = _another_libpython()
    theirs = library.name.removeprefix("libpython").split(".so")[0]
    fmu = Unpacked(self_contained[version]["FlexibleRobot"], tmp_path)
    done = _host(stress_hosts[version], "apart", 5, 1, *fmu.arguments(), preload=library)
    assert _lines(done) == {"fmu0": "NULL"}
    assert (f"the process has Python {theirs}'s library loaded but not started; this FMU "
            f"starts only the Python {sys.version_info.major}.{sys.version_info.minor} it "
            "brings") in done.stderr, done.stderr


#: Threads of the churn, and how much resident memory they may add after the first tenth:
#: nothing grows per thread (before: 13 MB for 9,000 threads, 1.4 kB each).
CHURN, CHURN_BOUND_KB = 10_000, 1024


@VERSIONS
def test_thread_states_of_ended_threads_are_freed(stress_hosts, self_contained, tmp_path,
                                                  version):
    fmu = Unpacked(self_contained[version]["SquareTrajectory"], tmp_path)
    done = _host(stress_hosts[version], "churn", CHURN, *fmu.arguments())
    resident = [int(value) for value in _lines(done).values()]
    assert len(resident) == 10 and resident[-1] - resident[0] <= CHURN_BOUND_KB, resident


@VERSIONS
def test_unloaded_and_loaded_again_from_new_folders_fifty_times(stress_hosts, self_contained,
                                                                tmp_path, version):
    """Two FMUs in turn, each unloaded and its folder moved away after its run, the first
    FMU's (whose Python runs) among them (before: the second FMU failed with ``No module
    named 'contextvars'``: the interpreter kept the vanished folder's paths)."""
    fmus = [Unpacked(self_contained[version][m], tmp_path / m)
            for m in ("SquareTrajectory", "FuzzyController")]
    each = [_values(_lines(_host(stress_hosts[version], "apart", 20, 1, *fmu.arguments())))[0]
            for fmu in fmus]
    arguments = [a for f in fmus for a in (f.root, f.relative, f.token, f.outputs)]
    done = _host(stress_hosts[version], "reload", 20, 50, *arguments)
    assert _values(_lines(done)) == each * 25
    assert not any(fmu.root.exists() for fmu in fmus)


_MISSING_FUNCTION = """
import ctypes, sys
import fmpy
from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE
from fmpy.logging import addLoggerProxy
description = fmpy.read_model_description(sys.argv[1])
slave = FMU2Slave(guid=description.guid, unzipDirectory=fmpy.extract(sys.argv[1]),
                  modelIdentifier=description.coSimulation.modelIdentifier, instanceName="me")
messages = []
def logger(environment, name, status, category, message):
    messages.append(message.decode())
callbacks = fmi2CallbackFunctions(logger=fmi2CallbackLoggerTYPE(logger))
addLoggerProxy(ctypes.byref(callbacks))  # FMI 2.0's message is a printf format: formatted
slave.instantiate(callbacks=callbacks, loggingOn=True)
set_time = slave.dll.fmi2SetTime
set_time.argtypes, set_time.restype = [ctypes.c_void_p, ctypes.c_double], ctypes.c_int
print(set_time(slave.component, 0.0), messages[-1] if messages else "no message")
"""


def test_a_model_exchange_function_pythonfmu_lacks_is_an_error_with_a_message(built_fmus,
                                                                              clean_room):
    """pythonfmu 0.7's binary lacks 10 Model Exchange functions the FMI 2.0 header declares:
    the layer returns fmi2Error and says why through the instance's logger (before: no word)."""
    done = subprocess.run([str(clean_room.python), "-c", _MISSING_FUNCTION,
                           str(built_fmus["FlexibleRobot"])], capture_output=True, text=True,
                          env=clean_environment(), timeout=120)
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout.strip() == ("3 FlexibleRobot: fmi2SetTime is not implemented "
                                   "(pythonfmu's binary has no such function)"), done.stdout
