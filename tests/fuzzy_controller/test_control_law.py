"""The control law against independent closed forms (MODEL.md §4)."""

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from flexible_robot_cosim.fmus.fuzzy_controller import (LAW_JOINT_PID, ControllerParameters,
                                                        FuzzyController, VibrationFLS, lqr_gain)
from flexible_robot_cosim.fmus.shared.rigid_arm import (PlanarKinematics, RigidArm,
                                                        RigidArmParameters, wrap_angle)


L1 = L2 = 4.5
angles = st.floats(-math.pi, math.pi)
rates = st.floats(-2.0, 2.0)
coordinates = st.floats(-8.0, 8.0)


def fk(th1, th2):
    return np.array([L1 * np.cos(th1) + L2 * np.cos(th1 + th2),
                     L1 * np.sin(th1) + L2 * np.sin(th1 + th2)])


def jacobian(th1, th2):
    """Eq. (18) with J21 corrected to L1 cos θ1 + L2 cos(θ1+θ2)."""
    return np.array([[-L1 * np.sin(th1) - L2 * np.sin(th1 + th2), -L2 * np.sin(th1 + th2)],
                     [L1 * np.cos(th1) + L2 * np.cos(th1 + th2), L2 * np.cos(th1 + th2)]])


def inputs(ref, theta, omega, delta=(0.0, 0.0)):
    return (*ref, *theta, *omega, *delta)


@pytest.mark.numerics
@settings(max_examples=200, deadline=None)
@given(x=coordinates, y=coordinates, vx=rates, vy=rates, th1=angles, th2=angles, w1=rates, w2=rates)
def test_pd_law_is_jacobian_transpose_of_cartesian_pd(x, y, vx, vy, th1, th2, w1, w2):
    p = ControllerParameters()
    controller = FuzzyController(params=p)
    tau1, tau2, _, ex, ey = controller.outputs(inputs((x, y, vx, vy), (th1, th2), (w1, w2)))
    j = jacobian(th1, th2)
    e = np.array([x, y]) - fk(th1, th2)
    e_dot = np.array([vx, vy]) - j @ np.array([w1, w2])
    expected = j.T @ (p.Kp * e + p.Kd * e_dot)
    scale = 1.0 + np.abs(expected).max()
    np.testing.assert_allclose([tau1, tau2], expected, rtol=0, atol=1e-12 * scale)
    np.testing.assert_allclose([ex, ey], e, rtol=0, atol=1e-12 * (1 + np.abs(e).max()))


@pytest.mark.numerics
@settings(max_examples=100, deadline=None)
@given(th1=angles, th2=angles)
def test_jacobian_is_the_derivative_of_the_forward_kinematics(th1, th2):
    kinematics = PlanarKinematics(L1, L2)
    _, (j11, j12, j21, j22) = kinematics.forward_and_jacobian(th1, th2)
    eps = 1e-6
    d1 = (fk(th1 + eps, th2) - fk(th1 - eps, th2)) / (2 * eps)
    d2 = (fk(th1, th2 + eps) - fk(th1, th2 - eps)) / (2 * eps)
    # Central differences: rounding ε·|x|/eps ≤ 2e-9 (|x| ≤ 9 m), truncation eps²·|x‴|/6 ≤ 2e-12.
    np.testing.assert_allclose([[j11, j12], [j21, j22]], np.column_stack([d1, d2]), atol=1e-8)


@pytest.mark.numerics
@settings(max_examples=200, deadline=None)
@given(th1=angles, th2=st.floats(0.05, math.pi - 0.05), elbow=st.sampled_from([1, -1]))
def test_inverse_kinematics_inverts_forward_on_the_elbow_branch(th1, th2, elbow):
    kinematics = PlanarKinematics(L1, L2)
    th2 = elbow * th2
    x, y = kinematics.forward(th1, th2)
    back1, back2 = kinematics.inverse(x, y, elbow)
    assert wrap_angle(back1 - th1) == pytest.approx(0.0, abs=1e-9)
    assert back2 == pytest.approx(th2, abs=1e-9)


@pytest.mark.numerics
def test_joint_rates_invert_the_jacobian():
    kinematics = PlanarKinematics(L1, L2)
    w = kinematics.joint_rates(-0.9, 0.6, 0.3, -0.2)
    np.testing.assert_allclose(jacobian(-0.9, 0.6) @ w, [0.3, -0.2], atol=1e-14)


