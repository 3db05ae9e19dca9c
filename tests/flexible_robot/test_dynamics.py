"""Physics of the FlexibleRobot core (MODEL.md §1): reference values and invariants."""

from decimal import Decimal
import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from flexible_robot_cosim.fmus.flexible_robot import ArmParameters, FlexibleArm, ModeShape
from flexible_robot_cosim.fmus.flexible_robot.mode_shape import BETA_1

from . import independent_model


DEFAULTS = {f: getattr(ArmParameters(), f) for f in ArmParameters.__dataclass_fields__}

# MODEL.md §1 reference values, computed independently of this project, as printed there (the
# digits shown are their precision).
CASE_A = dict(
    params=ArmParameters(),
    q=[0.3, 0.5, 0.2, -0.1], dq=[0.1, -0.2, 1.0, 0.5],
    M=[["87.674310835", "23.572285793", "3.7771962425", "0.85117916356"],
       ["23.572285793", "20.175775750", "1.2149970986", "0.38587716389"],
       ["3.7771962425", "1.2149970986", "0.18595184940", "0.044184441163"],
       ["0.85117916356", "0.38587716389", "0.044184441163", "0.015075000000"]],
    h=["0.141242706", "0.1393073134", "0.008322977", "0.0048785928"],
    energy="0.6829284502", tip=("7.3971586418", "4.6205174792"),
    ddq=["1.2948805469", "-0.4929160342", "-48.439952462", "96.239857943"],
)
CASE_B = dict(
    params=ArmParameters(mh2=2.0, mp=1.0),
    q=[-0.9, 1.2, -0.5, 0.3], dq=[0.4, 0.3, -2.0, 1.5],
    M=[["167.43086520", "43.180051601", "7.6833933296", "1.8157476388"],
       ["43.180051601", "40.430581750", "2.4607788245", "1.2858771639"],
       ["7.6833933296", "2.4607788245", "0.38257209030", "0.10351836952"],
       ["1.8157476388", "1.2858771639", "0.10351836952", "0.055075000000"]],
    h=["-10.214859535", "2.9973241321", "-0.3897552049", "0.1135784542"],
    energy="15.343444669", tip=("7.040617609", "-2.3315596844"),
    ddq=["-2.9293882923", "1.2753082033", "82.320803767", "-102.37442075"],
)

angles = st.floats(-math.pi, math.pi)
modal = st.floats(-0.5, 0.5)
rates = st.floats(-3.0, 3.0)


def _assert_rounds_to(computed, printed, rounding):
    """Each computed value within half a unit of the last digit of its printed reference
    (a decimal string), plus ``rounding`` (relative) for the computation's own rounding."""
    for value, text in zip(np.ravel(computed), np.ravel(printed), strict=True):
        half_unit = 0.5 * 10.0 ** Decimal(text).as_tuple().exponent
        assert abs(value - float(text)) <= half_unit + rounding * abs(value), (value, text)


#: Rounding of a closed form of some hundred operations on O(1) numbers: 64 ulps.
CLOSED_FORM_ROUNDING = 64 * np.finfo(float).eps


@pytest.mark.numerics
@pytest.mark.parametrize("case", [CASE_A, CASE_B], ids=["A", "B"])
def test_reference_values_of_model_md(case):
    """MODEL.md prints each value rounded to 7-11 significant digits: that rounding is the
    tolerance, with the computation's rounding; q̈ solves M q̈ = τ − h − Kq, which magnifies
    the rounding of M and h by up to cond(M) (2e4 and 3e4 here)."""
    arm = FlexibleArm(case["params"])
    _assert_rounds_to(arm.mass_matrix(case["q"]), case["M"], CLOSED_FORM_ROUNDING)
    _assert_rounds_to(arm.velocity_terms(case["q"], case["dq"]), case["h"], CLOSED_FORM_ROUNDING)
    _assert_rounds_to(arm.energy(case["q"], case["dq"]), case["energy"], CLOSED_FORM_ROUNDING)
    _assert_rounds_to(arm.end_effector(case["q"]), case["tip"], CLOSED_FORM_ROUNDING)
    solve_rounding = CLOSED_FORM_ROUNDING * np.linalg.cond(np.array(case["M"], dtype=float))
    _assert_rounds_to(arm.acceleration(case["q"], case["dq"], [1.0, -1.0]), case["ddq"],
                      solve_rounding)


