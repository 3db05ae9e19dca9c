"""Two-input Mamdani systems with triangular sets, defined as plain data."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .mamdani import PiecewiseLinear


@dataclass(frozen=True)
class TriangularVariable:
    """A fuzzy variable whose sets are triangles, sampled on its universe as scikit-fuzzy does.

    Each set is represented by its samples on the universe, linear between them, which is
    exactly how a ``skfuzzy.control`` variable built with ``skfuzzy.trimf`` on the same
    universe represents it (the tests compare the two vertex by vertex): the samples are
    ``samples`` points from ``low`` to ``high`` and every corner of every set.

    Parameters
    ----------
    label : str
        The variable's name.
    low, high : float
        Its universe (extended to corners beyond it); inputs are clipped to it.
    samples : int
        Evenly spaced samples of ``[low, high]``, besides the corners.
    sets : dict
        ``{term: (a, b, c)}``: feet ``a``, ``c`` and peak ``b`` (``a == b`` or ``b == c``
        for a shoulder).

    Raises
    ------
    ValueError
        For an empty universe, fewer than two samples, or a set that is not a triangle.
    """

    label: str
    low: float
    high: float
    samples: int
    sets: dict

    def __post_init__(self):
        if not self.low < self.high or self.samples < 2:
            raise ValueError(f"{self.label}: universe [{self.low!r}, {self.high!r}] with "
                             f"{self.samples!r} samples is empty")
        for term, (a, b, c) in self.sets.items():
            if not a <= b <= c or a == c:
                raise ValueError(f"{self.label}.{term} = tri{(a, b, c)!r} is not a triangle")

    def functions(self) -> dict[str, PiecewiseLinear]:
        """Each set's membership function.

        Returns
        -------
        dict of str to PiecewiseLinear
            By term, the polyline through the set's samples (the vertices only).
        """
        corners = sorted({v for triangle in self.sets.values() for v in triangle})
        universe = np.union1d(np.linspace(self.low, self.high, self.samples), corners)
        return {term: PiecewiseLinear.from_samples(universe, _triangle_samples(universe, *abc))
                for term, abc in self.sets.items()}


def _triangle_samples(x: np.ndarray, a: float, b: float, c: float) -> np.ndarray:
    """Membership of each ``x`` in tri(a, b, c), computed as ``skfuzzy.trimf`` computes it."""
    y = np.zeros(len(x))
    if a != b:
        rising = (a < x) & (x < b)
        y[rising] = (x[rising] - a) / float(b - a)
    if b != c:
        falling = (b < x) & (x < c)
        y[falling] = (c - x[falling]) / float(c - b)
    y[x == b] = 1.0
    return y


@dataclass(frozen=True)
class TwoInputSystem:
    """Rules ``IF first is A AND second is B THEN output is C``: min, max, centroid.

    Parameters
    ----------
    first, second, output : TriangularVariable
        The two inputs and the output.
    rules : dict
        ``{(term of first, term of second): term of output}``.

    Raises
    ------
    ValueError
        For a rule naming a term its variable does not have.
    """

    first: TriangularVariable
    second: TriangularVariable
    output: TriangularVariable
    rules: dict

    def __post_init__(self):
        for (a, b), out in self.rules.items():
            for variable, term in ((self.first, a), (self.second, b), (self.output, out)):
                if term not in variable.sets:
                    raise ValueError(f"rule ({a}, {b}) -> {out}: {variable.label} has no set "
                                     f"{term!r}")

    def firing_strengths(self, first, second) -> dict[str, np.ndarray]:
        """How strongly each output term fires at each pair of inputs (vectorised).

        The strength of a term is that of its strongest rule, ``max over its rules of
        min(μ_a(first), μ_b(second))``: the height at which the term is clipped before
        aggregation, with the membership functions of :meth:`TriangularVariable.functions`
        (inputs clipped to their universes, as the inference clips them).

        Parameters
        ----------
        first, second : array_like
            The inputs, of one shape.

        Returns
        -------
        dict of str to numpy.ndarray
            By output term, in the output variable's order, its strength at every input pair.
        """
        first, second = np.asarray(first, dtype=float), np.asarray(second, dtype=float)
        memberships = [{term: np.interp(x, f.xs, f.ys) for term, f in variable.functions().items()}
                       for variable, x in ((self.first, first), (self.second, second))]
        strengths = {term: np.zeros(np.broadcast(first, second).shape)
                     for term in self.output.sets}
        for (a, b), out in self.rules.items():
            np.maximum(strengths[out], np.minimum(memberships[0][a], memberships[1][b]),
                       out=strengths[out])
        return strengths
