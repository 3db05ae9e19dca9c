"""A call sequence that crashed or hung its process, read back and shrunk in fresh processes.

hypothesis shrinks a sequence that breaks an invariant inside the probe; a sequence that
kills the process takes hypothesis with it.  So the checker reads the sequence back from
the dead probe's journal and shrinks it itself: delta debugging (Zeller's ddmin) over the
calls, each candidate replayed in a fresh process (:func:`.fmu_probes.sequences.replay`),
kept when it still fails the same way (the same signal, or a hang), within a budget of
replays.
"""

from __future__ import annotations

import time

from .isolation import HANG_TIMEOUT, Outcome, run_probe


def crashed_sequence(journal: list) -> list[dict]:
    """The calls of the sequence a journal ends in (from its last ``sequence`` line)."""
    start = max((i for i, entry in enumerate(journal) if "sequence" in entry), default=-1)
    return [entry["step"] for entry in journal[start + 1:]
            if "step" in entry and entry["step"]["f"] != "freeInstance"]


def _failure(outcome: Outcome) -> tuple:
    """How a probe failed: its verdict and the signal or exit (not the FMI call: a call that
    corrupts memory can kill the process a few calls later)."""
    return outcome.verdict, outcome.detail.split(" ", 1)[0]


def shrink(spec: dict, calls: list[dict], original: Outcome, python=None,
           hang_timeout: float = HANG_TIMEOUT, budget: int = 40,
           seconds: float = 300.0) -> tuple[list[dict], Outcome | None]:
    """The smallest sub-sequence of ``calls`` found that fails as ``original`` did.

    Parameters
    ----------
    spec : dict
        The sequences probe's spec (``fmu``, ``foreign_fmus``).
    calls : list of dict
        The sequence read back from the journal.
    original : Outcome
        The probe's outcome: a candidate counts when it crashes with the same signal (or
        hangs).
    python, hang_timeout
        As for :func:`.isolation.run_probe`.
    budget : int
        Replays at most.
    seconds : float
        Time at most [s].

    Returns
    -------
    (list of dict, Outcome or None)
        The shrunk sequence and the outcome of its replay (None: no replay reproduced it,
        the sequence is returned as read).
    """
    started, replays = time.monotonic(), 0
    confirmed = None

    def still_fails(candidate):
        nonlocal replays, confirmed
        if replays >= budget or time.monotonic() - started > seconds:
            return False
        replays += 1
        outcome = run_probe("replay", {**spec, "calls": candidate}, python, hang_timeout)
        if _failure(outcome) == _failure(original):
            confirmed = outcome
            return True
        return False

    if not still_fails(calls):
        return calls, None
    granularity = 2
    while len(calls) >= 2:
        size = max(len(calls) // granularity, 1)
        chunks = [calls[i:i + size] for i in range(0, len(calls), size)]
        for i in range(len(chunks)):
            complement = [c for j, chunk in enumerate(chunks) if j != i for c in chunk]
            if still_fails(complement):
                calls, granularity = complement, max(granularity - 1, 2)
                break
        else:
            if granularity >= len(calls):
                break
            granularity = min(granularity * 2, len(calls))
        if replays >= budget or time.monotonic() - started > seconds:
            break
    return calls, confirmed
