"""The Windows binaries of the self-contained FMUs under Wine, side by side with the Linux ones.

Part 1, speed: the baseline of ``--stop-time`` s (42) at 1 ms, all four FMUs, in the C host
(``tests/hosts/fmi_host.c``) built for Linux (gcc, ``env -i``) and for Windows (mingw-w64,
under Wine in a private prefix without Python), FMI 2.0 and 3.0, each configuration once per
round in turn, ``--repeats`` rounds, every run a fresh process on the same unpacked FMUs;
medians of the host's own timings (``host times:``: start-up from the first load to the first
step, stepping with its recording) and the process's wall time.  Target: stepping under Wine
≤ 1.5× Linux's.  The two runs' outputs are compared too (1e-9 of each signal's scale, as in
the suite).

Part 2, soak (unless ``--soak 0``): ``--soak`` consecutive Wine processes of the Windows C
host over the four FMUs (FMI 2.0 and 3.0 alternating, ``--soak-time`` s each): exits other
than 0, hangs (no exit in 120 s), and runs whose output is not the first run's of its
version.  Target: 0 of each.

Part 3, sizes: each self-contained FMU (Linux and Windows runtimes in one file), each SSP,
and the system FMU of ``cosim export --self-contained``.  Targets: ≤ 100 MB per FMU, ≤ 250 MB
per SSP.

    python benchmarks/windows_hosts.py [--stop-time 42] [--repeats 3] [--soak 100]
        [--soak-time 0.2] [--self-contained-dir build-sc] [--json]

The self-contained build is made (``cosim build --self-contained``, both platforms) when the
folder has none with Windows binaries.  Needs Debian's ``wine64`` and
``gcc-mingw-w64-x86-64``.
"""

from __future__ import annotations

import argparse
from datetime import datetime
import json
from pathlib import Path
import re
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
import zipfile

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(ROOT)]  # the C host lives with the tests

from tests.hosts.c_host import SOURCE, compile_host, system_config, wine_path  # noqa: E402

TARGET_SPEED, TARGET_FMU_MB, TARGET_SSP_MB = 1.5, 100.0, 250.0
HANG_S = 120
SSP = {2: "FlexibleRobot.ssp", 3: "FlexibleRobot-fmi3.ssp"}
_TIMES = re.compile(r"host times: start-up ([0-9.]+) s, stepping ([0-9.]+) s")


def _self_contained_build(folder: Path) -> Path:
    """``folder``, holding a self-contained build for Linux and Windows (made if it has not)."""
    fmu = folder / "fmus" / "SquareTrajectory.fmu"
    served = fmu.exists() and any(n.startswith("binaries/win64/")
                                  for n in zipfile.ZipFile(fmu).namelist())
    if not (served and all((folder / "ssp" / name).exists() for name in SSP.values())):
        subprocess.run([sys.executable, "-m", "flexible_robot_cosim.orchestrator", "build",
                        "--self-contained", "--platforms", "linux,windows",
                        "--build-dir", str(folder)], check=True)
    return folder


def _windows_host(folder: Path, version: int) -> Path:
    executable = folder / f"fmi{version}_host.exe"
    subprocess.run(["x86_64-w64-mingw32-gcc", "-O2", f"-DFMI_VERSION={version}", "-static",
                    "-o", str(executable), str(SOURCE), "-lpthread"], check=True)
    return executable


def _run(command: list[str], environment: dict) -> dict:
    started = time.perf_counter()
    try:
        done = subprocess.run(command, capture_output=True, text=True, env=environment,
                              timeout=HANG_S)
    except subprocess.TimeoutExpired:
        return {"hung": True, "code": None, "wall": HANG_S, "stdout": ""}
    times = _TIMES.search(done.stderr)
    return {"hung": False, "code": done.returncode, "wall": time.perf_counter() - started,
            "start_up": float(times.group(1)) if times else None,
            "stepping": float(times.group(2)) if times else None, "stdout": done.stdout,
            "stderr": done.stderr[-2000:]}


def _table(stdout: str) -> np.ndarray:
    return np.array([[float(v) for v in row.split(",")] for row in stdout.splitlines()])


def _worst(theirs: str, ours: str) -> float:
    a, b = _table(theirs), _table(ours)
    if a.shape != b.shape:
        return float("inf")
    return float((np.abs(a - b) / np.maximum(np.abs(b).max(axis=0), 1e-300)).max())


