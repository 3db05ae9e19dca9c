"""The rigid-link model: equal to the flexible plant at q = 0; RK4 and its exact Jacobian."""

import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from flexible_robot_cosim.fmus.flexible_robot import ArmParameters, FlexibleArm
from flexible_robot_cosim.fmus.shared.rigid_arm import RigidArm, RigidArmParameters


masses = st.floats(0.0, 5.0)


@pytest.mark.numerics
@settings(max_examples=100, deadline=None)
@given(th2=st.floats(-math.pi, math.pi), w1=st.floats(-3, 3), w2=st.floats(-3, 3),
       mh2=masses, mp=masses)
def test_rigid_model_is_the_plant_with_the_modes_frozen(th2, w1, w2, mh2, mp):
    flexible = ArmParameters(mh2=mh2, mp=mp, Ja1=7.0, Ja2=3.0)
    plant, rigid = FlexibleArm(flexible), RigidArm(flexible.rigid())
    q, dq = [0.4, th2, 0.0, 0.0], [w1, w2, 0.0, 0.0]
    # Two closed forms of one matrix: they differ by rounding, tens of ulps of its largest
    # entry (M₁₂ = c + b·cos θ₂ crosses zero, where a relative difference means nothing).
    expected = plant.mass_matrix(q)[:2, :2]
    np.testing.assert_allclose(rigid.mass_matrix(th2), expected, rtol=1e-13,
                               atol=1e-13 * np.abs(expected).max())
    np.testing.assert_allclose(rigid.velocity_terms(th2, (w1, w2)),
                               plant.velocity_terms(q, dq)[:2], rtol=1e-12, atol=1e-12)


@pytest.mark.numerics
def test_acceleration_solves_the_equation_of_motion():
    arm = RigidArm(RigidArmParameters(mp=1.0))
    x, tau = [0.3, -1.1, 0.5, -0.8], np.array([12.0, -4.0])
    acc = arm.acceleration(x, tau)
    residual = arm.mass_matrix(x[1]) @ acc + arm.velocity_terms(x[1], x[2:]) - tau
    np.testing.assert_allclose(residual, 0.0, atol=1e-12)


@pytest.mark.numerics
def test_rk4_step_is_classical_rk4_and_phi_its_exact_jacobian():
    arm = RigidArm(RigidArmParameters(mh2=2.0))
    x, tau, h = (-0.9, 0.3, 0.4, -0.7), (30.0, -5.0), 1e-3

    def f(state):
        return np.array([state[2], state[3], *arm.acceleration(state, tau)])

    x0 = np.array(x)
    k1 = f(x0)
    k2 = f(x0 + h / 2 * k1)
    k3 = f(x0 + h / 2 * k2)
    k4 = f(x0 + h * k3)
    x_next, phi = arm.rk4_step(x, *tau, h)
    # The same stages in the same order: equal but for the final sum's rounding (4.5 ulps).
    np.testing.assert_allclose(x_next, x0 + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4), rtol=1e-15)
    eps = 1e-6
    numeric = np.zeros((4, 4))
    for j in range(4):
        step = np.zeros(4)
        step[j] = eps
        numeric[:, j] = (np.array(arm.rk4_step(tuple(x0 + step), *tau, h)[0])
                         - np.array(arm.rk4_step(tuple(x0 - step), *tau, h)[0])) / (2 * eps)
    # Central differences: rounding ε·|x|/eps ≈ 2e-10, truncation eps²·|Φ″|/6 ≈ 1e-12.
    np.testing.assert_allclose(np.reshape(phi, (4, 4)), numeric, atol=1e-9)


def test_invalid_parameters_are_each_named():
    problems = RigidArmParameters(L2=-1.0, Ja1=-2.0).problems()
    assert sorted(p.split(" ")[0] for p in problems) == ["Ja1", "L2"]
