"""``cosim check``'s table for each FMU: the static checks, the contract, the call sequences.

A co-simulation FMU gets the rows of the FMI contract, of what real hosts do and its call
sequences; a Model Exchange FMU the rows of Model Exchange and its call sequences; an FMU
with both interfaces all of them."""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor, as_completed
from dataclasses import asdict, dataclass, field
import math
import os
from pathlib import Path
import time

import fmpy

from . import static
from .crash_shrinking import crashed_sequence, shrink
from .fmu_probes.calls import describe
from .fmu_probes import contract, hosting, model_exchange
from .isolation import HANG_TIMEOUT, kill_running_probes, run_probe

#: The probes' rows of a co-simulation FMU, in table order: the FMI contract, then what real
#: hosts do.
PROBES = {**contract.PROBES, **hosting.PROBES}
#: The rows of a Model Exchange FMU.
MODEL_EXCHANGE_PROBES = model_exchange.PROBES

#: Verdicts under which a row holds (``n/a``: the FMU declares nothing the row could check).
PASSING = ("holds", "n/a")


@dataclass
class Row:
    """One row of the table.

    Attributes
    ----------
    fmu : str
        The FMU's path.
    check : str
        The row's key (``life_cycle``, ``sequences``...).
    title : str
        What the row checks.
    verdict : str
        ``holds``, ``n/a``, ``fails``, ``crashed`` or ``hung``.
    detail : str
        One line: what was seen, or why it fails.
    data : dict
        What the probe saw (see each probe's docstring).
    seconds : float
        Time taken [s].
    output : str
        For a row that does not hold: what the probe process printed, its traceback.
    """

    fmu: str
    check: str
    title: str
    verdict: str
    detail: str = ""
    data: dict = field(default_factory=dict)
    seconds: float = 0.0
    output: str = ""

    @property
    def passed(self) -> bool:
        return self.verdict in PASSING

    def as_json(self) -> dict:
        """The row as JSON data (a non-finite number as the string ``"nan"``, ``"inf"``, ``"-inf"``)."""
        return _finite_json({**asdict(self), "passed": self.passed})


