"""The uncertainty of a new measurement: the model's part plus what the fit leaves.

``sigma_mm`` (:mod:`._uncertainty`) is the uncertainty of the fitted model's prediction:
on a simulated, geometric truth the error of a prediction. A user of a real arm asks
where the tool will be *measured*; that includes the noise and the error the model does
not capture. Per axis a,

    σ_new,a²(q) = Σ_aa(q) + σ_map,a²(q) + τ_a²,

Σ(q) = J·C·Jᵀ the model's part, σ_map² the residual map's posterior variance (when the
calibration has one, :mod:`._residual_map`) and τ_a² the leftover: estimated by k-fold
cross-validation on the training rows only (:func:`cv_residuals`). A held-out residual
r_i of a fold's fit carries that fit's own error at row i, of variance S_i = Σ_aa(q_i)
under the fold's covariance (plus the fold map's σ_map²): r_i ~ N(0, τ_a² + S_i). τ_a²
is the root of the likelihood's score,

    Σ_i (r_i² − τ_a² − S_i) / (τ_a² + S_i)² = 0   (τ_a² = 0 when the score at 0 is ≤ 0),

so a row the fold fit extrapolates to (S_i large) weighs less. The former rule,
mean(r²) − k/(k−1)·mean(Σ_aa of the full fit), assumed the folds' variance is the full
fit's times k/(k−1), true for many rows per parameter; with few (the TIAGo's 37 postures
and 31 parameters) a fold fit's variance at its held-out rows is several times that, and
one extrapolated row (23 mm held-out, S 8 mm on the TIAGo's training rows) dominated the
mean: τ was about twice too large. On simulated 12-row D-H fits
(``tests/calibration/test_newmeasure.py``) the former gave E = 0.78, this 1.10.

``sigma_new_mm`` = √(Σ_a σ_new,a²): E[|e|²/σ_new²] = 1
for a new measured point.

Example (a simulated UR5, geometric truth, 0.05 mm noise per axis):
    >>> import numpy as np
    >>> from study import load_robot
    >>> from study.measurements import Measurements
    >>> from study.models import Parameterization
    >>> robot = load_robot("ur5")
    >>> rng = np.random.default_rng(0)
    >>> q = robot.sample_configurations(60, rng)
    >>> data = Measurements.from_arrays(q, robot.tool_position(q) + rng.normal(0, 5e-5, (60, 3)))
    >>> cv = cv_residuals(robot, data, lambda r, m: Parameterization(r, "dh"), k=5)
    >>> tau = leftover_variance(cv, np.zeros((60, 3)))
    >>> bool(np.all(np.sqrt(tau) < 1e-4))
    True
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from study.kinematics import Robot
from study.models import FitModel, KinematicModel

from ._calibrate import model_inputs
from ._compliant import calibrate_model
from ._crossval import FAST_SETTINGS, FoldFit, FoldFits, fold_fits
from ._residual_map import PerFold, fold_map
from ._settings import CalibrationSettings
from ._types import ModelFactory
from ._uncertainty import point_covariance

if TYPE_CHECKING:
    from study.measurements import Measurements

#: A floor on a row's variance in the likelihood of τ² (1 nm², m²): guards a division by zero.
TINY_VARIANCE_M2 = 1e-18


def fitted_residuals(
    robot: Robot, measurements: Measurements, model: KinematicModel, settings: CalibrationSettings
) -> tuple[KinematicModel, np.ndarray, np.ndarray]:
    """Fit ``model`` on all rows: ``(fitted model, x, residuals measured − predicted (N, 3) m)``."""
    fitted, x, inside, _ = _fitted(robot, measurements, model, settings)
    return fitted, x, inside


def _fitted(
    robot: Robot, measurements: Measurements, model: KinematicModel, settings: CalibrationSettings
) -> tuple[KinematicModel, np.ndarray, np.ndarray, np.ndarray | None]:
    """:func:`fitted_residuals` and the fit's parameter covariance (or None)."""
    result = calibrate_model(robot, measurements, settings, model)
    fitted, x = result.model, result.x
    predicted = fitted.positions(model_inputs(fitted, measurements), x)
    return fitted, x, measurements.positions_m - predicted, result.covariance