@pytest.mark.numerics
def test_beta_is_the_first_root_and_the_mode_integrals_have_their_closed_forms():
    assert math.cos(BETA_1) * math.cosh(BETA_1) + 1.0 == pytest.approx(0.0, abs=1e-13)
    assert BETA_1 == pytest.approx(independent_model.beta_root(), abs=1e-14)
    shape = ModeShape(4.5, 0.1)
    lam = shape.wavenumber
    assert shape.value(4.5) == pytest.approx(0.2, rel=1e-12)  # φ(L) = 2A
    assert shape.value(0.0) == 0.0 and shape.slope(0.0) == 0.0
    assert shape.curvature(4.5) == pytest.approx(0.0, abs=1e-12)  # free end: no moment
    assert shape.integral(lambda x: shape.value(x) ** 2) == pytest.approx(0.01 * 4.5, rel=1e-12)
    assert shape.integral(lambda x: shape.curvature(x) ** 2) == pytest.approx(
        0.01 * lam**4 * 4.5, rel=1e-12)


@pytest.mark.numerics
def test_clamped_link_frequency_is_beta_squared_sqrt_ei_over_rho_l4():
    p = ArmParameters()
    arm = FlexibleArm(p)
    closed_form = BETA_1**2 * math.sqrt(p.EI2 / (p.rho2 * p.L2**4))
    assert closed_form == pytest.approx(12.2812, abs=5e-5)
    for th2, q1 in [(0.0, 0.0), (1.1, 0.3), (-2.0, -0.2)]:
        q = [0.4, th2, q1, 0.05]
        omega = math.sqrt(arm.stiffness_matrix()[3, 3] / arm.mass_matrix(q)[3, 3])
        assert omega == pytest.approx(closed_form, rel=1e-12)
        # With theta1, theta2 and q1 held, the q2 equation has no velocity term: a pure
        # harmonic oscillator at omega.
        assert arm.velocity_terms(q, [0.0, 0.0, 0.0, 0.7])[3] == pytest.approx(0.0, abs=1e-15)


@settings(max_examples=200, deadline=None)
@given(th2=angles, q1=modal, q2=modal, mh2=st.floats(0, 5), mp=st.floats(0, 5),
       ja=st.floats(0, 20))
def test_mass_matrix_is_symmetric_positive_definite(th2, q1, q2, mh2, mp, ja):
    arm = FlexibleArm(ArmParameters(mh2=mh2, mp=mp, Ja1=ja, Ja2=ja))
    m = arm.mass_matrix([0.0, th2, q1, q2])
    np.testing.assert_array_equal(m, m.T)
    assert np.linalg.eigvalsh(m).min() > 0.0


@pytest.mark.numerics
@settings(max_examples=100, deadline=None)
@given(th2=angles, ja1=st.floats(0, 20), ja2=st.floats(0, 20))
def test_rigid_limit_is_the_closed_form_two_link_matrix(th2, ja1, ja2):
    p = ArmParameters(Ja1=ja1, Ja2=ja2, L1=4.0, L2=3.0, rho1=0.5, rho2=0.3)
    m1, m2 = p.rho1 * p.L1, p.rho2 * p.L2
    c = math.cos(th2)
    rigid = np.array([
        [ja1 + m1 * p.L1**2 / 3 + m2 * (p.L1**2 + p.L2**2 / 3 + p.L1 * p.L2 * c),
         m2 * (p.L2**2 / 3 + p.L1 * p.L2 * c / 2)],
        [m2 * (p.L2**2 / 3 + p.L1 * p.L2 * c / 2), ja2 + m2 * p.L2**2 / 3],
    ])
    m = FlexibleArm(p).mass_matrix([0.7, th2, 0.0, 0.0])
    # The closed form of the rigid two-link matrix against the flexible one's at q₁ = q₂ = 0:
    # rounding only, a few ulps of the largest entry (4500 ulps allowed).
    np.testing.assert_allclose(m[:2, :2], rigid, rtol=1e-12, atol=1e-12 * np.abs(rigid).max())


