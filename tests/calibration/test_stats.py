"""study.calibration's statistics: the covariance by SVD against the normal equations."""

from __future__ import annotations

import math

import numpy as np

from study.calibration import noise_sigma, parameter_covariance, parameter_std


def test_covariance_by_svd_equals_the_inverse_of_the_normal_equations():
    rng = np.random.default_rng(0)
    # mixed units: a metre column next to a radian column a thousand times larger
    jacobian = rng.normal(size=(60, 4)) * np.array([1.0, 1e3, 0.1, 5.0])
    expected = 0.02**2 * np.linalg.inv(jacobian.T @ jacobian)
    np.testing.assert_allclose(parameter_covariance(jacobian, 0.02), expected, rtol=1e-10)
    np.testing.assert_allclose(parameter_std(jacobian, 0.02), np.sqrt(np.diag(expected)))


def test_a_rank_deficient_direction_gets_no_covariance_instead_of_a_blow_up():
    rng = np.random.default_rng(1)
    a = rng.normal(size=(40, 2))
    jacobian = np.column_stack([a, a[:, 0] + a[:, 1]])  # the third column is the sum
    covariance = parameter_covariance(jacobian, 1.0)
    assert np.all(np.isfinite(covariance))
    # a generalised inverse of JᵀJ: C·JᵀJ·C = C, and of rank 2 (the sum's direction dropped)
    np.testing.assert_allclose(
        covariance @ jacobian.T @ jacobian @ covariance, covariance, atol=1e-12
    )
    assert np.linalg.matrix_rank(covariance, tol=1e-9 * np.abs(covariance).max()) == 2


def test_no_degree_of_freedom_gives_a_nan_noise_and_nan_sigmas():
    assert math.isnan(noise_sigma(np.ones(6), 6))
    assert math.isnan(noise_sigma(np.ones(6), 7))
    assert noise_sigma(np.ones(6), 5) == math.sqrt(6.0)
    assert np.all(np.isnan(parameter_std(np.eye(3), math.nan)))