def test_wrap_angle_maps_to_minus_pi_exclusive_pi_inclusive():
    assert wrap_angle(math.pi) == math.pi
    assert wrap_angle(-math.pi) == math.pi
    assert wrap_angle(3 * math.pi / 2) == pytest.approx(-math.pi / 2)
    assert wrap_angle(-7.0) == pytest.approx(-7.0 + 2 * math.pi)


@pytest.mark.numerics
def test_lqr_gain_solves_the_riccati_equation_and_stabilises():
    arm = RigidArm(RigidArmParameters())
    p = ControllerParameters()
    k, s = lqr_gain(arm, p.theta2_0, p.q_theta, p.q_omega, p.r_tau)
    a = np.zeros((4, 4))
    a[:2, 2:] = np.eye(2)
    b = np.zeros((4, 2))
    b[2:] = np.linalg.inv(arm.mass_matrix(p.theta2_0))
    q = np.diag([p.q_theta, p.q_theta, p.q_omega, p.q_omega])
    residual = a.T @ s + s @ a - s @ b @ b.T @ s / p.r_tau + q
    assert np.abs(residual).max() < 1e-9 * np.abs(s).max()
    np.testing.assert_allclose(k, b.T @ s / p.r_tau, rtol=1e-12)
    assert np.linalg.eigvals(a - b @ k).real.max() < 0.0


def _joint_reference(ref, elbow=1):
    kinematics = PlanarKinematics(L1, L2)
    th = kinematics.inverse(ref[0], ref[1], elbow)
    w = np.linalg.solve(jacobian(*th), ref[2:])
    return np.array(th), w


@pytest.mark.numerics
def test_lqg_term_is_minus_k_times_the_wrapped_state_error():
    p = ControllerParameters(lqg=True)
    base = FuzzyController(params=dataclasses.replace(p, lqg=False))
    controller = FuzzyController(params=p)
    # On the square's left side: the reference's θ₁ is near +π, the estimate's just past −π.
    ref = (-6.3, 0.5, 0.0, 1.2)
    th_ref, w_ref = _joint_reference(ref)
    theta = (wrap_angle(th_ref[0] + 0.01), th_ref[1] - 0.02)
    omega = (w_ref[0] + 0.1, w_ref[1] - 0.05)
    u = inputs(ref, theta, omega)
    error = np.array([wrap_angle(theta[0] - th_ref[0]), theta[1] - th_ref[1],
                      omega[0] - w_ref[0], omega[1] - w_ref[1]])
    assert abs(error[0]) < 0.05  # no 2π in the error
    expected = np.array(base.outputs(u)[:2]) - controller.lqr @ error
    np.testing.assert_allclose(controller.outputs(u)[:2], expected, rtol=1e-12, atol=1e-9)


@pytest.mark.numerics
def test_fls_scales_the_reference_law_by_ks_lambda():
    p = ControllerParameters(fls=True)
    base = FuzzyController(params=dataclasses.replace(p, fls=False))
    controller = FuzzyController(params=p)
    u = inputs((6.0, -5.0, 0.3, 0.4), (-0.9, 0.3), (0.05, -0.1), (0.2, -0.35))
    lam = VibrationFLS()(p.Kn * 0.2, p.Kn * -0.35)
    tau, out_lambda = controller.outputs(u)[:2], controller.outputs(u)[2]
    assert out_lambda == lam
    # One product more, in another order: a few ulps (45 allowed).
    np.testing.assert_allclose(tau, p.Ks * lam * np.array(base.outputs(u)[:2]), rtol=1e-14)


@pytest.mark.numerics
def test_joint_pid_tunes_each_joint_on_the_diagonal_of_m_and_integrates_its_error():
    p = ControllerParameters(law=LAW_JOINT_PID)
    controller = FuzzyController(params=p)
    m = RigidArm(RigidArmParameters()).mass_matrix(p.theta2_0)
    w, z = p.pid_omega, p.pid_zeta
    kp = np.diag(m) * w**2
    kd = 2 * z * w * np.diag(m)
    ki = kp * w / 10
    ref = (6.0, -5.5, 0.2, 0.3)
    th_ref, w_ref = _joint_reference(ref)
    theta, omega = (th_ref[0] - 0.01, th_ref[1] + 0.02), (0.0, 0.0)
    u = inputs(ref, theta, omega)
    error = th_ref - np.array(theta)
    expected = kp * error + kd * (w_ref - np.array(omega))
    np.testing.assert_allclose(controller.outputs(u)[:2], expected, rtol=1e-10)
    for _ in range(3):
        controller.step(u, 1e-3)
    np.testing.assert_allclose(controller.outputs(u)[:2], expected + ki * error * 3e-3,
                               rtol=1e-10)
