"""Self-contained FMUs (``cosim build --self-contained``): they run where no Python is, as
fast as in our master, and exit cleanly; in Python hosts they equal the lean FMUs."""

from __future__ import annotations

import csv
import json
from pathlib import Path
import platform
import re
import struct
import subprocess
import zipfile

import fmpy
import numpy as np
import pytest

from flexible_robot_cosim.orchestrator.master.scenario import run_scenario
from flexible_robot_cosim.orchestrator.packaging.self_contained.build import (
    PLATFORMS, WINDOWS, original_binary)
from tests.clean_room_venv import clean_environment, make_venv
from tests.shared_artefacts import artefact, made_once
from tests.hosts.c_host import run_host, single_config, system_config
from tests.hosts.test_c_host import HELD, START

from .conftest import MINGW, SSP_NAMES
from .hidden_python import STILL_RUNS, can_hide, run_without_python

VERSIONS = pytest.mark.parametrize("version", [2, 3], ids=["fmi2", "fmi3"])
MODELS = pytest.mark.parametrize("model", sorted(HELD))


def _section_names(elf: bytes) -> set[str]:
    """The section names of a 64-bit little-endian ELF file, read from its section headers."""
    offset, = struct.unpack_from("<Q", elf, 0x28)
    size, count, names_index = struct.unpack_from("<HHH", elf, 0x3A)
    headers = [struct.unpack_from("<I20xQQ", elf, offset + i * size) for i in range(count)]
    names_at, _ = headers[names_index][1:]
    return {elf[names_at + name:elf.index(b"\0", names_at + name)].decode()
            for name, _, _ in headers}


def _table(stdout):
    return np.array([[float(v) for v in line.split(",")] for line in stdout.splitlines()])


@VERSIONS
def test_each_fmu_carries_its_python_and_needs_no_execution_tool(self_contained, tmp_path,
                                                                  version):
    for model, fmu in self_contained[version].items():
        description = fmpy.read_model_description(str(fmu))
        kinds = [k for k in (description.coSimulation, description.modelExchange) if k]
        assert kinds and all(k.needsExecutionTool is False for k in kinds), model
        with zipfile.ZipFile(fmu) as archive:
            names = set(archive.namelist())
            requirements = archive.read("resources/requirements.txt").decode().split()
        identifier = kinds[0].modelIdentifier
        folder = f"binaries/{PLATFORMS[version]}"
        assert {f"{folder}/{identifier}.so", f"{folder}/{original_binary(identifier)}"} <= names, model
        windows = {n for n in names if n.startswith(f"binaries/{WINDOWS[version]}/")}
        assert windows == ({f"binaries/{WINDOWS[version]}/{name}" for name in (
            f"{identifier}.dll", original_binary(identifier, "windows"),
            "flexible_robot_rendezvous.dll")} if MINGW else set()), model  # both, or Linux
        assert any(n.startswith("resources/python/lib/libpython3") for n in names), model
        assert "resources/python/lib/python3.11/encodings/__init__.py" in names, model
        for requirement in requirements:
            package = requirement.split(">")[0]
            assert f"resources/python/site-packages/{package}/__init__.py" in names, model
        assert not any("/tests/" in n or n.endswith((".h", ".pyi")) for n in names), model
        with zipfile.ZipFile(fmu) as archive:  # the interpreter's binaries, stripped of debug
            for binary in [n for n in names if n.startswith("resources/python/")
                           and re.search(r"/libpython3[.0-9]*\.so|/_decimal\.", n)]:
                sections = _section_names(archive.read(binary))
                assert ".dynsym" in sections and not any(
                    s.startswith(".debug") for s in sections), (model, binary, sections)
                # and of the build machine's search paths, as binutils' readelf reads them
                extracted = tmp_path / Path(binary).name
                extracted.write_bytes(archive.read(binary))
                dynamic = subprocess.run(["readelf", "-d", str(extracted)], check=True,
                                         capture_output=True, text=True).stdout
                assert "(NEEDED)" in dynamic and "PATH)" not in dynamic, (model, binary, dynamic)
        assert fmu.stat().st_size < 100e6, (model, fmu.stat().st_size)
        with zipfile.ZipFile(fmu) as archive:
            page = archive.read("documentation/index.html").decode()
        assert re.search(r"glibc 2\.\d+ or newer", page), model
        assert f"CPython {platform.python_version()}" in page and "x86-64" in page, model


