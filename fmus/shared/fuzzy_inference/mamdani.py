"""Closed-form min/max/centroid inference for two-input Mamdani systems.

Every membership function is piecewise linear: sampled on its universe and linear between
the samples, as scikit-fuzzy represents it; :class:`PiecewiseLinear` keeps its vertices.
With rule strengths ``c_j = max over rules (min(μ_a, μ_b))`` per output term, the
aggregated output ``μ(y) = max_j min(c_j, MF_j(y))`` is again piecewise linear; its
breakpoints are the vertices, the cut points ``MF_j(y) = c_j`` and the crossings of the
clipped terms, all found in closed form, so the centroid ``∫yμ / ∫μ`` is exact.

scikit-fuzzy itself adds the cut points to the sampled output universe but not the
crossings of two clipped terms, so it agrees with the exact centroid to the resolution of
that universe (the tests bound the difference).
"""

from __future__ import annotations

from bisect import bisect_right
from dataclasses import dataclass
import math

import numpy as np

_COLLINEAR = 1e-9


@dataclass(frozen=True)
class PiecewiseLinear:
    """A function linear between the vertices ``xs`` (ascending), constant outside them."""

    xs: tuple
    ys: tuple

    @classmethod
    def from_samples(cls, universe, values) -> "PiecewiseLinear":
        """Vertices of the linear interpolant of ``values`` sampled on ``universe``."""
        x = np.asarray(universe, dtype=float)
        y = np.asarray(values, dtype=float)
        slopes = np.diff(y) / np.diff(x)
        scale = max(1.0, float(np.abs(slopes).max()))
        keep = [0] + [i for i in range(1, len(x) - 1)
                      if abs(slopes[i] - slopes[i - 1]) > _COLLINEAR * scale] + [len(x) - 1]
        return cls(tuple(float(x[i]) for i in keep), tuple(float(y[i]) for i in keep))

    def __call__(self, value: float) -> float:
        xs, ys = self.xs, self.ys
        if value <= xs[0]:
            return ys[0]
        if value >= xs[-1]:
            return ys[-1]
        i = bisect_right(xs, value) - 1
        t = (value - xs[i]) / (xs[i + 1] - xs[i])
        return ys[i] + t * (ys[i + 1] - ys[i])


class _Partition:
    """The terms of one variable, cut at the union of their vertices into linear pieces.

    ``labels`` names the terms by index; ``pieces[i]`` lists ``(index, slope, intercept)``
    for every term that is not zero throughout ``[breaks[i], breaks[i+1]]``.
    """

    def __init__(self, terms: dict[str, PiecewiseLinear]):
        self.labels = tuple(terms)
        self.breaks = tuple(sorted({x for f in terms.values() for x in f.xs}))
        self.pieces = []
        for lo, hi in zip(self.breaks, self.breaks[1:]):
            interval = []
            for index, f in enumerate(terms.values()):
                y_lo, y_hi = f(lo), f(hi)
                if y_lo > 0.0 or y_hi > 0.0:
                    slope = (y_hi - y_lo) / (hi - lo)
                    interval.append((index, slope, y_lo - slope * lo))
            self.pieces.append(tuple(interval))
        self._last = len(self.pieces) - 1

    def memberships(self, value: float):
        """``(index, μ)`` of the terms with non-zero membership of ``value`` (clipped)."""
        breaks = self.breaks
        if value < breaks[0]:
            value = breaks[0]
        elif value > breaks[-1]:
            value = breaks[-1]
        i = bisect_right(breaks, value) - 1
        if i > self._last:
            i = self._last
        found = []
        for index, slope, intercept in self.pieces[i]:
            mu = slope * value + intercept
            if mu > 0.0:
                found.append((index, mu))
        return found


class TwoInputMamdani:
    """Evaluate a :class:`.definitions.TwoInputSystem` exactly and fast.

    Parameters
    ----------
    system : TwoInputSystem
        Its triangular sets and rules (min conjunction, max aggregation, centroid).

    Raises
    ------
    ValueError
        If an output interval is covered by more than two sets (the closed-form centroid
        handles at most two overlapping terms).
    """

    def __init__(self, system):
        self._first = _Partition(system.first.functions())
        self._second = _Partition(system.second.functions())
        self._output = _Partition(system.output.functions())
        if any(len(pieces) > 2 for pieces in self._output.pieces):
            raise ValueError(f"more than two sets of {system.output.label} overlap")
        first_index = {label: i for i, label in enumerate(self._first.labels)}
        second_index = {label: i for i, label in enumerate(self._second.labels)}
        out_index = {label: i for i, label in enumerate(self._output.labels)}
        # _table[a][b]: index of the output term of the rule (a, b), or None.
        self._table = [[None] * len(second_index) for _ in first_index]
        for (a, b), out in system.rules.items():
            self._table[first_index[a]][second_index[b]] = out_index[out]
        self._intervals = tuple(_Interval(lo, hi, pieces) for lo, hi, pieces in
                                zip(self._output.breaks, self._output.breaks[1:],
                                    self._output.pieces))

    def __call__(self, first: float, second: float) -> float:
        """Crisp output for crisp inputs (each clipped to its universe); NaN for a NaN input."""
        if first != first or second != second:
            return math.nan
        cuts = [0.0] * len(self._output.labels)
        table = self._table
        second_memberships = self._second.memberships(second)
        for index_a, mu_a in self._first.memberships(first):
            row = table[index_a]
            for index_b, mu_b in second_memberships:
                out = row[index_b]
                if out is not None:
                    strength = mu_a if mu_a < mu_b else mu_b
                    if strength > cuts[out]:
                        cuts[out] = strength
        area = moment = 0.0
        for interval in self._intervals:
            a, m = interval.integrals(cuts)
            area += a
            moment += m
        if area <= 0.0:
            raise ValueError(f"no rule fires for inputs ({first!r}, {second!r})")
        return moment / area


