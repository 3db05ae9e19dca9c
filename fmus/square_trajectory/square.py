"""The paper's reference: a square traced counter-clockwise with a quintic time law.

Corners (cx ± side/2, cy ± side/2), visited from the lower right: (+, −) → (+, +) → (−, +)
→ (−, −) → (+, −), each side in ``T_side`` with s(τ) = 10τ³ − 15τ⁴ + 6τ⁵, τ ∈ [0, 1]: the
tip starts and stops at rest at every corner, peaks at 1.875·side/T_side mid-side, and
holds the start corner after the fourth side (and before ``t_start``).
"""

from dataclasses import dataclass
import math

from ..shared.model_parameters import finite, parameter, positive

#: Output order of :meth:`SquarePath.at` (the FMU's output variables).
OUTPUT_NAMES = ("x_ref", "y_ref", "vx_ref", "vy_ref", "ax_ref", "ay_ref")


@dataclass(frozen=True)
class SquareParameters:
    """Geometry and timing of the square (MODEL.md §2)."""

    side: float = parameter(12.6, "m", "Side length of the square", minimum=0.0)
    cx: float = parameter(0.0, "m", "x of the square's centre")
    cy: float = parameter(0.0, "m", "y of the square's centre")
    T_side: float = parameter(10.0, "s", "Time to trace one side", minimum=0.0)
    t_start: float = parameter(0.0, "s", "Time the first side starts (the start corner is held before)")

    def problems(self) -> list[str]:
        """Return one message per invalid parameter (empty when all are valid)."""
        return positive(self, ("side", "T_side")) + finite(self, ("cx", "cy", "t_start"))


class SquarePath:
    """Position, velocity and acceleration of the reference at any time.

    Parameters
    ----------
    params : SquareParameters
    """

    def __init__(self, params: SquareParameters = SquareParameters()):
        self.params = params
        half = 0.5 * params.side
        cx, cy = params.cx, params.cy
        self.corners = ((cx + half, cy - half), (cx + half, cy + half), (cx - half, cy + half),
                        (cx - half, cy - half), (cx + half, cy - half))

    def get_state(self) -> dict:
        """No dynamic state: the outputs are functions of time."""
        return {}

    def set_state(self, state: dict):
        """Nothing to restore."""

    def at(self, t: float) -> tuple:
        """``(x, y, vx, vy, ax, ay)`` at time ``t`` [s], in the order of :data:`OUTPUT_NAMES`."""
        period = self.params.T_side
        elapsed = t - self.params.t_start
        side = math.floor(elapsed / period) if elapsed > 0.0 else -1
        if side < 0 or side >= 4:
            x, y = self.corners[0]
            return (x, y, 0.0, 0.0, 0.0, 0.0)
        tau = elapsed / period - side
        s = tau * tau * tau * (10.0 + tau * (-15.0 + 6.0 * tau))
        ds = tau * tau * (30.0 + tau * (-60.0 + 30.0 * tau)) / period
        dds = tau * (60.0 + tau * (-180.0 + 120.0 * tau)) / (period * period)
        (x0, y0), (x1, y1) = self.corners[side], self.corners[side + 1]
        dx, dy = x1 - x0, y1 - y0
        return (x0 + s * dx, y0 + s * dy, ds * dx, ds * dy, dds * dx, dds * dy)
