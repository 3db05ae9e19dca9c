"""Rigid two-link arm: M_r(θ₂), h_r(θ₂, θ̇), and an RK4 step with its exact Jacobian.

With a = Ja1 + J1 + m2 L1² + J2, b = H2 L1, c = J2, d = Ja2 + J2 (J1 = ρ1L1³/3 + mh2 L1²,
m2 = ρ2L2 + mp, H2 = ρ2L2²/2 + mp L2, J2 = ρ2L2³/3 + mp L2²):

    M_r = [[a + 2b cos θ₂, c + b cos θ₂], [c + b cos θ₂, d]],
    h_r = b sin θ₂ [−(2 θ̇₁θ̇₂ + θ̇₂²), θ̇₁²],

the FlexibleRobot's M and h with q1 = q2 = 0 (tested).  State x = [θ₁, θ₂, θ̇₁, θ̇₂].
"""

from dataclasses import dataclass
import math

import numpy as np

from ..model_parameters import non_negative, parameter, positive


#: Joint angles [rad] that put the tip at the square's start corner (6.3, −6.3) with
#: L1 = L2 = 4.5 m, elbow-up branch: the default start of the plant and of the estimator.
START_ANGLES = (-0.927295218, 0.283794109)


@dataclass(frozen=True)
class RigidArmParameters:
    """Mass geometry of the arm; defaults are those of MODEL.md §1 (SI units).

    Attributes
    ----------
    L1, L2 : float
        Link lengths [m].
    rho1, rho2 : float
        Linear mass densities [kg/m].
    Ja1, Ja2 : float
        Reflected actuator inertias of the joints [kg·m²].
    mh2 : float
        Elbow hub point mass at link 1's tip [kg].
    mp : float
        Payload point mass at link 2's tip [kg].
    """

    L1: float = parameter(4.5, "m", "Length of link 1", minimum=0.0)
    L2: float = parameter(4.5, "m", "Length of link 2", minimum=0.0)
    rho1: float = parameter(0.335, "kg/m", "Linear mass density of link 1", minimum=0.0)
    rho2: float = parameter(0.335, "kg/m", "Linear mass density of link 2", minimum=0.0)
    Ja1: float = parameter(10.0, "kg.m2", "Reflected actuator inertia of joint 1", minimum=0.0)
    Ja2: float = parameter(10.0, "kg.m2", "Reflected actuator inertia of joint 2", minimum=0.0)
    mh2: float = parameter(0.0, "kg", "Point mass of the elbow hub at link 1's tip", minimum=0.0)
    mp: float = parameter(0.0, "kg", "Point payload mass at link 2's tip", minimum=0.0)

    def problems(self) -> list[str]:
        """Return one message per invalid parameter (empty when all are valid)."""
        return (positive(self, ("L1", "L2", "rho1", "rho2"))
                + non_negative(self, ("Ja1", "Ja2", "mh2", "mp")))


def _stage_derivative(c, previous, partials):
    """D = J(x_stage) (I + c D_previous) on the columns (θ₂, θ̇₁, θ̇₂).

    ``previous`` holds D's rows 1-4 (12 floats); ``partials`` is :meth:`RigidArm._acceleration`'s
    result at the stage point.  J's rows are e₃, e₄ and the partials of θ̈.
    """
    _, _, r1t, r2t, r1u, r2u, r1v, r2v = partials
    _, _, _, d2t, d2u, d2v, d3t, d3u, d3v, d4t, d4u, d4v = previous
    s2t, s2u, s2v = 1.0 + c * d2t, c * d2u, c * d2v
    s3t, s3u, s3v = c * d3t, 1.0 + c * d3u, c * d3v
    s4t, s4u, s4v = c * d4t, c * d4u, 1.0 + c * d4v
    return (s3t, s3u, s3v,
            s4t, s4u, s4v,
            r1t * s2t + r1u * s3t + r1v * s4t, r1t * s2u + r1u * s3u + r1v * s4u,
            r1t * s2v + r1u * s3v + r1v * s4v,
            r2t * s2t + r2u * s3t + r2v * s4t, r2t * s2u + r2u * s3u + r2v * s4u,
            r2t * s2v + r2u * s3v + r2v * s4v)