def _variance_at(
    model: FitModel, x: np.ndarray, covariance: np.ndarray | None, poses: np.ndarray
) -> np.ndarray:
    """Σ_aa (N, 3), m², of a fit at poses (its model's inputs); zero without a covariance."""
    if covariance is None:
        return np.zeros((len(poses), 3))
    point = point_covariance(model, x, covariance, poses)
    return np.nan_to_num(np.diagonal(point, axis1=1, axis2=2))


def cv_residuals(
    robot: Robot,
    measurements: Measurements,
    factory: ModelFactory,
    k: int = 5,
    seed: int = 0,
    settings: CalibrationSettings = FAST_SETTINGS,
    residual_map: tuple | PerFold | None = None,
    fits: FoldFits | None = None,
) -> dict[str, Any]:
    """K-fold held-out residual vectors of a candidate, and of it with a residual map.

    Args:
        robot: the robot.
        measurements: the training rows.
        factory: ``(robot, measurements) -> model``.
        k: the number of folds.
        seed: seeds the folds.
        settings: the folds' fit (least squares).
        residual_map: the map's fixed hyperparameters ``(constant, length_scales,
            noise)``, or :data:`study.calibration.PER_FOLD` (each fold's own), or None:
            no map. Each fold's map is fitted to that fold's in-sample residuals, in the
            fold fit's base frame, and predicts in the device's
            (:func:`study.calibration.fold_map`).
        fits: the folds already fitted (:func:`study.calibration.fold_fits` of the same
            rows, factory, k, seed and settings: the report's cross-validation), or None:
            fitted here.

    Returns:
        ``residual_m`` (N, 3) held-out, measured − predicted; with a map also
        ``map_residual_m`` (N, 3) after the fold's map and ``map_variance_m2`` (N, 3) its
        posterior variance; ``fold_variance_m2`` (N, 3), each held-out row's Σ_aa under
        its fold's fit; ``k``, ``seed``, ``rows``.

    Raises:
        IdentificationError: a fold's fit failed.
    """
    if fits is None:
        fits = fold_fits(robot, measurements, settings, factory, k, seed)
    if fits.failure is not None:
        raise fits.failure[2]
    n = len(measurements)
    residual, own = np.zeros((n, 3)), np.zeros((n, 3))
    after, variance = np.zeros((n, 3)), np.zeros((n, 3))
    for fitted in fits.fits:
        fold, rows = fitted.fold, fitted.training
        model, x, inside, covariance = _fold_fit(fitted)
        held = measurements.subset(fold)
        poses = model_inputs(model, held)
        residual[fold] = held.positions_m - model.positions(poses, x)
        own[fold] = _variance_at(model, x, covariance, poses)
        if residual_map is not None:  # in the fold fit's base frame, as calibrate keeps it
            rotation = model.measurement_frame_pose(x)[:3, :3]
            mean, variance[fold] = fold_map(rows.q, inside, held.q, residual_map, rotation)
            after[fold] = residual[fold] - mean
    out: dict[str, Any] = {"k": k, "seed": seed, "rows": n, "residual_m": residual}
    out["fold_variance_m2"] = own
    if residual_map is not None:
        out |= {"map_residual_m": after, "map_variance_m2": variance}
    return out


def _fold_fit(fitted: FoldFit) -> tuple[KinematicModel, np.ndarray, np.ndarray, np.ndarray | None]:
    """``(fitted model, x, in-sample residuals measured − predicted, covariance)`` of a fold."""
    rows = fitted.training
    if fitted.result is None:  # nothing to fit (n = 0)
        model, x, covariance = fitted.model, np.zeros(0), None
    else:
        model, x, covariance = fitted.result.model, fitted.result.x, fitted.result.covariance
    inside = rows.positions_m - model.positions(model_inputs(model, rows), x)
    return model, x, inside, covariance


#: The bisection of :func:`_likelihood_tau2` stops within this fraction of max r².
TAU2_XTOL = 1e-12


