"""The FLAEKF's fading weight α as a Mamdani system (paper Table I, Fig. 2).

Inputs ``mean_in`` (normalised residual mean) and ``pz_in`` (normalised residual
covariance), both on [0, 1], and the output ``alpha`` on [1, alpha_max] each carry four
triangular sets Z, S, M, L peaking at 0, 1/3, 2/3 and 1 of their range (shoulders at the
ends).  The rule matrix (row P_z, column Mean) is Table I.  :func:`alpha_system` is the
single source of truth; :class:`FuzzyAlpha` evaluates it per step in closed form.
"""

from ..shared.fuzzy_inference import TriangularVariable, TwoInputMamdani, TwoInputSystem

LEVELS = ("Z", "S", "M", "L")

#: Table I: for each P_z level (row), α's level for Mean = Z, S, M, L (columns).
TABLE_I = {
    "Z": ("Z", "S", "M", "L"),
    "S": ("S", "M", "L", "L"),
    "M": ("M", "L", "L", "L"),
    "L": ("L", "L", "L", "L"),
}


#: Samples of each universe besides the sets' corners (how finely scikit-fuzzy would sample
#: it; the output's keeps skfuzzy's own centroid within 1e-7 of the exact one).
INPUT_SAMPLES = 601
OUTPUT_SAMPLES = 2401


def _four_levels(low, high):
    """Z, S, M, L peaking at 0, 1/3, 2/3 and 1 of [low, high], shoulders at the ends."""
    p = [low + k * (high - low) / 3.0 for k in range(4)]
    return dict(zip(LEVELS, [(p[0], p[0], p[1]), (p[0], p[1], p[2]), (p[1], p[2], p[3]),
                             (p[2], p[3], p[3])]))


def alpha_system(alpha_max: float) -> TwoInputSystem:
    """The α system of Table I.

    Parameters
    ----------
    alpha_max : float
        Upper end of α's universe (> 1).

    Returns
    -------
    TwoInputSystem
        Inputs ``mean_in``, ``pz_in``; output ``alpha``.
    """
    return TwoInputSystem(
        TriangularVariable("mean_in", 0.0, 1.0, INPUT_SAMPLES, _four_levels(0.0, 1.0)),
        TriangularVariable("pz_in", 0.0, 1.0, INPUT_SAMPLES, _four_levels(0.0, 1.0)),
        TriangularVariable("alpha", 1.0, alpha_max, OUTPUT_SAMPLES, _four_levels(1.0, alpha_max)),
        {(mean_level, pz_level): out_level for pz_level, row in TABLE_I.items()
         for mean_level, out_level in zip(LEVELS, row)})


class FuzzyAlpha:
    """α(mean_in, pz_in) ∈ [1, alpha_max]; exactly 1 when ``alpha_max`` is 1.

    Parameters
    ----------
    alpha_max : float
        Upper end of α's universe (≥ 1).
    """

    def __init__(self, alpha_max: float):
        self.alpha_max = alpha_max
        self._surface = (None if alpha_max == 1.0 else
                         TwoInputMamdani(alpha_system(alpha_max)))

    def __call__(self, mean_in: float, pz_in: float) -> float:
        if self._surface is None:
            return 1.0
        return self._surface(mean_in, pz_in)
