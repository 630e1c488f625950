"""The figures of a fit, each written once: error statistics, noise sigma, standard errors.

Every report of position errors (the calibration's residuals, a cross-validation, the
study's workspace check) gives the same three figures of the error magnitudes |e|, in
mm: ``rms_mm`` = √(mean |e|²), ``mean_mm`` and ``max_mm``. The noise of a fit is the
dof-corrected σ = √(r·r / (m − p)) of its m residuals and p fitted parameters; the
parameters' standard deviations follow from σ²·(JᵀJ)⁻¹; the standard error of an RMS
from the spread of the squared errors by the delta method.

Example:
    >>> import numpy as np
    >>> error_stats_mm(np.array([[3e-3, 4e-3, 0.0], [0.0, 0.0, 1e-3]]))
    {'rows': 2, 'rms_mm': 3.605551275463989, 'mean_mm': 3.0, 'max_mm': 5.0}
    >>> noise_sigma(np.array([1.0, -1.0, 1.0, -1.0]), 2)
    1.4142135623730951
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from study.models import KinematicModel


def norm_stats_mm(norms_mm: np.ndarray) -> dict[str, Any]:
    """RMS, mean and max of error magnitudes.

    Args:
        norms_mm: shape (N,), N >= 1, error magnitudes |e| in mm.

    Returns:
        ``{"rms_mm", "mean_mm", "max_mm"}``, floats in mm.
    """
    return {
        "rms_mm": float(np.sqrt(np.mean(norms_mm**2))),
        "mean_mm": float(np.mean(norms_mm)),
        "max_mm": float(np.max(norms_mm)),
    }


def error_stats_mm(errors_m: np.ndarray) -> dict[str, Any]:
    """The row count and :func:`norm_stats_mm` of per-row position errors.

    Args:
        errors_m: shape (N, 3), position errors in m (N may be 0).

    Returns:
        ``{"rows", "rms_mm", "mean_mm", "max_mm"}``; the figures are None when N is 0.
    """
    if len(errors_m) == 0:
        return {"rows": 0, "rms_mm": None, "mean_mm": None, "max_mm": None}
    norms = np.linalg.norm(errors_m, axis=1) * 1e3
    return {"rows": int(norms.size), **norm_stats_mm(norms)}


def noise_sigma(residual: np.ndarray, n_fitted: float) -> float:
    """The dof-corrected noise sigma of a fit's residuals, √(r·r / (m − p)).

    Args:
        residual: shape (m,), the residuals (any unit; the result has the same).
        n_fitted: p, the number of parameters fitted.

    Returns:
        σ, per residual coordinate; NaN when the fit leaves no degree of freedom
        (m ≤ p): then nothing in the data tells the noise.
    """
    dof = residual.size - n_fitted
    if dof <= 0:
        return math.nan
    return math.sqrt(float(residual @ residual) / dof)


#: Singular values of the column-scaled Jacobian below this fraction of the largest
#: count as zero: their directions get no covariance (they are not fitted).
COVARIANCE_RCOND = 1e-10


def parameter_covariance(jacobian: np.ndarray, sigma: float) -> np.ndarray:
    """The fit's parameter covariance σ²·(JᵀJ)⁻¹, from the SVD of the column-scaled J.

    Metres and radians mix in J, so its columns are scaled to unit norm first
    (J = Js·D); with Js = U·S·Vᵀ, the covariance is σ²·D⁻¹·V·S⁻²·Vᵀ·D⁻¹. Directions with
    a singular value below :data:`COVARIANCE_RCOND` of the largest are dropped.

    Args:
        jacobian: shape (m, p), d residuals / d parameters at the solution.
        sigma: the residuals' noise sigma (:func:`noise_sigma`).

    Returns:
        Shape (p, p), in the parameters' units; all NaN if σ is NaN.
    """
    p = jacobian.shape[1]
    if not math.isfinite(sigma):
        return np.full((p, p), np.nan)
    scale = np.linalg.norm(jacobian, axis=0)
    scale[scale == 0] = 1.0
    _, s, vt = np.linalg.svd(jacobian / scale, full_matrices=False)
    kept = s > COVARIANCE_RCOND * (s[0] if s.size else 0.0)
    v = vt[kept].T / s[kept]
    return sigma**2 * (v @ v.T) / np.outer(scale, scale)


def parameter_std(jacobian: np.ndarray, sigma: float) -> np.ndarray:
    """The standard deviations of fitted parameters, √diag(:func:`parameter_covariance`).

    Args:
        jacobian: shape (m, p), d residuals / d parameters at the solution.
        sigma: the residuals' noise sigma (:func:`noise_sigma`).

    Returns:
        Shape (p,), in the parameters' units (NaN when σ is).
    """
    return np.sqrt(np.clip(np.diag(parameter_covariance(jacobian, sigma)), 0, None))


def rms_standard_error(squared: np.ndarray) -> tuple[float, float]:
    """The RMS of errors from their squares, and its standard error (delta method).

    se(√m) = se(m) / (2√m), with se(m) = std(e²) / √n.

    Args:
        squared: shape (n,), n >= 2, squared errors e².

    Returns:
        ``(rms, se)`` in the unit of e; se is 0 when the RMS is.
    """
    rms = float(np.sqrt(np.mean(squared)))
    se = float(np.std(squared, ddof=1) / math.sqrt(len(squared)) / (2 * rms)) if rms > 0 else 0.0
    return rms, se


def residual_table(
    model: KinematicModel,
    q: np.ndarray,
    measured: np.ndarray,
    x: np.ndarray,
    splits: dict[str, np.ndarray],
) -> dict[str, dict[str, Any]]:
    """Error statistics before (nominal) and after (``x``) on each split's rows."""
    nominal = np.zeros(model.n)
    residuals = {}
    for label, rows in splits.items():
        qs, ms = q[rows], measured[rows]
        residuals[label] = {
            "before": error_stats_mm(
                model.positions(qs, nominal) - ms if len(rows) else np.zeros((0, 3))
            ),
            "after": error_stats_mm(model.positions(qs, x) - ms if len(rows) else np.zeros((0, 3))),
        }
    return residuals
