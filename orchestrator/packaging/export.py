"""``cosim export DIR``: the FMUs, the SSP and the parameter sets, ready for another tool.

The folder's README says how to run them elsewhere: which Python packages each FMU needs,
how ``pythonfmu deploy`` installs them, and the environment a host that is not a Python
program needs so that the FMUs find an interpreter (values measured on the exporting
machine).
"""

from __future__ import annotations

import json
import shutil
import site
import sys
import sysconfig
import zipfile
from pathlib import Path

from .fmu_build import FMU_SOURCES
from . import PLATFORMS
from .system_fmu import OUTPUTS, build_system_fmu
from ..ssp_io.package import SOURCE_FOLDER


def python_environment() -> dict:
    """The host environment a non-Python importer needs, for the running interpreter."""
    library = Path(sysconfig.get_config_var("LIBDIR")) / (sysconfig.get_config_var("INSTSONAME")
                                                          or sysconfig.get_config_var("LDLIBRARY"))
    return {"LD_PRELOAD": str(library), "PYTHONHOME": sys.base_prefix,
            "PYTHONPATH": ":".join(site.getsitepackages())}


def _requirements(fmu: Path) -> list[str]:
    with zipfile.ZipFile(fmu) as archive:
        return archive.read("resources/requirements.txt").decode().split()


#: The SSP package of each FMI version and the folder of its FMUs.
PACKAGES = {2: ("FlexibleRobot.ssp", "fmus"), 3: ("FlexibleRobot-fmi3.ssp", "fmus3")}


def export(build_dir: Path, destination: Path, versions=(2, 3),
           self_contained: bool = False, platforms=PLATFORMS) -> list[Path]:
    """Copy the built FMUs and SSP packages of ``versions``, and the parameter sets, into
    ``destination`` and write its README.

    Parameters
    ----------
    build_dir : Path
        The build folder of ``cosim build`` (lean or self-contained FMUs).
    destination : Path
        The folder to write.
    versions : sequence of int
        The FMI versions to export.
    self_contained : bool
        Export self-contained FMUs (:mod:`.self_contained`), made from the lean ones of the
        build where it holds lean ones; with the FMI 2.0 SSP, the system FMU carries one
        runtime for its four FMUs.  A build of self-contained FMUs is exported as such
        either way.
    platforms : sequence of str
        The platforms the self-contained FMUs made here serve (``"linux"``, ``"windows"``;
        default: both), and so the system FMU.

    Raises
    ------
    ValueError
        If something is not built yet.
    """
    built = {version: ([build_dir / PACKAGES[version][1] / f"{model}.fmu"
                        for model, source in FMU_SOURCES.items() if version in source.fmi_versions],
                       build_dir / "ssp" / PACKAGES[version][0]) for version in versions}
    missing = [str(p) for fmus, package in built.values() for p in (*fmus, package)
               if not p.exists()]
    if missing:
        raise ValueError(f"not built: {', '.join(missing)}; run 'cosim build' first")
    (destination / "scenarios").mkdir(parents=True, exist_ok=True)
    from .self_contained.build import is_self_contained, make_all_self_contained
    already = all(is_self_contained(f) for fmus, _ in built.values() for f in fmus)
    convert = self_contained and not already
    if convert:
        from ..ssp_io.package import pack_ssp
        made = make_all_self_contained({destination / PACKAGES[version][1]: fmus
                                        for version, (fmus, _) in built.items()}, platforms)
    written = []
    for version, (fmus, package) in built.items():
        folder = destination / PACKAGES[version][1]
        folder.mkdir(exist_ok=True)
        if convert:
            written += [m for m in made if m.parent == folder]
            written.append(pack_ssp(folder, destination / package.name))
        else:
            written += [Path(shutil.copy2(f, folder / f.name)) for f in fmus]
            written.append(Path(shutil.copy2(package, destination / package.name)))
    written += [Path(shutil.copy2(s, destination / "scenarios" / s.name))
                for s in sorted((SOURCE_FOLDER / "scenarios").glob("*.ssv"))]
    kind = convert or already
    if 2 in built:
        written.append(build_system_fmu(destination / PACKAGES[2][0], destination, kind))
    first = next(iter(built))
    readme = destination / "README.md"
    readme.write_text(_readme([destination / PACKAGES[first][1] / f.name for f in built[first][0]],
                              list(built), kind), encoding="utf-8")
    return [*written, readme]


