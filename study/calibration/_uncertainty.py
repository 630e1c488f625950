"""Predicted uncertainty of a calibrated point: the parameter covariance through the Jacobian.

A fit's parameters x (n,) have the covariance C (n, n), SI units
(:func:`parameter_covariance`: σ²·(JᵀJ)⁻¹ with σ the fit's estimated noise). To first
order, the position the model predicts at a pose q has the covariance

    Σ(q) = J(q) · C · J(q)ᵀ,   (3, 3), m²,

with J(q) = ∂P/∂x (3, n) at the fitted x. The standard uncertainty of the point is
σ(q) = √trace Σ(q): the RMS of the 3-D error |P̂ − P| one should expect there (it is the
noise of the estimate, not of a new measurement). Per axis, σ_k = √Σ_kk. The 95%
ellipsoid of the point is {e : eᵀ Σ⁻¹ e ≤ χ²₃(0.95)}: its semi-axes are √(χ²₃(0.95)·λ_k)
along Σ's eigenvectors.

Example:
    >>> import numpy as np
    >>> from study.kinematics import load_robot
    >>> from study.models import Parameterization
    >>> model = Parameterization(load_robot("ur5"), "dh")
    >>> covariance = np.diag(np.full(model.n, 1e-10))  # 10 µm (or 10 µrad) on every parameter
    >>> q = np.zeros((2, 6))
    >>> point_covariance(model, np.zeros(model.n), covariance, q).shape
    (2, 3, 3)
    >>> bool(np.all(sigma_mm(model, np.zeros(model.n), covariance, q) > 0))
    True
"""

from __future__ import annotations

import numpy as np

from study.models import FitModel

#: χ²(0.95) with 3 degrees of freedom: 95% of 3-D Gaussian errors have eᵀΣ⁻¹e below it.
CHI2_95_3DOF = 7.814727903251178


def point_covariance(
    model: FitModel, x: np.ndarray, covariance: np.ndarray, q: np.ndarray
) -> np.ndarray:
    """The covariance of the positions a fit predicts at poses q, J·C·Jᵀ.

    Args:
        model: the fitted parameterization (``jacobians(q, x)`` of shape (N, 3, n)).
        x: shape (n,), the fitted parameters, SI units.
        covariance: shape (n, n), their covariance, SI units.
        q: shape (N, 6) (or (6,)), joint angles in rad.

    Returns:
        Shape (N, 3, 3), m²; NaN where the covariance is.
    """
    q = np.atleast_2d(np.asarray(q, dtype=float))
    jacobian = model.jacobians(q, np.asarray(x, float))[:, :3, :]
    return jacobian @ np.asarray(covariance, float) @ np.swapaxes(jacobian, 1, 2)


def sigma_mm_from_covariance(point: np.ndarray) -> np.ndarray:
    """√trace of point covariances (N, 3, 3) in m²: shape (N,), mm."""
    return np.sqrt(np.clip(np.trace(point, axis1=1, axis2=2), 0, None)) * 1e3


def axis_sigma_mm(point: np.ndarray) -> np.ndarray:
    """The per-axis standard uncertainties √Σ_kk of covariances (N, 3, 3), m²: (N, 3), mm."""
    return np.sqrt(np.clip(np.diagonal(point, axis1=1, axis2=2), 0, None)) * 1e3


def sigma_mm(model: FitModel, x: np.ndarray, covariance: np.ndarray, q: np.ndarray) -> np.ndarray:
    """The standard uncertainty of the predicted points at q, √trace(J·C·Jᵀ).

    Args:
        model: the fitted parameterization.
        x: shape (n,), the fitted parameters, SI units.
        covariance: shape (n, n), their covariance, SI units.
        q: shape (N, 6), joint angles in rad.

    Returns:
        Shape (N,), mm.
    """
    return sigma_mm_from_covariance(point_covariance(model, x, covariance, q))


def ellipsoid_axes(point: np.ndarray, chi2: float = CHI2_95_3DOF) -> tuple[np.ndarray, np.ndarray]:
    """The semi-axes of the confidence ellipsoids of covariances (N, 3, 3), m².

    Args:
        point: shape (N, 3, 3), m².
        chi2: the squared Mahalanobis radius (default: 95% in 3-D).

    Returns:
        ``(radii, axes)``: radii (N, 3) in m, and axes (N, 3, 3) whose columns are the
        unit directions of the radii.
    """
    values, vectors = np.linalg.eigh(np.asarray(point, float))
    return np.sqrt(chi2 * np.clip(values, 0, None)), vectors