@VERSIONS
@MODELS
def test_each_fmu_alone_in_the_c_host_with_nothing_set_equals_fmpy_on_the_lean_fmu(
        c_hosts, self_contained, fmus_by_version, tmp_path, model, version):
    config, outputs = single_config(self_contained[version][model], tmp_path,
                                    START.get(model, {}), HELD[model], 500)
    result = run_host(c_hosts[version], config, environment={})
    assert result.returncode == 0, result.stderr[-3000:]
    _assert_equals_fmpy_on(fmus_by_version[version][model], model, result.stdout, outputs, 0.5)


def _assert_equals_fmpy_on(lean_fmu, model, stdout, outputs, stop_time):
    """The C host's output columns equal fmpy's run of the lean FMU to 1e-12 (time arithmetic)."""
    lean = fmpy.simulate_fmu(str(lean_fmu), stop_time=stop_time, step_size=1e-3,
                             output_interval=1e-3,
                             start_values={**START.get(model, {}), **HELD[model]})
    np.testing.assert_allclose(_table(stdout)[:, 1:],
                               np.column_stack([lean[name] for name in outputs]),
                               rtol=1e-12, atol=1e-14)


def _master_columns(ssp_package, folder, stop_time=2.0):
    run_scenario(ssp_package, "baseline", folder, stop_time=stop_time, algorithm="jacobi",
                 progress=False)
    with open(folder / "baseline" / "results.csv", encoding="utf-8") as stream:
        return list(csv.DictReader(stream))


def _assert_bit_identical(stdout, columns, rows):
    ours = _table(stdout)
    compared = [name for name in columns if name in rows[0]]
    assert len(compared) >= 20 and ours.shape[0] == len(rows), (compared, ours.shape)
    for name in compared:
        np.testing.assert_array_equal(ours[:, 1 + columns.index(name)],
                                      [float(row[name]) for row in rows], err_msg=name)


@VERSIONS
def test_the_closed_loop_in_the_c_host_with_nothing_set_is_bit_identical_to_our_master(
        c_hosts, self_contained_dir, ssp_package, ssp_package3, tmp_path, version):
    config, columns = system_config(self_contained_dir / "ssp" / SSP_NAMES[version], "baseline",
                                    tmp_path, 2.0)
    result = run_host(c_hosts[version], config, environment={})
    assert result.returncode == 0, result.stderr[-3000:]
    lean = {2: ssp_package, 3: ssp_package3}[version]
    _assert_bit_identical(result.stdout, columns, _master_columns(lean, tmp_path / "master"))


needs_hiding = pytest.mark.skipif(can_hide() is not None, reason=str(can_hide()))


@needs_hiding
@VERSIONS
def test_with_every_python_of_the_machine_hidden_the_loop_still_runs_bit_identical(
        c_hosts, self_contained_dir, ssp_package, ssp_package3, clean_room, tmp_path, version):
    config, columns = system_config(self_contained_dir / "ssp" / SSP_NAMES[version], "baseline",
                                    tmp_path, 2.0)
    result = run_without_python([c_hosts[version], config],
                                extra=[clean_room.python.parent.parent])
    assert result.returncode != STILL_RUNS, result.stdout
    assert result.returncode == 0, result.stdout[-2000:] + result.stderr[-3000:]
    lean = {2: ssp_package, 3: ssp_package3}[version]
    _assert_bit_identical(result.stdout, columns, _master_columns(lean, tmp_path / "master"))