def _finite_json(value):
    if isinstance(value, float) and not math.isfinite(value):
        return "nan" if value != value else ("inf" if value > 0 else "-inf")
    if isinstance(value, dict):
        return {k: _finite_json(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_finite_json(v) for v in value]
    return value


@dataclass(frozen=True)
class CheckOptions:
    """How ``cosim check`` probes each FMU.

    Attributes
    ----------
    sequences : int
        Random call sequences per FMU (0: none).
    seed : int
        The seed of the sequences.
    start_values : dict
        Start values of the probes' runs (name: value), for every FMU that has the name.
    inputs_csv : str or None
        Input rows of the probes' runs (a header of names; see :class:`.fmu_probes.driving.Drive`).
    python : str or None
        The interpreter of the probe processes (default: this one).
    hang_timeout : float
        Seconds without an answer after which a probe is killed as hung [s].
    jobs : int
        Probe processes at a time.
    checks : tuple of str or None
        Only these rows (default: all).
    """

    sequences: int = 100
    seed: int = 0
    start_values: dict = field(default_factory=dict)
    inputs_csv: str | None = None
    python: str | None = None
    hang_timeout: float = HANG_TIMEOUT
    jobs: int = max(os.cpu_count() or 1, 1)
    checks: tuple | None = None


#: The key of the call sequences' row (of the co-simulation and the Model Exchange interface).
SEQUENCES, MODEL_EXCHANGE_SEQUENCES = "sequences", "me_sequences"

#: Per interface (the model description's attribute): its probes' rows, its sequences' row,
#: and the ``interface`` its probes are handed.
INTERFACES = {"coSimulation": (PROBES, SEQUENCES, "CoSimulation"),
              "modelExchange": (MODEL_EXCHANGE_PROBES, MODEL_EXCHANGE_SEQUENCES,
                                "ModelExchange")}


def check_names() -> list[str]:
    """The keys of every row, in table order (what ``--only`` takes)."""
    return [*static.CHECKS, *PROBES, SEQUENCES, *MODEL_EXCHANGE_PROBES, MODEL_EXCHANGE_SEQUENCES]


def _wanted(options, name):
    return options.checks is None or name in options.checks


def _static_rows(fmu, options):
    rows = []
    for name, (check, title) in static.CHECKS.items():
        if _wanted(options, name):
            started = time.monotonic()
            try:
                verdict, detail = check(fmu)
            except Exception as error:  # an archive that is not one, an unreadable XML
                verdict, detail = "fails", f"{type(error).__name__}: {error}"
            rows.append(Row(str(fmu), name, title, verdict, detail,
                            seconds=time.monotonic() - started))
    return rows


def _spec(fmu, description, options):
    names = {v.name for v in description.modelVariables}
    inputs = options.inputs_csv and str(Path(options.inputs_csv).resolve())
    return {"fmu": str(Path(fmu).resolve()), "inputs_csv": inputs,
            "start_values": {k: v for k, v in options.start_values.items() if k in names}}


def _probe_row(fmu, name, title, spec, options):
    outcome = run_probe(name, spec, options.python, options.hang_timeout)
    return outcome, Row(str(fmu), name, title, outcome.verdict, outcome.detail, outcome.data,
                        outcome.seconds, "" if outcome.verdict in PASSING else outcome.output)


def _contract_row(fmu, name, title, spec, options):
    return _probe_row(fmu, name, title, spec, options)[1]


def _sequence_row(fmu, name, title, spec, options):
    spec = {**spec, "count": options.sequences, "seed": options.seed}
    outcome, row = _probe_row(fmu, name, title, spec, options)
    if outcome.verdict in ("crashed", "hung"):
        number = max((e["sequence"] for e in outcome.journal if "sequence" in e), default=0)
        calls, replayed = shrink(spec, crashed_sequence(outcome.journal), outcome,
                                 options.python, options.hang_timeout)
        if replayed:
            how, which = replayed.detail, f"minimal sequence ({len(calls)} calls)"
        else:  # it needed what earlier sequences of the process left behind
            how, which = outcome.detail, (f"not reproduced alone in a fresh process; the "
                                          f"sequence ({len(calls)} calls)")
        row.detail = f"{how}, in sequence {number}; {which}: " + ", ".join(map(describe, calls))
        row.data = {"sequence": calls}
        row.seconds = outcome.seconds + (replayed.seconds if replayed else 0.0)
    return row


def _guarded(make, fmu, name, title, *arguments):
    """``make(...)``'s row, or a row naming the checker's own failure (never an exception)."""
    try:
        return make(*arguments)
    except Exception as error:
        return Row(str(fmu), name, title, "crashed", f"the checker failed: "
                   f"{type(error).__name__}: {error}")


def check_fmus(fmus, options: CheckOptions = CheckOptions(), progress=None) -> list[Row]:
    """Every row of ``cosim check`` for each of ``fmus``.

    Parameters
    ----------
    fmus : sequence of path
        FMI 2.0 or 3.0 FMUs (co-simulation, Model Exchange or both).
    options : CheckOptions
        How to probe them.
    progress : callable, optional
        Called with each row when it is done.

    Returns
    -------
    list of Row
        Per FMU: the static rows, then per interface its probes' rows and its sequences' row,
        in table order.

    Raises
    ------
    ValueError
        An FMU that does not exist.
    """
    fmus = [Path(f) for f in fmus]
    for fmu in fmus:
        if not fmu.is_file():
            raise ValueError(f"{fmu}: no such FMU")
    unknown = sorted(set(options.checks or ()) - set(check_names()))
    if unknown:
        raise ValueError(f"no check {', '.join(unknown)}; the checks: {', '.join(check_names())}")
    tables, loadable = [], {}
    for fmu in fmus:
        rows = _static_rows(fmu, options)
        description, problem = _probed(fmu)
        if problem is not None:
            rows.append(problem)
        else:
            loadable[fmu] = description
        tables.append(rows)
    done = [row for rows in tables for row in rows]
    try:
        with ThreadPoolExecutor(max_workers=max(options.jobs, 1)) as pool:
            futures = {}
            for fmu, rows in zip(fmus, tables):
                if fmu not in loadable:
                    continue
                for attribute, (probes, sequences, interface) in INTERFACES.items():
                    if getattr(loadable[fmu], attribute) is None:
                        continue
                    spec = {**_spec(fmu, loadable[fmu], options), "interface": interface}
                    for name, (_, title) in probes.items():
                        if _wanted(options, name):
                            futures[pool.submit(_guarded, _contract_row, fmu, name, title, fmu,
                                                name, title, spec, options)] = (rows, len(rows))
                            rows.append(None)
                    if options.sequences and _wanted(options, sequences):
                        others = [str(f.resolve()) for f in loadable
                                  if f != fmu and getattr(loadable[f], attribute) is not None]
                        title = (f"{options.sequences} random call sequences (seed "
                                 f"{options.seed})" + ("" if sequences == SEQUENCES else
                                                       ", Model Exchange"))
                        futures[pool.submit(_guarded, _sequence_row, fmu, sequences, title, fmu,
                                            sequences, title, {**spec, "foreign_fmus": others},
                                            options)] = (rows, len(rows))
                        rows.append(None)
            for row in done:
                progress and progress(row)
            for future in as_completed(futures):
                rows, index = futures[future]
                rows[index] = future.result()
                progress and progress(rows[index])
    except BaseException:  # Ctrl-C or a bug: no probe process outlives the checker
        kill_running_probes()
        raise
    return [row for rows in tables for row in rows]


def _probed(fmu) -> tuple:
    """``(model description, None)`` of an FMU the probes can drive, else ``(None, the row
    that says why not)``."""
    try:
        description = fmpy.read_model_description(str(fmu))
    except Exception as error:  # not a zip, no modelDescription.xml, not XML
        return None, Row(str(fmu), "model_description", "the model description is read",
                         "fails", f"{type(error).__name__}: {error}")
    if not description.fmiVersion.startswith(("2.", "3.")):
        return None, Row(str(fmu), "fmi_version", "FMI 2.0 or 3.0", "fails",
                         f"fmiVersion {description.fmiVersion!r}: the probes drive FMI 2.0 "
                         "and 3.0")
    if description.coSimulation is None and description.modelExchange is None:
        return None, Row(str(fmu), "interface", "a co-simulation or Model Exchange interface",
                         "fails", "the FMU has neither a co-simulation nor a Model Exchange "
                         "interface")
    return description, None