def _readme(fmus, versions, self_contained=False) -> str:
    return f"""# Flexible-robot FMUs and SSP, exported

Green & Sasiadek's flexible two-link robot control system as co-simulation FMUs written in
Python (FMI 2.0 with pythonfmu, FMI 3.0 with pythonfmu3, the same numerical code in both)
and SSP 1.0 packages that wire them.

| file | holds |
|---|---|
| `FlexibleRobot.ssp` | `SystemStructure.ssd` (4 components, 18 connections, default experiment 0–42 s at 1 ms in the `com.opensimulationplatform` annotation), the FMI 2.0 FMUs under `resources/`, the six parameter sets beside the SSD |
| `FlexibleRobot-fmi3.ssp` | the same system with the FMI 3.0 FMUs |
| `fmus/*.fmu`, `fmus3/*.fmu` | the FMI 2.0 and FMI 3.0 FMUs, for use one by one |
| `scenarios/*.ssv` | the six scenarios' parameter sets, names `instance.parameter` |
| `FlexibleRobotSystem.fmu` | the closed loop as one FMI 2.0 FMU, for one-FMU tools (with FMI 2.0; section 5) |

(This folder holds FMI {" and ".join(f"{v}.0" for v in versions)}.)

## Which tools take which

| tool | FMI 2.0 (`fmus/`, `FlexibleRobot.ssp`) | FMI 3.0 (`fmus3/`, `FlexibleRobot-fmi3.ssp`) |
|---|---|---|
| fmpy (`simulate_fmu`, `FMU2Slave`/`FMU3Slave`) | yes | yes |
| ecos (`ecospy`) | yes, FMUs and SSP | yes, FMUs and SSP |
| libcosim (`libcosimpy` 0.0.6) | yes, FMUs and SSP | no: it cannot load FMI 3.0 (it returns no slave and then crashes; libcosim issue #741) |
| FMI importers of tools (Simulink, Dymola, OMSimulator, your own C host) | yes, as any FMI 2.0 co-simulation FMU (see section 3 for the Python they need) | where the tool imports FMI 3.0 co-simulation |

The two versions give bit-identical results. In FMI 3.0, `fmi3DoStep` leaves
`eventHandlingNeeded` and `earlyReturn` as the importer initialised them (pythonfmu3 writes
only the status and `terminateSimulation`); these FMUs have no events and never return
early, so initialise them to false.

{_python_section(fmus, self_contained).rstrip()}

## 2. Python hosts (fmpy, libcosimpy, ecospy)

They already run Python: only the packages above are needed.

```python
import fmpy
fmpy.simulate_fmu("fmus/FlexibleRobot.fmu", stop_time=1.0, step_size=1e-3)

from libcosimpy.CosimExecution import CosimExecution          # libcosim: Jacobi, ns steps
execution = CosimExecution.from_ssp_file("FlexibleRobot.ssp", step_size=1_000_000)
execution.simulate_until(42_000_000_000)

from ecospy import EcosSimulation                             # ecos (needs libtbb12)
simulation = EcosSimulation(step_size=1e-3, ssp_path="FlexibleRobot.ssp")
simulation.init(0.0, "default")
simulation.step_until(42.0)
```

The SSD binds, per component, a parameter set named `default` (the baseline switches); the
ecos command line applies it only when named (`ecos simulate --path FlexibleRobot.ssp
--stepSize 0.001 --stopTime 42 --parameterSet default`), and without it every FMU keeps its
start values. For another scenario, set its parameters (`scenarios/<id>.ssv`) as start values before
initialisation: with libcosim `execution.integer_initial_value(...)` and friends, with ecos
`simulation.set_integer("estimator::mode", 2)` etc. before `simulation.init(0.0)`.

{_native_section(self_contained).rstrip()}

## 4. What to expect from these FMUs

- Log messages reach the importer only when it instantiates with logging on (pythonfmu).
- Invalid parameters are logged with status `fmi2Error` (category `logStatusError`) at
  initialisation, naming each parameter and its value; the FMU then outputs NaN and refuses
  every step with `fmi2Discard`. A non-finite input or a diverging state discards the step
  with a message naming it and the simulated time. No Python exception ever leaves an FMU
  (pythonfmu would turn it into `fmi2Fatal` and corrupt the interpreter).
- `canGetAndSetFMUstate` and `canSerializeFMUstate` are true: the FMU state is the whole
  state (noise generators, filter covariance and residual window, controller integrators),
  serialized as JSON; a rerun from a restored state is bit-identical.
- Misuse (a fixed parameter set after initialisation, a set of an output or of an unknown
  value reference, a step outside step mode or with a bad step size or time) is refused
  and logged, never fatal; pythonfmu cannot return `fmi2Error`, so refused sets return OK
  and refused steps `fmi2Discard`. Each FMU's `documentation/index.html` has the full table
  and pythonfmu's limits.
- Tunable: the plant's noise levels and the controller's gains (`Kp`, `Kd`, `Ks`, `Kn`,
  `pid_omega`, `pid_zeta`), taken from the next step. Any communication step size works
  (the plant sub-steps to at most 1 ms).
- The Estimator and the FuzzyController have direct feedthrough (declared exactly in
  `ModelStructure`); the plant and the trajectory have none.

## 5. The whole closed loop as one FMU (`FlexibleRobotSystem.fmu`)

For a tool that imports one FMU but no SSP (Simulink's FMU block, the paper's own tool):
fmu-manipulation-toolbox's `fmucontainer` packs the four FMI 2.0 FMUs, wired as the SSD
wires them, into one FMI 2.0 co-simulation FMU (sequential mode, in the order
trajectory → plant → estimator → controller). Import it as any co-simulation FMU, {_system_needs(self_contained)}; its step is 1 ms.

- Parameters: every parameter of the four FMUs, named `instance.parameter` as in
  `scenarios/*.ssv` (`estimator.mode`, `controller.fls`, `controller.lqg`, `controller.law`,
  `controller.Ks`, `controller.Kn`, `plant.seed`, ...). Their start values are the baseline's
  (the SSD's default bindings): to run another scenario, set that scenario's values.
- Outputs: {", ".join(f"`{name}`" for _, name in OUTPUTS)}.

It computes what the project's master computes in Gauss-Seidel mode exactly (bit for bit)
when no FMU has both memory and direct feedthrough (`baseline`: the estimator passes the
measurements through and the PD law is memoryless). Otherwise it differs: the container
reads an FMU's outputs right after stepping it, with the inputs it had before the step, so
the filter's estimate pairs its new prior with the previous measurement and the PID's torque
its new integral with the previous error (a one-step lag, as in ecos); the tracking is of
the same quality (RMS tracking error within 25 % over 2 s, tested) but the numbers are not
those of `cosim run`.
"""

