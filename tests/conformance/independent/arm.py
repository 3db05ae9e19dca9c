"""The flexible two-link arm of MODEL.md §1 by quadrature: M(q), h(q, q̇), K, energy, tip.

Kinematics: p₁(x) = R(θ₁)u₁(x), u₁ = [x, φ₁(x)q₁]; β = θ₁ + θ₂ + φ₁′(L₁)q₁;
p₂(x) = p₁(L₁) + R(β)u₂(x), u₂ = [x, φ₂(x)q₂].  With J(x) = ∂p/∂q and the convective
acceleration a(x) = J̇(x)q̇ (the acceleration with q̈ = 0), the Lagrangian of
T = ½∫ρ|ṗ|² + point masses + ½Jaᵢθ̇ᵢ² gives M = ∫ρJᵀJ + ..., h = ∫ρJᵀa + ... .
Written for complex arguments too (complex-step differentiation by the filter).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

NODES = 40
S = np.array([[0.0, -1.0], [1.0, 0.0]])  # dR/da = R S


def beta_root() -> float:
    """The first root of cos β cosh β + 1 = 0."""
    return brentq(lambda b: np.cos(b) * np.cosh(b) + 1.0, 1.5, 2.5, xtol=1e-16, rtol=1e-15)


@dataclass(frozen=True)
class Arm:
    """MODEL.md §1's parameters (defaults as there)."""

    L1: float = 4.5
    L2: float = 4.5
    EI1: float = 1676.0
    EI2: float = 1676.0
    rho1: float = 0.335
    rho2: float = 0.335
    A: float = 0.1
    Ja1: float = 10.0
    Ja2: float = 10.0
    mh2: float = 0.0
    mp: float = 0.0
    zeta_s: float = 0.0


def mode(x, length, amplitude, beta):
    """φ, φ′ and φ″ of eq. (8) at x (arrays welcome)."""
    lam = beta / length
    k = (np.cos(beta) + np.cosh(beta)) / (np.sin(beta) + np.sinh(beta))
    z = lam * x
    phi = amplitude * (np.cosh(z) - np.cos(z) - k * (np.sinh(z) - np.sin(z)))
    slope = amplitude * lam * (np.sinh(z) + np.sin(z) - k * (np.cosh(z) - np.cos(z)))
    curvature = amplitude * lam**2 * (np.cosh(z) + np.cos(z) - k * (np.sinh(z) + np.sin(z)))
    return phi, slope, curvature


def _rotation(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s], [s, c]])


