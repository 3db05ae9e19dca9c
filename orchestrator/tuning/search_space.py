"""What ``cosim tune`` searches and for what: the varied dimensions, the objectives and the
constraints, parsed from the command line and checked against the package before any run.

A dimension is one tunable parameter (``--vary controller.Ks=1:100:log``), or one factor that
scales the scenario's values of several parameters together (``--scale
controller.Kp,controller.Kd=0.2:20:log``: Kp = g·Kp₀ and Kd = g·Kd₀).  Only parameters an
FMU declares ``causality="parameter"``, ``variability="tunable"`` and of type Real are varied:
those are the gains and noise levels a tuning means; the structural switches and the physical
constants are ``fixed`` and are set with ``--set`` instead.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
import math
from pathlib import Path
import re
import tempfile

from ..errors import ConfigurationError
from ..reporting.metrics import METRIC_NAMES
from ..sweeps.sweep import SEED_PARAMETER

#: The metrics a tune may minimise or constrain: every metric of a run but its timings.
TUNABLE_METRICS = tuple(m for m in METRIC_NAMES
                        if m not in ("simulated_time", "wall_time", "real_time_factor"))
#: Objectives a tune minimises at most (the plots and the Pareto front are for two).
MAX_OBJECTIVES = 2
_CONSTRAINT = re.compile(r"^\s*([A-Za-z_][A-Za-z0-9_]*)\s*(<=|>=)\s*(\S+)\s*$")


@dataclass(frozen=True)
class Dimension:
    """One quantity the optimizer chooses.

    Attributes
    ----------
    name : str
        ``instance.parameter``, or ``scale(instance.a,instance.b)`` for a factor.
    low, high : float
        Its range (inclusive).
    log : bool
        Searched on a logarithmic scale.
    parameters : tuple of str
        The parameters it sets.
    scale : bool
        A factor of the parameters' nominal values rather than a parameter's value.
    nominal : tuple of float
        The scenario's values of ``parameters`` (after ``--set``), filled by :func:`checked`.
    """

    name: str
    low: float
    high: float
    log: bool
    parameters: tuple
    scale: bool = False
    nominal: tuple = ()

    def overrides(self, value: float) -> dict:
        """``{parameter: value}`` for the dimension at ``value``."""
        if self.scale:
            return {p: value * n for p, n in zip(self.parameters, self.nominal)}
        return {self.parameters[0]: value}

    @property
    def paper_value(self) -> float:
        """The scenario's own value: its parameter's, or 1 for a factor."""
        return 1.0 if self.scale else self.nominal[0]


@dataclass(frozen=True)
class Constraint:
    """``metric <= bound`` (or ``>=``), on the trial's mean over the seeds."""

    metric: str
    operator: str
    bound: float

    def violation(self, value: float) -> float:
        """How far ``value`` is outside (> 0), or inside (≤ 0)."""
        return value - self.bound if self.operator == "<=" else self.bound - value

    def __str__(self):
        return f"{self.metric}{self.operator}{self.bound!r}"


