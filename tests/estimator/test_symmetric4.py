"""The unrolled 4×4 algebra against numpy."""

import numpy as np
import pytest

from flexible_robot_cosim.fmus.estimator import symmetric4


@pytest.fixture
def matrices():
    rng = np.random.default_rng(7)
    a = rng.normal(size=(4, 4))
    spd = a @ a.T + 0.1 * np.eye(4)
    w = rng.normal(size=(4, 4))
    return spd, w + w.T, rng.normal(size=4), rng.normal(size=(4, 4))


@pytest.mark.numerics
def test_inverse_cholesky_factor(matrices):
    spd, *_ = matrices
    m = symmetric4.inverse_cholesky(spd.ravel().tolist())
    lower = np.zeros((4, 4))
    lower[np.tril_indices(4)] = m
    np.testing.assert_allclose(lower, np.linalg.inv(np.linalg.cholesky(spd)), atol=1e-12)
    np.testing.assert_allclose(symmetric4.column_norms_squared(m),
                               np.diag(np.linalg.inv(spd)), rtol=1e-12)


@pytest.mark.numerics
def test_whitened_products_and_congruence(matrices):
    spd, w, r, phi = matrices
    m = symmetric4.inverse_cholesky(spd.ravel().tolist())
    gain_r, gram = symmetric4.whitened_products(m, w.ravel().tolist(), r.tolist())
    np.testing.assert_allclose(gain_r, w @ np.linalg.solve(spd, r), atol=1e-12)
    np.testing.assert_allclose(np.reshape(gram, (4, 4)), w @ np.linalg.solve(spd, w), atol=1e-12)
    out = symmetric4.congruence(phi.ravel().tolist(), spd.ravel().tolist())
    np.testing.assert_allclose(np.reshape(out, (4, 4)), phi @ spd @ phi.T, atol=1e-12)


def test_indefinite_matrix_is_refused():
    with pytest.raises(FloatingPointError):
        symmetric4.inverse_cholesky(np.diag([1.0, 1.0, -1.0, 1.0]).ravel().tolist())