class ArmModel:
    """Mass matrix, velocity terms, stiffness and energy of :class:`Arm` by quadrature."""

    def __init__(self, arm: Arm = Arm()):
        self.arm = arm
        beta = beta_root()
        nodes, weights = np.polynomial.legendre.leggauss(NODES)
        self.x1 = 0.5 * arm.L1 * (nodes + 1.0)
        self.x2 = 0.5 * arm.L2 * (nodes + 1.0)
        self.w1 = 0.5 * arm.L1 * weights * arm.rho1
        self.w2 = 0.5 * arm.L2 * weights * arm.rho2
        self.phi1, _, curv1 = mode(self.x1, arm.L1, arm.A, beta)
        self.phi2, _, curv2 = mode(self.x2, arm.L2, arm.A, beta)
        self.tip1, self.slope1, _ = mode(arm.L1, arm.L1, arm.A, beta)
        self.tip2, _, _ = mode(arm.L2, arm.L2, arm.A, beta)
        self.k = np.array([arm.EI1 * (0.5 * arm.L1 * weights) @ curv1**2,
                           arm.EI2 * (0.5 * arm.L2 * weights) @ curv2**2])
        modal_mass = np.array([self.w1 @ self.phi1**2, self.w2 @ self.phi2**2])
        self.damping = 2.0 * arm.zeta_s * np.sqrt(self.k * modal_mass)

    def _link1(self, q, dq, x, phi):
        """Position, Jacobian (2×4) and convective acceleration of link-1 points at x."""
        th1, _, q1, _ = q
        r = _rotation(th1)
        u = np.stack([x + 0 * q1, phi * q1])                      # 2 × n
        du_q1 = np.stack([0 * x, phi + 0 * q1])
        pos = r @ u
        jac = np.zeros((2, 4) + np.shape(x), dtype=np.result_type(q, float))
        jac[:, 0] = r @ S @ u
        jac[:, 2] = r @ du_q1
        a = r @ (-u * dq[0] ** 2 + 2.0 * S @ du_q1 * dq[0] * dq[2])
        return pos, jac, a

    def _link2(self, q, dq, x, phi):
        """The same for link-2 points at x."""
        th1, th2, q1, q2 = q
        elbow, jac_e, a_e = self._link1(q, dq, np.array([self.arm.L1]), np.array([self.tip1]))
        beta = th1 + th2 + self.slope1 * q1
        dbeta = dq[0] + dq[1] + self.slope1 * dq[2]
        r = _rotation(beta)
        u = np.stack([x + 0 * q2, phi * q2])
        du_q2 = np.stack([0 * x, phi + 0 * q2])
        pos = elbow + r @ u
        turn = r @ S @ u
        jac = np.zeros((2, 4) + np.shape(x), dtype=np.result_type(q, float))
        jac[:] = jac_e
        jac[:, 0] += turn
        jac[:, 1] += turn
        jac[:, 2] += turn * self.slope1
        jac[:, 3] += r @ du_q2
        a = a_e + r @ (-u * dbeta**2 + 2.0 * S @ du_q2 * dbeta * dq[3])
        return pos, jac, a

    def mass_and_bias(self, q, dq):
        """(M(q), h(q, q̇)): M q̈ + h + D q̇ + K q = [τ₁, τ₂, 0, 0]."""
        q, dq = np.asarray(q), np.asarray(dq)
        arm = self.arm
        _, j1, a1 = self._link1(q, dq, self.x1, self.phi1)
        _, j2, a2 = self._link2(q, dq, self.x2, self.phi2)
        mass = np.einsum("n,ain,ajn->ij", self.w1, j1, j1) + np.einsum("n,ain,ajn->ij", self.w2, j2, j2)
        bias = np.einsum("n,ain,an->i", self.w1, j1, a1) + np.einsum("n,ain,an->i", self.w2, j2, a2)
        for point_mass, (_, j, a) in ((arm.mh2, self._link1(q, dq, np.array([arm.L1]),
                                                          np.array([self.tip1]))),
                                      (arm.mp, self._link2(q, dq, np.array([arm.L2]),
                                                           np.array([self.tip2])))):
            mass = mass + point_mass * np.einsum("ain,ajn->ij", j, j)
            bias = bias + point_mass * np.einsum("ain,an->i", j, a)
        mass = mass + np.diag([arm.Ja1, arm.Ja2, 0.0, 0.0])
        return mass, bias

    def acceleration(self, x, tau):
        """q̈ for the state x = (θ₁, θ₂, q₁, q₂, θ̇₁, θ̇₂, q̇₁, q̇₂) and joint torques tau."""
        q, dq = x[:4], x[4:]
        mass, bias = self.mass_and_bias(q, dq)
        generalized = np.array([tau[0], tau[1], 0.0, 0.0]) - bias
        generalized[2:] -= self.damping * dq[2:] + self.k * q[2:]
        return np.linalg.solve(mass, generalized)

    def rk4(self, x, tau, h):
        """One classical RK4 step of the state with tau held."""
        def f(state):
            return np.concatenate([state[4:], self.acceleration(state, tau)])
        k1 = f(x)
        k2 = f(x + 0.5 * h * k1)
        k3 = f(x + 0.5 * h * k2)
        k4 = f(x + h * k3)
        return x + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)

    def energy(self, x) -> float:
        mass, _ = self.mass_and_bias(x[:4], x[4:])
        return float(0.5 * x[4:] @ mass @ x[4:] + 0.5 * self.k @ x[2:4] ** 2)

    def tip(self, q):
        pos, _, _ = self._link2(np.asarray(q), np.zeros(4), np.array([self.arm.L2]),
                                np.array([self.tip2]))
        return float(pos[0, 0]), float(pos[1, 0])

    def deflections(self, q):
        return self.tip1 * q[2], self.tip2 * q[3]
