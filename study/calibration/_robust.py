"""The least-squares stage: a fit of some parameters, robust if asked, and its outliers.

With a robust loss (``soft_l1`` or ``huber``) the robust fit only finds the outliers;
a plain least-squares fit of the rows kept always gives the answer, so that on clean
data the default loss costs nothing against ``--loss linear``. The steps:

1. a linear fit, and the residuals' robust sigma of each kind (the MAD as a sigma,
   :data:`MAD_TO_SIGMA`): one for the position columns, one for the weighted rotation
   entries when orientations are fitted (their units and noise differ);
2. the robust fit with its loss bending at :data:`ROBUST_SCALE_SIGMAS` of those sigmas,
   per column; the sigmas are re-estimated from its residuals and the fit repeated
   until they change by less than :data:`SCALE_SETTLED` (at most :data:`ROBUST_ROUNDS`
   fits);
3. rows whose residual norm of a kind exceeds ``outlier_sigma`` sigmas of that kind
   (times √(its columns): the norm's RMS for normal noise) are outliers;
4. a linear fit of the other rows, from the robust solution: the answer.

The noise and the parameters' standard deviations come from that last fit's rows
(:mod:`study.calibration._stats`).
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np

from study.models import FitModel, WithTermPrior

from ._lsq import LeastSquaresResult, least_squares
from ._settings import CalibrationSettings
from ._stats import noise_sigma, parameter_covariance

#: The MAD of normal residuals times this is their sigma.
MAD_TO_SIGMA = 1.4826
#: The robust scale never falls below this (m), so that a perfect fit keeps a scale.
MIN_ROBUST_SCALE_M = 1e-7
#: The robust loss bends at this many robust sigmas. At 3σ soft-L1 treats 99.7% of normal
#: residuals almost quadratically (its weight ρ' is above 0.95 inside 1σ and 0.75 at 2σ),
#: so the inliers pull as in least squares, while a gross error of k sigmas pulls with
#: about 3σ instead of kσ (a 5 mm error at 0.02 mm noise: 3σ against 250σ).
ROBUST_SCALE_SIGMAS = 3.0
#: The robust fit is repeated with re-estimated sigmas until they change by less than this.
SCALE_SETTLED = 0.01
#: ... or at most this many robust fits.
ROBUST_ROUNDS = 5
#: The least-squares evaluation limit of each fit.
MAX_NFEV = 200
#: Where a prior's Tikhonov rows "bend" under a robust loss, m: never (a prior row is
#: a few tenths of a mm; the loss acts on the measured rows alone).
UNBENT_M = 1e3
#: Residual columns per pose that are positions (m); any further ones (9 weighted rotation
#: entries of :class:`study.models.WithOrientation`) are of a second kind.
POSITION_COLUMNS = 3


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
    model: FitModel,
    q: np.ndarray,
    measured: np.ndarray,
    x0: np.ndarray,
    index: np.ndarray,
    sigma: np.ndarray,
    loss: str = "linear",
    f_scale: float | np.ndarray = 1.0,
    prior: np.ndarray | None = None,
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
        f_scale: where the robust loss bends, m: one number, or shape (c,), one per
            target column.
        prior: shape (n,), the weights w_j (m per unit) of Tikhonov rows w_j·x_j, the
            least-squares prior of :func:`term_prior_weights` (0: free); None: none.
            Its rows are never robustified.

    Returns:
        ``(x, result)``: the parameters (n,) and the solver's result.
    """
    x_full = x0.copy()
    at_poses = model.at(q)
    held = _prior_rows(prior, index)

    def residual(xr: np.ndarray) -> np.ndarray:
        x_full[index] = xr
        return np.r_[(at_poses.positions(x_full) - measured).ravel(), held @ xr]

    def jacobian(xr: np.ndarray) -> np.ndarray:
        x_full[index] = xr
        return np.vstack([at_poses.jacobians(x_full)[:, :, index].reshape(-1, len(index)), held])

    bends = np.resize(np.asarray(f_scale, float), measured.size)
    result = least_squares(
        residual,
        jacobian,
        x0[index],
        x_scale=sigma[index],
        loss=loss,
        f_scale=np.r_[bends, np.full(len(held), UNBENT_M)],
        xtol=1e-12,
        ftol=1e-12,
        gtol=1e-12,
        max_nfev=MAX_NFEV,
    )
    x = x0.copy()
    x[index] = result.x
    return x, result


