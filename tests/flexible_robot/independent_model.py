"""An independent evaluation of the arm's energy, straight from MODEL.md §1's kinematics.

Nothing here comes from the project's core: the mode shape and its root (found with brentq)
are those of the conformance references' independent arm, the velocities of material
points come from complex-step differentiation of the positions, and the kinetic energy
from Gauss-Legendre quadrature of ½ρ|ṗ|² along each link.
"""

import numpy as np

from tests.conformance.independent.arm import beta_root, mode

NODES = 48


def _rotate(angle, u, v):
    return np.cos(angle) * u - np.sin(angle) * v, np.sin(angle) * u + np.cos(angle) * v


def positions(q, p, x1, x2):
    """Points of link 1 at x1 and of link 2 at x2 (arrays), for coordinates q (may be complex)."""
    beta = beta_root()
    th1, th2, q1, q2 = q
    phi1, _, _ = mode(x1, p["L1"], p["A"], beta)
    tip1, slope1, _ = mode(p["L1"], p["L1"], p["A"], beta)
    phi2, _, _ = mode(x2, p["L2"], p["A"], beta)
    link1 = _rotate(th1, x1, phi1 * q1)
    elbow = _rotate(th1, p["L1"], tip1 * q1)
    local2 = _rotate(th1 + th2 + slope1 * q1, x2, phi2 * q2)
    link2 = (elbow[0] + local2[0], elbow[1] + local2[1])
    return link1, elbow, link2


def energy(state, p):
    """T + U of ``state = (theta1, theta2, q1, q2, dtheta1, dtheta2, dq1, dq2)``."""
    q, dq = np.array(state[:4], dtype=complex), np.array(state[4:], dtype=float)
    nodes, weights = np.polynomial.legendre.leggauss(NODES)
    x1 = 0.5 * p["L1"] * (nodes + 1.0)
    x2 = 0.5 * p["L2"] * (nodes + 1.0)
    x_tip2 = np.array([p["L2"]])
    eps = 1e-30
    shifted = q + 1j * eps * dq
    (l1x, l1y), (ex, ey), (l2x, l2y) = positions(shifted, p, x1, x2)
    _, _, (tx, ty) = positions(shifted, p, x1, x_tip2)
    speed2 = lambda u, v: (np.imag(u) / eps) ** 2 + (np.imag(v) / eps) ** 2
    kinetic = 0.5 * p["rho1"] * 0.5 * p["L1"] * weights @ speed2(l1x, l1y)
    kinetic += 0.5 * p["rho2"] * 0.5 * p["L2"] * weights @ speed2(l2x, l2y)
    kinetic += 0.5 * p["mh2"] * speed2(ex, ey) + 0.5 * p["mp"] * speed2(tx, ty)[0]
    kinetic += 0.5 * p["Ja1"] * dq[0] ** 2 + 0.5 * p["Ja2"] * dq[1] ** 2
    beta = beta_root()
    _, _, c1 = mode(x1, p["L1"], p["A"], beta)
    _, _, c2 = mode(x2, p["L2"], p["A"], beta)
    k1 = p["EI1"] * 0.5 * p["L1"] * weights @ c1**2
    k2 = p["EI2"] * 0.5 * p["L2"] * weights @ c2**2
    potential = 0.5 * k1 * state[2] ** 2 + 0.5 * k2 * state[3] ** 2
    return float(kinetic + potential)
