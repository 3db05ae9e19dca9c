"""The vibration-suppression FLS λ(δ₁, δ₂) as a scikit-fuzzy Mamdani system (Table II, Fig. 3).

Inputs: the scaled tip deflections Kn·δ₁, Kn·δ₂ on [−5, 5] with N = tri(−5, −5, 0),
ZERO = tri(−2.5, 0, 2.5), P = tri(0, 5, 5); output λ on [0, 1] with ZERO = tri(0, 0, 0.5),
PM = tri(0, 0.5, 1), PMAX = tri(0.5, 1, 1).  Table II: PMAX where both links deflect,
ZERO where neither does, PM elsewhere.  Min/max inference, centroid: λ(0, 0) = 1/6.
:func:`vibration_control_system` is the single source of truth; :class:`VibrationFLS`
evaluates it per step in closed form.
"""

from skfuzzy import control as ctrl

from ..shared.fuzzy_inference import TwoInputMamdani, triangular_variable

DEFLECTION_SETS = {"N": (-5.0, -5.0, 0.0), "ZERO": (-2.5, 0.0, 2.5), "P": (0.0, 5.0, 5.0)}
LAMBDA_SETS = {"ZERO": (0.0, 0.0, 0.5), "PM": (0.0, 0.5, 1.0), "PMAX": (0.5, 1.0, 1.0)}

#: Table II: λ's set for (δ₁'s set, δ₂'s set).
TABLE_II = {
    ("N", "N"): "PMAX", ("N", "ZERO"): "PM", ("N", "P"): "PMAX",
    ("ZERO", "N"): "PM", ("ZERO", "ZERO"): "ZERO", ("ZERO", "P"): "PM",
    ("P", "N"): "PMAX", ("P", "ZERO"): "PM", ("P", "P"): "PMAX",
}

INPUT_SAMPLES = 401
OUTPUT_SAMPLES = 2401


def vibration_control_system() -> ctrl.ControlSystem:
    """The FLS as a ``skfuzzy.control.ControlSystem`` (inputs ``delta1``, ``delta2``; output ``lambda``)."""
    d1 = triangular_variable(ctrl.Antecedent, "delta1", -5.0, 5.0, INPUT_SAMPLES, DEFLECTION_SETS)
    d2 = triangular_variable(ctrl.Antecedent, "delta2", -5.0, 5.0, INPUT_SAMPLES, DEFLECTION_SETS)
    lam = triangular_variable(ctrl.Consequent, "lambda", 0.0, 1.0, OUTPUT_SAMPLES, LAMBDA_SETS)
    return ctrl.ControlSystem([ctrl.Rule(d1[a] & d2[b], lam[out])
                               for (a, b), out in TABLE_II.items()])


class VibrationFLS:
    """λ(Kn·δ₁, Kn·δ₂) ∈ [0, 1]; inputs already scaled, clipped to [−5, 5]."""

    def __init__(self):
        self._surface = TwoInputMamdani(vibration_control_system(), "delta1", "delta2", "lambda")

    def __call__(self, scaled_delta1: float, scaled_delta2: float) -> float:
        return self._surface(scaled_delta1, scaled_delta2)