def _system_needs(self_contained: bool) -> str:
    if self_contained:
        return ("with nothing installed or set: it carries one Python runtime\n"
                "(`resources/python`) that its four self-contained FMUs share")
    return "with the\nPython of section 1 (and, outside Python, the environment of section 3)"


def _python_section(fmus, self_contained: bool) -> str:
    """Section 1: the Python the FMUs need (lean), or what they carry (self-contained)."""
    if self_contained:
        return _carried_python_section(fmus)
    rows = "\n".join(f"| `fmus/{f.name}` | {', '.join(_requirements(f)) or '(standard library only)'} |"
                     for f in fmus)
    all_requirements = sorted({r for f in fmus for r in _requirements(f)})
    return f"""## 1. The Python the FMUs need

A pythonfmu FMU runs its model in the Python interpreter of the process that loads it.
That interpreter (Python ≥ 3.11) must have these packages:

| FMU | requirements (in the FMU's `resources/requirements.txt`) |
|---|---|
{rows}

Install them into that interpreter with pip, or let pythonfmu read each FMU's own file:

```sh
python -m pip install {' '.join(repr(r) for r in all_requirements)}
python -m pythonfmu deploy -f fmus/Estimator.fmu      # one FMU at a time
```"""


def _carried_python_section(fmus) -> str:
    from .self_contained.build import carried_packages
    records = {f.name: json.loads(zipfile.ZipFile(f).read("resources/python/runtime.json"))
               for f in fmus}
    rows = "\n".join(f"| `fmus/{f.name}` | CPython {records[f.name]['python']}, "
                     f"{carried_packages(records[f.name])} | {f.stat().st_size / 1e6:.0f} MB |"
                     for f in fmus)
    python = next(iter(records.values()))["python"]
    return f"""## 1. The Python the FMUs need: none, they carry it

These are *self-contained* FMUs (`cosim export --self-contained`): each carries under
`resources/python/` the Python it runs in, CPython {python} with its standard library and
the FMU's packages, and its binary, a small native layer in front of pythonfmu's, starts it
where the importing process has no Python. Nothing needs to be installed or set.

| FMU | carries | size |
|---|---|---|
{rows}

What the target needs (each FMU's `documentation/index.html` says it too): x86-64 Linux with
glibc {"%d.%d" % max(tuple(r["glibc"]) for r in records.values())} or newer and a CPU of at least x86-64-v2 (numpy's baseline). {_windows_text(fmus)}
"""


