"""The vibration-suppression FLS λ(δ₁, δ₂) as a Mamdani system (Table II, Fig. 3).

Inputs: the scaled tip deflections Kn·δ₁, Kn·δ₂ on [−5, 5] with N = tri(−5, −5, 0),
ZERO = tri(−2.5, 0, 2.5), P = tri(0, 5, 5); output λ on [0, 1] with ZERO = tri(0, 0, 0.5),
PM = tri(0, 0.5, 1), PMAX = tri(0.5, 1, 1).  Table II: PMAX where both links deflect,
ZERO where neither does, PM elsewhere.  Min/max inference, centroid: λ(0, 0) = 1/6.
:data:`VIBRATION_SYSTEM` is the single source of truth; :class:`VibrationFLS` evaluates it
per step in closed form.
"""

from ..shared.fuzzy_inference import TriangularVariable, TwoInputMamdani, TwoInputSystem

DEFLECTION_SETS = {"N": (-5.0, -5.0, 0.0), "ZERO": (-2.5, 0.0, 2.5), "P": (0.0, 5.0, 5.0)}
LAMBDA_SETS = {"ZERO": (0.0, 0.0, 0.5), "PM": (0.0, 0.5, 1.0), "PMAX": (0.5, 1.0, 1.0)}

#: Table II: λ's set for (δ₁'s set, δ₂'s set).
TABLE_II = {
    ("N", "N"): "PMAX", ("N", "ZERO"): "PM", ("N", "P"): "PMAX",
    ("ZERO", "N"): "PM", ("ZERO", "ZERO"): "ZERO", ("ZERO", "P"): "PM",
    ("P", "N"): "PMAX", ("P", "ZERO"): "PM", ("P", "P"): "PMAX",
}

#: Samples of each universe besides the sets' corners (see :class:`TriangularVariable`).
INPUT_SAMPLES = 401
OUTPUT_SAMPLES = 2401

#: The FLS: inputs ``delta1``, ``delta2`` (scaled deflections); output ``lambda``.
VIBRATION_SYSTEM = TwoInputSystem(
    TriangularVariable("delta1", -5.0, 5.0, INPUT_SAMPLES, DEFLECTION_SETS),
    TriangularVariable("delta2", -5.0, 5.0, INPUT_SAMPLES, DEFLECTION_SETS),
    TriangularVariable("lambda", 0.0, 1.0, OUTPUT_SAMPLES, LAMBDA_SETS), TABLE_II)


class VibrationFLS:
    """λ(Kn·δ₁, Kn·δ₂) ∈ [0, 1]; inputs already scaled, clipped to [−5, 5]."""

    def __init__(self):
        self._surface = TwoInputMamdani(VIBRATION_SYSTEM)

    def __call__(self, scaled_delta1: float, scaled_delta2: float) -> float:
        return self._surface(scaled_delta1, scaled_delta2)