class _Interval:
    """One output interval [lo, hi] on which at most two terms are linear, non-zero pieces.

    A missing second term is the zero line.  The constants of the breakpoint formulas
    (reciprocal slopes, the crossing of the two lines) are computed once.
    """

    __slots__ = ("lo", "hi", "j", "k", "s1", "i1", "r1", "s2", "i2", "r2", "crossing",
                 "partition")

    def __init__(self, lo, hi, pieces):
        (self.j, self.s1, self.i1), (self.k, self.s2, self.i2) = (
            pieces if len(pieces) == 2 else (pieces[0], (None, 0.0, 0.0)))
        self.lo, self.hi = lo, hi
        # A falling term 1 → 0 and a rising one 0 → 1 across the interval: closed form.
        width = hi - lo
        self.partition = (self.k is not None
                          and abs(self.s1 * width + 1.0) < 1e-12 and abs(self.s1 * lo + self.i1 - 1.0) < 1e-12
                          and abs(self.s2 * width - 1.0) < 1e-12 and abs(self.s2 * lo + self.i2) < 1e-12)
        self.r1 = 1.0 / self.s1 if self.s1 != 0.0 else None
        self.r2 = 1.0 / self.s2 if self.s2 != 0.0 else None
        self.crossing = ((self.i2 - self.i1) / (self.s1 - self.s2)
                         if self.s1 != self.s2 else None)

    def integrals(self, cuts):
        """∫μ and ∫yμ over the interval of μ(y) = max over its terms of min(cut, line)."""
        c1 = cuts[self.j]
        c2 = 0.0 if self.k is None else cuts[self.k]
        if c1 <= 0.0 and c2 <= 0.0:
            return 0.0, 0.0
        if self.partition:
            lo, width = self.lo, self.hi - self.lo
            a0, a1 = _partition_integrals(c1, c2)
            return width * a0, width * (lo * a0 + width * a1)
        return _two_clipped_lines(self.lo, self.hi, c1, self.s1, self.i1, self.r1,
                                  c2, self.s2, self.i2, self.r2, self.crossing)


def _partition_integrals(a, b):
    """∫μ dt and ∫tμ dt over t ∈ [0, 1] of μ(t) = max(min(a, 1 − t), min(b, t)).

    The falling part min(a, 1 − t) wins up to the crossing t*, the rising part min(b, t)
    after it: t* = a if a ≤ min(b, ½); 1 − b if b < a and b ≤ ½; ½ otherwise.
    """
    if a <= b and a <= 0.5:
        cross = a
    elif b < a and b <= 0.5:
        cross = 1.0 - b
    else:
        cross = 0.5
    # ∫₀^t* min(a, 1 − t) (1, t) dt: flat at a up to s = 1 − a, then 1 − t.
    s = 1.0 - a
    if cross <= s:
        area = a * cross
        moment = 0.5 * a * cross * cross
    else:
        area = a * s + 0.5 * (a * a - (1.0 - cross) ** 2)
        moment = (0.5 * a * s * s + 0.5 * (cross * cross - s * s)
                  - (cross ** 3 - s ** 3) / 3.0)
    # ∫_t*^1 min(b, t) (1, t) dt: rising as t up to b, then flat at b.
    if cross >= b:
        area += b * (1.0 - cross)
        moment += 0.5 * b * (1.0 - cross * cross)
    else:
        area += 0.5 * (b * b - cross * cross) + b * (1.0 - b)
        moment += (b ** 3 - cross ** 3) / 3.0 + 0.5 * b * (1.0 - b * b)
    return area, moment


def _two_clipped_lines(lo, hi, c1, s1, i1, r1, c2, s2, i2, r2, crossing):
    """∫μ and ∫yμ over [lo, hi] of μ(y) = max(min(c1, s1 y + i1), min(c2, s2 y + i2)).

    ``r1``, ``r2`` are 1/s1, 1/s2 (None for a flat line), ``crossing`` where the lines
    meet (None if parallel).  μ is linear between the points where a line meets a cut or
    the lines meet each other; all of them inside (lo, hi) are included.
    """
    points = [lo, hi]
    if r1 is not None:
        y = (c1 - i1) * r1
        if lo < y < hi:
            points.append(y)
        y = (c2 - i1) * r1
        if lo < y < hi:
            points.append(y)
    if r2 is not None:
        y = (c2 - i2) * r2
        if lo < y < hi:
            points.append(y)
        y = (c1 - i2) * r2
        if lo < y < hi:
            points.append(y)
    if crossing is not None and lo < crossing < hi:
        points.append(crossing)
    points.sort()
    area = moment = 0.0
    y0 = lo
    f, g = s1 * lo + i1, s2 * lo + i2
    f = c1 if c1 < f else f
    g = c2 if c2 < g else g
    m0 = f if f > g else g
    for y1 in points[1:]:
        f, g = s1 * y1 + i1, s2 * y1 + i2
        f = c1 if c1 < f else f
        g = c2 if c2 < g else g
        m1 = f if f > g else g
        width = y1 - y0
        if width > 0.0:
            area += 0.5 * width * (m0 + m1)
            moment += width * (y0 * (2.0 * m0 + m1) + y1 * (m0 + 2.0 * m1)) / 6.0
        y0, m0 = y1, m1
    return area, moment