@needs_hiding
@VERSIONS
@MODELS
def test_with_every_python_hidden_each_fmu_alone_equals_fmpy_on_the_lean_fmu(
        c_hosts, self_contained, fmus_by_version, clean_room, tmp_path, model, version):
    config, outputs = single_config(self_contained[version][model], tmp_path,
                                    START.get(model, {}), HELD[model], 200)
    result = run_without_python([c_hosts[version], config], extra=[clean_room.python.parent.parent])
    assert result.returncode == 0, result.stdout[-2000:] + result.stderr[-3000:]
    _assert_equals_fmpy_on(fmus_by_version[version][model], model, result.stdout, outputs, 0.2)


def _without(fmu: Path, prefix: str, destination: Path) -> Path:
    """A copy of ``fmu`` without the members whose names start with ``prefix``."""
    destination.parent.mkdir(parents=True, exist_ok=True)
    with zipfile.ZipFile(fmu) as source, zipfile.ZipFile(destination, "w") as target:
        removed = 0
        for item in source.infolist():
            if item.filename.startswith(prefix):
                removed += 1
            else:
                target.writestr(item, source.read(item))
    assert removed, prefix
    return destination


#: A runtime damaged or removed, and what the FMU logs then.
DAMAGED = [("resources/python/lib/libpython3", "cannot load the bundled Python library"),
           ("resources/python/lib/python3.11/encodings/", "cannot start the bundled Python"),
           ("resources/python/site-packages/numpy/", "No module named 'numpy'")]


@VERSIONS
@pytest.mark.parametrize("removed, message", DAMAGED, ids=["libpython", "stdlib", "numpy"])
def test_a_damaged_runtime_is_a_logged_failure_and_no_instance_never_a_crash(
        c_hosts, self_contained, tmp_path, version, removed, message):
    fmu = _without(self_contained[version]["Estimator"], removed,
                   tmp_path / "damaged" / "Estimator.fmu")
    config, _ = single_config(fmu, tmp_path, {}, HELD["Estimator"], 10)
    result = run_host(c_hosts[version], config, environment={})
    assert result.returncode == 1, (result.returncode, result.stderr[-3000:])  # no signal
    assert message in result.stdout + result.stderr, result.stderr[-3000:]
    assert "Instantiate of alone failed" in result.stderr


_SIMULATE_EACH = """
import json, sys
import fmpy, numpy as np
out = {}
for path in json.loads(sys.argv[1]):
    result = fmpy.simulate_fmu(path, stop_time=0.2, step_size=1e-3, output_interval=1e-3)
    out[path] = {name: result[name].tolist() for name in result.dtype.names}
json.dump(out, open(sys.argv[2], "w"))
print("scipy" in sys.modules, end="")
"""


@artefact
def fmpy_alone(tmp_path_factory):
    """The Python of a fresh venv holding fmpy and what it installs: numpy, but not scipy."""
    from importlib.metadata import version as installed
    python = made_once(tmp_path_factory, "fmpy_alone", lambda f: make_venv(
        f / "venv", [f"fmpy=={installed('fmpy')}"])) / "venv" / "bin" / "python"
    lacks = subprocess.run([str(python), "-c", "import scipy"], capture_output=True)
    assert lacks.returncode != 0, "the venv has scipy"
    return python


#: The process ends with ``os._exit`` once it has printed, as the clean room's checks do
#: (tests/clean_room/__main__.py): pythonfmu 0.7's interpreter teardown now and then aborts
#: at exit (FMI-NOTES, "Exit-time bug"; seen here as ``corrupted double-linked list``, exit
#: -6, after the refusal was printed).  A crash while instantiating still gives no line.
_SIMULATE_ONE = """
import os, sys
import fmpy
try:
    fmpy.simulate_fmu(sys.argv[1], stop_time=0.01, step_size=1e-3, debug_logging=True)
    print("instantiated")
except Exception as error:
    print("refused:", error)
sys.stdout.flush()
os._exit(0)
"""


