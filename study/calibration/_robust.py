"""The least-squares stage: a fit of some parameters, robust if asked, and its outliers.

With a robust loss (``soft_l1`` or ``huber``) the stage runs three fits: a linear one
gives the residuals' robust scale (the MAD, as a sigma), a robust fit with that
``f_scale`` finds the model the bulk of the rows agree on, and rows whose |residual|
exceeds ``outlier_sigma`` robust sigmas (per axis, so × √3 for the norm) are listed as
outliers and left out of a final linear fit. The noise and the parameters' standard
deviations come from that last fit's rows (:mod:`study.calibration._stats`).
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np

from ._lsq import LeastSquaresResult, least_squares
from ._settings import CalibrationSettings
from ._stats import noise_sigma, parameter_covariance

#: The MAD of normal residuals times this is their sigma.
MAD_TO_SIGMA = 1.4826
#: The robust scale never falls below this (m), so that a perfect fit keeps a scale.
MIN_ROBUST_SCALE_M = 1e-7


class StageFit(NamedTuple):
    """What the least-squares stage found.

    Attributes:
        x: shape (n,), the parameters (SI units; unfitted ones as given).
        std: shape (n,), their standard deviations (NaN where not fitted).
        outliers: file line numbers of the rows left out of the final fit.
        noise: the per-axis noise sigma of the final fit's position residuals, m.
        record: the stage's JSON-ready record (loss, robust scale, nfev, status, message);
            None where no least squares ran.
        covariance: shape (n, n), the parameters' covariance (SI units; zero rows and
            columns for those not fitted); None where no least squares ran.
    """

    x: np.ndarray
    std: np.ndarray
    outliers: list[int]
    noise: float
    record: dict[str, Any] | None
    covariance: np.ndarray | None = None


def fit_rows(
    model: Any,
    q: np.ndarray,
    measured: np.ndarray,
    x0: np.ndarray,
    index: np.ndarray,
    sigma: np.ndarray,
    loss: str = "linear",
    f_scale: float = 1.0,
) -> tuple[np.ndarray, LeastSquaresResult]:
    """Least squares of the parameters ``index`` from ``x0``, the others held.

    Args:
        model: the parameterization (``at(q)`` with ``positions`` and ``jacobians``).
        q: shape (N, 6), joint angles in rad.
        measured: shape (N, c), the targets in m.
        x0: shape (n,), the start (SI units).
        index: the parameters fitted.
        sigma: shape (n,), their typical sizes (the steps' scale).
        loss: ``linear``, ``soft_l1`` or ``huber``.
        f_scale: where the robust loss bends, m.

    Returns:
        ``(x, result)``: the parameters (n,) and the solver's result.
    """
    x_full = x0.copy()
    at_poses = model.at(q)

    def residual(xr: np.ndarray) -> np.ndarray:
        x_full[index] = xr
        return (at_poses.positions(x_full) - measured).ravel()

    def jacobian(xr: np.ndarray) -> np.ndarray:
        x_full[index] = xr
        return at_poses.jacobians(x_full)[:, :, index].reshape(-1, len(index))

    result = least_squares(
        residual,
        jacobian,
        x0[index],
        x_scale=sigma[index],
        loss=loss,
        f_scale=f_scale,
        xtol=1e-12,
        ftol=1e-12,
        gtol=1e-12,
        max_nfev=200,
    )
    x = x0.copy()
    x[index] = result.x
    return x, result


def _robust_sigma(residuals: np.ndarray) -> float:
    """The residuals' robust per-coordinate sigma, MAD_TO_SIGMA · median |r| (m)."""
    return max(MAD_TO_SIGMA * float(np.median(np.abs(residuals))), MIN_ROBUST_SCALE_M)


def _robust_fit(
    model: Any,
    q: np.ndarray,
    measured: np.ndarray,
    x0: np.ndarray,
    index: np.ndarray,
    sigma: np.ndarray,
    settings: CalibrationSettings,
    record: dict[str, Any],
) -> tuple[np.ndarray, LeastSquaresResult, np.ndarray]:
    """The robust fit and its outlier test: ``(x, result, keep)``, keep (N,) bool."""
    x, _ = fit_rows(model, q, measured, x0, index, sigma)
    scale = _robust_sigma(model.positions(q, x) - measured)
    x, result = fit_rows(model, q, measured, x, index, sigma, settings.loss, scale)
    axis_residuals = model.positions(q, x) - measured
    scale = _robust_sigma(axis_residuals)
    norms = np.linalg.norm(axis_residuals[:, :3], axis=1)
    keep = norms <= settings.outlier_sigma * scale * math.sqrt(3)
    record["robust_scale_mm"] = scale * 1e3
    if keep.sum() * 3 < len(index) + 1:
        keep[:] = True
    if not keep.all():
        x, result = fit_rows(model, q[keep], measured[keep], x, index, sigma)
    return x, result, keep


def lm_stage(
    model: Any,
    q: np.ndarray,
    measured: np.ndarray,
    x0: np.ndarray,
    index: np.ndarray,
    sigma: np.ndarray,
    settings: CalibrationSettings,
    rows: np.ndarray,
) -> StageFit:
    """Least squares, robust if ``settings.loss`` asks, with its noise and outliers.

    Args:
        model: the parameterization fitted.
        q: shape (N, 6), the training rows' joint angles in rad.
        measured: shape (N, c), their targets in m.
        x0: shape (n,), the start (zero, or the GA's best).
        index: the parameters fitted.
        sigma: shape (n,), their scales (SI units).
        settings: gives ``loss`` and ``outlier_sigma``.
        rows: shape (N,), the rows' file line numbers (to name the outliers).

    Returns:
        A :class:`StageFit`.
    """
    record: dict[str, Any] = {"loss": settings.loss}
    if settings.loss == "linear":
        x, result = fit_rows(model, q, measured, x0, index, sigma)
        keep = np.ones(len(q), bool)
    else:
        x, result, keep = _robust_fit(model, q, measured, x0, index, sigma, settings, record)
    residual = (model.positions(q[keep], x) - measured[keep])[:, :3].ravel()
    noise = noise_sigma(residual, len(index))
    jac = model.jacobians(q[keep], x)[:, :, index].reshape(-1, len(index))
    covariance = np.zeros((model.n, model.n))
    covariance[np.ix_(index, index)] = parameter_covariance(jac, noise)
    std = np.full(model.n, np.nan)
    std[index] = np.sqrt(np.clip(np.diag(covariance)[index], 0, None))
    record.update(nfev=int(result.nfev), status=int(result.status), message=str(result.message))
    outliers = [int(r) for r in np.asarray(rows)[~keep]]
    return StageFit(x, std, outliers, noise, record, covariance)


def fit_subspace(
    model: Any,
    q: np.ndarray,
    measured: np.ndarray,
    identified: np.ndarray,
    prior_sigma: np.ndarray,
) -> np.ndarray:
    """Plain least squares of the parameters marked ``identified``, from zero.

    Used to find what a perfect calibration would give (noise-free data, many poses).

    Args:
        model: the parameterization.
        q: shape (N, 6), joint angles in rad.
        measured: shape (N, 3), tool positions in m.
        identified: shape (n,) bool, the parameters fitted.
        prior_sigma: shape (n,), their scales (SI units).

    Returns:
        Shape (n,): the parameters (zero where not identified).
    """
    index = np.flatnonzero(identified)
    x, _ = fit_rows(model, q, measured, np.zeros(model.n), index, prior_sigma)
    return x
