"""Native FMI hosts on the self-contained FMUs, side by side with our master.

Part 1, speed: the baseline of ``--stop-time`` s (42) at 1 ms, each configuration once per
round in turn, ``--repeats`` rounds, medians reported, every run a fresh process:

* **master**: ``cosim run baseline --algorithm jacobi``'s stepping (``simulate_scenario``,
  the ``stepping`` timing) on the lean package: the reference;
* **C host**: ``tests/hosts/fmi_host.c`` (FMI 2.0 and 3.0) on the self-contained FMUs under
  ``env -i``, recording every output each step; it times itself (``host times:``);
* **ecos**: the ``ecos`` program of the ecospy wheel on the self-contained SSP (FMI 2.0)
  under ``env -i`` with ``--parameterSet default`` (the SSD's set: the baseline), as it runs
  by default (a CSV of every variable of every FMU each step) and with ``--noCsv``; stepping
  from its log (``simulated 42.000s in ...``).

And the floors, what each host costs per step beyond the models' own work: the C host and
the ecos program (with and without its CSV) on do-nothing FMUs with the four models'
variables (names, value references, types), of two kinds: in C (``native_null_fmu.c``, no
Python at all: the host's own cost), and the self-contained pythonfmu twins of
``null_fmus.py`` (pythonfmu's own getters and setters, a ``do_step`` that returns at once:
the host's cost plus that of crossing into Python).

Start-up: from starting the process (ecos; it unpacks the SSP and each FMU first) or from
the first ``dlopen`` (C host) to the first step.  Target: stepping ≤ 1.5× the master's.

Part 2, Python hosts: our master's stepping through the self-contained package against the
lean one, same rounds.  Target ≤ 1.05×.

Part 3, soak (unless ``--soak 0``): ``--soak`` consecutive processes each of the C host
(FMI 2.0 and 3.0 alternating) and of the ecos program, all four FMUs, ``--soak-time`` s each,
every process in a temporary folder of its own (``TMPDIR``); ecos is given the SSP unpacked
(given a ``.ssp`` file it unpacks it into ``TMPDIR`` and leaves it there, 110 MB a run,
whatever the FMUs).  Counted: exits other than 0,
deaths by a signal, hangs (no exit in 120 s), runs whose output is not the first run's, and
what the runs left in their temporary folders.  Target: 0 of each.

    python benchmarks/native_hosts.py [--stop-time 42] [--repeats 3] [--soak 200]
        [--soak-time 0.2] [--self-contained-dir build-sc] [--json]

The self-contained build is made (``cosim build --self-contained``) when the folder has none.
Needs Debian's ``libtbb12`` for the ecos program and ``gcc`` for the C host.
"""

from __future__ import annotations

import argparse
from datetime import datetime
import io
import json
import os
from pathlib import Path
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from xml.etree import ElementTree
import zipfile

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT), str(ROOT / "benchmarks")]  # the C host lives with the tests

from null_fmus import null_package  # noqa: E402
from tests.hosts.c_host import compile_host, system_config  # noqa: E402

TARGET_NATIVE, TARGET_PYTHON = 1.5, 1.05
HANG_S = 120
SSP = {2: "FlexibleRobot.ssp", 3: "FlexibleRobot-fmi3.ssp"}
_ECOS_STEPPING = re.compile(r"simulated [0-9.]+s in ([0-9.]+)s")
_ECOS_COMMENCING = re.compile(r"^\[([0-9-]+ [0-9:.]+)\] \[ecos\] \[info\] Simulation commencing",
                              re.MULTILINE)
_HOST_TIMES = re.compile(r"host times: start-up ([0-9.]+) s, stepping ([0-9.]+) s")


def master_child(package: str, stop_time: float) -> None:
    """In a fresh process: print the master's timings of the Jacobi baseline as JSON."""
    from flexible_robot_cosim.orchestrator.master.scenario import simulate_scenario
    started = time.perf_counter()
    _, metrics, error, _ = simulate_scenario(Path(package), "baseline", stop_time,
                                             algorithm="jacobi")
    if error is not None or metrics["status"] != "completed":
        raise SystemExit(f"{package}: {metrics['status']}: {error}")
    timings = metrics["timings"]
    print(json.dumps({"stepping": timings["stepping"],
                      "start_up": time.perf_counter() - started - timings["stepping"]}))


def run_master(package: Path, stop_time: float) -> dict:
    done = subprocess.run([sys.executable, __file__, "--master-child", str(package),
                           "--stop-time", str(stop_time)], capture_output=True, text=True,
                          check=True)
    return json.loads(done.stdout.splitlines()[-1])


