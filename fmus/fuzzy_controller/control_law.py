"""The paper's control law (eqs. 13–18, 34–38; MODEL.md §4).

* ``law`` 0, Jacobian-transpose PD on the rigid kinematics of the estimate:
  e = p_ref − fk(θ̂), ė = v_ref − J(θ̂)θ̂̇, τ_r = Jᵀ(Kp e + Kd ė);
  ``law`` 1, joint PID on e_θ = IK(p_ref) − θ̂ (each joint tuned to ω, ζ on the diagonal of
  M_r at the start configuration, Ki = Kp·ω/10).
* ``fls``: τ_r ← Ks λ τ_r with λ = FLS(Kn·δ₁, Kn·δ₂) (eq. 37).
* ``lqg``: τ = τ_r − K(x̂ − x_ref), x_ref = [IK(p_ref), J⁻¹ v_ref], K = R⁻¹BᵀS from the
  continuous algebraic Riccati equation of A = [[0, I], [0, 0]], B = [0; M_r⁻¹(θ₂,₀)]
  (eqs. 34–36).

Joint-angle errors are wrapped to (−π, π]: on the square's left side IK's θ₁ crosses ±π.
"""

from __future__ import annotations

from dataclasses import dataclass
import math

import numpy as np
from scipy.linalg import solve_continuous_are

from ..shared.model_parameters import non_negative, parameter, positive
from ..shared.rigid_arm import (START_ANGLES, PlanarKinematics, RigidArm, RigidArmParameters,
                                wrap_angle)

from .vibration_fls import VibrationFLS

LAW_JACOBIAN_PD, LAW_JOINT_PID = 0, 1

#: Input order of :meth:`FuzzyController.outputs`.
INPUT_NAMES = ("x_ref", "y_ref", "vx_ref", "vy_ref", "theta1_hat", "theta2_hat",
               "dtheta1_hat", "dtheta2_hat", "delta1", "delta2")
#: Output order of :meth:`FuzzyController.outputs` (the FMU's output variables).
OUTPUT_NAMES = ("tau1", "tau2", "lambda", "ex", "ey")


@dataclass(frozen=True)
class ControllerParameters:
    """Gains and switches of the control law; defaults are those of MODEL.md §4."""

    Kp: float = parameter(150.79, "N/m", "Cartesian proportional gain (omega_c1^2, eq. 14)",
                          minimum=0.0, tunable=True)
    Kd: float = parameter(17.364, "N.s/m", "Cartesian derivative gain (2 zeta omega_c1, eq. 15)",
                          minimum=0.0, tunable=True)
    Ks: float = parameter(15.0, "1", "Gain of the FLS-adapted law, tau_r <- Ks*lambda*tau_r (eq. 37)",
                          minimum=0.0, tunable=True)
    Kn: float = parameter(5.0, "1/m", "Normalising gain of the deflections entering the FLS",
                          minimum=0.0, tunable=True)
    fls: bool = parameter(False, None, "Apply the fuzzy vibration suppression (eq. 37)")
    lqg: bool = parameter(False, None, "Add the LQG regulator term -K(x_hat - x_ref) (eqs. 34-36)")
    law: int = parameter(LAW_JACOBIAN_PD, None,
                         "Reference law: 0 Jacobian-transpose PD (eq. 13), 1 joint PID",
                         minimum=0, maximum=1)
    elbow: int = parameter(1, None, "Elbow branch of the inverse kinematics: +1 or -1",
                           minimum=-1, maximum=1)
    q_theta: float = parameter(100.0, None, "LQR weight on each joint-angle error (mixed units)",
                               minimum=0.0)
    q_omega: float = parameter(1.0, None, "LQR weight on each joint-rate error (mixed units)",
                               minimum=0.0)
    r_tau: float = parameter(1.0, None, "LQR weight on each torque, R = r_tau*I (mixed units)",
                             minimum=0.0)
    pid_omega: float = parameter(12.28, "rad/s", "Joint PID design bandwidth",
                                 minimum=0.0, tunable=True)
    pid_zeta: float = parameter(0.707, "1", "Joint PID design damping ratio",
                                minimum=0.0, tunable=True)
    theta2_0: float = parameter(START_ANGLES[1], "rad",
                                "theta2 of the start configuration (LQR linearisation, PID tuning)")

    def problems(self) -> list[str]:
        """Return one message per invalid parameter (empty when all are valid)."""
        found = (non_negative(self, ("Kp", "Kd", "Ks", "Kn"))
                 + positive(self, ("q_theta", "q_omega", "r_tau", "pid_omega", "pid_zeta")))
        if not math.isfinite(self.theta2_0):
            found.append(f"theta2_0 = {self.theta2_0!r} must be finite")
        if self.law not in (LAW_JACOBIAN_PD, LAW_JOINT_PID):
            found.append(f"law = {self.law!r} must be 0 (Jacobian-transpose PD) or 1 (joint PID)")
        if self.elbow not in (1, -1):
            found.append(f"elbow = {self.elbow!r} must be +1 or -1")
        return found


def lqr_gain(arm: RigidArm, theta2: float, q_theta: float, q_omega: float, r_tau: float):
    """K (2×4) and S (4×4) of the LQR of the rigid error model linearised at ``theta2``."""
    a = np.zeros((4, 4))
    a[:2, 2:] = np.eye(2)
    b = np.zeros((4, 2))
    b[2:, :] = np.linalg.inv(arm.mass_matrix(theta2))
    q = np.diag([q_theta, q_theta, q_omega, q_omega])
    r = r_tau * np.eye(2)
    s = solve_continuous_are(a, b, q, r)
    return np.linalg.solve(r, b.T @ s), s


