"""The residual map: plain arrays that rebuild scikit-learn's GP exactly."""

from __future__ import annotations

import numpy as np
from sklearn.gaussian_process import GaussianProcessRegressor

from study.calibration import MAP_JITTER, fit_residual_map
from study.calibration._residual_map import _kernel, features
from study.export import load_residual_map, write_residual_map


def _data(n=80, seed=0):
    rng = np.random.default_rng(seed)
    q = rng.uniform(-np.pi, np.pi, (n, 6))
    smooth = 1e-4 * np.column_stack(
        [np.sin(q[:, 1]), np.cos(q[:, 2] + q[:, 3]), np.sin(2 * q[:, 4])]
    )
    return q, smooth, smooth + rng.normal(0, 1e-5, (n, 3))


def test_rebuilt_map_equals_scikit_learn(tmp_path):
    q, _, residual = _data()
    fitted = fit_residual_map(q, residual, seed=0)
    gp = GaussianProcessRegressor(
        _kernel(fitted.constant, fitted.length_scales, fitted.noise),
        normalize_y=True,
        optimizer=None,
        alpha=MAP_JITTER,
    ).fit(features(q, 6), residual)
    fresh = np.random.default_rng(5).uniform(-np.pi, np.pi, (50, 6))
    mean_sk, std_sk = gp.predict(features(fresh, 6), return_std=True)
    write_residual_map(tmp_path, fitted)
    again = load_residual_map(tmp_path)
    mean, variance = again.predict(fresh)
    assert np.abs(mean - mean_sk).max() < 1e-12
    # scikit-learn's σ includes the white noise; the map's is the latent function's
    latent = std_sk**2 - fitted.noise * fitted.y_std**2
    assert np.abs(variance - latent).max() < 1e-12 + 1e-9 * latent.max()


def test_map_learns_a_smooth_residual_and_says_so():
    q, smooth, residual = _data(200)
    fresh_q, fresh_smooth, _ = _data(100, seed=1)
    fitted = fit_residual_map(q, residual, seed=0)
    mean, variance = fitted.predict(fresh_q)
    error = mean - fresh_smooth
    # the map's error is a fraction of the signal, and its posterior σ covers it
    assert np.sqrt(np.mean(error**2)) < 0.3 * np.sqrt(np.mean(fresh_smooth**2))
    ratio = np.mean(error**2 / variance)
    assert 0.2 < ratio < 5, ratio