def ecos_program() -> Path:
    import ecospy
    return Path(ecospy.__file__).parent / "binaries" / "ecos"


def _clean_environment(folder: Path) -> dict:
    """``env -i`` plus what every process has: a PATH to the system's tools (ecos unpacks
    with them; ``proxyfmu`` is found beside it), and TMPDIR."""
    return {"PATH": f"{ecos_program().parent}:/usr/bin:/bin", "TMPDIR": str(folder)}


def run_ecos(package: Path, stop_time: float, folder: Path, csv: bool = True) -> dict:
    """One run of the ecos program; its stepping and start-up [s], rc, output bytes."""
    folder.mkdir(parents=True, exist_ok=True)
    command = [str(ecos_program()), "simulate", "--path", str(package), "--stopTime",
               str(stop_time), "--stepSize", "0.001", "--parameterSet", "default",
               *([] if csv else ["--noCsv"])]
    started = time.time()
    try:
        done = subprocess.run(command, cwd=folder, env=_clean_environment(folder),
                              capture_output=True, text=True, timeout=HANG_S)
    except subprocess.TimeoutExpired:
        return {"returncode": "hung"}
    found = {"returncode": done.returncode, "wall": time.time() - started,
             "log": done.stdout[-2000:] + done.stderr[-2000:]}
    stepping = _ECOS_STEPPING.findall(done.stdout)
    commencing = _ECOS_COMMENCING.search(done.stdout)
    if stepping and commencing:
        found["stepping"] = float(stepping[-1])
        found["start_up"] = datetime.strptime(commencing.group(1),
                                              "%Y-%m-%d %H:%M:%S.%f").timestamp() - started
    output = folder / f"{package.stem}.csv"
    if output.exists():
        found["output"] = output.read_bytes()
        output.unlink()
    return found


def run_c_host(executable: Path, config: Path, folder: Path) -> dict:
    """One run of the C host; its stepping and start-up [s], rc, output bytes."""
    folder.mkdir(parents=True, exist_ok=True)
    try:
        done = subprocess.run([str(executable), str(config)], cwd=folder,
                              env=_clean_environment(folder), capture_output=True,
                              timeout=HANG_S)
    except subprocess.TimeoutExpired:
        return {"returncode": "hung"}
    found = {"returncode": done.returncode, "output": done.stdout,
             "log": done.stderr[-2000:].decode(errors="replace")}
    times = _HOST_TIMES.search(found["log"])
    if times:
        found["start_up"], found["stepping"] = map(float, times.groups())
    return found


def _median(runs: list, key: str):
    values = [r[key] for r in runs if key in r]
    return statistics.median(values) if values else None


def _checked(name: str, result: dict) -> dict:
    if result.get("returncode") != 0:
        raise SystemExit(f"{name} failed ({result.get('returncode')}): {result.get('log', '')}")
    return result


def speed(lean: Path, self_contained: Path, hosts: dict, null: dict, stop_time: float,
          repeats: int, folder: Path) -> dict:
    """Part 1 and 2: ``{configuration: {"stepping": median s, "start_up": median s}}``;
    ``null`` is ``{kind: SSP package of do-nothing FMUs}``, each with a C host in ``hosts``."""
    configurations = {
        "master, lean": lambda: run_master(lean / "ssp" / SSP[2], stop_time),
        "master, self-contained": lambda: run_master(self_contained / "ssp" / SSP[2], stop_time),
        **{f"C host, FMI {v}.0": (lambda v=v: _checked(f"C host {v}", run_c_host(
            hosts[v][0], hosts[v][1], folder / "c"))) for v in (2, 3)},
        "ecos, CSV of every variable": lambda: _checked("ecos", run_ecos(
            self_contained / "ssp" / SSP[2], stop_time, folder / "ecos")),
        "ecos, --noCsv": lambda: _checked("ecos --noCsv", run_ecos(
            self_contained / "ssp" / SSP[2], stop_time, folder / "ecos", csv=False)),
    }
    for kind, package in null.items():
        configurations |= {
            f"floor: C host, {kind}": lambda kind=kind: _checked(kind, run_c_host(
                *hosts[kind], folder / "c")),
            f"floor: ecos --noCsv, {kind}": lambda package=package: _checked(kind, run_ecos(
                package, stop_time, folder / "ecos", csv=False)),
            f"floor: ecos with its CSV, {kind}": lambda package=package: _checked(kind, run_ecos(
                package, stop_time, folder / "ecos")),
        }
    runs = {name: [] for name in configurations}
    for round_ in range(repeats):
        for name, run in configurations.items():
            runs[name].append(run())
            print(f"round {round_ + 1}/{repeats}  {name:30s} stepping "
                  f"{runs[name][-1]['stepping']:6.2f} s", file=sys.stderr)
    return {name: {"stepping": _median(r, "stepping"), "start_up": _median(r, "start_up")}
            for name, r in runs.items()}


