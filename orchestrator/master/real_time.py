"""Pacing a run against the wall clock (``cosim run --real-time``), a rehearsal of a
hardware-in-the-loop run.

Communication point k (simulated time t₀ + k·h) has the deadline ``w₀ + k·h / factor`` on
the wall clock, w₀ being the moment point 0 was ready.  A point is *ready* when its exchange
is done (the values of every FMU at that point are known); its lateness is how long after its
deadline that happened (0 when on time), and a point ready after its deadline is a *missed
deadline*.  After a point is ready the loop waits for its deadline before stepping on, so
simulated time advances ``factor`` times as fast as the wall clock and a late point does not
shift the later deadlines.
"""

from __future__ import annotations

import math
import time as clock

import numpy as np

#: Keys the pacer adds to ``metrics.json``: the target and the deadline statistics [s].
PACING_METRICS = ("real_time_factor_target", "deadlines", "missed_deadlines", "lateness_max",
                  "lateness_mean", "lateness_p99")
#: The last part of a wait is spun rather than slept: ``time.sleep`` wakes up ~0.1 ms late.
_SPIN = 2e-4


def checked_factor(factor: float) -> float:
    """``factor`` as a float.

    Raises
    ------
    ValueError
        Unless it is a positive finite number.
    """
    if not (math.isfinite(factor) and factor > 0):
        raise ValueError(f"--real-time {factor!r}: the factor must be a positive number")
    return float(factor)


class RealTimePacer:
    """An observer that holds each communication point until its deadline.

    Parameters
    ----------
    factor : float
        Simulated seconds per wall-clock second (1: real time; 2: twice as fast).

    Raises
    ------
    ValueError
        If ``factor`` is not a positive finite number.
    """

    def __init__(self, factor: float):
        self.factor = checked_factor(factor)
        self._lateness = None
        self._origin = self._start = 0.0
        self._points = 0
        self._missed = 0
        self._worst = 0.0

    def started(self, columns, steps):
        self._lateness = np.zeros(steps)
        self._points = self._missed = 0
        self._worst = 0.0

    def step_complete(self, step, time, values):
        now = clock.perf_counter()
        if step == 0:
            self._origin, self._start = now, time
            return
        deadline = self._origin + (time - self._start) / self.factor
        late = now - deadline
        if late > 0.0:
            self._lateness[self._points] = late
            self._missed += 1
            self._worst = max(self._worst, late)
        else:
            if -late > _SPIN:
                clock.sleep(-late - _SPIN)
            while clock.perf_counter() < deadline:
                pass
        self._points += 1

    def finished(self, status):
        pass

    def live(self) -> dict:
        """What the progress display shows: missed deadlines and worst lateness so far."""
        return {"missed": self._missed, "late max": f"{self._worst * 1e3:.2f} ms"}

    def statistics(self) -> dict:
        """:data:`PACING_METRICS` over the points after point 0 [s]; lateness 0 when on time."""
        lateness = self._lateness[:self._points] if self._lateness is not None else np.zeros(0)
        have = lateness.size > 0
        return {"real_time_factor_target": self.factor,
                "deadlines": int(lateness.size),
                "missed_deadlines": int(self._missed),
                "lateness_max": float(lateness.max()) if have else 0.0,
                "lateness_mean": float(lateness.mean()) if have else 0.0,
                "lateness_p99": float(np.percentile(lateness, 99)) if have else 0.0}