@VERSIONS
def test_a_lean_fmu_whose_requirement_is_missing_logs_it_and_gives_no_instance_no_crash(
        fmpy_alone, fmus_by_version, version):
    """The lean FuzzyController where scipy is missing. pythonfmu3 went on after an entry
    module it could not import and crashed the host (exit -11); the FMI 3.0 entry module now
    imports the model itself and its class refuses to be made (fmu_build._DEFERRED_IMPORT):
    a logged message, a NULL instance, fmpy's error."""
    done = subprocess.run([str(fmpy_alone), "-c", _SIMULATE_ONE,
                           str(fmus_by_version[version]["FuzzyController"])],
                          env=clean_environment(), capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, (done.returncode, done.stdout[-2000:], done.stderr[-2000:])
    assert "No module named 'scipy'" in done.stdout, done.stdout[-2000:]
    assert "refused: Failed to instantiate" in done.stdout, done.stdout[-2000:]


def test_in_a_venv_with_fmpy_alone_each_fmu_equals_the_lean_one(self_contained, fmus_by_version,
                                                                 fmpy_alone, tmp_path):
    """fmpy installs numpy but not scipy: the controller takes scipy from its bundle."""
    python = fmpy_alone
    paths = {str(fmu): fmus_by_version[v][m] for v in (2, 3)
             for m, fmu in self_contained[v].items() if m != "FlexibleRobotME"}
    done = subprocess.run([str(python), "-c", _SIMULATE_EACH, json.dumps(list(paths)),
                           str(tmp_path / "out.json")], env=clean_environment(),
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-3000:]
    assert done.stdout == "True"  # the bundled scipy served
    results = json.loads((tmp_path / "out.json").read_text())
    for path, lean in paths.items():
        expected = fmpy.simulate_fmu(str(lean), stop_time=0.2, step_size=1e-3,
                                     output_interval=1e-3)
        for name in expected.dtype.names:
            np.testing.assert_allclose(results[path][name], expected[name], rtol=1e-12,
                                       atol=1e-14, err_msg=f"{path} {name}")


@VERSIONS
def test_our_master_through_the_self_contained_package_writes_the_lean_ones_bytes(
        self_contained_dir, ssp_package, ssp_package3, tmp_path, version):
    """In a Python host the FMUs use its interpreter: the same results, bit for bit."""
    lean = {2: ssp_package, 3: ssp_package3}[version]
    for package, folder in ((lean, tmp_path / "lean"),
                            (self_contained_dir / "ssp" / SSP_NAMES[version], tmp_path / "sc")):
        run_scenario(package, "fls-lqg-flaekf", folder, stop_time=1.0, progress=False)
    assert (tmp_path / "lean" / "fls-lqg-flaekf" / "results.csv").read_bytes() \
        == (tmp_path / "sc" / "fls-lqg-flaekf" / "results.csv").read_bytes()


def test_the_export_of_a_self_contained_build_needs_nothing_and_its_system_fmu_one_runtime(
        self_contained_export, c_hosts, tmp_path):
    """The system FMU embeds the four FMUs without runtimes and carries one for all; in the
    C host with nothing set it equals the same FMU in fmpy."""
    destination = self_contained_export
    readme = (destination / "README.md").read_text(encoding="utf-8")
    assert "nothing to set" in readme and "LD_PRELOAD=" not in readme
    assert "cannot load the bundled Python library" in readme
    system = destination / "FlexibleRobotSystem.fmu"
    assert system.stat().st_size < 100e6, system.stat().st_size
    with zipfile.ZipFile(system) as archive:
        names = archive.namelist()
    assert "resources/python/lib/python3.11/encodings/__init__.py" in names
    embedded = {n.split("/")[1] for n in names if re.match(r"resources/\d+/binaries/", n)}
    assert len(embedded) == 4
    assert not any(re.match(r"resources/\d+/resources/python/", n) for n in names)
    assert fmpy.read_model_description(str(system)).coSimulation.needsExecutionTool is False
    config, outputs = single_config(system, tmp_path, {}, {}, 500)
    result = run_host(c_hosts[2], config, environment={})
    assert result.returncode == 0, result.stderr[-3000:]
    in_fmpy = fmpy.simulate_fmu(str(system), stop_time=0.5, step_size=1e-3, output_interval=1e-3)
    np.testing.assert_allclose(_table(result.stdout)[:, 1:],
                               np.column_stack([in_fmpy[name] for name in outputs]),
                               rtol=1e-12, atol=1e-14)