def _kinds(columns: int) -> np.ndarray:
    """Shape (columns,): the residual kind of each target column, 0 position, 1 rotation."""
    return (np.arange(columns) >= POSITION_COLUMNS).astype(int)


def kind_sigmas(residuals: np.ndarray) -> np.ndarray:
    """The robust per-coordinate sigma of each residual kind, MAD_TO_SIGMA · median |r|.

    Args:
        residuals: shape (N, c), the fit's residuals (m; weighted rotation entries
            after the first :data:`POSITION_COLUMNS` columns).

    Returns:
        Shape (c,): each column's sigma, that of its kind (m), at least
        :data:`MIN_ROBUST_SCALE_M`.
    """
    kinds = _kinds(residuals.shape[1])
    sigmas = np.empty(residuals.shape[1])
    for kind in np.unique(kinds):
        median = float(np.median(np.abs(residuals[:, kinds == kind])))
        sigmas[kinds == kind] = max(MAD_TO_SIGMA * median, MIN_ROBUST_SCALE_M)
    return sigmas


def inlier_rows(residuals: np.ndarray, sigmas: np.ndarray, outlier_sigma: float) -> np.ndarray:
    """Shape (N,) bool: rows whose residual norm of each kind is within ``outlier_sigma``.

    A kind of d columns with per-coordinate sigma σ has a norm of RMS σ·√d under normal
    noise; a row is kept while every kind's norm is at most ``outlier_sigma``·σ·√d.

    Args:
        residuals: shape (N, c), m.
        sigmas: shape (c,), :func:`kind_sigmas`.
        outlier_sigma: the threshold in sigmas.
    """
    kinds = _kinds(residuals.shape[1])
    keep = np.ones(len(residuals), bool)
    for kind in np.unique(kinds):
        columns = kinds == kind
        limit = outlier_sigma * sigmas[columns][0] * math.sqrt(columns.sum())
        keep &= np.linalg.norm(residuals[:, columns], axis=1) <= limit
    return keep


def _prior_rows(prior: np.ndarray | None, index: np.ndarray) -> np.ndarray:
    """Shape (k, len(index)): the Tikhonov rows of the fitted parameters that have a prior."""
    if prior is None:
        return np.zeros((0, len(index)))
    weights = np.asarray(prior, float)[index]
    return np.diag(weights)[weights > 0]


def term_prior_weights(model: object, noise_m: float) -> np.ndarray | None:
    """Shape (n,): the Tikhonov weights σ_n/σ_j of a model's least-squares prior, or None.

    ``model`` declares it (:class:`study.models.WithTermPrior`); σ_n is ``noise_m`` (the
    fit's own per-axis noise, or :data:`study.calibration.MAP_NOISE_M` for the first fit),
    σ_j its ``term_prior_sigma()`` (inf: free, weight 0). None where it declares none or
    every σ_j is inf.
    """
    if not isinstance(model, WithTermPrior):
        return None
    sigma = np.asarray(model.term_prior_sigma(), float)
    finite = np.isfinite(sigma)
    if not np.any(finite):
        return None
    return np.where(finite, noise_m / np.where(finite, sigma, 1.0), 0.0)