def soak(self_contained: Path, hosts: dict, count: int, stop_time: float, folder: Path) -> dict:
    """Part 3: ``{host: {"runs", "failed", "signalled", "hung", "different", "left_behind"}}``."""
    def c_host(k):
        version = 2 + k % 2
        return run_c_host(*hosts[version], folder / f"c{k}"), version

    unpacked = folder / "FlexibleRobot"  # given a .ssp, ecos leaves it unpacked in TMPDIR
    with zipfile.ZipFile(self_contained / "ssp" / SSP[2]) as package:
        package.extractall(unpacked)

    def ecos(k):
        return run_ecos(unpacked, stop_time, folder / f"e{k}"), 2

    report = {}
    for name, one in (("C host (FMI 2.0 and 3.0)", c_host), ("ecos program", ecos)):
        first, counts = {}, dict(runs=0, failed=0, signalled=0, hung=0, different=0,
                                 left_behind=0)
        started = time.perf_counter()
        for k in range(count):
            result, version = one(k)
            counts["runs"] += 1
            code = result["returncode"]
            if code == "hung":
                counts["hung"] += 1
            elif code < 0 or code >= 128:
                counts["signalled"] += 1
            elif code != 0:
                counts["failed"] += 1
            else:
                first.setdefault(version, result["output"])
                counts["different"] += result["output"] != first[version]
            run_folder = folder / (f"c{k}" if one is c_host else f"e{k}")
            counts["left_behind"] += len(os.listdir(run_folder))
            shutil.rmtree(run_folder, ignore_errors=True)
            if code != 0:
                print(f"{name} run {k}: {code}: {result.get('log', '')[-500:]}", file=sys.stderr)
        counts["seconds"] = round(time.perf_counter() - started, 1)
        report[name] = counts
        print(f"soak {name}: {counts}", file=sys.stderr)
    return report


def null_self_contained(package: Path, folder: Path) -> Path:
    """``package`` (lean, FMI 2.0) with its FMUs replaced by self-contained do-nothing twins."""
    from flexible_robot_cosim.orchestrator.packaging.self_contained.build import (
        make_all_self_contained)
    lean = null_package(package, folder / "lean")
    twins = []
    with zipfile.ZipFile(lean) as archive:
        for name in archive.namelist():
            if name.endswith(".fmu"):
                twin = folder / "twins" / Path(name).name
                twin.parent.mkdir(parents=True, exist_ok=True)
                twin.write_bytes(archive.read(name))
                with zipfile.ZipFile(twin, "a") as fmu:  # what a built FMU has beside
                    fmu.writestr("resources/requirements.txt", "")
                    fmu.writestr("documentation/index.html", "<html><body></body></html>")
                twins.append(twin)
    made = {fmu.name: fmu for fmu in make_all_self_contained({folder / "sc": twins})}
    target = folder / SSP[2]
    with zipfile.ZipFile(lean) as source, zipfile.ZipFile(target, "w") as archive:
        for item in source.infolist():
            data = source.read(item)
            if item.filename.endswith(".fmu"):
                data = made[Path(item.filename).name].read_bytes()
            archive.writestr(item, data)
    return target


def c_null_package(package: Path, folder: Path) -> Path:
    """``package`` (FMI 2.0) with each FMU replaced by ``native_null_fmu.c`` built under its
    model identifier, beside that FMU's own model description."""
    import fmpy
    headers = Path(fmpy.__file__).parent / "c-code"
    target = folder / SSP[2]
    folder.mkdir(parents=True, exist_ok=True)
    with zipfile.ZipFile(package) as source, zipfile.ZipFile(target, "w") as archive:
        for item in source.infolist():
            data = source.read(item)
            if item.filename.endswith(".fmu"):
                with zipfile.ZipFile(io.BytesIO(data)) as fmu:
                    description = fmu.read("modelDescription.xml")
                identifier = ElementTree.fromstring(description).find(
                    "CoSimulation").get("modelIdentifier")
                binary = folder / f"{identifier}.so"
                subprocess.run([shutil.which("gcc") or "cc", "-shared", "-fPIC", "-O2",
                                f"-I{headers}", "-o", str(binary),
                                str(Path(__file__).with_name("native_null_fmu.c"))], check=True)
                made = io.BytesIO()
                with zipfile.ZipFile(made, "w", zipfile.ZIP_DEFLATED) as fmu:
                    fmu.writestr("modelDescription.xml", description)
                    fmu.write(binary, f"binaries/linux64/{identifier}.so")
                data = made.getvalue()
            archive.writestr(item, data)
    return target


