"""Rigid two-link kinematics (paper eqs. 16–18, with the misprint of J₂₁ fixed).

x = L₁ cos θ₁ + L₂ cos(θ₁ + θ₂),  y = L₁ sin θ₁ + L₂ sin(θ₁ + θ₂),

    J = [[−L₁ sin θ₁ − L₂ sin(θ₁+θ₂), −L₂ sin(θ₁+θ₂)],
         [ L₁ cos θ₁ + L₂ cos(θ₁+θ₂),  L₂ cos(θ₁+θ₂)]]

(the paper prints J₂₁ = L₁ sin θ₁ + L₂ cos(θ₁+θ₂)).  Plain floats throughout: these run
every step of the controller.
"""

import math

#: |sin θ₂| at or below which the Jacobian is taken as singular.
SINGULAR = 1e-12


class PlanarKinematics:
    """Forward and inverse kinematics of a planar two-link arm.

    Parameters
    ----------
    L1, L2 : float
        Link lengths [m].
    """

    def __init__(self, L1: float, L2: float):
        self.L1, self.L2 = L1, L2

    def forward(self, theta1: float, theta2: float):
        """Tip position (x, y) [m]."""
        a12 = theta1 + theta2
        return (self.L1 * math.cos(theta1) + self.L2 * math.cos(a12),
                self.L1 * math.sin(theta1) + self.L2 * math.sin(a12))

    def forward_and_jacobian(self, theta1: float, theta2: float):
        """((x, y), (J11, J12, J21, J22)) at the given angles."""
        L1, L2 = self.L1, self.L2
        c1, s1 = math.cos(theta1), math.sin(theta1)
        a12 = theta1 + theta2
        c12, s12 = math.cos(a12), math.sin(a12)
        return ((L1 * c1 + L2 * c12, L1 * s1 + L2 * s12),
                (-L1 * s1 - L2 * s12, -L2 * s12, L1 * c1 + L2 * c12, L2 * c12))

    def inverse(self, x: float, y: float, elbow: int = 1):
        """Joint angles (θ₁, θ₂) reaching (x, y), θ₂ of the sign of ``elbow``.

        Out-of-reach points are projected onto the workspace boundary (cos θ₂ clipped).
        """
        L1, L2 = self.L1, self.L2
        c2 = (x * x + y * y - L1 * L1 - L2 * L2) / (2.0 * L1 * L2)
        c2 = 1.0 if c2 > 1.0 else (-1.0 if c2 < -1.0 else c2)
        theta2 = math.copysign(math.acos(c2), elbow)
        theta1 = math.atan2(y, x) - math.atan2(L2 * math.sin(theta2), L1 + L2 * c2)
        return theta1, theta2

    def joint_rates(self, theta1: float, theta2: float, vx: float, vy: float):
        """θ̇ = J⁻¹(θ) v [rad/s]: the joint rates that move the tip at (vx, vy).

        At a singular configuration (|sin θ₂| below 1e-12: the arm stretched or folded, as
        for an out-of-reach point projected by :meth:`inverse`) J has rank one and the
        least-squares rates of least norm are taken instead: θ̇ = J⁺v = Jᵀv / ‖J‖²_F.
        """
        _, (j11, j12, j21, j22) = self.forward_and_jacobian(theta1, theta2)
        det = j11 * j22 - j12 * j21  # = L1 L2 sin θ₂
        if abs(det) <= SINGULAR * self.L1 * self.L2:
            norm2 = j11 * j11 + j12 * j12 + j21 * j21 + j22 * j22
            return ((j11 * vx + j21 * vy) / norm2, (j12 * vx + j22 * vy) / norm2)
        return ((j22 * vx - j12 * vy) / det, (-j21 * vx + j11 * vy) / det)


def wrap_angle(angle: float) -> float:
    """``angle`` wrapped to (−π, π]."""
    wrapped = math.remainder(angle, 2.0 * math.pi)
    return math.pi if wrapped == -math.pi else wrapped