def _robust_fit(
    model: FitModel,
    q: np.ndarray,
    measured: np.ndarray,
    x0: np.ndarray,
    index: np.ndarray,
    sigma: np.ndarray,
    settings: CalibrationSettings,
    record: dict[str, Any],
    prior: np.ndarray | None = None,
) -> tuple[np.ndarray, LeastSquaresResult, np.ndarray]:
    """The robust outlier search, then the plain refit: ``(x, result, keep)``, keep (N,) bool."""
    x, result = fit_rows(model, q, measured, x0, index, sigma, prior=prior)
    _trace(record, "least squares", result, len(q))
    scales = kind_sigmas(model.positions(q, x) - measured)
    rounds, settled = 0, False
    while rounds < ROBUST_ROUNDS and not settled:
        f_scale = ROBUST_SCALE_SIGMAS * scales
        x, result = fit_rows(model, q, measured, x, index, sigma, settings.loss, f_scale, prior)
        _trace(record, f"robust ({settings.loss}) round {rounds + 1}", result, len(q))
        residuals = model.positions(q, x) - measured
        previous, scales = scales, kind_sigmas(residuals)
        settled = bool(np.max(np.abs(scales - previous) / previous) < SCALE_SETTLED)
        rounds += 1
    keep = inlier_rows(residuals, scales, settings.outlier_sigma)
    record["robust_scale_mm"] = float(scales[0]) * 1e3
    if residuals.shape[1] > POSITION_COLUMNS:
        record["robust_scale_rotation_mm"] = float(scales[-1]) * 1e3
    record["robust_rounds"] = rounds
    if keep.sum() * POSITION_COLUMNS < len(index) + 1:
        keep[:] = True
    x, result = fit_rows(model, q[keep], measured[keep], x, index, sigma, prior=prior)
    _trace(record, f"refit on {int(keep.sum())} inlier rows", result, int(keep.sum()))
    return x, result, keep


def _trace(record: dict[str, Any], stage: str, result: LeastSquaresResult, rows: int) -> None:
    """Append a fit's convergence to ``record["trace"]``: RMS |residual| per step, mm."""
    rms_mm = [math.sqrt(s / max(rows, 1)) * 1e3 for s in result.squares]
    record.setdefault("trace", []).append({"stage": stage, "rms_mm": rms_mm})


def lm_stage(
    model: FitModel,
    q: np.ndarray,
    measured: np.ndarray,
    x0: np.ndarray,
    index: np.ndarray,
    sigma: np.ndarray,
    settings: CalibrationSettings,
    rows: np.ndarray,
    prior: np.ndarray | None = None,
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
        prior: shape (n,), Tikhonov weights of a least-squares prior
            (:func:`term_prior_weights`), or None: in the fit and in the covariance,
            σ²·(JᵀJ + W²)⁻¹.

    Returns:
        A :class:`StageFit`.
    """
    record: dict[str, Any] = {"loss": settings.loss}
    if settings.loss == "linear":
        x, result = fit_rows(model, q, measured, x0, index, sigma, prior=prior)
        _trace(record, "least squares", result, len(q))
        keep = np.ones(len(q), bool)
    else:
        x, result, keep = _robust_fit(model, q, measured, x0, index, sigma, settings, record, prior)
    residual = (model.positions(q[keep], x) - measured[keep])[:, :3].ravel()
    noise = noise_sigma(residual, len(index))
    jac = model.jacobians(q[keep], x)[:, :, index].reshape(-1, len(index))
    jac = np.vstack([jac, _prior_rows(prior, index)])  # the prior's information
    covariance = np.zeros((model.n, model.n))
    covariance[np.ix_(index, index)] = parameter_covariance(jac, noise)
    std = np.full(model.n, np.nan)
    std[index] = np.sqrt(np.clip(np.diag(covariance)[index], 0, None))
    record.update(nfev=int(result.nfev), status=int(result.status), message=str(result.message))
    outliers = [int(r) for r in np.asarray(rows)[~keep]]
    return StageFit(x, std, outliers, noise, record, covariance)


def fit_subspace(
    model: FitModel,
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
