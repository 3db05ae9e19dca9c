"""``cosim check``'s table for each FMU: the static checks, the contract, the call sequences."""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
from dataclasses import asdict, dataclass, field
import os
from pathlib import Path
import time

import fmpy

from . import static
from .crash_shrinking import crashed_sequence, shrink
from .fmu_probes.calls import describe
from .fmu_probes.contract import PROBES
from .isolation import HANG_TIMEOUT, run_probe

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
    """

    fmu: str
    check: str
    title: str
    verdict: str
    detail: str = ""
    data: dict = field(default_factory=dict)
    seconds: float = 0.0

    @property
    def passed(self) -> bool:
        return self.verdict in PASSING

    def as_json(self) -> dict:
        return {**asdict(self), "passed": self.passed}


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
    return Row(str(fmu), name, title, outcome.verdict, outcome.detail, outcome.data,
               outcome.seconds)


def _sequence_row(fmu, spec, options):
    title = f"{options.sequences} random call sequences (seed {options.seed})"
    spec = {**spec, "count": options.sequences, "seed": options.seed}
    outcome = run_probe("sequences", spec, options.python, options.hang_timeout)
    row = Row(str(fmu), "sequences", title, outcome.verdict, outcome.detail, outcome.data,
              outcome.seconds)
    if outcome.verdict in ("crashed", "hung"):
        number = max((e["sequence"] for e in outcome.journal if "sequence" in e), default=0)
        calls, replayed = shrink(spec, crashed_sequence(outcome.journal), options.python,
                                 options.hang_timeout)
        how = replayed.detail if replayed else outcome.detail + " (not reproduced in a replay)"
        row.detail = (f"{how}, in sequence {number}; minimal sequence ({len(calls)} calls): "
                      + ", ".join(map(describe, calls)))
        row.data = {"sequence": calls}
        row.seconds = outcome.seconds + (replayed.seconds if replayed else 0.0)
    return row


def check_fmus(fmus, options: CheckOptions = CheckOptions(), progress=None) -> list[Row]:
    """Every row of ``cosim check`` for each of ``fmus``.

    Parameters
    ----------
    fmus : sequence of path
        FMI 2.0 or 3.0 co-simulation FMUs.
    options : CheckOptions
        How to probe them.
    progress : callable, optional
        Called with each row when it is done.

    Returns
    -------
    list of Row
        Per FMU: the static rows, the contract rows, the sequences' row, in table order.

    Raises
    ------
    ValueError
        An FMU that does not exist.
    """
    fmus = [Path(f) for f in fmus]
    for fmu in fmus:
        if not fmu.is_file():
            raise ValueError(f"{fmu}: no such FMU")
    jobs, ordered = [], []
    with ThreadPoolExecutor(max_workers=max(options.jobs, 1)) as pool:
        for fmu in fmus:
            rows = _static_rows(fmu, options)
            for row in rows:
                progress and progress(row)
            ordered.append(rows)
            try:
                description = fmpy.read_model_description(str(fmu))
            except Exception as error:
                ordered.append([Row(str(fmu), "model_description", "the model description is read",
                                    "fails", f"{type(error).__name__}: {error}")])
                continue
            if description.coSimulation is None:
                ordered.append([Row(str(fmu), "co_simulation", "a co-simulation interface",
                                    "fails", "the FMU has no co-simulation interface")])
                continue
            spec = _spec(fmu, description, options)
            futures = [pool.submit(_probe_row, fmu, name, title, spec, options)
                       for name, (_, title) in PROBES.items() if _wanted(options, name)]
            if options.sequences and _wanted(options, "sequences"):
                others = [str(f.resolve()) for f in fmus if f != fmu]
                futures.append(pool.submit(_sequence_row, fmu, {**spec, "foreign_fmus": others},
                                           options))
            if progress:
                for future in futures:
                    future.add_done_callback(lambda done: progress(done.result()))
            jobs.append(futures)
            ordered.append(futures)
    return [row if isinstance(row, Row) else row.result() for rows in ordered for row in rows]
