"""MODEL.md §4: Jacobian-transpose PD, fuzzy vibration suppression, LQG term (law 0)."""

from __future__ import annotations

import math

import numpy as np

from .arm import Arm, ArmModel
from .mamdani import clip, mamdani

START_THETA2 = 0.283794109
FLS_INPUT = {"N": (-5.0, -5.0, 0.0), "ZERO": (-2.5, 0.0, 2.5), "P": (0.0, 5.0, 5.0)}
FLS_OUTPUT = {"ZERO": (0.0, 0.0, 0.5), "PM": (0.0, 0.5, 1.0), "PMAX": (0.5, 1.0, 1.0)}
TABLE_II = {(a, b): ("PMAX" if a != "ZERO" and b != "ZERO" else
                     "ZERO" if a == b == "ZERO" else "PM")
            for a in FLS_INPUT for b in FLS_INPUT}


def rigid_mass(theta2, arm=Arm()):
    """M_r(θ₂): the flexible arm's mass matrix at q₁ = q₂ = 0, joint block."""
    mass, _ = ArmModel(arm).mass_and_bias(np.array([0.0, theta2, 0.0, 0.0]), np.zeros(4))
    return mass[:2, :2]


def lqr(theta2=START_THETA2, q_theta=100.0, q_omega=1.0, r_tau=1.0):
    """K = R⁻¹BᵀS, S from the Hamiltonian's stable invariant subspace."""
    a = np.block([[np.zeros((2, 2)), np.eye(2)], [np.zeros((2, 2)), np.zeros((2, 2))]])
    b = np.vstack([np.zeros((2, 2)), np.linalg.inv(rigid_mass(theta2))])
    q = np.diag([q_theta, q_theta, q_omega, q_omega])
    r_inv = np.eye(2) / r_tau
    hamiltonian = np.block([[a, -b @ r_inv @ b.T], [-q, -a.T]])
    values, vectors = np.linalg.eig(hamiltonian)
    stable = vectors[:, values.real < 0]
    s = np.real(stable[4:] @ np.linalg.inv(stable[:4]))
    return r_inv @ b.T @ (0.5 * (s + s.T))


def _forward(th1, th2, L1=4.5, L2=4.5):
    return L1 * math.cos(th1) + L2 * math.cos(th1 + th2), L1 * math.sin(th1) + L2 * math.sin(th1 + th2)


def _jacobian(th1, th2, L1=4.5, L2=4.5):
    s1, c1, s12, c12 = math.sin(th1), math.cos(th1), math.sin(th1 + th2), math.cos(th1 + th2)
    return np.array([[-L1 * s1 - L2 * s12, -L2 * s12], [L1 * c1 + L2 * c12, L2 * c12]])


def _inverse(x, y, elbow=1, L1=4.5, L2=4.5):
    c2 = min(1.0, max(-1.0, (x * x + y * y - L1 * L1 - L2 * L2) / (2 * L1 * L2)))
    th2 = math.copysign(math.acos(c2), elbow)
    return math.atan2(y, x) - math.atan2(L2 * math.sin(th2), L1 + L2 * c2), th2


def _wrap(angle):
    wrapped = math.remainder(angle, 2 * math.pi)
    return math.pi if wrapped == -math.pi else wrapped


def controller_outputs(inputs, Kp=150.79, Kd=17.364, Ks=15.0, Kn=5.0, fls=True, lqg=True):
    """(tau1, tau2, lambda, ex, ey) rows for input rows in MODEL.md §4's order."""
    gain = lqr() if lqg else None
    rows = []
    for x_ref, y_ref, vx_ref, vy_ref, th1, th2, w1, w2, d1, d2 in inputs:
        jac = _jacobian(th1, th2)
        x, y = _forward(th1, th2)
        e = np.array([x_ref - x, y_ref - y])
        de = np.array([vx_ref, vy_ref]) - jac @ [w1, w2]
        tau = jac.T @ (Kp * e + Kd * de)
        lam = mamdani(clip(Kn * d1, -5, 5), clip(Kn * d2, -5, 5), FLS_INPUT, FLS_INPUT,
                      FLS_OUTPUT, TABLE_II, (0.0, 1.0))
        if fls:
            tau = Ks * lam * tau
        if gain is not None:
            r1, r2 = _inverse(x_ref, y_ref)
            rates = np.linalg.solve(_jacobian(r1, r2), [vx_ref, vy_ref])
            err = np.array([_wrap(th1 - r1), _wrap(th2 - r2), w1 - rates[0], w2 - rates[1]])
            tau = tau - gain @ err
        rows.append([tau[0], tau[1], lam, e[0], e[1]])
    return np.array(rows)
