"""The Estimator core: statistical consistency, FLAEKF = EKF at α = 1, α's behaviour, P."""

import dataclasses
import math

import numpy as np
import pytest
from scipy.stats import chi2

from flexible_robot_cosim.fmus.estimator import (MODE_EKF, MODE_FLAEKF, MODE_NONE, OUTPUT_NAMES,
                                                 FilterParameters, PriorEstimate, StateEstimator)
from flexible_robot_cosim.fmus.shared.rigid_arm import RigidArm, RigidArmParameters
from tests.long_forms import long_form, short_or_long


H = 1e-3
ARM = RigidArm(RigidArmParameters())
SETTINGS = FilterParameters()
SIGMA_V = np.array([SETTINGS.sigma_theta] * 2 + [SETTINGS.sigma_omega] * 2)


def _torque(k):
    return 20.0 * math.cos(2.0 * k * H), -5.0


def _assumed_process_covariance(x, s=SETTINGS):
    """Q = G Σw Gᵀ + q_model I with G = h [0; M_r⁻¹(θ₂)], computed independently with numpy."""
    g = np.zeros((4, 2))
    g[2:] = H * np.linalg.inv(ARM.mass_matrix(x[1]))
    return s.sigma_w**2 * g @ g.T + s.q_model * np.eye(4)


def _truth_step(x, tau, rng):
    """The filter's own model: x⁺ = f(x, τ) + w, w ~ N(0, Q)."""
    noise = rng.multivariate_normal(np.zeros(4), _assumed_process_covariance(x))
    return np.array(ARM.rk4_step(tuple(x), tau[0], tau[1], H)[0]) + noise


def _measure(x, rng):
    return tuple(x + SIGMA_V * rng.standard_normal(4))


def test_ekf_nees_over_independent_runs_is_inside_its_95_percent_bounds():
    """100 runs × 50 steps; x₀ ~ N(x̂⁻₀, P₀). NEES at the last step of each run is χ²(4)."""
    rng = np.random.default_rng(11)
    runs, steps = 100, 50
    nees = []
    for _ in range(runs):
        estimator = StateEstimator(settings=dataclasses.replace(SETTINGS, mode=MODE_EKF))
        x = np.array(PriorEstimate().as_state()) + math.sqrt(SETTINGS.p0) * rng.standard_normal(4)
        for k in range(steps):
            z = _measure(x, rng)
            estimate = np.array(estimator.estimate(z)[:4])
            if k + 1 < steps:
                estimator.step(z, *_torque(k), H)
                x = _truth_step(x, _torque(k), rng)
        error = x - estimate
        nees.append(error @ np.linalg.solve(estimator.covariance(), error))
    low, high = chi2.ppf([0.025, 0.975], 4 * runs) / runs
    assert low < np.mean(nees) < high


@pytest.fixture(scope="module")
def long_run():
    """6,000 steps of the EKF and the FLAEKF on the same truth and measurements."""
    rng = np.random.default_rng(3)
    filters = {mode: StateEstimator(settings=dataclasses.replace(SETTINGS, mode=mode))
               for mode in (MODE_EKF, MODE_FLAEKF)}
    x = np.array(PriorEstimate().as_state())
    record = {mode: {"nis": [], "error": [], "alpha": []} for mode in filters}
    for k in range(6000):
        z = _measure(x, rng)
        for mode, estimator in filters.items():
            innovation = np.array(z) - np.array(estimator.prior)
            s = np.array(estimator.prior_covariance).reshape(4, 4) + np.diag(SIGMA_V**2)
            out = estimator.estimate(z)
            record[mode]["nis"].append(innovation @ np.linalg.solve(s, innovation))
            record[mode]["error"].append(x - np.array(out[:4]))
            record[mode]["alpha"].append(out[OUTPUT_NAMES.index("alpha")])
            estimator.step(z, *_torque(k), H)
        x = _truth_step(x, _torque(k), rng)
    return {mode: {key: np.array(v[500:]) for key, v in rec.items()} for mode, rec in record.items()}


def test_ekf_nis_time_average_is_inside_its_95_percent_bounds(long_run):
    nis = long_run[MODE_EKF]["nis"]
    low, high = chi2.ppf([0.025, 0.975], 4 * len(nis)) / len(nis)
    assert low < nis.mean() < high


@pytest.mark.parametrize("mode", [MODE_EKF, MODE_FLAEKF], ids=["EKF", "FLAEKF"])
def test_rate_estimation_error_is_three_times_below_the_measurement_noise(long_run, mode):
    rates = long_run[mode]["error"][:, 2:]
    assert math.sqrt(np.mean(rates**2)) < SETTINGS.sigma_omega / 3.0


def test_alpha_stays_in_its_universe(long_run):
    alpha = long_run[MODE_FLAEKF]["alpha"]
    assert alpha.min() >= 1.0 and alpha.max() <= SETTINGS.alpha_max
    assert np.all(long_run[MODE_EKF]["alpha"] == 1.0)


