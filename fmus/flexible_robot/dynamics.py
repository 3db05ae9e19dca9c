"""Closed-form Lagrangian dynamics of the flexible two-link arm (MODEL.md §1).

Generalised coordinates ``q = [theta1, theta2, q1, q2]`` and velocities
``v = [dtheta1, dtheta2, dq1, dq2]``.  The kinetic energy is exact (no term dropped):
link 1 carries the elbow hub ``mh2`` at its tip, link 2 the payload ``mp`` at its tip,
and both are folded into the links' mass integrals at initialisation.  With the
notation below,

    2T = vᵀ M(q) v,     M = M_const + c11 q1² e₁e₁ᵀ + JJ(q2) BBᵀ + (B gᵀ + g Bᵀ)
                                   + P2 (e₄ yᵀ + y e₄ᵀ) + X2 (B e₄ᵀ + e₄ Bᵀ) + ...

where B = [1, 1, s1, 0] maps v onto the angular rate of link 2's root, and g(q), y(q)
collect the coupling of link 1's tip velocity with link 2.  The velocity-product
term is h = Ṁ v − ½ ∂(vᵀ M v)/∂q, written out term by term in :meth:`FlexibleArm._bias`.

The hot path (:meth:`FlexibleArm.acceleration`, :meth:`FlexibleArm.rk4_step`) uses
plain floats: for 4×4 systems the interpreter is several times faster than numpy's
per-call overhead.
"""

from dataclasses import dataclass, fields
import math

import numpy as np

from .mode_shape import BETA_1, ModeShape
from ..shared.model_parameters import non_negative, parameter, positive
from ..shared.rigid_arm import RigidArmParameters


@dataclass(frozen=True)
class ArmParameters(RigidArmParameters):
    """Physical parameters of the flexible arm; defaults are those of MODEL.md §1 (SI units).

    The mass geometry (``L1, L2, rho1, rho2, Ja1, Ja2, mh2, mp``) is inherited from
    :class:`~flexible_robot_cosim.fmus.shared.rigid_arm.RigidArmParameters`; the flexible arm adds:

    Attributes
    ----------
    EI1, EI2 : float
        Flexural rigidities [N·m²].
    A : float
        Mode-shape amplitude constant of eq. (8) [m]: φ(L) = 2A, the modal amplitudes q
        are dimensionless and δ = 2A·q is in metres.
    zeta_s : float
        Modal (structural) damping ratio of each link [-].
    beta : float
        Root of the clamped-free characteristic equation used for both links.
    """

    EI1: float = parameter(1676.0, "N.m2", "Flexural rigidity of link 1", minimum=0.0)
    EI2: float = parameter(1676.0, "N.m2", "Flexural rigidity of link 2", minimum=0.0)
    A: float = parameter(0.1, "m", "Amplitude constant of the assumed mode shape (eq. 8); "
                         "tip deflection = 2*A*q")
    zeta_s: float = parameter(0.0, "1", "Modal (structural) damping ratio of each link",
                              minimum=0.0)
    beta: float = parameter(BETA_1, "1", "Root of cos(b)cosh(b)+1=0 used for the mode shape "
                            "(first root)", minimum=0.0)

    def problems(self) -> list[str]:
        """Return one message per invalid parameter (empty when all are valid)."""
        found = (super().problems() + positive(self, ("EI1", "EI2", "beta"))
                 + non_negative(self, ("zeta_s",)))
        if not (math.isfinite(self.A) and self.A != 0.0):
            found.append(f"A = {self.A!r} must be finite and non-zero")
        return found

    def rigid(self) -> RigidArmParameters:
        """The mass geometry alone (the rigid-link model's parameters)."""
        return RigidArmParameters(**{f.name: getattr(self, f.name) for f in fields(RigidArmParameters)})