class FuzzyController:
    """Torques from the reference, the estimated joint state and the tip deflections.

    Parameters
    ----------
    arm : RigidArmParameters
        The controller's rigid-link model (kinematics, and M_r for the LQR and PID tuning).
    params : ControllerParameters
    """

    def __init__(self, arm: RigidArmParameters = RigidArmParameters(),
                 params: ControllerParameters = ControllerParameters()):
        self.params = params
        self.kinematics = PlanarKinematics(arm.L1, arm.L2)
        rigid = RigidArm(arm)
        self._fls = VibrationFLS()
        self.lqr = (lqr_gain(rigid, params.theta2_0, params.q_theta, params.q_omega, params.r_tau)[0]
                    if params.lqg else None)
        self._lqr_rows = None if self.lqr is None else [row.tolist() for row in self.lqr]
        m = rigid.mass_matrix(params.theta2_0)
        self._joint_inertia = (float(m[0, 0]), float(m[1, 1]))
        self.pid_gains = self._pid_gains(params)
        self._integral = (0.0, 0.0)
        self._cache = (None, None)

    def _pid_gains(self, params):
        """(Kp, Ki, Kd) per joint: ω, ζ on the diagonal of M_r at the start, Ki = Kp·ω/10."""
        omega, zeta = params.pid_omega, params.pid_zeta
        return tuple((j * omega**2, j * omega**3 / 10.0, 2.0 * zeta * omega * j)
                     for j in self._joint_inertia)

    def retune(self, params: ControllerParameters):
        """Take new gains (``Kp``, ``Kd``, ``Ks``, ``Kn``, ``pid_omega``, ``pid_zeta``); the
        switches and the LQR weights must be those the controller was built with."""
        self.params = params
        self.pid_gains = self._pid_gains(params)
        self._cache = (None, None)

    def get_state(self) -> dict:
        """The dynamic state (JSON data): the PID's integrals."""
        return {"integral": list(self._integral)}

    def set_state(self, state: dict):
        """Restore what :meth:`get_state` returned."""
        self._integral = tuple(state["integral"])
        self._cache = (None, None)

    def outputs(self, inputs) -> tuple:
        """``(tau1, tau2, lambda, ex, ey)`` for inputs in the order of :data:`INPUT_NAMES`."""
        inputs = tuple(inputs)
        if self._cache[0] != inputs:
            self._cache = (inputs, self._compute(inputs))
        return self._cache[1][0]

    def _joint_reference(self, x_ref, y_ref, vx_ref, vy_ref):
        kin = self.kinematics
        th1, th2 = kin.inverse(x_ref, y_ref, self.params.elbow)
        w1, w2 = kin.joint_rates(th1, th2, vx_ref, vy_ref)
        return th1, th2, w1, w2

    def _compute(self, inputs):
        x_ref, y_ref, vx_ref, vy_ref, th1, th2, w1, w2, delta1, delta2 = inputs
        p = self.params
        (x, y), (j11, j12, j21, j22) = self.kinematics.forward_and_jacobian(th1, th2)
        ex, ey = x_ref - x, y_ref - y
        joint_error = None
        if p.law == LAW_JACOBIAN_PD:
            fx = p.Kp * ex + p.Kd * (vx_ref - (j11 * w1 + j12 * w2))
            fy = p.Kp * ey + p.Kd * (vy_ref - (j21 * w1 + j22 * w2))
            tau1, tau2 = j11 * fx + j21 * fy, j12 * fx + j22 * fy
        else:
            r1, r2, rw1, rw2 = self._joint_reference(x_ref, y_ref, vx_ref, vy_ref)
            joint_error = (wrap_angle(r1 - th1), wrap_angle(r2 - th2))
            (kp1, ki1, kd1), (kp2, ki2, kd2) = self.pid_gains
            tau1 = kp1 * joint_error[0] + ki1 * self._integral[0] + kd1 * (rw1 - w1)
            tau2 = kp2 * joint_error[1] + ki2 * self._integral[1] + kd2 * (rw2 - w2)
        lam = self._fls(p.Kn * delta1, p.Kn * delta2)
        if p.fls:
            scale = p.Ks * lam
            tau1, tau2 = scale * tau1, scale * tau2
        if self._lqr_rows is not None:
            r1, r2, rw1, rw2 = self._joint_reference(x_ref, y_ref, vx_ref, vy_ref)
            err = (wrap_angle(th1 - r1), wrap_angle(th2 - r2), w1 - rw1, w2 - rw2)
            k1, k2 = self._lqr_rows
            tau1 -= k1[0] * err[0] + k1[1] * err[1] + k1[2] * err[2] + k1[3] * err[3]
            tau2 -= k2[0] * err[0] + k2[1] * err[1] + k2[2] * err[2] + k2[3] * err[3]
        return (tau1, tau2, lam, ex, ey), joint_error

    def step(self, inputs, h: float):
        """Commit the step: the PID integrates its joint error over ``h`` [s]."""
        self.outputs(inputs)
        joint_error = self._cache[1][1]
        if joint_error is not None:
            self._integral = (self._integral[0] + joint_error[0] * h,
                              self._integral[1] + joint_error[1] * h)
            self._cache = (None, None)
