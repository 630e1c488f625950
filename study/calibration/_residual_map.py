"""A residual map: a Gaussian process over joint space for what the fitted model leaves.

The residual r(q) = measured − predicted (3 axes, m) of a calibrated model is regressed
on the features φ(q) = (sin q₁..sin qₙ, cos q₁..cos qₙ) (periodic in every joint, so a
joint that turns more than once is seen at the same angle) with scikit-learn's
:class:`~sklearn.gaussian_process.GaussianProcessRegressor`: kernel c·RBF(ℓ₁..ℓ₂ₙ) +
white noise, the outputs standardised (``normalize_y``). The hyperparameters are
maximum-marginal-likelihood on at most :data:`HYPER_ROWS` seeded training rows; the
weights α on all of them with the hyperparameters fixed.

:class:`ResidualMap` is that GP as plain numbers (training inputs, α, the kernel's
hyperparameters, the output scaling): it rebuilds the kernel with fixed hyperparameters
and predicts the correction's mean and its posterior variance (the latent function's,
without the white noise, which the leftover variance τ² carries). It never needs a
pickle.

The frame. A residual is measured in the device's (tracker's) frame, but the error it
shows is the arm's: it does not turn when the tracker is moved. Given the fitted
measurement frame's rotation R (the base frame in the device's,
``model.measurement_frame_pose(x)[:3, :3]``), :func:`fit_residual_map` fits the map on
Rᵀ·r, the residual in the robot's base frame (``frame = "base"``); without R, on r as
given (``frame = "device"``). A base-frame map is applied in a device frame of rotation
R by :meth:`ResidualMap.in_device`: the mean R·m(q), the per-axis variance the diagonal
of R·diag(v)·Rᵀ (the map's axes are independent in its own frame). With the
hyperparameters fixed the GP's mean is linear in the outputs, column by column, so
R·m(q) is the mean a device-frame map of the same hyperparameters gives, to rounding:
in the station it was fitted in, the map predicts what it predicted when it was kept in
the device's frame. The hyperparameters are fitted on the residuals as measured, as
before: the per-axis standardisation makes the marginal likelihood depend on the frame,
and its optimiser starts once; on the UR10's training rows the start on Rᵀ·r ended in a
worse optimum than the one on r, by the base-frame residuals' own likelihood. Only the
weights and the per-axis variance are the base frame's.

Example:
    >>> import numpy as np
    >>> rng = np.random.default_rng(0)
    >>> q = rng.uniform(-np.pi, np.pi, (60, 2))
    >>> r = 1e-4 * np.column_stack([np.sin(q[:, 0]), np.cos(q[:, 1]), 0 * q[:, 0]])
    >>> fitted = fit_residual_map(q, r + rng.normal(0, 1e-6, r.shape), seed=0)
    >>> mean, var = fitted.predict(q)
    >>> bool(np.sqrt(np.mean((mean - r) ** 2)) < 1e-5), var.shape
    (True, (60, 3))
    >>> turn = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])  # 90 deg about z
    >>> based = fit_residual_map(q, r @ turn.T, seed=0, rotation=turn)  # measured: turn·r
    >>> based.frame, bool(np.abs(based.in_device(q, turn)[0] - r @ turn.T).max() < 1e-5)
    ('base', True)
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numpy as np

#: Hyperparameters are fitted on at most this many training rows (seeded subsample). 400
#: served the simulated cells of ``benchmarks/bench_hyper_rows.py`` (smooth truths) at a
#: quarter of the cost, but on the real UR10's training rows it lost the short-scale
#: structure 800 rows find (training 5-fold CV RMS 0.365 against 0.249 mm): docs/method.md,
#: "One rule for ``--model auto``".
HYPER_ROWS = 800


@dataclass(frozen=True)
class PerFold:
    """``fold_map``'s hyperparameters: fitted on each fold's own rows (nested), not fixed."""


#: The one :class:`PerFold` value, passed where fixed hyperparameters would go.
PER_FOLD = PerFold()
#: The jitter scikit-learn adds to the kernel's diagonal (its ``alpha`` default).
MAP_JITTER = 1e-10
#: The frames a map's correction can be in (see the module docstring).
MAP_FRAMES = ("base", "device")


def features(q: np.ndarray, n_joints: int) -> np.ndarray:
    """Shape (N, 2·n_joints): sin and cos of the first ``n_joints`` columns of q (rad)."""
    angles = np.atleast_2d(np.asarray(q, float))[:, :n_joints]
    return np.column_stack([np.sin(angles), np.cos(angles)])


def _kernel(constant: float, length_scales: np.ndarray, noise: float | None) -> Any:
    """The kernel c·RBF(ℓ) (+ white noise), every hyperparameter fixed."""
    from sklearn.gaussian_process.kernels import RBF, ConstantKernel, WhiteKernel

    latent = ConstantKernel(constant, "fixed") * RBF(np.asarray(length_scales), "fixed")
    return latent if noise is None else latent + WhiteKernel(noise, "fixed")


def gram_cholesky(
    inputs: np.ndarray, constant: float, length_scales: np.ndarray, noise: float
) -> np.ndarray:
    """The lower Cholesky factor of K(X, X) + noise + :data:`MAP_JITTER`, as scikit-learn's fit.

    The kernel matrix of :func:`_kernel` with its diagonal raised by the jitter, factored
    by ``scipy.linalg.cholesky`` (the call :class:`GaussianProcessRegressor`'s ``fit``
    makes, so its ``L_`` is this to the bit).
    """
    from scipy.linalg import cholesky

    gram = _kernel(constant, length_scales, noise)(inputs)
    gram[np.diag_indices_from(gram)] += MAP_JITTER
    return cholesky(gram, lower=True, check_finite=False)


@dataclass(frozen=True)
class ResidualMap:
    """A fitted GP residual map as plain data (see the module docstring).

    Attributes:
        inputs: (M, 2n) the training features.
        alpha: (M, 3) the dual weights (standardised outputs).
        constant: the kernel's signal variance c (standardised units).
        length_scales: (2n,) the RBF length scales.
        noise: the white-noise variance (standardised units).
        y_mean: (3,) the outputs' mean, m.
        y_std: (3,) the outputs' scale, m.
        frame: ``"base"`` (fitted on Rᵀ·r: the robot's base frame) or ``"device"`` (on
            r as measured); see the module docstring.
    """

    inputs: np.ndarray
    alpha: np.ndarray
    constant: float
    length_scales: np.ndarray
    noise: float
    y_mean: np.ndarray
    y_std: np.ndarray
    frame: str = "device"

    @property
    def n_joints(self) -> int:
        """The joints the map reads."""
        return self.inputs.shape[1] // 2

    @cached_property
    def _cholesky(self) -> np.ndarray:
        """The lower Cholesky factor of K(X, X) + noise + jitter (:func:`gram_cholesky`).

        :func:`fit_residual_map` hands over its fit's own factor (the same call on the same
        matrix), so a fitted map does not factor its Gram matrix twice.
        """
        return gram_cholesky(self.inputs, self.constant, self.length_scales, self.noise)

    def predict(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The correction's mean (N, 3), m, and its posterior variance (N, 3), m², at q."""
        from scipy.linalg import solve_triangular

        phi = features(q, self.n_joints)
        cross = _kernel(self.constant, self.length_scales, None)(phi, self.inputs)
        mean = cross @ self.alpha * self.y_std + self.y_mean
        v = solve_triangular(self._cholesky, cross.T, lower=True, check_finite=False)
        latent = np.clip(self.constant - np.sum(v * v, axis=0), 0.0, None)
        return mean, latent[:, None] * self.y_std**2

    def in_device(self, q: np.ndarray, rotation: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`predict` in a device frame of rotation R (the base in it): R·m, diag(R·V·Rᵀ).

        A ``"device"`` map is returned as it predicts (it has no base-frame form).
        """
        mean, variance = self.predict(q)
        if self.frame == "device":
            return mean, variance
        return mean @ rotation.T, variance @ np.square(rotation).T

    def describe(self) -> dict[str, Any]:
        """The kernel and its hyperparameters, for report.json."""
        return {
            "kernel": "ConstantKernel * RBF(anisotropic) + WhiteKernel on sin/cos of the joints",
            "frame": self.frame,
            "rows": int(self.inputs.shape[0]),
            "signal_variance": float(self.constant),
            "length_scales": np.asarray(self.length_scales).tolist(),
            "noise_variance": float(self.noise),
            "output_scale_mm": (np.asarray(self.y_std) * 1e3).tolist(),
        }


def _hyperparameters(
    phi: np.ndarray, y: np.ndarray, seed: int, hyper_rows: int = HYPER_ROWS
) -> tuple[float, np.ndarray, float]:
    """Maximum marginal likelihood (c, ℓ, noise) on at most ``hyper_rows`` rows."""
    from sklearn.exceptions import ConvergenceWarning
    from sklearn.gaussian_process import GaussianProcessRegressor
    from sklearn.gaussian_process.kernels import RBF, ConstantKernel, WhiteKernel

    rows = np.arange(len(phi))
    if len(rows) > hyper_rows:
        rows = np.sort(np.random.default_rng(seed).choice(len(phi), hyper_rows, replace=False))
    kernel = ConstantKernel(1.0, (1e-3, 1e2)) * RBF(
        np.ones(phi.shape[1]), (1e-1, 1e2)
    ) + WhiteKernel(0.5, (1e-4, 2.0))
    gp = GaussianProcessRegressor(kernel, normalize_y=True, random_state=seed)
    with warnings.catch_warnings():  # a length scale at its bound: that joint does not matter
        warnings.simplefilter("ignore", ConvergenceWarning)
        gp.fit(phi[rows], y[rows])
    fitted = gp.kernel_
    return (
        float(fitted.k1.k1.constant_value),
        np.atleast_1d(np.asarray(fitted.k1.k2.length_scale, float)),
        float(fitted.k2.noise_level),
    )


def fit_residual_map(
    q: np.ndarray,
    residual_m: np.ndarray,
    seed: int = 0,
    hyper: tuple[float, np.ndarray, float] | None = None,
    n_joints: int | None = None,
    rotation: np.ndarray | None = None,
    hyper_rows: int = HYPER_ROWS,
) -> ResidualMap:
    """Fit a :class:`ResidualMap` to residuals (measured − predicted) at poses q.

    Args:
        q: (N, n) or (N, n + 1) joint angles, rad (a payload column is ignored).
        residual_m: (N, 3), m.
        seed: seeds the hyperparameters' subsample.
        hyper: fixed ``(constant, length_scales, noise)`` (e.g. a cross-validation's
            folds reuse the whole training set's); None fits them.
        n_joints: the joint columns of q (default: all but none).
        rotation: (3, 3) the fitted measurement frame's rotation (the base in the
            device's frame): the map's weights are fitted on Rᵀ·r, in the base frame
            (its hyperparameters on r); None: on r.
        hyper_rows: the most rows the hyperparameters are fitted on (default
            :data:`HYPER_ROWS`; ``benchmarks/bench_hyper_rows.py`` compares others).

    Returns:
        The map; its prediction equals scikit-learn's to rounding.
    """
    from sklearn.gaussian_process import GaussianProcessRegressor

    q = np.atleast_2d(np.asarray(q, float))
    phi = features(q, q.shape[1] if n_joints is None else n_joints)
    y = np.asarray(residual_m, float)
    # the hyperparameters on the residuals as measured (see the module docstring)
    if hyper is None:
        hyper = _hyperparameters(phi, y, seed, hyper_rows)
    constant, scales, noise = hyper
    if rotation is not None:
        y = y @ np.asarray(rotation, float)  # row i: Rᵀ·r_i
    gp = GaussianProcessRegressor(
        _kernel(constant, scales, noise), normalize_y=True, optimizer=None, alpha=MAP_JITTER
    )
    gp.fit(phi, y)
    fitted = ResidualMap(
        inputs=phi,
        alpha=np.asarray(gp.alpha_, float),
        constant=constant,
        length_scales=np.asarray(scales, float),
        noise=noise,
        y_mean=np.asarray(gp._y_train_mean, float),
        y_std=np.asarray(gp._y_train_std, float),
        frame="device" if rotation is None else "base",
    )
    fitted.__dict__["_cholesky"] = np.asarray(gp.L_, float)  # the cached factor: the fit's own
    return fitted


def fold_map(
    q_fit: np.ndarray,
    residual_m: np.ndarray,
    q_held: np.ndarray,
    hyper: tuple[float, np.ndarray, float] | PerFold,
    rotation: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """A fold's map, in the fold fit's base frame: its mean and variance at q_held, device frame.

    Args:
        q_fit: (M, n) the fold's training rows' joint angles, rad.
        residual_m: (M, 3) the fold fit's residuals there, device frame, m.
        q_held: (F, n) the held-out rows' joint angles.
        hyper: the hyperparameters: fixed (the whole training set's map's), or
            :data:`PER_FOLD`: fitted on the fold's own rows, so that the held-out rows
            choose nothing of the map they judge (nested cross-validation).
        rotation: (3, 3) the fold fit's measurement frame rotation.
    """
    fixed = None if isinstance(hyper, PerFold) else hyper
    fitted = fit_residual_map(
        q_fit, residual_m, hyper=fixed, n_joints=q_held.shape[1], rotation=rotation
    )
    return fitted.in_device(q_held, rotation)
