"""MODEL.md §3: the FLAEKF (mode 2) on the rigid-link model, in plain matrix form.

Rigid model: the flexible arm's joint block at q₁ = q₂ = 0 (:mod:`.arm`), x = [θ, θ̇],
ẋ = [θ̇; M_r⁻¹(τ − h_r)], predicted by one RK4 step; Φ = ∂f/∂x by complex-step
differentiation of that step.  Choices the Estimator README documents and this follows:
the mean residual of α's input includes the current residual; N of the first update is 0;
G = h[0; M_r⁻¹] at the updated estimate.
"""

from __future__ import annotations

import numpy as np

from .arm import ArmModel
from .mamdani import four_levels, mamdani

START = np.array([-0.927295218, 0.283794109, 0.0, 0.0])
LEVELS = ("Z", "S", "M", "L")
TABLE_I = {"Z": "ZSML", "S": "SMLL", "M": "MLLL", "L": "LLLL"}  # row P_z, column Mean
COMPLEX_STEP = 1e-30


class RigidModel:
    """f(x, τ): one RK4 step of the rigid-link model, for real or complex x."""

    def __init__(self):
        self.arm = ArmModel()

    def derivative(self, x, tau):
        q = np.array([x[0], x[1], 0.0, 0.0], dtype=x.dtype)
        dq = np.array([x[2], x[3], 0.0, 0.0], dtype=x.dtype)
        mass, bias = self.arm.mass_and_bias(q, dq)
        return np.concatenate([x[2:], np.linalg.solve(mass[:2, :2], np.asarray(tau) - bias[:2])])

    def step(self, x, tau, h):
        k1 = self.derivative(x, tau)
        k2 = self.derivative(x + 0.5 * h * k1, tau)
        k3 = self.derivative(x + 0.5 * h * k2, tau)
        k4 = self.derivative(x + h * k3, tau)
        return x + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)

    def jacobian(self, x, tau, h):
        columns = [np.imag(self.step(x + 1j * COMPLEX_STEP * e, tau, h)) / COMPLEX_STEP
                   for e in np.eye(4)]
        return np.array(columns).T

    def inverse_mass(self, theta2):
        mass, _ = self.arm.mass_and_bias(np.array([0.0, theta2, 0.0, 0.0]), np.zeros(4))
        return np.linalg.inv(mass[:2, :2])


def estimator_outputs(times, inputs, sigma_w=0.5, sigma_theta=2e-3, sigma_omega=2e-2,
                      q_model=1e-8, n_scale=0.0, p0=1e-4, alpha_max=1.2, window=50):
    """Output rows (x̂, α, residual norm, diag P) for rows (z, τ) at ``times``."""
    model = RigidModel()
    r = np.diag([sigma_theta**2, sigma_theta**2, sigma_omega**2, sigma_omega**2])
    levels = four_levels(0.0, 1.0)
    alpha_levels = four_levels(1.0, alpha_max)
    rules = {(pz, mean): TABLE_I[pz][j] for pz in LEVELS for j, mean in enumerate(LEVELS)}
    prior, p_prior, n = START.copy(), p0 * np.eye(4), np.zeros((4, 4))
    residuals, rows = [], []
    for k in range(len(times)):
        z, tau = inputs[k, :4], inputs[k, 4:6]
        residual = z - prior
        recent = residuals[-(window - 1):] + [residual] if window > 1 else [residual]
        mean = np.mean(recent, axis=0)
        mean_in = min(1.0, np.max(np.abs(mean) / (3.0 * np.sqrt(np.diag(r)))))
        p_z = np.linalg.inv(np.linalg.inv(p_prior) + np.linalg.inv(r))
        pz_in = min(1.0, max(0.0, np.trace(p_z) / np.trace(r)))
        alpha = mamdani(pz_in, mean_in, levels, levels, alpha_levels, rules, (1.0, alpha_max))
        a2 = alpha * alpha
        gain = (a2 * p_prior + n) @ np.linalg.inv(a2 * p_prior + r + n + n.T)
        estimate = prior + gain @ residual
        p = (np.eye(4) - gain) @ p_prior - gain @ n.T / a2
        rows.append([*estimate, alpha, float(np.sqrt(residual @ np.linalg.solve(r, residual))),
                     *np.diag(p)])
        if k + 1 == len(times):
            break
        h = times[k + 1] - times[k]
        residuals.append(residual)
        phi = model.jacobian(estimate, tau, h)
        prior = model.step(estimate, tau, h)
        g = h * np.vstack([np.zeros((2, 2)), model.inverse_mass(estimate[1])])
        q = sigma_w**2 * g @ g.T + q_model * np.eye(4)
        p_prior = a2 * phi @ p @ phi.T + q
        n = n_scale * np.diag(np.sqrt(np.diag(q) * np.diag(r)))
    return np.array(rows)