@dataclass(frozen=True)
class LinkModalProperties:
    """Mass and stiffness integrals of one link with its first mode.

    Attributes
    ----------
    mass, first_moment, second_moment : float
        ∫ρ dx [kg], ∫ρx dx [kg·m], ∫ρx² dx [kg·m²] (point masses included).
    mode_mass_integral, mode_moment_integral, modal_mass : float
        ∫ρφ dx, ∫ρxφ dx, ∫ρφ² dx (point masses included).
    tip_value, tip_slope : float
        φ(L) [-] and φ′(L) [1/m].
    stiffness : float
        Modal stiffness k = EI ∫φ″² dx [N·m].
    link_modal_mass : float
        ∫ρφ² dx of the link alone (used for the damping constant).
    """

    mass: float
    first_moment: float
    second_moment: float
    mode_mass_integral: float
    mode_moment_integral: float
    modal_mass: float
    tip_value: float
    tip_slope: float
    stiffness: float
    link_modal_mass: float

    @classmethod
    def of_link(cls, length, EI, rho, amplitude, beta, tip_mass=0.0):
        """Integrate a uniform link of density ``rho`` with a point mass at its tip."""
        shape = ModeShape(length, amplitude, beta)
        tip_value = float(shape.value(length))
        link_modal_mass = rho * shape.integral(lambda x: shape.value(x) ** 2)
        return cls(
            mass=rho * length + tip_mass,
            first_moment=rho * length**2 / 2.0 + tip_mass * length,
            second_moment=rho * length**3 / 3.0 + tip_mass * length**2,
            mode_mass_integral=rho * shape.integral(shape.value) + tip_mass * tip_value,
            mode_moment_integral=rho * shape.integral(lambda x: x * shape.value(x))
            + tip_mass * length * tip_value,
            modal_mass=link_modal_mass + tip_mass * tip_value**2,
            tip_value=tip_value,
            tip_slope=float(shape.slope(length)),
            stiffness=EI * shape.integral(lambda x: shape.curvature(x) ** 2),
            link_modal_mass=link_modal_mass,
        )