def _number(text: str, where: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise ConfigurationError(f"{where}: {text!r} is not a number") from None
    if not math.isfinite(value):
        raise ConfigurationError(f"{where}: {text!r} is not a finite number")
    return value


def parse_dimension(text: str, scale: bool = False) -> Dimension:
    """``NAME=LO:HI[:log]`` (``--vary``), or ``NAME,NAME...=LO:HI[:log]`` (``--scale``).

    Raises
    ------
    ConfigurationError
        For a malformed assignment, LO ≥ HI, or a bound ≤ 0 with ``:log``.
    """
    option = "--scale" if scale else "--vary"
    names, sep, bounds = text.partition("=")
    parts = bounds.strip().split(":")
    form = "NAME[,NAME...]=LO:HI[:log]" if scale else "INSTANCE.PARAMETER=LO:HI[:log]"
    if not sep or not names.strip() or len(parts) not in (2, 3) or (
            len(parts) == 3 and parts[2].strip() != "log"):
        raise ConfigurationError(f"{option} {text!r}: expected {form}")
    where = f"{option} {text}"
    low, high = (_number(p.strip(), where) for p in parts[:2])
    log = len(parts) == 3
    if low >= high:
        raise ConfigurationError(f"{where}: LO = {low:g} must be below HI = {high:g}")
    if log and low <= 0.0:
        raise ConfigurationError(f"{where}: a logarithmic range needs LO > 0 (LO = {low:g})")
    parameters = tuple(n.strip() for n in names.split(",")) if scale else (names.strip(),)
    if not all(parameters) or (not scale and "," in names):
        raise ConfigurationError(f"{option} {text!r}: expected {form}")
    name = f"scale({','.join(parameters)})" if scale else parameters[0]
    return Dimension(name, low, high, log, parameters, scale)


def parse_constraint(text: str) -> Constraint:
    """``METRIC<=VALUE`` or ``METRIC>=VALUE``.

    Raises
    ------
    ConfigurationError
        For another form, an unknown metric or a bound that is not a finite number.
    """
    match = _CONSTRAINT.match(text)
    if match is None:
        raise ConfigurationError(f"--constraint {text!r}: expected METRIC<=VALUE or "
                                 "METRIC>=VALUE")
    metric, operator, bound = match.groups()
    checked_metric(metric, "--constraint")
    return Constraint(metric, operator, _number(bound, f"--constraint {text}"))


def checked_metric(metric: str, option: str = "--objective") -> str:
    """``metric`` if a tune can use it; ConfigurationError listing those it can otherwise."""
    if metric not in TUNABLE_METRICS:
        raise ConfigurationError(f"{option} {metric}: unknown metric; one of "
                                 f"{', '.join(TUNABLE_METRICS)}")
    return metric


def checked_objectives(objectives) -> tuple:
    """One or two known metrics, none twice."""
    objectives = tuple(objectives)
    if not 1 <= len(objectives) <= MAX_OBJECTIVES or len(set(objectives)) != len(objectives):
        raise ConfigurationError(f"--objective: one or two different metrics (given: "
                                 f"{', '.join(objectives) or 'none'})")
    return tuple(checked_metric(m) for m in objectives)


def _declared_parameters(folder: Path, structure) -> dict:
    """``{"instance.parameter": ModelVariable}`` of every component's parameters."""
    from fmpy import read_model_description
    found = {}
    for instance, component in structure.components.items():
        description = read_model_description(str(folder / component.source), validate=False)
        for variable in description.modelVariables:
            if variable.causality == "parameter":
                found[f"{instance}.{variable.name}"] = variable
    return found


def checked(package: Path, scenario_id: str, dimensions, settings: dict) -> list[Dimension]:
    """The dimensions, each checked against the package and given its nominal values.

    Parameters
    ----------
    package : Path
        The SSP package.
    scenario_id : str
        The scenario tuned (known to the package).
    dimensions : list of Dimension
        As parsed.
    settings : dict
        ``--set``: fixed for every trial.

    Raises
    ------
    ConfigurationError
        For a parameter no FMU has, one that is not a tunable Real parameter, the seed, one
        given twice or also in ``settings``, or a factor of a parameter whose value is 0.
    """
    from ..master.scenario import component_parameters
    from ..ssp_io.package import extract_ssp, read_scenarios
    from ..ssp_io.system_structure import read_ssd
    with tempfile.TemporaryDirectory(prefix="cosim_tune_") as folder:
        ssd = extract_ssp(package, Path(folder))
        structure = read_ssd(ssd)
        scenario = {s.id: s for s in read_scenarios(ssd.parent)}[scenario_id]
        declared = _declared_parameters(ssd.parent, structure)
    bound = component_parameters(structure, scenario, settings)
    tunable = sorted(n for n, v in declared.items()
                     if v.variability == "tunable" and v.type in ("Real", "Float64"))
    seen, result = set(), []
    for dimension in dimensions:
        nominal = []
        for name in dimension.parameters:
            if name == SEED_PARAMETER:
                raise ConfigurationError(f"{name}: the noise seeds are set with --seeds")
            variable = declared.get(name)
            if variable is None:
                raise ConfigurationError(f"unknown parameter {name!r}: no FMU of the package "
                                         f"has it; tunable: {', '.join(tunable)}")
            if name not in tunable:
                raise ConfigurationError(
                    f"{name} is a {variable.variability} {variable.type} parameter: a tune "
                    f"varies tunable Real parameters ({', '.join(tunable)}); set it with --set")
            if name in seen:
                raise ConfigurationError(f"{name} is varied twice")
            if name in settings:
                raise ConfigurationError(f"{name} is both varied and set with --set")
            seen.add(name)
            instance, _, parameter = name.partition(".")
            nominal.append(float(bound[instance].get(parameter, variable.start)))
        if dimension.scale and not all(nominal):
            zero = [n for n, v in zip(dimension.parameters, nominal) if v == 0.0]
            raise ConfigurationError(f"--scale {dimension.name}: {', '.join(zero)} is 0 in "
                                     f"{scenario_id}, so a factor does not change it")
        result.append(replace(dimension, nominal=tuple(nominal)))
    if not result:
        raise ConfigurationError("nothing to tune: give --vary or --scale")
    return result


@dataclass(frozen=True)
class TuneSetup:
    """Everything a tune is defined by (``DIR/tune.json``), but its number of trials.

    Attributes
    ----------
    scenario : str
        The scenario tuned.
    dimensions : tuple of Dimension
        Checked (:func:`checked`).
    objectives : tuple of str
        Minimised.
    constraints : tuple of Constraint
        On the trials' means.
    seeds : int
        Noise seeds 1..``seeds`` per trial.
    settings : dict
        ``--set``, for every run.
    stop_time, step : float or None
        Of every run (None: the SSD's).
    seed : int
        The sampler's.
    """

    scenario: str
    dimensions: tuple
    objectives: tuple
    constraints: tuple
    seeds: int
    settings: dict
    stop_time: float | None = None
    step: float | None = None
    seed: int = 0

    def as_json(self) -> dict:
        """The setup as ``tune.json`` holds it."""
        return {"scenario": self.scenario,
                "dimensions": [{"name": d.name, "low": d.low, "high": d.high, "log": d.log,
                                "parameters": list(d.parameters), "scale": d.scale,
                                "nominal": list(d.nominal)} for d in self.dimensions],
                "objectives": list(self.objectives),
                "constraints": [str(c) for c in self.constraints], "seeds": self.seeds,
                "set": self.settings, "stop_time": self.stop_time, "step": self.step,
                "seed": self.seed}
