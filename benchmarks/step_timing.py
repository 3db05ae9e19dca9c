"""Timing of one communication step through fmpy and of a core alone (shared by the benchmarks).

Through fmpy two ways: with ``FMU2Slave``'s convenience methods (``setReal(list)``, which
builds ctypes arrays on every call), and as a master resolves value references once:
preallocated ctypes arrays passed to fmpy's ``fmi2SetReal``/``fmi2GetReal``/``fmi2DoStep``.
The second is the figure the targets are judged on; both are printed.
"""

from __future__ import annotations

from pathlib import Path
import statistics
import tempfile
import time

import fmpy
from fmpy.fmi2 import FMU2Slave, fmi2Real, fmi2True, fmi2ValueReference

from flexible_robot_cosim.orchestrator.packaging.fmu_build import FMU_SOURCES, build_fmu

STEP = 1e-3


def per_step_us(run, steps: int, repeats: int):
    """Best and median over ``repeats`` timings of ``run(steps)``, in µs per step."""
    samples = []
    for _ in range(repeats):
        started = time.perf_counter()
        run(steps)
        samples.append((time.perf_counter() - started) / steps * 1e6)
    return min(samples), statistics.median(samples)


def time_fmu_step(model: str, inputs: dict, outputs, steps: int, repeats: int,
                  start_values: dict | None = None, varying: str | None = None):
    """µs per step of ``setReal(inputs)``, ``getReal(outputs)``, ``doStep`` through fmpy.

    The FMU is built afresh into a temporary folder.  The input named ``varying`` changes a
    little at every step, so that no FMU can serve its outputs from a cache.
    """
    with tempfile.TemporaryDirectory() as folder:
        fmu = build_fmu(FMU_SOURCES[model], Path(folder))
        description = fmpy.read_model_description(str(fmu))
        vr = {v.name: v.valueReference for v in description.modelVariables}
        slave = FMU2Slave(guid=description.guid, unzipDirectory=fmpy.extract(str(fmu)),
                          modelIdentifier=model, instanceName="bench")
        slave.instantiate()
        try:
            slave.setupExperiment(startTime=0.0)
            slave.enterInitializationMode()
            for name, value in (start_values or {}).items():
                setter = (slave.setBoolean if isinstance(value, bool) else
                          slave.setInteger if isinstance(value, int) else slave.setReal)
                setter([vr[name]], [value])
            slave.exitInitializationMode()
            in_vr, values = [vr[n] for n in inputs], list(inputs.values())
            out_vr = [vr[n] for n in outputs]
            position = list(inputs).index(varying) if varying else None
            base = values[position] if varying else 0.0
            clock = [0]

            def convenience(n):
                set_real, do_step, get_real = slave.setReal, slave.doStep, slave.getReal
                k = clock[0]
                for _ in range(n):
                    if position is not None:
                        values[position] = base + 1e-6 * (k % 7)
                    set_real(in_vr, values)
                    get_real(out_vr)
                    do_step(k * STEP, STEP)
                    k += 1
                clock[0] = k

            c_in, c_values = (fmi2ValueReference * len(in_vr))(*in_vr), (fmi2Real * len(values))(*values)
            c_out, c_results = (fmi2ValueReference * len(out_vr))(*out_vr), (fmi2Real * len(out_vr))()
            component, n_in, n_out = slave.component, len(in_vr), len(out_vr)

            def preallocated(n):
                set_real, get_real, do_step = slave.fmi2SetReal, slave.fmi2GetReal, slave.fmi2DoStep
                k = clock[0]
                for _ in range(n):
                    if position is not None:
                        c_values[position] = base + 1e-6 * (k % 7)
                    set_real(component, c_in, n_in, c_values)
                    get_real(component, c_out, n_out, c_results)
                    do_step(component, k * STEP, STEP, fmi2True)
                    k += 1
                clock[0] = k

            return (per_step_us(preallocated, steps, repeats),
                    per_step_us(convenience, steps, repeats))
        finally:
            slave.terminate()
            slave.freeInstance()


def report(title: str, fmu_timings, core_timing, target_us: float, detail: str):
    """Print the benchmark's result lines (median judged against the target)."""
    (fmu_best, fmu_median), (easy_best, easy_median) = fmu_timings
    core_best, core_median = core_timing
    verdict = "met" if fmu_median <= target_us else "NOT met"
    print(title)
    print(f"  through fmpy, preallocated arrays ({detail}):")
    print(f"      best {fmu_best:6.1f} us, median {fmu_median:6.1f} us   target <= {target_us:g} us"
          f" -> {verdict}")
    print("  through fmpy, FMU2Slave.setReal/getReal lists:")
    print(f"      best {easy_best:6.1f} us, median {easy_median:6.1f} us")
    print(f"  core alone: best {core_best:6.1f} us, median {core_median:6.1f} us; FMI overhead "
          f"{fmu_median - core_median:.1f} us per step")