class FlexibleArm:
    """Equations of motion M(q) q̈ + h(q, q̇) + D q̇ + K q = [τ₁, τ₂, 0, 0].

    Parameters
    ----------
    params : ArmParameters
        Physical parameters; call :meth:`ArmParameters.problems` first to refuse bad ones.
    """

    def __init__(self, params: ArmParameters):
        self.params = params
        p = params
        # The elbow hub is a point on link 1's tip; the payload is a point on link 2's.
        self.link1 = LinkModalProperties.of_link(p.L1, p.EI1, p.rho1, p.A, p.beta, p.mh2)
        self.link2 = LinkModalProperties.of_link(p.L2, p.EI2, p.rho2, p.A, p.beta, p.mp)
        l1, l2 = self.link1, self.link2
        self._L1, self._L2 = p.L1, p.L2
        self._e1, self._s1, self._e2 = l1.tip_value, l1.tip_slope, l2.tip_value
        self._Ja1, self._Ja2 = p.Ja1, p.Ja2
        self._J1, self._F1, self._X1 = l1.second_moment, l1.modal_mass, l1.mode_moment_integral
        self._m2, self._H2, self._J2 = l2.mass, l2.first_moment, l2.second_moment
        self._P2, self._X2, self._F2 = l2.mode_mass_integral, l2.mode_moment_integral, l2.modal_mass
        # Coefficient of q1² in M11: link 1's own modal mass plus link 2 carried at δ₁.
        self._c11 = self._F1 + self._m2 * self._e1**2
        self._k1, self._k2 = l1.stiffness, l2.stiffness
        self._d1 = 2.0 * p.zeta_s * math.sqrt(l1.stiffness * l1.link_modal_mass)
        self._d2 = 2.0 * p.zeta_s * math.sqrt(l2.stiffness * l2.link_modal_mass)

    # ------------------------------------------------------------------ core terms
    def _mass_entries(self, th2, q1, q2):
        """The 10 independent entries of M and the intermediates h needs."""
        L1, e1, s1 = self._L1, self._e1, self._s1
        H2, P2, X2 = self._H2, self._P2, self._X2
        d1 = e1 * q1
        gamma = th2 + s1 * q1
        cg, sg = math.cos(gamma), math.sin(gamma)
        wxa = L1 * sg - d1 * cg
        wxc = e1 * sg
        wya = L1 * cg + d1 * sg
        wyc = e1 * cg
        q2p2 = q2 * P2
        ga = H2 * wya - q2p2 * wxa
        gc = H2 * wyc - q2p2 * wxc
        jj = self._J2 + self._F2 * q2 * q2
        m11 = (self._Ja1 + self._J1 + self._c11 * q1 * q1 + self._m2 * L1 * L1
               + jj + 2.0 * ga)
        m12 = jj + ga
        m13 = self._X1 + self._m2 * L1 * e1 + jj * s1 + gc + s1 * ga
        m14 = X2 + P2 * wya
        m22 = self._Ja2 + jj
        m23 = jj * s1 + gc
        m24 = X2
        m33 = self._F1 + self._m2 * e1 * e1 + jj * s1 * s1 + 2.0 * s1 * gc
        m34 = X2 * s1 + P2 * wyc
        m44 = self._F2
        entries = (m11, m12, m13, m14, m22, m23, m24, m33, m34, m44)
        return entries, (cg, sg, wxa, wxc, wya, wyc, q2p2)

    def _bias(self, q1, q2, a, b, c, d, inter):
        """h = Ṁ v − ½ ∂(vᵀMv)/∂q from the intermediates of :meth:`_mass_entries`."""
        e1, s1 = self._e1, self._s1
        H2, P2, F2 = self._H2, self._P2, self._F2
        cg, sg, wxa, wxc, wya, wyc, q2p2 = inter
        # Partial derivatives of g = (ga, gc) and y = (wya, wyc) along theta2, q1, q2.
        ga_t = -H2 * wxa - q2p2 * wya
        gc_t = -H2 * wxc - q2p2 * wyc
        ga_1 = s1 * ga_t + e1 * (H2 * sg + q2p2 * cg)
        gc_1 = s1 * gc_t
        ga_2 = -P2 * wxa
        gc_2 = -P2 * wxc
        ya_t, yc_t = -wxa, -wxc
        ya_1 = s1 * ya_t + e1 * sg
        yc_1 = s1 * yc_t
        # Time derivatives ġ, ẏ and the directional derivatives (∂g/∂q_i)·v.
        ga_dot = ga_t * b + ga_1 * c + ga_2 * d
        gc_dot = gc_t * b + gc_1 * c + gc_2 * d
        ya_dot = ya_t * b + ya_1 * c
        yc_dot = yc_t * b + yc_1 * c
        g_theta = ga_t * a + gc_t * c
        g_q1 = ga_1 * a + gc_1 * c
        g_q2 = ga_2 * a + gc_2 * c
        y_theta = ya_t * a + yc_t * c
        y_q1 = ya_1 * a + yc_1 * c
        gdot_v = ga_dot * a + gc_dot * c
        ydot_v = ya_dot * a + yc_dot * c
        beta_rate = a + b + s1 * c
        jj_dot = 2.0 * F2 * q2 * d
        c11q1 = self._c11 * q1
        h1 = 2.0 * c11q1 * c * a + jj_dot * beta_rate + gdot_v + ga_dot * beta_rate + P2 * ya_dot * d
        h2 = jj_dot * beta_rate + gdot_v - beta_rate * g_theta - P2 * d * y_theta
        h3 = (s1 * (jj_dot * beta_rate + gdot_v) + gc_dot * beta_rate + P2 * yc_dot * d
              - c11q1 * a * a - beta_rate * g_q1 - P2 * d * y_q1)
        h4 = P2 * ydot_v - F2 * q2 * beta_rate * beta_rate - beta_rate * g_q2
        return h1, h2, h3, h4

    def _accel(self, th2, q1, q2, a, b, c, d, tau1, tau2):
        """q̈ as four floats: solves M q̈ = τ − h − D v − K q by Cholesky."""
        (m11, m12, m13, m14, m22, m23, m24, m33, m34, m44), inter = self._mass_entries(th2, q1, q2)
        h1, h2, h3, h4 = self._bias(q1, q2, a, b, c, d, inter)
        r1 = tau1 - h1
        r2 = tau2 - h2
        r3 = -h3 - self._d1 * c - self._k1 * q1
        r4 = -h4 - self._d2 * d - self._k2 * q2
        # Cholesky M = L Lᵀ, unrolled for 4×4.
        l11 = math.sqrt(m11)
        l21 = m12 / l11
        l31 = m13 / l11
        l41 = m14 / l11
        l22 = math.sqrt(m22 - l21 * l21)
        l32 = (m23 - l31 * l21) / l22
        l42 = (m24 - l41 * l21) / l22
        l33 = math.sqrt(m33 - l31 * l31 - l32 * l32)
        l43 = (m34 - l41 * l31 - l42 * l32) / l33
        l44 = math.sqrt(m44 - l41 * l41 - l42 * l42 - l43 * l43)
        z1 = r1 / l11
        z2 = (r2 - l21 * z1) / l22
        z3 = (r3 - l31 * z1 - l32 * z2) / l33
        z4 = (r4 - l41 * z1 - l42 * z2 - l43 * z3) / l44
        x4 = z4 / l44
        x3 = (z3 - l43 * x4) / l33
        x2 = (z2 - l32 * x3 - l42 * x4) / l22
        x1 = (z1 - l21 * x2 - l31 * x3 - l41 * x4) / l11
        return x1, x2, x3, x4

    # ------------------------------------------------------------------ public API
    def mass_matrix(self, q) -> np.ndarray:
        """M(q), 4×4 symmetric positive definite [SI mixed units].

        Parameters
        ----------
        q : array_like, shape (4,)
            ``[theta1, theta2, q1, q2]`` (theta1 does not enter M).
        """
        (m11, m12, m13, m14, m22, m23, m24, m33, m34, m44), _ = self._mass_entries(q[1], q[2], q[3])
        return np.array([[m11, m12, m13, m14],
                         [m12, m22, m23, m24],
                         [m13, m23, m33, m34],
                         [m14, m24, m34, m44]])

    def velocity_terms(self, q, dq) -> np.ndarray:
        """Velocity-product (Coriolis and centrifugal) vector h(q, q̇), shape (4,)."""
        _, inter = self._mass_entries(q[1], q[2], q[3])
        return np.array(self._bias(q[2], q[3], *dq, inter))

    def stiffness_matrix(self) -> np.ndarray:
        """K = diag(0, 0, k1, k2) [N·m]."""
        return np.diag([0.0, 0.0, self._k1, self._k2])

    def damping_matrix(self) -> np.ndarray:
        """D = diag(0, 0, 2ζ√(k1 m1), 2ζ√(k2 m2)) [N·m·s]."""
        return np.diag([0.0, 0.0, self._d1, self._d2])

    def acceleration(self, q, dq, tau) -> np.ndarray:
        """q̈ for joint torques ``tau = [tau1, tau2]`` [N·m], shape (4,)."""
        return np.array(self._accel(q[1], q[2], q[3], *dq, tau[0], tau[1]))

    def energy(self, q, dq) -> float:
        """Total mechanical energy T + U [J]."""
        m = self.mass_matrix(q)
        v = np.asarray(dq, dtype=float)
        return float(0.5 * v @ m @ v + 0.5 * (self._k1 * q[2] ** 2 + self._k2 * q[3] ** 2))

    def energy_of_state(self, x) -> float:
        """T + U [J] of the state tuple used by :meth:`rk4_step` (fast, no numpy)."""
        th1, th2, q1, q2, a, b, c, d = x
        (m11, m12, m13, m14, m22, m23, m24, m33, m34, m44), _ = self._mass_entries(th2, q1, q2)
        kinetic = (m11 * a * a + m22 * b * b + m33 * c * c + m44 * d * d
                   + 2.0 * (m12 * a * b + m13 * a * c + m14 * a * d
                            + m23 * b * c + m24 * b * d + m34 * c * d))
        return 0.5 * (kinetic + self._k1 * q1 * q1 + self._k2 * q2 * q2)

    def tip_deflections(self, q1, q2):
        """Tip deflections δ₁ = φ₁(L₁) q₁, δ₂ = φ₂(L₂) q₂ [m]."""
        return self._e1 * q1, self._e2 * q2

    def end_effector(self, q):
        """End-effector position (x, y) [m] of the flexible kinematics (no foreshortening)."""
        th1, th2, q1, q2 = q[0], q[1], q[2], q[3]
        d1, d2 = self._e1 * q1, self._e2 * q2
        c1, s1 = math.cos(th1), math.sin(th1)
        root2 = th1 + th2 + self._s1 * q1
        c2, s2 = math.cos(root2), math.sin(root2)
        x = c1 * self._L1 - s1 * d1 + c2 * self._L2 - s2 * d2
        y = s1 * self._L1 + c1 * d1 + s2 * self._L2 + c2 * d2
        return x, y

    def rk4_step(self, x, tau1, tau2, h):
        """One classical Runge-Kutta step of length ``h`` [s] with torques held.

        Parameters
        ----------
        x : tuple of 8 floats
            ``(theta1, theta2, q1, q2, dtheta1, dtheta2, dq1, dq2)``.
        tau1, tau2 : float
            Joint torques [N·m], held constant over the step.
        h : float
            Step length [s].

        Returns
        -------
        tuple of 8 floats
            The state after the step.
        """
        acc = self._accel
        p1, p2, p3, p4, v1, v2, v3, v4 = x
        a1, a2, a3, a4 = acc(p2, p3, p4, v1, v2, v3, v4, tau1, tau2)
        hh = 0.5 * h
        u1, u2, u3, u4 = v1 + hh * a1, v2 + hh * a2, v3 + hh * a3, v4 + hh * a4
        b1, b2, b3, b4 = acc(p2 + hh * v2, p3 + hh * v3, p4 + hh * v4, u1, u2, u3, u4, tau1, tau2)
        w1, w2, w3, w4 = v1 + hh * b1, v2 + hh * b2, v3 + hh * b3, v4 + hh * b4
        c1, c2, c3, c4 = acc(p2 + hh * u2, p3 + hh * u3, p4 + hh * u4, w1, w2, w3, w4, tau1, tau2)
        z1, z2, z3, z4 = v1 + h * c1, v2 + h * c2, v3 + h * c3, v4 + h * c4
        d1, d2, d3, d4 = acc(p2 + h * w2, p3 + h * w3, p4 + h * w4, z1, z2, z3, z4, tau1, tau2)
        s = h / 6.0
        return (
            p1 + s * (v1 + 2.0 * (u1 + w1) + z1),
            p2 + s * (v2 + 2.0 * (u2 + w2) + z2),
            p3 + s * (v3 + 2.0 * (u3 + w3) + z3),
            p4 + s * (v4 + 2.0 * (u4 + w4) + z4),
            v1 + s * (a1 + 2.0 * (b1 + c1) + d1),
            v2 + s * (a2 + 2.0 * (b2 + c2) + d2),
            v3 + s * (a3 + 2.0 * (b3 + c3) + d3),
            v4 + s * (a4 + 2.0 * (b4 + c4) + d4),
        )
