"""Running a scenario of the paper from the SSP package: parameters, execution, results."""

from __future__ import annotations

import json
import math
from pathlib import Path
import tempfile
import time as clock

from ..errors import ConfigurationError, CosimError, FmuDiscard
from .execution import COMPLETED, FAILED, INTERRUPTED, Execution
from .fmu_slave import FmuSlave
from .real_time import RealTimePacer
from ..reporting.metrics import RunParameters, compute_metrics
from ..reporting.observers import CsvRecorder, MemoryRecorder, ProgressBar
from ..results import RunResult
from ..reporting import plot_process
from ..ssp_io.package import Scenario, extract_ssp, read_scenarios
from ..ssp_io.system_structure import read_ssd

DIVERGED = "diverged"
#: What a run writes into its folder (a rerun refuses to mix with them without ``force``).
RESULT_FILES = ("results.csv", "metrics.json", *plot_process.PLOT_FILES, "arm.gif")


def claim_output(folder: Path, ours, force: bool = False):
    """Check that ``folder`` can be written and holds none of ``ours`` (removed if ``force``).

    Raises
    ------
    ConfigurationError
        If earlier results are there (without ``force``) or the folder cannot be written.
    """
    earlier = sorted(name for name in ours if (folder / name).exists())
    if earlier and not force:
        raise ConfigurationError(f"{folder} already holds results ({', '.join(earlier)}): use "
                                 "--force (force=True) to replace them, or another --out")
    try:
        folder.mkdir(parents=True, exist_ok=True)
        for name in earlier:
            (folder / name).unlink()
        probe = folder / ".cosim-write-check"
        probe.write_text("", encoding="utf-8")
        probe.unlink()
    except OSError as error:
        raise ConfigurationError(f"cannot write results to {folder}: "
                                 f"{error.strerror or error}") from None


def component_parameters(structure, scenario: Scenario, overrides: dict) -> dict:
    """``{instance: {parameter: value}}``: the SSD's bindings, then the scenario, then overrides.

    Raises
    ------
    ConfigurationError
        For a name that is not ``instance.parameter`` with a known instance.
    """
    parameters = {name: dict(c.parameters) for name, c in structure.components.items()}
    for source, values in (("scenario " + scenario.id, scenario.parameters),
                           ("--set", overrides)):
        for name, value in values.items():
            instance, dot, parameter = name.partition(".")
            if not dot or instance not in parameters:
                raise ConfigurationError(f"{source}: {name!r} is not <instance>.<parameter> "
                                         f"with an instance of {', '.join(parameters)}")
            parameters[instance][parameter] = value
    return parameters


def output_units(slaves) -> dict:
    """``{"instance.output": unit}`` of every output, from the model descriptions (a
    variable's unit, else its declared type's, else ``""``)."""
    units = {}
    for slave in slaves:
        for name in slave.output_names:
            variable = slave.variables[name]
            declared = getattr(variable.declaredType, "unit", None)
            units[f"{slave.name}.{name}"] = variable.unit or declared or ""
    return units


def run_parameters(slaves, parameters: dict) -> RunParameters:
    """The values of a run that its metrics depend on.

    Parameters
    ----------
    slaves : list of FmuSlave
        The run's FMUs (their model descriptions give the start values).
    parameters : dict
        ``{instance: {parameter: value}}`` as bound, set or overridden
        (:func:`component_parameters`): these win over the start values.

    Returns
    -------
    RunParameters
        ``trajectory.t_start`` and ``T_side`` [s], ``controller.Kn`` and ``fls``, and whether
        ``estimator.mode`` is 2; MODEL.md's default for an instance or variable the SSP lacks.
    """
    by_name = {slave.name: slave for slave in slaves}
    defaults = RunParameters()

    def value(instance, name, default):
        if name in parameters.get(instance, {}):
            return parameters[instance][name]
        variable = getattr(by_name.get(instance), "variables", {}).get(name)
        if variable is None or variable.start is None:
            return default
        if variable.type == "Boolean":
            return variable.start in ("true", "1")
        return float(variable.start)

    return RunParameters(t_start=float(value("trajectory", "t_start", defaults.t_start)),
                         T_side=float(value("trajectory", "T_side", defaults.T_side)),
                         Kn=float(value("controller", "Kn", defaults.Kn)),
                         fls=bool(value("controller", "fls", defaults.fls)),
                         fading=int(value("estimator", "mode", 0)) == 2)


