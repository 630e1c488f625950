"""The residual map: plain arrays that rebuild scikit-learn's GP exactly."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation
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


#: A rotation of the base frame in a device's (50 deg about z, 20 about x).
TURN = Rotation.from_euler("zx", [50, 20], degrees=True).as_matrix()


def test_rebuilt_map_equals_scikit_learn(tmp_path):
    q, _, residual = _data()
    fitted = fit_residual_map(q, residual, seed=0, rotation=TURN)  # measured in the device
    base = residual @ TURN  # Rᵀ·r: what the map is fitted on
    gp = GaussianProcessRegressor(
        _kernel(fitted.constant, fitted.length_scales, fitted.noise),
        normalize_y=True,
        optimizer=None,
        alpha=MAP_JITTER,
    ).fit(features(q, 6), base)
    fresh = np.random.default_rng(5).uniform(-np.pi, np.pi, (50, 6))
    mean_sk, std_sk = gp.predict(features(fresh, 6), return_std=True)
    write_residual_map(tmp_path, fitted)
    again = load_residual_map(tmp_path)
    assert again.frame == "base"
    mean, variance = again.predict(fresh)
    assert np.abs(mean - mean_sk).max() < 1e-12
    # scikit-learn's σ includes the white noise; the map's is the latent function's
    latent = std_sk**2 - fitted.noise * fitted.y_std**2
    assert np.abs(variance - latent).max() < 1e-12 + 1e-9 * latent.max()
    # in the device frame: R·m, and the diagonal of R·diag(v)·Rᵀ
    device_mean, device_variance = again.in_device(fresh, TURN)
    assert np.abs(device_mean - mean_sk @ TURN.T).max() < 1e-12
    covariance = np.einsum("ab,nb,cb->nac", TURN, latent, TURN)
    expected = np.diagonal(covariance, axis1=1, axis2=2)
    assert np.abs(device_variance - expected).max() < 1e-12 + 1e-9 * latent.max()


def test_a_base_frame_map_turns_with_the_device():
    """Fitted in the base frame, the map predicts what a device-frame map predicts, turned.

    With fixed hyperparameters the GP's mean is linear in the outputs column by column, so
    the device-frame map of the same rows and R·(the base-frame map) agree to rounding (in
    its own station the map predicts what it did when it was kept in the device's frame);
    the same map read in another station (rotation S) is S·m, not R·m.
    """
    q, _, residual = _data()
    based = fit_residual_map(q, residual, seed=0, rotation=TURN)
    device = fit_residual_map(q, residual, seed=0)
    # the hyperparameters are the residuals' as measured: the same fit
    assert device.frame == "device" and np.array_equal(device.length_scales, based.length_scales)
    assert (device.constant, device.noise) == (based.constant, based.noise)
    fresh = np.random.default_rng(6).uniform(-np.pi, np.pi, (40, 6))
    m_device, v_device = device.in_device(fresh, TURN)  # a device map is not turned
    m_based, v_based = based.in_device(fresh, TURN)
    assert np.abs(m_based - m_device).max() < 1e-12
    # the variance's sum over the axes (what sigma_new reads) is the same in every frame
    assert np.abs(v_based.sum(axis=1) - v_device.sum(axis=1)).max() < 1e-9 * v_device.max()
    other = Rotation.from_euler("z", 70, degrees=True).as_matrix() @ TURN
    assert (
        np.abs(based.in_device(fresh, other)[0] - based.predict(fresh)[0] @ other.T).max() < 1e-15
    )
    assert np.abs(based.in_device(fresh, other)[0] - m_device).max() > 1e-5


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
