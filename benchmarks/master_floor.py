"""The master's own cost per communication step, against the floor of the FMI boundary.

One process, each configuration alternated ``--repeats`` times (medians reported), a
scenario of ``--stop-time`` s at 1 ms, Gauss-Seidel, recording in memory as every run does
(``--csv`` adds results.csv and the progress bar, as ``cosim run`` has them):

* **real**: the four FMUs of the SSP package;
* **real, GIL released**: the same with ctypes releasing the GIL around every FMI call (as
  a ``CDLL`` does; the master holds it, see ``fmu_slave._Calls``);
* **null**: their do-nothing twins (``null_fmus.py``: same variables, pythonfmu's own getters
  and setters, ``do_step`` returns at once), through the same master: the floor of the
  FMI boundary with this master;
* **stub**: Python objects with the slaves' interface and no FMI at all: the master's own
  Python (exchange, recorders);
* **cores**: the numerical cores called in-process, wired as the SSD wires the FMUs.

Reported per step: real, null, stub, cores; FMI boundary = null − stub; the FMUs' own
slave layer = real − null − cores.

    python benchmarks/master_floor.py [--scenario baseline] [--stop-time 10] [--repeats 3] [--csv]
"""

from __future__ import annotations

import argparse
from pathlib import Path
import statistics
import tempfile

from flexible_robot_cosim.orchestrator.master import fmu_slave
from flexible_robot_cosim.orchestrator.master.execution import Execution
from flexible_robot_cosim.orchestrator.master.fmu_slave import FmuSlave
from flexible_robot_cosim.orchestrator.master.scenario import run_scenario, simulate_scenario
from flexible_robot_cosim.orchestrator.reporting.observers import MemoryRecorder
from flexible_robot_cosim.orchestrator.ssp_io.package import extract_ssp, list_scenarios
from flexible_robot_cosim.orchestrator.ssp_io.system_structure import read_ssd
from null_fmus import null_package
from scenario import run_cores

STEP = 1e-3


class StubSlave:
    """The interface the algorithm drives, doing nothing, with the FMU's names."""

    def __init__(self, slave: FmuSlave):
        self.name, self.input_names = slave.name, slave.input_names
        self.output_names, self.output_dependencies = slave.output_names, slave.output_dependencies
        self.inputs, self.outputs = slave.inputs, slave.outputs

    def instantiate(self):
        pass

    def setup(self, start_time, stop_time=None):
        pass

    def set_parameters(self, values):
        pass

    def enter_initialization(self):
        pass

    def exit_initialization(self):
        pass

    def set_inputs(self, indices=None):
        pass

    def get_outputs(self):
        return self.outputs

    def do_step(self, time, step):
        pass

    def close(self):
        pass


def stub_run(package: Path, stop_time: float) -> float:
    """Stepping seconds of the master over stub slaves (the package's names and wiring)."""
    with tempfile.TemporaryDirectory() as folder:
        ssd = extract_ssp(package, Path(folder))
        structure = read_ssd(ssd)
        slaves = [StubSlave(FmuSlave(name, ssd.parent / c.source))
                  for name, c in structure.components.items()]
        execution = Execution(slaves, structure.connections, 0.0, stop_time, STEP,
                              observers=[MemoryRecorder()])
        execution.run({})
    return execution.timings["stepping"]


def fmu_run(package: Path, scenario: str, stop_time: float, csv: bool) -> float:
    """Stepping seconds of a scenario of ``package`` through the master."""
    if not csv:
        return simulate_scenario(package, scenario, stop_time)[1]["timings"]["stepping"]
    with tempfile.TemporaryDirectory() as out:
        result = run_scenario(package, scenario, Path(out), stop_time, progress=True)
        return result.metrics["timings"]["stepping"]


def releasing_gil(package: Path, scenario: str, stop_time: float, csv: bool) -> float:
    """:func:`fmu_run` with the FMI calls made through fmpy's ``CDLL`` (GIL released)."""
    held = fmu_slave.runs_python_in_caller_thread
    fmu_slave.runs_python_in_caller_thread = lambda description: False
    try:
        return fmu_run(package, scenario, stop_time, csv)
    finally:
        fmu_slave.runs_python_in_caller_thread = held


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ssp", type=Path, default=Path("build/ssp/FlexibleRobot.ssp"))
    parser.add_argument("--scenario", default="baseline")
    parser.add_argument("--stop-time", type=float, default=10.0)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--csv", action="store_true", help="write results.csv and show progress")
    args = parser.parse_args()
    steps = round(args.stop_time / STEP)
    with tempfile.TemporaryDirectory() as folder:
        null = null_package(args.ssp, Path(folder))
        parameters = next(s for s in list_scenarios(args.ssp) if s.id == args.scenario).parameters
        samples = {"real": [], "released": [], "null": [], "stub": [], "cores": []}
        for _ in range(args.repeats):
            samples["real"].append(fmu_run(args.ssp, args.scenario, args.stop_time, args.csv))
            samples["released"].append(releasing_gil(args.ssp, args.scenario, args.stop_time,
                                                     args.csv))
            samples["null"].append(fmu_run(null, args.scenario, args.stop_time, args.csv))
            samples["stub"].append(stub_run(args.ssp, args.stop_time))
            samples["cores"].append(run_cores(parameters, args.stop_time))
    us = {name: statistics.median(values) / steps * 1e6 for name, values in samples.items()}
    print(f"{args.scenario}, {args.stop_time:g} s at 1 ms, {args.repeats} alternated repeats, "
          f"median us per step{' (results.csv and progress bar on)' if args.csv else ''}:")
    print(f"  real FMUs through the master        {us['real']:7.1f}")
    print(f"    the same, GIL released per call   {us['released']:7.1f}   "
          f"(holding it saves {us['released'] - us['real']:.1f})")
    print(f"  do-nothing FMUs (the floor)         {us['null']:7.1f}")
    print(f"    of which the master's own Python  {us['stub']:7.1f}   (stub slaves, no FMI)")
    print(f"    of which the FMI boundary         {us['null'] - us['stub']:7.1f}   "
          "(ctypes, pythonfmu's C++ and its Python getters/setters)")
    print(f"  cores in-process                    {us['cores']:7.1f}")
    print(f"  the FMUs' own slave layer           {us['real'] - us['null'] - us['cores']:7.1f}"
          "   (real - floor - cores)")
    print(f"  master above the floor: {us['real'] - us['null']:.1f} us per step is the FMUs' "
          f"work; the floor is {us['null'] / us['real']:.0%} of a real step")


if __name__ == "__main__":
    main()