def simulate_scenario(package: Path, scenario_id: str, stop_time: float | None = None,
                      step: float | None = None, algorithm: str = "gauss-seidel",
                      overrides: dict | None = None, observers=(), pacer=None,
                      memory: MemoryRecorder | None = None):
    """Run one scenario of ``package`` in memory; returns ``(scenario, metrics, error, recorder)``.

    ``metrics`` holds MODEL.md §6's keys with ``status`` (``completed``, ``diverged``,
    ``failed`` or ``interrupted``) and, when not completed, ``status_time`` and ``error``;
    non-finite numbers are None; ``timings`` holds the wall time [s] of loading the FMUs,
    initialising and stepping.  ``observers`` are told of every point beside the memory
    recorder (``memory``, a new one by default).  ``pacer`` (a :class:`.real_time.RealTimePacer`),
    when given, paces the run and its deadline statistics join the metrics.  Bad input raises
    :class:`ConfigurationError` before any step.
    """
    memory = MemoryRecorder() if memory is None else memory
    paced = [] if pacer is None else [pacer]
    with tempfile.TemporaryDirectory(prefix="cosim_") as unpacked:
        began = clock.perf_counter()
        ssd = extract_ssp(package, Path(unpacked))
        structure = read_ssd(ssd)
        scenarios = {s.id: s for s in read_scenarios(ssd.parent)}
        if scenario_id not in scenarios:
            raise ConfigurationError(f"unknown scenario {scenario_id!r}; known: "
                                     f"{', '.join(scenarios)}")
        scenario = scenarios[scenario_id]
        parameters = component_parameters(structure, scenario, overrides or {})
        slaves = [FmuSlave(name, ssd.parent / component.source)
                  for name, component in structure.components.items()]
        memory.units = {"time": "s", **output_units(slaves)}
        execution = Execution(slaves, structure.connections, structure.start_time,
                              stop_time if stop_time is not None else structure.stop_time,
                              step if step is not None else structure.step_size,
                              algorithm, [memory, *paced, *observers])
        error = None
        started = clock.perf_counter()
        load_time = started - began
        try:
            execution.run(parameters)
        except ConfigurationError:
            raise  # bad input, not a run: nothing to report
        except CosimError as caught:
            error = caught
        wall_time = clock.perf_counter() - started
    status = execution.status
    if error is not None:
        status = DIVERGED if isinstance(error, FmuDiscard) else FAILED
    metrics = compute_metrics(memory, wall_time, run_parameters(slaves, parameters))
    metrics.update(status=status, scenario=scenario_id, algorithm=algorithm)
    if pacer is not None:
        metrics.update(pacer.statistics())
    metrics["timings"] = {"load": load_time, **execution.timings}
    if status != COMPLETED:
        metrics["status_time"] = execution.time
        if error is not None:
            metrics["error"] = str(error)
    metrics = {k: None if isinstance(v, float) and not math.isfinite(v) else v
               for k, v in metrics.items()}  # strict JSON: no NaN or Infinity
    return scenario, metrics, error, memory


def _write_metrics(folder: Path, metrics: dict):
    (folder / "metrics.json").write_text(json.dumps(metrics, indent=2, allow_nan=False) + "\n",
                                         encoding="utf-8")