class RigidArm:
    """Rigid-link dynamics M_r(θ₂) θ̈ + h_r(θ₂, θ̇) = τ.

    Parameters
    ----------
    params : RigidArmParameters
    """

    def __init__(self, params: RigidArmParameters):
        p = params
        self.params = params
        m2 = p.rho2 * p.L2 + p.mp
        j1 = p.rho1 * p.L1**3 / 3.0 + p.mh2 * p.L1**2
        j2 = p.rho2 * p.L2**3 / 3.0 + p.mp * p.L2**2
        h2 = p.rho2 * p.L2**2 / 2.0 + p.mp * p.L2
        self._a = p.Ja1 + j1 + m2 * p.L1**2 + j2
        self._b = h2 * p.L1
        self._c = j2
        self._d = p.Ja2 + j2

    def mass_matrix(self, theta2: float) -> np.ndarray:
        """M_r(θ₂), 2×2 [kg·m²]."""
        cb = self._b * math.cos(theta2)
        return np.array([[self._a + 2.0 * cb, self._c + cb], [self._c + cb, self._d]])

    def velocity_terms(self, theta2: float, rates) -> np.ndarray:
        """Coriolis and centrifugal torques h_r(θ₂, θ̇) [N·m]."""
        w1, w2 = rates
        bs = self._b * math.sin(theta2)
        return np.array([-bs * (2.0 * w1 * w2 + w2 * w2), bs * w1 * w1])

    def _acceleration(self, th2, w1, w2, tau1, tau2):
        """θ̈ and its partial derivatives along θ₂, θ̇₁, θ̇₂ (plain floats)."""
        b, c, s = self._b, math.cos(th2), math.sin(th2)
        bc, bs = b * c, b * s
        m11, m12, m22 = self._a + 2.0 * bc, self._c + bc, self._d
        inv_det = 1.0 / (m11 * m22 - m12 * m12)
        i11, i12, i22 = m22 * inv_det, -m12 * inv_det, m11 * inv_det
        q = 2.0 * w1 * w2 + w2 * w2
        r1, r2 = tau1 + bs * q, tau2 - bs * w1 * w1
        a1, a2 = i11 * r1 + i12 * r2, i12 * r1 + i22 * r2
        # ∂θ̈/∂θ₂ = −M⁻¹ (∂M/∂θ₂ θ̈ + ∂h/∂θ₂), ∂M/∂θ₂ = −b s [[2, 1], [1, 0]].
        e1 = -bs * (2.0 * a1 + a2) - bc * q
        e2 = -bs * a1 + bc * w1 * w1
        # ∂θ̈/∂θ̇ⱼ = −M⁻¹ ∂h/∂θ̇ⱼ.
        f1, f2 = -2.0 * bs * w2, 2.0 * bs * w1        # ∂h/∂θ̇₁
        g1 = -2.0 * bs * (w1 + w2)                    # ∂h/∂θ̇₂ = (g1, 0)
        return (a1, a2,
                -(i11 * e1 + i12 * e2), -(i12 * e1 + i22 * e2),
                -(i11 * f1 + i12 * f2), -(i12 * f1 + i22 * f2),
                -i11 * g1, -i12 * g1)

    def acceleration(self, x, tau) -> np.ndarray:
        """θ̈ for state ``x = [θ₁, θ₂, θ̇₁, θ̇₂]`` and torques ``tau`` [rad/s²]."""
        return np.array(self._acceleration(x[1], x[2], x[3], tau[0], tau[1])[:2])

    def inverse_mass_entries(self, theta2: float):
        """(i11, i12, i22) of M_r(θ₂)⁻¹ [1/(kg·m²)] as plain floats."""
        cb = self._b * math.cos(theta2)
        m11, m12, m22 = self._a + 2.0 * cb, self._c + cb, self._d
        det = m11 * m22 - m12 * m12
        return m22 / det, -m12 / det, m11 / det

    def rk4_step(self, x, tau1: float, tau2: float, h: float):
        """One RK4 step of the rigid model and its Jacobian Φ = ∂x⁺/∂x.

        Φ is the exact derivative of the discrete RK4 map (the variational equation carried
        through the four stages), not a linearisation of the continuous model.

        Parameters
        ----------
        x : sequence of 4 floats
            ``[θ₁, θ₂, θ̇₁, θ̇₂]`` [rad, rad/s].
        tau1, tau2 : float
            Joint torques held over the step [N·m].
        h : float
            Step [s].

        Returns
        -------
        x_next : tuple of 4 floats
        phi : list of 16 floats
            Φ in row-major order.
        """
        acc = self._acceleration
        x1, x2, x3, x4 = x
        hh = 0.5 * h
        # Stage slopes k_i and their derivatives D_i = J(x_i) (I + c_i D_{i-1}); F does not
        # depend on θ₁, so D has only the columns (θ₂, θ̇₁, θ̇₂): 12 floats per stage.
        p1 = acc(x2, x3, x4, tau1, tau2)
        d1 = (0.0, 1.0, 0.0, 0.0, 0.0, 1.0, p1[2], p1[4], p1[6], p1[3], p1[5], p1[7])
        p2 = acc(x2 + hh * x4, x3 + hh * p1[0], x4 + hh * p1[1], tau1, tau2)
        d2 = _stage_derivative(hh, d1, p2)
        y3, y4 = x3 + hh * p2[0], x4 + hh * p2[1]
        p3 = acc(x2 + hh * (x4 + hh * p1[1]), y3, y4, tau1, tau2)
        d3 = _stage_derivative(hh, d2, p3)
        z3, z4 = x3 + h * p3[0], x4 + h * p3[1]
        p4 = acc(x2 + h * y4, z3, z4, tau1, tau2)
        d4 = _stage_derivative(h, d3, p4)
        sixth = h / 6.0
        v2 = x4 + hh * p1[1]
        x_next = (x1 + sixth * (x3 + 2.0 * (x3 + hh * p1[0] + y3) + z3),
                  x2 + sixth * (x4 + 2.0 * (v2 + y4) + z4),
                  x3 + sixth * (p1[0] + 2.0 * (p2[0] + p3[0]) + p4[0]),
                  x4 + sixth * (p1[1] + 2.0 * (p2[1] + p3[1]) + p4[1]))
        g = [sixth * (a + 2.0 * (b + c) + e) for a, b, c, e in zip(d1, d2, d3, d4)]
        phi = [1.0, g[0], g[1], g[2],
               0.0, 1.0 + g[3], g[4], g[5],
               0.0, g[6], 1.0 + g[7], g[8],
               0.0, g[9], g[10], 1.0 + g[11]]
        return x_next, phi