def _windows_text(fmus) -> str:
    """What the self-contained ``fmus`` do on Windows."""
    from .self_contained.build import carried_packages
    from .self_contained.windows_runtime import RECORD
    records = []
    for fmu in fmus:
        with zipfile.ZipFile(fmu) as archive:
            if RECORD not in archive.namelist():
                return ("The FMUs carry no Windows binary (built with `--platforms linux`; "
                        "pythonfmu's needs the importer's Python there): on Windows, use the "
                        "lean FMUs of a plain `cosim export`.")
            records.append(json.loads(archive.read(RECORD)))
    packages = sorted({carried_packages(r) for r in records} - {"no other package"})
    return (f"On x86-64 Windows 10 or newer the same files serve too: each carries under "
            f"`resources/python-windows/` the embeddable CPython {records[0]['python']} "
            f"and Windows wheels of what it needs ({' or '.join(packages)}), started by the layer's Windows "
            f"build (`binaries/win64`, `binaries/x86_64-windows`) where the process has no "
            f"Python; nothing to install there either. When it cannot start, the importer's "
            f"logger gets one message beginning `<Model> (self-contained):` that names what "
            f"is missing, and the instance is NULL.")


def _native_section(self_contained: bool) -> str:
    """Section 3: hosts that are not Python programs."""
    if self_contained:
        return _NATIVE_SELF_CONTAINED
    env = python_environment()
    return f"""## 3. Hosts that are not Python programs (OMSimulator, fmuCheck, Simulink, Dymola, the libcosim or ecos command lines, your own C or C++ importer)

The FMU's binary starts an embedded interpreter: it must find libpython, the standard
library and the packages. On the machine that exported this folder:

```sh
export LD_PRELOAD={env['LD_PRELOAD']}
export PYTHONHOME={env['PYTHONHOME']}
export PYTHONPATH={env['PYTHONPATH']}
```

Use your own interpreter's paths elsewhere: `LD_PRELOAD` is its shared library
(`python3 -c "import sysconfig; print(sysconfig.get_config_var('LIBDIR'))"`), `PYTHONHOME`
its `sys.base_prefix`, `PYTHONPATH` the site-packages holding the packages of section 1.

Nothing beyond the FMI functions needs to be called: each FMU's binary is a small native
layer of ours in front of pythonfmu's (`<id>_pythonfmu.so` beside it), which accepts every
resource-location form, instantiates safely from several threads, and resets pythonfmu's
interpreter guard itself before the process exits (pythonfmu's teardown otherwise reads
freed memory at exit: `free(): corrupted ...`).

The project's test suite does exactly this with a small C importer (`tests/hosts/fmi_host.c`
in the project, FMI 2.0 or 3.0): under `env -i` with only these three variables it runs each
FMU alone (equal to fmpy to 1e-12) and the four FMUs in a closed loop wired as the SSD wires
them (Jacobi, 1 ms, bit-identical to the project's own master).

Troubleshooting (each one a test of that suite):

| what you see | what is missing |
|---|---|
| `no Python in this process` logged, and the instantiation returns NULL | `LD_PRELOAD` of libpython (the binaries do not link it) |
| `Fatal py exception encountered: [ctor] findClass` with `No module named 'numpy'` (or scipy), and `fmi2Instantiate` returns NULL | `PYTHONPATH` to the packages of section 1 |
| `No module named 'encodings'` and the process stops | a wrong `PYTHONHOME` (unset works where the interpreter finds its prefix beside its library, as on the exporting machine) |"""