def leftover_variance(
    cv: dict[str, Any], model_variance_m2: np.ndarray, estimator: str = "likelihood"
) -> np.ndarray:
    """τ² per axis (3,), m²: the CV residuals' variance the model (and map) do not explain.

    Args:
        cv: a :func:`cv_residuals` result (with a map: the residuals after it).
        model_variance_m2: (N, 3) the full fit's Σ_aa at the training rows (used by
            ``"scaled"`` only).
        estimator: ``"likelihood"`` (the default): per axis, the τ² that maximises the
            likelihood of the held-out residuals r_i ~ N(0, τ² + S_i), S_i the row's
            variance under its own fold's fit (``cv["fold_variance_m2"]``, plus the fold
            map's); ``"moments"``: mean(r²) − mean(S); ``"scaled"`` (the former rule):
            mean(r²) − k/(k−1)·mean(Σ_aa) of the full fit. See the module docstring.
    """
    k = cv["k"]
    mapped = "map_residual_m" in cv
    residual = cv["map_residual_m"] if mapped else cv["residual_m"]
    if estimator == "scaled":
        own = np.broadcast_to(k / (k - 1) * np.nan_to_num(model_variance_m2), residual.shape)
    else:
        own = cv["fold_variance_m2"]
    if mapped:
        own = own + cv["map_variance_m2"]
    if estimator == "likelihood":
        return np.array([_likelihood_tau2(residual[:, a], own[:, a]) for a in range(3)])
    return np.clip(np.mean(residual**2, axis=0) - np.mean(own, axis=0), 0.0, None)


def _likelihood_tau2(residual: np.ndarray, own: np.ndarray) -> float:
    """The τ² ≥ 0 maximising Π N(r_i; 0, τ² + S_i): the root of Σ (r_i² − τ² − S_i)/(τ² + S_i)².

    The score is positive at 0 (else τ² = 0) and negative at max r², so bisection of that
    bracket finds a root to within :data:`TAU2_XTOL` of the bracket (SciPy's ``brentq``
    gives the same root, ``tests/calibration/test_newmeasure.py``; bisection here spares
    ``study calibrate`` the import of ``scipy.optimize``, most of a second).
    """
    r2, own = residual**2, np.clip(own, 0.0, None)

    def score(tau2: float) -> float:
        total = tau2 + own
        return float(np.sum((r2 - total) / np.maximum(total, TINY_VARIANCE_M2) ** 2))

    if score(0.0) <= 0.0:  # the fold fits' own variance explains the residuals
        return 0.0
    low, high = 0.0, float(np.max(r2))  # score(max r²) < 0: every term is then ≤ 0
    tolerance = 1e-3 * TINY_VARIANCE_M2 + TAU2_XTOL * high
    while high - low > tolerance:
        middle = 0.5 * (low + high)
        low, high = (middle, high) if score(middle) > 0.0 else (low, middle)
    return 0.5 * (low + high)


def sigma_new_mm(
    point_covariance: np.ndarray, tau2_m2: np.ndarray, map_variance_m2: np.ndarray | None = None
) -> np.ndarray:
    """σ_new (N,), mm: √(trace Σ + Σ_a τ_a² + Σ_a σ_map,a²) (see the module docstring)."""
    model = np.trace(np.nan_to_num(point_covariance), axis1=1, axis2=2)
    total = model + float(np.sum(tau2_m2))
    if map_variance_m2 is not None:
        total = total + np.sum(map_variance_m2, axis=1)
    return np.sqrt(np.clip(total, 0.0, None)) * 1e3


def cv_summary(cv: dict[str, Any]) -> dict[str, Any]:
    """The CV figures, mm: mean and RMS |e| without the map, and with it where there is one."""
    norms = np.linalg.norm(cv["residual_m"], axis=1) * 1e3
    out = {
        "k": cv["k"],
        "seed": cv["seed"],
        "rows": cv["rows"],
        "mean_mm": float(np.mean(norms)),
        "rms_mm": float(np.sqrt(np.mean(norms**2))),
    }
    if "folds" in cv:  # one-step folds (refitted ones say nothing: the former bytes)
        out["folds"] = cv["folds"]
    if "map_residual_m" in cv:
        mapped = np.linalg.norm(cv["map_residual_m"], axis=1) * 1e3
        out |= {
            "with_map_mean_mm": float(np.mean(mapped)),
            "with_map_rms_mm": float(np.sqrt(np.mean(mapped**2))),
        }
    return out