def _noisy_run(settings, steps, bias=None, seed=2):
    """Outputs of a run on a rigid truth driven by the physical torque disturbance."""
    rng = np.random.default_rng(seed)
    estimator = StateEstimator(settings=settings)
    x = PriorEstimate().as_state()
    rows = []
    for k in range(steps):
        z = np.array(x) + SIGMA_V * rng.standard_normal(4)
        if bias is not None:
            z = z + bias(k)
        rows.append(estimator.estimate(tuple(z)))
        estimator.step(tuple(z), *_torque(k), H)
        w = SETTINGS.sigma_w * rng.standard_normal(2)
        tau = _torque(k)
        x, _ = ARM.rk4_step(x, tau[0] + w[0], tau[1] + w[1], H)
    return np.array(rows)


def test_flaekf_with_alpha_max_one_equals_the_ekf_to_the_last_bit():
    for n_scale in (0.0, 0.4):
        ekf = _noisy_run(FilterParameters(mode=MODE_EKF, n_scale=n_scale), 3000)
        flaekf = _noisy_run(FilterParameters(mode=MODE_FLAEKF, alpha_max=1.0, n_scale=n_scale), 3000)
        np.testing.assert_array_equal(flaekf, ekf)


def test_alpha_rises_under_a_5_sigma_bias_and_falls_back_after_it():
    start, stop = 1000, 1400
    bias = np.array([0.0, 5 * SETTINGS.sigma_theta, 0.0, 0.0])
    alpha = _noisy_run(SETTINGS, 2200, bias=lambda k: bias if start <= k < stop else 0.0 * bias)
    alpha = alpha[:, OUTPUT_NAMES.index("alpha")]
    before = alpha[start - 200:start].max()
    assert alpha[start:start + 100].max() > before + 0.02
    assert alpha[stop + 300:stop + 500].max() < before + 0.01


@long_form
def test_covariance_stays_symmetric_positive_definite_over_a_long_run():
    """10,000 steps (10 s at 1 ms, checked every 1,000); 100,000 in the long form."""
    steps = short_or_long(10_000, 100_000)
    rng = np.random.default_rng(9)
    estimator = StateEstimator()
    x = PriorEstimate().as_state()
    noise = rng.standard_normal((steps, 4)) * SIGMA_V
    for k in range(steps):
        z = tuple(np.add(x, noise[k]))
        estimator.estimate(z)
        if k % 1000 == 0:
            p = estimator.covariance()
            np.testing.assert_array_equal(p, p.T)
            assert np.linalg.eigvalsh(p).min() > 0.0
        estimator.step(z, 10.0 * math.sin(k * H), -2.0, H)
        x = estimator.prior  # a truth that follows the model, cheaply


@pytest.mark.numerics
def test_mode_none_passes_measurements_through_with_covariance_r():
    estimator = StateEstimator(settings=FilterParameters(mode=MODE_NONE))
    z = (0.1, -0.2, 0.3, -0.4)
    out = dict(zip(OUTPUT_NAMES, estimator.estimate(z)))
    assert [out[n] for n in OUTPUT_NAMES[:4]] == list(z)
    assert (out["alpha"], out["residual_norm"]) == (1.0, 0.0)
    assert [out[f"P{i}{i}"] for i in range(1, 5)] == pytest.approx(list(SIGMA_V**2), rel=1e-15)
    estimator.step(z, 1.0, 1.0, H)
    assert estimator.estimate((1.0, 2.0, 3.0, 4.0))[:4] == (1.0, 2.0, 3.0, 4.0)


@pytest.mark.numerics
def test_update_equals_the_textbook_gain_and_residual_norm():
    settings = FilterParameters(mode=MODE_EKF, n_scale=0.5)
    estimator = StateEstimator(settings=settings)
    z0 = (-0.92, 0.29, 0.01, -0.02)
    estimator.estimate(z0)
    estimator.step(z0, 5.0, -1.0, H)  # now N ≠ 0
    prior = np.array(estimator.prior)
    p = np.array(estimator.prior_covariance).reshape(4, 4)
    n = np.diag(estimator._cross)
    r = np.diag(SIGMA_V**2)
    z = np.array((-0.921, 0.2905, 0.02, -0.01))
    gain = (p + n) @ np.linalg.inv(p + r + 2 * n)
    out = estimator.estimate(tuple(z))
    np.testing.assert_allclose(out[:4], prior + gain @ (z - prior), rtol=0, atol=1e-13)
    np.testing.assert_allclose(estimator.covariance(), (np.eye(4) - gain) @ p - gain @ n,
                               rtol=1e-9, atol=1e-18)
    residual = z - prior
    assert out[OUTPUT_NAMES.index("residual_norm")] == pytest.approx(
        math.sqrt(residual @ np.linalg.solve(r, residual)), rel=1e-12)


def test_a_non_finite_prediction_raises_and_keeps_the_state():
    estimator = StateEstimator(settings=FilterParameters(mode=MODE_EKF))
    z = (-0.92, 0.29, 0.0, 0.0)
    estimator.estimate(z)
    before = (estimator.prior, list(estimator.prior_covariance))
    with pytest.raises(FloatingPointError):
        estimator.step(z, float("inf"), 0.0, H)
    assert (estimator.prior, estimator.prior_covariance) == before


def test_invalid_settings_are_each_named():
    problems = FilterParameters(mode=5, sigma_theta=0.0, alpha_max=0.5, window=0,
                                n_scale=2.0).problems()
    names = sorted(p.split(" ")[0] for p in problems)
    assert names == ["alpha_max", "mode", "n_scale", "sigma_theta", "window"]