_NATIVE_SELF_CONTAINED = """## 3. Hosts that are not Python programs (OMSimulator, fmuCheck, Simulink, Dymola, the libcosim or ecos command lines, your own C or C++ importer): nothing to set

A self-contained FMU starts its own Python at the first instantiation in a process that has
none: no `LD_PRELOAD`, `PYTHONHOME` or `PYTHONPATH`, and no call beyond the FMI functions
(free the instances, and exit). Each calling thread keeps one Python thread state, so no
call pays for creating one. Several of these FMUs, of either FMI version, share the first
one's interpreter in one process.

The project's test suite runs them so with a small C importer (`tests/hosts/fmi_host.c`),
under `env -i` and with every Python of the machine hidden (a private mount namespace):
each FMU alone equals fmpy on the lean FMU to 1e-12, and the four FMUs in a closed loop
wired as the SSD wires them (Jacobi, 1 ms) are bit-identical to the project's own master.

The `ecos` command line (in the ecospy wheel) runs the SSP packages so, with nothing set:
`ecos simulate --path FlexibleRobot.ssp --stepSize 0.001 --stopTime 42 --parameterSet default`
(section 2). Given a `.ssp` file, it unpacks it into the temporary folder and leaves it there
at every run (the whole package, FMUs and all: ecos's behaviour, whatever the FMUs); give it
the package unpacked (`unzip FlexibleRobot.ssp -d FlexibleRobot`, then `--path
FlexibleRobot`) and it leaves nothing. `--noCsv` more than halves its stepping time: its CSV reads and
writes every variable of every FMU at every step.

These FMUs find a host's Python by `dlsym(RTLD_DEFAULT, "Py_IsInitialized")`. A host that
loads its Python privately (`dlopen` with `RTLD_LOCAL`, where its own extension modules
cannot find it either) looks to them like one without: they start their own interpreter
beside it, and the two share nothing. No host the project tests does that (fmpy,
libcosimpy, ecospy, the ecos program, the C importer), and that case is untested.

Troubleshooting: a self-contained FMU that cannot start returns NULL from its instantiation
and logs one message (status Error, category `logError`) that begins `<Model>
(self-contained):`:

| what the message says | what is wrong |
|---|---|
| `cannot load the bundled Python library: ...` | `resources/python/lib/libpython3.*.so.1.0` is missing or cannot be loaded (an older glibc than the FMU needs, see section 1, or another CPU architecture) |
| `cannot start the bundled Python (home ...): ...` | the bundled standard library is missing or damaged (`resources/python/lib/python3.*`) |
| `cannot import its model ...: ModuleNotFoundError: No module named 'numpy'` | a package is missing from `resources/python/site-packages` (or, in a Python host of another version, from the host) |
| `cannot find the folder it was unpacked to` | the binary was loaded from outside an unpacked FMU (`binaries/x86_64-linux/` or `binaries/linux64/` under the FMU's folder) |
"""