def _report(folder: Path, memory, metrics: dict, scenario, plot_separately: bool) -> list[Path]:
    """Write ``metrics.json`` and the plots of a run into ``folder``; the files written."""
    began = clock.perf_counter()
    _write_metrics(folder, metrics)  # before the plots: whatever happens to them, it is kept
    files = [f for f in (folder / "results.csv", folder / "metrics.json") if f.exists()]
    if len(memory.table) > 1:
        files += plot_process.plot_run(memory, folder, f"{scenario.id}: {scenario.description}",
                                       plot_separately)
    metrics["timings"]["report"] = clock.perf_counter() - began
    _write_metrics(folder, metrics)
    return files


def run_scenario(package: Path, scenario_id: str, out: Path | None = None,
                 stop_time: float | None = None,
                 step: float | None = None, algorithm: str = "gauss-seidel",
                 overrides: dict | None = None, csv_every: int = 1,
                 progress: bool | None = None, force: bool = False,
                 real_time: float | None = None, observers=(),
                 plot_separately: bool = True) -> RunResult:
    """Run one scenario of ``package``; with ``out``, write ``out/<id>/``: results.csv,
    metrics.json, plots.

    Parameters
    ----------
    package : Path
        The ``.ssp`` file.
    scenario_id : str
        A scenario of the package (see :func:`..ssp_io.package.list_scenarios`).
    out : Path, optional
        Results folder; the run writes into ``out/<scenario_id>/``.  Without, nothing is
        written: the result holds what was recorded.
    stop_time, step : float, optional
        Override the SSD's default experiment [s].
    algorithm : str
        ``gauss-seidel`` (default) or ``jacobi``.
    overrides : dict, optional
        ``{"instance.parameter": value}`` applied after the scenario.
    csv_every : int
        Write every ``csv_every``-th communication point to ``results.csv`` and the result's
        signals (the metrics use all).
    progress : bool, optional
        Show a progress bar (default: when the terminal is interactive).
    force : bool
        Replace the results of an earlier run in ``out/<scenario_id>/``.
    real_time : float, optional
        Pace the run so that simulated time advances ``real_time`` times as fast as the wall
        clock (see :mod:`.real_time`); the metrics gain the deadline statistics.
    observers : sequence, optional
        Told of every point besides the recorders (a progress display of several runs).
    plot_separately : bool
        Have the figures drawn by this process's plot process, started as the stepping
        begins so that it imports matplotlib meanwhile on another core (see
        :mod:`..reporting.plot_process`); without, they are drawn here after the run.  Where
        other runs keep every core busy (the workers of :mod:`.concurrent_runs`), the plot
        process's imports would only add work.

    Returns
    -------
    RunResult
        With ``error`` set (and ``metrics["status"]`` not ``completed``) when an FMU stopped
        the run; the files up to that point are written all the same.

    Raises
    ------
    ConfigurationError
        For bad input, before anything is simulated: an unknown scenario, parameters or
        connections, a step that does not divide the run, an output folder that cannot be
        written or holds earlier results, parameters an FMU refuses.
    KeyboardInterrupt
        After writing the results of an interrupted run (``"status": "interrupted"``).
    """
    if csv_every < 1:
        raise ConfigurationError(f"csv_every = {csv_every}: must be >= 1")
    folder = None if out is None else Path(out) / scenario_id
    if folder is not None:
        claim_output(folder, RESULT_FILES, force)
    pacer = None if real_time is None else RealTimePacer(real_time)
    memory = MemoryRecorder()
    observers = [ProgressBar(scenario_id, disable=None if progress is None else not progress,
                             live=None if pacer is None else pacer.live), *observers]
    if folder is not None:
        observers.insert(0, CsvRecorder(folder / "results.csv", every=csv_every, source=memory))
        if plot_separately:
            observers.append(plot_process.StartsWithTheRun())
    scenario, metrics, error, memory = simulate_scenario(package, scenario_id, stop_time, step,
                                                         algorithm, overrides, observers, pacer,
                                                         memory)
    files = [] if folder is None else _report(folder, memory, metrics, scenario, plot_separately)
    result = RunResult(scenario_id, folder, metrics, error, files, memory, scenario.description,
                       csv_every)
    if metrics["status"] == INTERRUPTED:
        raise KeyboardInterrupt
    return result
