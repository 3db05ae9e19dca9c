"""The paper's noise filters on the rigid-link model: pass-through, EKF and FLAEKF.

State x = [θ₁, θ₂, θ̇₁, θ̇₂], measurement z = C x + v with C = I₄ and
R = diag(σθ², σθ², σω², σω²) (MODEL.md §3).  Per communication step k:

* update (a function of zₖ, recomputed whenever the measurement changes, committed at the
  step): r = zₖ − x̂⁻ₖ, α from the fuzzy system (FLAEKF) or 1 (EKF),
  K = (α²P⁻ + N)(α²P⁻ + R + 2N)⁻¹, x̂ = x̂⁻ + K r, P = (I − K)P⁻ − K N/α²
  (eqs. 25, 28, 29 with C = I, the misprint of (25) fixed), computed as
  P = P⁻ − W S⁻¹ W/α² with W = α²P⁻ + N, S = α²P⁻ + R + 2N (symmetric by construction);
* prediction over h with the applied torque τₖ: x̂⁻ₖ₊₁ = f(x̂ₖ, τₖ) (one RK4 step),
  Φ = ∂f/∂x exactly (see :meth:`rigid_arm.RigidArm.rk4_step`),
  Q = G Σw Gᵀ + q_model I with G = h [0; M_r⁻¹(θ̂₂)],
  P⁻ₖ₊₁ = α² Φ P Φᵀ + Q (eq. 27), N = n_scale·diag(√Qᵢᵢ √Rᵢᵢ) for the next update.

With α ≡ 1 the FLAEKF's arithmetic is the EKF's, operation for operation (×1.0 and ÷1.0 are
exact), so the two agree to the last bit.  The first update has N = 0: no process noise has
preceded it.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, fields
import math

import numpy as np

from ..shared.model_parameters import finite, non_negative, parameter, positive
from ..shared.rigid_arm import START_ANGLES, RigidArm, RigidArmParameters

from . import symmetric4
from .fuzzy_alpha import FuzzyAlpha

MODE_NONE, MODE_EKF, MODE_FLAEKF = 0, 1, 2

#: Output order of :meth:`StateEstimator.estimate` (the FMU's output variables).
OUTPUT_NAMES = ("theta1_hat", "theta2_hat", "dtheta1_hat", "dtheta2_hat", "alpha",
                "residual_norm", "P11", "P22", "P33", "P44")


@dataclass(frozen=True)
class FilterParameters:
    """Settings of the filters; defaults are those of MODEL.md §3.

    Attributes
    ----------
    mode : int
        0 pass the measurements through, 1 EKF, 2 FLAEKF.
    sigma_w : float
        Assumed std of the torque disturbance on each joint [N·m].
    sigma_theta, sigma_omega : float
        Assumed std of the angle [rad] and rate [rad/s] measurement noise (> 0).
    q_model : float
        Model-error variance added to every diagonal element of Q.
    n_scale : float
        Scale of the cross-covariance N = n_scale·diag(√Qᵢᵢ √Rᵢᵢ), in [0, 1].
    p0 : float
        Initial covariance P⁻₀ = p0·I.
    alpha_max : float
        Upper end of α's universe (≥ 1; 1 makes the FLAEKF an EKF).
    window : int
        Number of residuals averaged for the fuzzy ``mean_in`` input.
    """

    mode: int = parameter(MODE_FLAEKF, None, "Filter: 0 none (pass the measurements through), "
                          "1 EKF, 2 fuzzy adaptive EKF (FLAEKF)", minimum=0, maximum=2)
    sigma_w: float = parameter(0.5, "N.m", "Assumed std of the torque disturbance on each joint",
                               minimum=0.0)
    sigma_theta: float = parameter(2e-3, "rad", "Assumed std of the joint-angle measurement noise",
                                   minimum=0.0)
    sigma_omega: float = parameter(2e-2, "rad/s", "Assumed std of the joint-rate measurement noise",
                                   minimum=0.0)
    q_model: float = parameter(1e-8, None, "Model-error variance added to each diagonal element "
                               "of Q (mixed units: rad^2 and (rad/s)^2 by state)", minimum=0.0)
    n_scale: float = parameter(0.0, "1", "Scale of the cross-covariance "
                               "N = n_scale*diag(sqrt(Qii)*sqrt(Rii)), in [0, 1]",
                               minimum=0.0, maximum=1.0)
    p0: float = parameter(1e-4, None, "Initial covariance P0 = p0*I (mixed units: rad^2 and "
                          "(rad/s)^2 by state)", minimum=0.0)
    alpha_max: float = parameter(1.2, "1", "Upper end of the fading weight alpha (1 makes the "
                                 "FLAEKF an EKF)", minimum=1.0)
    window: int = parameter(50, None, "Number of residuals averaged for the fuzzy Mean input",
                            minimum=1)

    def problems(self) -> list[str]:
        """Return one message per invalid parameter (empty when all are valid)."""
        found = (positive(self, ("sigma_theta", "sigma_omega", "p0"))
                 + non_negative(self, ("sigma_w", "q_model", "n_scale")))
        if self.mode not in (MODE_NONE, MODE_EKF, MODE_FLAEKF):
            found.append(f"mode = {self.mode!r} must be 0 (none), 1 (EKF) or 2 (FLAEKF)")
        if not (math.isfinite(self.alpha_max) and self.alpha_max >= 1.0):
            found.append(f"alpha_max = {self.alpha_max!r} must be finite and >= 1")
        if not self.n_scale <= 1.0:
            found.append(f"n_scale = {self.n_scale!r} must be <= 1")
        if self.window < 1:
            found.append(f"window = {self.window!r} must be >= 1")
        return found


@dataclass(frozen=True)
class PriorEstimate:
    """Prior mean x̂⁻₀ (default: the plant's default start, at rest).

    Attributes
    ----------
    theta1_0, theta2_0 : float
        Joint angles [rad].
    dtheta1_0, dtheta2_0 : float
        Joint rates [rad/s].
    """

    theta1_0: float = parameter(START_ANGLES[0], "rad", "Prior estimate of theta1")
    theta2_0: float = parameter(START_ANGLES[1], "rad", "Prior estimate of theta2")
    dtheta1_0: float = parameter(0.0, "rad/s", "Prior estimate of dtheta1")
    dtheta2_0: float = parameter(0.0, "rad/s", "Prior estimate of dtheta2")

    def as_state(self) -> tuple:
        return tuple(float(getattr(self, f.name)) for f in fields(self))

    def problems(self) -> list[str]:
        return finite(self, [f.name for f in fields(self)])


class _Update:
    """The measurement update for one measurement (not yet committed)."""

    __slots__ = ("z", "residual", "alpha", "estimate", "covariance", "outputs")

    def __init__(self, z, residual, alpha, estimate, covariance, outputs):
        self.z, self.residual, self.alpha = z, residual, alpha
        self.estimate, self.covariance, self.outputs = estimate, covariance, outputs


class StateEstimator:
    """Pass-through, EKF or FLAEKF estimate of the joint angles and rates.

    Matrices are flat row-major lists of 16 floats (see :mod:`estimator.symmetric4`).

    Parameters
    ----------
    arm : RigidArmParameters
        The filter's rigid-link model of the plant.
    settings : FilterParameters
    prior : PriorEstimate
    """

    def __init__(self, arm: RigidArmParameters = RigidArmParameters(),
                 settings: FilterParameters = FilterParameters(),
                 prior: PriorEstimate = PriorEstimate()):
        self.arm = RigidArm(arm)
        self.settings = settings
        s = settings
        self._r_diag = (s.sigma_theta**2, s.sigma_theta**2, s.sigma_omega**2, s.sigma_omega**2)
        self._mean_scale = tuple(1.0 / (3.0 * math.sqrt(r)) for r in self._r_diag)
        self._trace_r = sum(self._r_diag)
        self._alpha = FuzzyAlpha(s.alpha_max) if s.mode == MODE_FLAEKF else None
        self.prior = prior.as_state()
        self.prior_covariance = [s.p0 if i % 5 == 0 else 0.0 for i in range(16)]
        self._cross = (0.0, 0.0, 0.0, 0.0)  # diagonal of N for the coming update
        self._residuals = deque(maxlen=s.window)
        self._residual_sum = (0.0, 0.0, 0.0, 0.0)
        self._update = None

    # ----------------------------------------------------------------- state
    def get_state(self) -> dict:
        """The dynamic state (JSON data): prior, its covariance, N and the residual window."""
        return {"prior": list(self.prior), "prior_covariance": list(self.prior_covariance),
                "cross": list(self._cross), "residuals": [list(r) for r in self._residuals],
                "residual_sum": list(self._residual_sum)}

    def set_state(self, state: dict):
        """Restore what :meth:`get_state` returned."""
        self.prior = tuple(state["prior"])
        self.prior_covariance = list(state["prior_covariance"])
        self._cross = tuple(state["cross"])
        self._residuals = deque((tuple(r) for r in state["residuals"]), maxlen=self.settings.window)
        self._residual_sum = tuple(state["residual_sum"])
        self._update = None

    # ----------------------------------------------------------------- update
    def estimate(self, z) -> tuple:
        """The outputs for measurement ``z``, in the order of :data:`OUTPUT_NAMES`."""
        return self._updated(tuple(z)).outputs

    def covariance(self) -> np.ndarray:
        """Posterior covariance P of the current update, 4×4."""
        return np.array(self._update.covariance).reshape(4, 4)

    def _updated(self, z: tuple) -> _Update:
        if self._update is None or self._update.z != z:
            self._update = self._compute_update(z)
        return self._update

    def _compute_update(self, z: tuple) -> _Update:
        r_diag = self._r_diag
        if self.settings.mode == MODE_NONE:
            covariance = [r_diag[i // 5] if i % 5 == 0 else 0.0 for i in range(16)]
            return _Update(z, (0.0,) * 4, 1.0, z, covariance, (*z, 1.0, 0.0, *r_diag))
        p = self.prior_covariance
        x = self.prior
        residual = (z[0] - x[0], z[1] - x[1], z[2] - x[2], z[3] - x[3])
        alpha = 1.0 if self._alpha is None else self._fuzzy_alpha(residual, p)
        a2 = alpha * alpha
        n = self._cross
        # W = α²P⁻ + N, S = α²P⁻ + R + 2N (C = I; R and N diagonal).
        w = [a2 * v for v in p]
        s = w[:]
        for i in range(4):
            w[5 * i] += n[i]
            s[5 * i] += r_diag[i] + 2.0 * n[i]
        # K = W S⁻¹: x̂ = x̂⁻ + W S⁻¹ r;  P = (I − K)P⁻ − K N/α² = P⁻ − W S⁻¹ W/α².
        gain_r, wsw = symmetric4.whitened_products(symmetric4.inverse_cholesky(s), w, residual)
        estimate = (x[0] + gain_r[0], x[1] + gain_r[1], x[2] + gain_r[2], x[3] + gain_r[3])
        covariance = [pi - v / a2 for pi, v in zip(p, wsw)]
        residual_norm = math.sqrt(residual[0] ** 2 / r_diag[0] + residual[1] ** 2 / r_diag[1]
                                  + residual[2] ** 2 / r_diag[2] + residual[3] ** 2 / r_diag[3])
        outputs = (*estimate, alpha, residual_norm,
                   covariance[0], covariance[5], covariance[10], covariance[15])
        return _Update(z, residual, alpha, estimate, covariance, outputs)

    def _kept_sum(self) -> tuple:
        """Sum of the residuals that stay in the window when the next one is appended."""
        t0, t1, t2, t3 = self._residual_sum
        history = self._residuals
        if len(history) == history.maxlen:
            o0, o1, o2, o3 = history[0]
            t0, t1, t2, t3 = t0 - o0, t1 - o1, t2 - o2, t3 - o3
        return t0, t1, t2, t3

    def _fuzzy_alpha(self, residual, p) -> float:
        """α from the mean of the last ``window`` residuals (this one included) and P_z."""
        t0, t1, t2, t3 = self._kept_sum()
        count = min(len(self._residuals) + 1, self._residuals.maxlen)
        m0, m1, m2, m3 = self._mean_scale
        mean_in = min(1.0, max(abs(t0 + residual[0]) * m0, abs(t1 + residual[1]) * m1,
                               abs(t2 + residual[2]) * m2, abs(t3 + residual[3]) * m3) / count)
        # P_z = [(P⁻)⁻¹ + R⁻¹]⁻¹ = R − R (P⁻ + R)⁻¹ R (eq. 33), so with P⁻ + R = L Lᵀ,
        # trace(P_z) = trace(R) − Σᵢ Rᵢᵢ² ‖L⁻¹ eᵢ‖² (R diagonal).
        t = p[:]
        r = self._r_diag
        t[0] += r[0]
        t[5] += r[1]
        t[10] += r[2]
        t[15] += r[3]
        norms = symmetric4.column_norms_squared(symmetric4.inverse_cholesky(t))
        shrink = r[0] * r[0] * norms[0] + r[1] * r[1] * norms[1] + r[2] * r[2] * norms[2] \
            + r[3] * r[3] * norms[3]
        pz_in = min(1.0, max(0.0, (self._trace_r - shrink) / self._trace_r))
        return self._alpha(mean_in, pz_in)

    # ----------------------------------------------------------------- step
    def step(self, z, tau1: float, tau2: float, h: float):
        """Commit the update for ``z`` and predict over ``h`` [s] with the torques held.

        Raises
        ------
        FloatingPointError
            If the prediction is not finite; the estimator keeps its state.
        """
        update = self._updated(tuple(z))
        if self.settings.mode == MODE_NONE:
            return
        try:
            x_next, phi = self.arm.rk4_step(update.estimate, tau1, tau2, h)
        except (ValueError, OverflowError, ZeroDivisionError) as error:  # e.g. cos(inf)
            raise FloatingPointError(f"the prediction failed ({error})") from None
        if not math.isfinite(sum(x_next)):  # a NaN or inf anywhere makes the sum non-finite
            raise FloatingPointError("the predicted estimate became non-finite")
        s = self.settings
        # Q = G Σw Gᵀ + q_model I, G = h [0; M⁻¹]: the rate block is (h σw)² M⁻².
        i11, i12, i22 = self.arm.inverse_mass_entries(update.estimate[1])
        scale = (h * s.sigma_w) ** 2
        q33 = scale * (i11 * i11 + i12 * i12)
        q34 = scale * (i11 * i12 + i12 * i22)
        q44 = scale * (i12 * i12 + i22 * i22)
        a2 = update.alpha * update.alpha
        p_next = [a2 * v for v in symmetric4.congruence(phi, update.covariance)]
        q_diag = (s.q_model, s.q_model, s.q_model + q33, s.q_model + q44)
        for i in range(4):
            p_next[5 * i] += q_diag[i]
        p_next[11] += q34
        p_next[14] += q34
        if not math.isfinite(sum(p_next)):
            raise FloatingPointError("the predicted covariance became non-finite")
        # Commit only once nothing can fail any more.
        t0, t1, t2, t3 = self._kept_sum()
        r0, r1, r2, r3 = update.residual
        self._residual_sum = (t0 + r0, t1 + r1, t2 + r2, t3 + r3)
        self._residuals.append(update.residual)
        self.prior = x_next
        self.prior_covariance = p_next
        if s.n_scale != 0.0:  # else N stays 0
            self._cross = tuple(s.n_scale * math.sqrt(q * r) for q, r in zip(q_diag, self._r_diag))
        self._update = None