def _config(package: Path, stop_time: float, folder: Path) -> Path:
    """The C host's configuration of ``package``'s baseline loop."""
    folder.mkdir()
    return system_config(package, "baseline", folder, stop_time)[0]


def _self_contained_build(folder: Path) -> Path:
    if not all((folder / "ssp" / name).exists() for name in SSP.values()):
        subprocess.run([sys.executable, "-m", "flexible_robot_cosim.orchestrator", "build",
                        "--self-contained", "--build-dir", str(folder)], check=True)
    return folder


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--stop-time", type=float, default=42.0,
                        help="simulated seconds of the speed runs (default 42)")
    parser.add_argument("--repeats", type=int, default=3, help="rounds of part 1 (default 3)")
    parser.add_argument("--soak", type=int, default=200,
                        help="processes of each host in part 3, 0 to skip it (default 200)")
    parser.add_argument("--soak-time", type=float, default=0.2,
                        help="simulated seconds of each soak run (default 0.2)")
    parser.add_argument("--build-dir", type=Path, default=ROOT / "build",
                        help="the lean build (default build/)")
    parser.add_argument("--self-contained-dir", type=Path, default=ROOT / "build-sc",
                        help="the self-contained build, made there when absent "
                             "(default build-sc/)")
    parser.add_argument("--json", action="store_true", help="print the results as JSON too")
    parser.add_argument("--master-child", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.master_child:
        master_child(args.master_child, args.stop_time)
        return 0
    self_contained = _self_contained_build(args.self_contained_dir)
    with tempfile.TemporaryDirectory() as scratch:
        folder = Path(scratch)
        hosts, short_hosts = {}, {}
        for version in (2, 3):
            executable = compile_host(folder, version)
            package = self_contained / "ssp" / SSP[version]
            hosts[version] = (executable, _config(package, args.stop_time,
                                                  folder / f"config{version}"))
            short_hosts[version] = (executable, _config(package, args.soak_time,
                                                        folder / f"short{version}"))
        null = {"do-nothing FMUs in C": c_null_package(args.build_dir / "ssp" / SSP[2],
                                                       folder / "c_null"),
                "pythonfmu do-nothing twins": null_self_contained(
                    args.build_dir / "ssp" / SSP[2], folder / "null")}
        for kind, package in null.items():
            hosts[kind] = (hosts[2][0], _config(package, args.stop_time,
                                                folder / f"config {kind}"))
        results = {"speed": speed(args.build_dir, self_contained, hosts, null, args.stop_time,
                                  args.repeats, folder)}
        if args.soak:
            results["soak"] = soak(self_contained, short_hosts, args.soak, args.soak_time,
                                   folder / "soak")
    _print(results, args)
    if args.json:
        print(json.dumps(results, indent=1))
    return 0


def _print(results: dict, args) -> None:
    speed_ = results["speed"]
    reference = speed_["master, lean"]["stepping"]
    print(f"\nThe {args.stop_time:g} s baseline at 1 ms, medians of {args.repeats} rounds run "
          "side by side (every run a fresh process)\n")
    print("| host | stepping [s] | × master (Jacobi, lean) | start-up [s] | target |")
    print("|---|---:|---:|---:|---|")
    for name, found in speed_.items():
        ratio = found["stepping"] / reference
        target = ("" if name == "master, lean" or name.startswith("floor") else
                  f"≤ {TARGET_PYTHON} {'met' if ratio <= TARGET_PYTHON else 'NOT met'}"
                  if name.startswith("master") else
                  f"≤ {TARGET_NATIVE} {'met' if ratio <= TARGET_NATIVE else 'NOT met'}")
        print(f"| {name} | {found['stepping']:.2f} | {ratio:.2f} | {found['start_up']:.2f} "
              f"| {target} |")
    for name, counts in results.get("soak", {}).items():
        bad = sum(counts[k] for k in ("failed", "signalled", "hung", "different", "left_behind"))
        print(f"\nsoak, {name}: {counts['runs']} processes of {args.soak_time:g} s in "
              f"{counts['seconds']} s: {counts['failed']} failed, {counts['signalled']} killed "
              f"by a signal, {counts['hung']} hung, {counts['different']} with other output, "
              f"{counts['left_behind']} files left behind: {'met' if bad == 0 else 'NOT met'}")


if __name__ == "__main__":
    sys.exit(main())
