"""A maximum-a-posteriori fit: least squares with a Gaussian prior on the parameters.

A model that offers ``map_sigma()`` (shape (n,), the prior σ of each parameter; inf for
a flat prior, as for a measurement frame or a marker) is fitted by minimising

    Σ |P(q_i, x) − p_i|² / σ_n²  +  Σ_j (x_j / σ_j)²,

every parameter at once: the prior, not a column selection, keeps the directions the
data hardly see near zero. σ_n is :data:`MAP_NOISE_M` (1 mm per axis): only the ratio
σ_j / σ_n matters, and the model's prior scale (chosen by cross-validation on the
training rows) sets it. The covariance is the posterior's, (JᵀJ/σ_n² + Σ⁻¹)⁻¹, scaled
by the residuals' noise estimate; the noise's degrees of freedom are those left by the
effective number of parameters, trace of the hat matrix. The minimiser is the package's
own :func:`~study.calibration.least_squares` (Levenberg-Marquardt; a test checks that it
reaches SciPy's trust-region optimum).
"""

from __future__ import annotations

import math
from typing import Protocol

import numpy as np

from study.models import KinematicModel, WithPrior

from ._identifiability import IdentifiabilityReport, analyse
from ._lsq import least_squares
from ._robust import StageFit

#: The assumed per-axis measurement noise the prior is weighed against, m.
MAP_NOISE_M = 1e-3


class PriorModel(KinematicModel, WithPrior, Protocol):
    """A :class:`study.models.KinematicModel` that declares a prior (:class:`study.models.WithPrior`)."""


def _prior(model: PriorModel) -> np.ndarray:
    """Shape (n,): the model's declared prior σ; a ValueError where it has none."""
    declared = model.map_sigma()
    if declared is None:
        raise ValueError(f"map_stage: this {type(model).__name__} has no prior (map_sigma None)")
    return np.asarray(declared, dtype=float)


def map_stage(
    model: PriorModel, q: np.ndarray, measured: np.ndarray
) -> tuple[StageFit, IdentifiabilityReport]:
    """The MAP fit of every parameter of ``model`` from zero: ``(stage, report)``.

    Args:
        model: a model that declares a prior (:class:`study.models.WithPrior`) and has one
            (e.g. ``SerialParameterization(map_scale=s)``).
        q: shape (N, n_joints), the training poses.
        measured: shape (N, 3), the measured points, m.

    Returns:
        The :class:`StageFit` (x, std, no outliers, noise m, record, covariance) and the
        identifiability report of the likelihood alone at the solution.
    """
    sigma = _prior(model)
    prior = np.isfinite(sigma)
    at_poses = model.at(q)

    def residual(x: np.ndarray) -> np.ndarray:
        fit = (at_poses.positions(x) - measured).ravel() / MAP_NOISE_M
        return np.concatenate([fit, x[prior] / sigma[prior]])

    def jacobian(x: np.ndarray) -> np.ndarray:
        fit = at_poses.jacobians(x).reshape(-1, model.n) / MAP_NOISE_M
        return np.vstack([fit, np.eye(model.n)[prior] / sigma[prior, None]])

    scale = model.prior_sigma(1e-3, 1e-3)
    result = least_squares(
        residual,
        jacobian,
        np.zeros(model.n),
        x_scale=scale,
        xtol=1e-12,
        ftol=1e-12,
        gtol=1e-12,
        max_nfev=200,
    )
    x = result.x
    data_jacobian = at_poses.jacobians(x).reshape(-1, model.n)
    information = data_jacobian.T @ data_jacobian / MAP_NOISE_M**2
    information[prior, prior] += 1.0 / sigma[prior] ** 2
    posterior = np.linalg.pinv(information)
    effective = float(np.trace(posterior @ (data_jacobian.T @ data_jacobian)) / MAP_NOISE_M**2)
    r = (at_poses.positions(x) - measured).ravel()
    dof = r.size - effective
    noise = math.sqrt(float(r @ r) / dof) if dof > 0 else math.nan
    covariance = posterior * (noise / MAP_NOISE_M) ** 2
    record = {
        "loss": "map",
        "map_noise_m": MAP_NOISE_M,
        "effective_parameters": round(effective, 6),
        "nfev": int(result.nfev),
        "status": int(result.status),
        "message": str(result.message),
    }
    std = np.sqrt(np.maximum(np.diag(covariance), 0.0))  # a held parameter: 0, not -1e-30
    stage = StageFit(x, std, [], noise, record, covariance)
    return stage, analyse(data_jacobian, model.names)  # the stacked Jacobian at x