@pytest.mark.numerics
@settings(max_examples=60, deadline=None)
@given(th2=angles, q1=modal, q2=modal, a=rates, b=rates, c=rates, d=rates)
def test_velocity_terms_equal_lagranges_from_finite_differences_of_m(th2, q1, q2, a, b, c, d):
    arm = FlexibleArm(ArmParameters(mh2=1.5, mp=0.7))
    q, v = np.array([0.2, th2, q1, q2]), np.array([a, b, c, d])
    eps = 1e-6
    dm = []
    for i in range(4):
        step = np.zeros(4)
        step[i] = eps
        dm.append((arm.mass_matrix(q + step) - arm.mass_matrix(q - step)) / (2 * eps))
    m_dot = sum(dm[k] * v[k] for k in range(4))
    expected = m_dot @ v - 0.5 * np.array([v @ dm[i] @ v for i in range(4)])
    # Central differences of M: rounding ε·|M|/eps ≈ 4e-8 per entry (|M| <= 170), times |v|²,
    # truncation eps²·|M‴|/6 ≈ 1e-10: 1e-6 of the terms' scale allowed (measured: 6e-8).
    scale = 1.0 + np.abs(expected).max()
    np.testing.assert_allclose(arm.velocity_terms(q, v), expected, atol=1e-6 * scale)


@pytest.mark.numerics
@pytest.mark.parametrize("params", [ArmParameters(), ArmParameters(mh2=2.0, mp=1.0)],
                         ids=["defaults", "hub_and_payload"])
def test_energy_agrees_with_the_independent_kinematic_evaluation(params):
    arm = FlexibleArm(params)
    p = {f: getattr(params, f) for f in ArmParameters.__dataclass_fields__}
    rng = np.random.default_rng(4)
    for _ in range(10):
        state = np.concatenate([rng.uniform(-2, 2, 2), rng.uniform(-0.3, 0.3, 2),
                                rng.uniform(-1, 1, 4)])
        # Closed form against 48-point quadrature (exact to rounding for these entire
        # functions): measured 2e-15, 1e-11 allowed.
        assert arm.energy_of_state(tuple(state)) == pytest.approx(
            independent_model.energy(state, p), rel=1e-11)


def _rk4_trajectory(arm, x0, h, duration):
    # Constant torques: a sampled time-varying torque would add a first-order hold error.
    x = x0
    for _ in range(round(duration / h)):
        x = arm.rk4_step(x, 30.0, -10.0, h)
    return np.array(x)


def test_rk4_converges_at_order_four():
    arm = FlexibleArm(ArmParameters())
    x0 = (-0.9, 0.3, 0.05, -0.02, 0.2, -0.1, 0.0, 0.5)
    reference = _rk4_trajectory(arm, x0, 1.25e-4, 0.5)
    errors = [np.abs(_rk4_trajectory(arm, x0, h, 0.5) - reference).max()
              for h in (4e-3, 2e-3, 1e-3)]
    ratios = [errors[i] / errors[i + 1] for i in range(2)]
    assert all(13.0 < r < 19.0 for r in ratios), ratios


def test_structural_damping_dissipates_energy_monotonically():
    arm = FlexibleArm(ArmParameters(zeta_s=0.05))
    x = (-0.9, 0.3, 0.1, -0.05, 0.0, 0.0, 0.0, 0.0)
    energies = [arm.energy_of_state(x)]
    for _ in range(2000):
        x = arm.rk4_step(x, 0.0, 0.0, 1e-3)
        energies.append(arm.energy_of_state(x))
    assert np.all(np.diff(energies) < 0.0)
    assert energies[-1] < 0.5 * energies[0]


def test_invalid_parameters_are_each_named():
    problems = ArmParameters(L1=0.0, EI2=-1.0, rho1=float("nan"), Ja2=-1.0, A=0.0).problems()
    assert sorted(p.split(" ")[0] for p in problems) == ["A", "EI2", "Ja2", "L1", "rho1"]
    assert ArmParameters().problems() == []
