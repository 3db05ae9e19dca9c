"""Two-input Mamdani inference (min, max, centroid) with triangular sets.

The aggregated output set is piecewise linear; its kinks lie where two of the lines it is
made of cross (the triangles' edges and the rules' clip levels).  Between consecutive kinks
Simpson's rule integrates μ and y·μ exactly.
"""

from __future__ import annotations

from itertools import combinations

import numpy as np


def triangle(value, a, b, c):
    """Membership of ``value`` in tri(a, b, c) (a == b or b == c: a shoulder)."""
    if value < a or value > c:
        return 0.0
    if value <= b:
        return 1.0 if b == a else (value - a) / (b - a)
    return 1.0 if c == b else (c - value) / (c - b)


def four_levels(low, high):
    """Z, S, M, L peaking at 0, 1/3, 2/3 and 1 of [low, high], shoulders at the ends."""
    p = [low + k * (high - low) / 3.0 for k in range(4)]
    return {"Z": (p[0], p[0], p[1]), "S": (p[0], p[1], p[2]), "M": (p[1], p[2], p[3]),
            "L": (p[2], p[3], p[3])}


def mamdani(first, second, first_sets, second_sets, output_sets, rules, universe):
    """Centroid of the rules' clipped output sets, aggregated by max.

    ``rules`` maps (first set, second set) to an output set; the inputs are clipped to
    their universes by the caller.
    """
    strength = {}
    for (a, b), out in rules.items():
        fire = min(triangle(first, *first_sets[a]), triangle(second, *second_sets[b]))
        strength[out] = max(strength.get(out, 0.0), fire)

    def membership(y):
        return max(min(s, triangle(y, *output_sets[o])) for o, s in strength.items())

    low, high = universe
    lines = [(0.0, s) for s in strength.values()] + [(0.0, 0.0), (0.0, 1.0)]  # (slope, intercept)
    for a, b, c in output_sets.values():
        if b > a:
            lines.append((1.0 / (b - a), -a / (b - a)))
        if c > b:
            lines.append((-1.0 / (c - b), c / (c - b)))
    cuts = {low, high, *(v for corners in output_sets.values() for v in corners)}
    for (m1, c1), (m2, c2) in combinations(lines, 2):
        if m1 != m2:
            cuts.add((c2 - c1) / (m1 - m2))
    cuts = sorted(c for c in cuts if low <= c <= high)
    area = moment = 0.0
    for left, right in zip(cuts, cuts[1:]):
        middle = 0.5 * (left + right)
        mu = [membership(left), membership(middle), membership(right)]
        width = (right - left) / 6.0
        area += width * (mu[0] + 4.0 * mu[1] + mu[2])
        moment += width * (left * mu[0] + 4.0 * middle * mu[1] + right * mu[2])
    return moment / area


def clip(value, low, high):
    return float(np.clip(value, low, high))