def _sizes(build: Path, scratch: Path) -> dict:
    from flexible_robot_cosim.orchestrator.packaging.export import export
    exported = export(build, scratch / "export")
    system = next(p for p in exported if p.name == "FlexibleRobotSystem.fmu")
    sizes = {f"{folder}/{fmu.name}": fmu.stat().st_size / 1e6 for folder in ("fmus", "fmus3")
             for fmu in sorted((build / folder).glob("*.fmu"))}
    sizes |= {f"ssp/{name}": (build / "ssp" / name).stat().st_size / 1e6 for name in SSP.values()}
    sizes["export/FlexibleRobotSystem.fmu"] = system.stat().st_size / 1e6
    return sizes


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--stop-time", type=float, default=42.0,
                        help="simulated seconds of the speed runs (default 42)")
    parser.add_argument("--repeats", type=int, default=3, help="rounds of part 1 (default 3)")
    parser.add_argument("--soak", type=int, default=100,
                        help="Wine processes in part 2, 0 to skip it (default 100)")
    parser.add_argument("--soak-time", type=float, default=0.2,
                        help="simulated seconds of each soak run (default 0.2)")
    parser.add_argument("--self-contained-dir", type=Path, default=ROOT / "build-sc",
                        help="the self-contained build, made there when absent "
                             "(default build-sc/)")
    parser.add_argument("--json", action="store_true", help="print the results as JSON too")
    args = parser.parse_args(argv)
    build = _self_contained_build(args.self_contained_dir)
    report = {"date": datetime.now().isoformat(timespec="minutes"), "stop_time": args.stop_time}
    with tempfile.TemporaryDirectory() as scratch:
        folder = Path(scratch)
        wine = {"WINEPREFIX": str(folder / "prefix"), "WINEDEBUG": "-all",
                "PATH": "/usr/bin:/bin", "HOME": str(folder), "LANG": "C.UTF-8",
                "WINEDLLOVERRIDES": "mscoree,mshtml="}
        (folder / "prefix").mkdir()
        # the prefix's server and Wine's services, persistent and without our pipes (as the
        # suite's fixture starts them: a service started by a run would hold its pipes)
        subprocess.run([shutil.which("wineserver") or "/usr/lib/wine/wineserver64", "-p"],
                       env=wine, check=True)
        subprocess.run(["wine", "cmd", "/c", "exit"], env=wine, stdin=subprocess.DEVNULL,
                       stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        configurations = {}
        for version in (2, 3):
            package = build / "ssp" / SSP[version]
            unpacked = folder / f"fmi{version}"
            linux = system_config(package, "baseline", unpacked, args.stop_time)[0]
            windows = system_config(package, "baseline", unpacked, args.stop_time,
                                    system="windows")[0]
            configurations[f"Linux C host, FMI {version}.0"] = (
                ["env", "-i", str(compile_host(folder, version)), str(linux)], {})
            configurations[f"Windows C host under Wine, FMI {version}.0"] = (
                ["wine", str(_windows_host(folder, version)), wine_path(windows)], wine)
        runs = {name: [] for name in configurations}
        for _ in range(args.repeats):
            for name, (command, environment) in configurations.items():
                runs[name].append(_run(command, environment))
        speed = {}
        for name, results in runs.items():
            failed = [r for r in results if r["code"] != 0]
            speed[name] = {"failed": len(failed)} if failed else {
                key: statistics.median(r[key] for r in results)
                for key in ("start_up", "stepping", "wall")}
        for version in (2, 3):
            linux = speed[f"Linux C host, FMI {version}.0"]
            windows = speed[f"Windows C host under Wine, FMI {version}.0"]
            if "stepping" in linux and "stepping" in windows:
                windows["stepping_ratio"] = windows["stepping"] / linux["stepping"]
                windows["worst_difference"] = _worst(
                    runs[f"Windows C host under Wine, FMI {version}.0"][0]["stdout"],
                    runs[f"Linux C host, FMI {version}.0"][0]["stdout"])
        report["speed"] = speed
        if args.soak:
            soak = {"processes": args.soak, "failed": 0, "hung": 0, "different": 0}
            first = {}
            short = {}
            for version in (2, 3):
                config = system_config(build / "ssp" / SSP[version], "baseline",
                                       folder / f"soak{version}", args.soak_time,
                                       system="windows")[0]
                short[version] = ["wine", str(folder / f"fmi{version}_host.exe"),
                                  wine_path(config)]
            started = time.perf_counter()
            for k in range(args.soak):
                result = _run(short[2 + k % 2], wine)
                soak["hung"] += result["hung"]
                soak["failed"] += not result["hung"] and result["code"] != 0
                if result["code"] == 0:
                    reference = first.setdefault(2 + k % 2, result["stdout"])
                    soak["different"] += result["stdout"] != reference
            soak["seconds"] = time.perf_counter() - started
            report["soak"] = soak
        report["sizes_mb"] = _sizes(build, folder)
        subprocess.run([shutil.which("wineserver") or "/usr/lib/wine/wineserver64", "-k"],
                       env=wine)
    _print(report)
    if args.json:
        print(json.dumps(report, indent=2))
    return 0


def _print(report: dict) -> None:
    print(f"Windows binaries under Wine against Linux, baseline {report['stop_time']:g} s, "
          f"medians ({report['date']})")
    for name, result in report["speed"].items():
        if "failed" in result:
            print(f"  {name:40s} FAILED in {result['failed']} runs")
            continue
        line = (f"  {name:40s} start-up {result['start_up']:6.2f} s  stepping "
                f"{result['stepping']:7.2f} s  wall {result['wall']:7.2f} s")
        if "stepping_ratio" in result:
            verdict = "ok" if result["stepping_ratio"] <= TARGET_SPEED else "OVER"
            line += (f"  = {result['stepping_ratio']:.2f}x Linux ({verdict}, target "
                     f"{TARGET_SPEED}x); outputs within {result['worst_difference']:.1e} of scale")
        print(line)
    if "soak" in report:
        soak = report["soak"]
        print(f"  soak: {soak['processes']} Wine processes in {soak['seconds']:.0f} s: "
              f"{soak['failed']} failed, {soak['hung']} hung, {soak['different']} different "
              f"(target 0)")
    for name, size in report["sizes_mb"].items():
        target = TARGET_SSP_MB if name.startswith("ssp/") else TARGET_FMU_MB
        print(f"  {name:40s} {size:7.1f} MB ({'ok' if size <= target else 'OVER'}, "
              f"target {target:g} MB)")


if __name__ == "__main__":
    sys.exit(main())
