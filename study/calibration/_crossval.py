"""K-fold cross-validation of a parameterization: the error on rows the fit did not see.

A calibration's training RMS always falls as parameters are added; what matters is the
error on rows the fit did not see. :func:`kfold_residuals` calibrates on k-1 folds and
predicts the held-out fold, for every fold, and pools the held-out errors;
:func:`repeated_kfold` averages several fold assignments.

A candidate is a ``model_factory(robot, measurements) -> parameterization``: it is
called on each fold's training rows, so that the Kabsch start of an unknown
measurement frame uses those rows only (:data:`study.models.CANDIDATES` holds the
standard ones).

Example (a simulated UR5 cell with a tracker at an unknown pose):
    >>> import numpy as np
    >>> from study import load_robot
    >>> from study.measurements import Measurements
    >>> from study.models import CANDIDATES
    >>> robot = load_robot("ur5")
    >>> rng = np.random.default_rng(0)
    >>> q = robot.sample_configurations(20, rng)
    >>> points = robot.tool_position(q) + [0.5, 0.2, 0.1] + rng.normal(0, 1e-4, (20, 3))
    >>> data = Measurements.from_arrays(q, points)
    >>> cv = kfold_residuals(robot, data, FAST_SETTINGS, CANDIDATES["frame+tool"], k=5)
    >>> cv["folds"], cv["rows"], bool(cv["rms_mm"] < 0.3)
    (5, 20, True)
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any

import numpy as np

from study.errors import IdentificationError
from study.kinematics import Robot
from study.models import CANDIDATES, KinematicModel

from ._calibrate import model_inputs
from ._compliant import calibrate_model
from ._settings import CalibrationSettings
from ._split import fold_indices
from ._stats import error_stats_mm, norm_stats_mm, rms_standard_error
from ._types import ModelFactory

if TYPE_CHECKING:
    from study.measurements import Measurements

    from ._result import CalibrationResult

#: Least squares only, plain loss: fast and deterministic, for the many fits of a CV.
FAST_SETTINGS = CalibrationSettings(method="lm", loss="linear")


def fit(
    robot: Robot, measurements: Measurements, settings: CalibrationSettings, model: KinematicModel
) -> tuple[np.ndarray, int, float]:
    """Calibrate ``model`` on all of ``measurements`` (``settings.holdout`` is ignored).

    A model with nothing to fit (``nominal``, n = 0) is returned as it is.

    Args:
        robot: a :class:`study.kinematics.Robot`.
        measurements: a :class:`study.measurements.Measurements`.
        settings: calibration settings.
        model: the parameterization to fit.

    Returns:
        ``(x, parameters fitted, training RMS mm)``.
    """
    if model.n == 0:
        x, fitted = np.zeros(0), 0
    else:
        whole = settings if settings.holdout == 0 else replace(settings, holdout=0.0)
        result = calibrate_model(robot, measurements, whole, model)
        model = result.model  # a compliant model's clipped joints are in its result's
        x, fitted = result.x, int(result.identified.sum())
    return x, fitted, fitted_rms_mm(model, x, measurements)


def fitted_rms_mm(model: KinematicModel, x: np.ndarray, measurements: Measurements) -> float:
    """The RMS |error| (mm) of ``model`` at ``x`` over the rows, at the model's poses."""
    poses = model_inputs(model, measurements)
    return error_stats_mm(model.positions(poses, x) - measurements.positions_m)["rms_mm"]


@dataclass
class FoldFit:
    """One fold's fit: the model built on the rows outside the fold, calibrated there.

    Attributes:
        fold: the held-out rows' indices.
        training: the rows outside the fold (a ``Measurements``).
        model: the factory's model on ``training`` (what the fold is predicted with).
        result: its ``CalibrationResult`` (``result.model``: a compliant model's clipped
            joints), or None for a model with nothing to fit (n = 0).
    """

    fold: np.ndarray
    training: Measurements
    model: KinematicModel
    result: CalibrationResult | None


@dataclass
class FoldFits:
    """The k fold fits of one candidate on one fold assignment: one set, several uses.

    :func:`kfold_residuals` (the report's ``cross_validation``) and
    :func:`study.calibration.cv_residuals` (the τ² of σ_new) both read it, so a
    calibration that needs both fits its folds once.

    Attributes:
        k: the number of folds asked for.
        seed: the fold assignment's seed.
        rows: the rows cross-validated.
        fits: the folds fitted, in order (stops at the first failure).
        failure: ``(fold, model, error)`` of the first fold whose fit raised an
            :class:`~study.errors.IdentificationError`, or None.
    """

    k: int
    seed: int
    rows: int
    fits: list[FoldFit] = field(default_factory=list)
    failure: tuple[np.ndarray, KinematicModel, IdentificationError] | None = None


def fold_fits(
    robot: Robot,
    measurements: Measurements,
    settings: CalibrationSettings = FAST_SETTINGS,
    model_factory: ModelFactory = CANDIDATES["dh+frame+tool"],
    k: int = 5,
    seed: int = 0,
) -> FoldFits:
    """Fit ``model_factory``'s model on the rows outside each of k folds (``fold_indices``).

    Args:
        robot: a :class:`study.kinematics.Robot`.
        measurements: a :class:`study.measurements.Measurements`.
        settings: calibration settings (``holdout`` is ignored: each fold is the holdout).
        model_factory: ``(robot, measurements) -> parameterization``.
        k: number of folds.
        seed: seeds the fold assignment.

    Returns:
        A :class:`FoldFits`; a fold whose fit fails ends it (``failure``).
    """
    n = len(measurements)
    whole = settings if settings.holdout == 0 else replace(settings, holdout=0.0)
    out = FoldFits(k, seed, n)
    for fold in fold_indices(n, k, seed):
        training = measurements.subset(np.setdiff1d(np.arange(n), fold))
        model = model_factory(robot, training)
        try:
            result = None if model.n == 0 else calibrate_model(robot, training, whole, model)
        except IdentificationError as error:
            out.failure = (fold, model, error)
            break
        out.fits.append(FoldFit(fold, training, model, result))
    return out


def _fold_figures(fitted: FoldFit) -> tuple[np.ndarray, int, float]:
    """``(x, parameters fitted, training RMS mm)`` of a fold's fit (as :func:`fit` gives)."""
    if fitted.result is None:
        x, count, model = np.zeros(0), 0, fitted.model
    else:
        x, count = fitted.result.x, int(fitted.result.identified.sum())
        model = fitted.result.model  # a compliant model's clipped joints are in its result's
    return x, count, fitted_rms_mm(model, x, fitted.training)


def kfold_residuals(
    robot: Robot,
    measurements: Measurements,
    settings: CalibrationSettings = FAST_SETTINGS,
    model_factory: ModelFactory = CANDIDATES["dh+frame+tool"],
    k: int = 5,
    seed: int = 0,
    fits: FoldFits | None = None,
) -> dict[str, Any]:
    """K-fold cross-validation of one parameterization.

    For each fold: build the model on the other folds' rows (``model_factory(robot,
    rows)``), calibrate it there, and predict the fold (``model.positions(q, x)``).

    Args:
        robot: a :class:`study.kinematics.Robot`.
        measurements: a :class:`study.measurements.Measurements`.
        settings: calibration settings (``holdout`` is ignored: each fold is the holdout).
        model_factory: ``(robot, measurements) -> parameterization``, e.g. a value of
            :data:`study.models.CANDIDATES`.
        k: number of folds (``len(measurements)``: leave-one-out).
        seed: seeds the fold assignment.
        fits: the folds already fitted (:func:`fold_fits` of the same arguments), or
            None: fitted here.

    Returns:
        A dict: ``rms_mm`` (pooled held-out RMS of |error|), ``mean_mm``, ``max_mm``,
        ``folds`` (k), ``rows``, ``k``, ``seed``, ``fold_rms_mm`` (per fold),
        ``fold_train_rms_mm``, ``fold_rows``, ``n_parameters`` (of the model),
        ``n_fitted`` (identifiable parameters fitted, per fold), ``errors_mm`` (per row,
        in the order of the measurements), ``rms_se_mm`` (standard error of the pooled
        RMS, from the spread of the per-row squared errors), ``failed`` (the reason, if a
        fold could not be fitted; then the figures are infinite).
    """
    if fits is None:
        fits = fold_fits(robot, measurements, settings, model_factory, k, seed)
    n = len(measurements)
    errors = np.full(n, np.nan)  # per row, filled fold by fold
    out: dict[str, Any] = {"k": k, "seed": seed, "rows": n, "folds": len(fold_indices(n, k, seed))}
    out |= dict(fold_rows=[], fold_rms_mm=[], fold_train_rms_mm=[], n_fitted=[])
    out |= {"n_parameters": None, "failed": None}
    for fitted in fits.fits:
        fold, model = fitted.fold, fitted.model
        out["n_parameters"] = model.n
        x, count, train_rms = _fold_figures(fitted)
        predicted = model.positions(model_inputs(model, measurements)[fold], x)
        errors[fold] = np.linalg.norm(predicted - measurements.positions_m[fold], axis=1) * 1e3
        out["fold_rows"].append(fold.tolist())
        out["fold_rms_mm"].append(norm_stats_mm(errors[fold])["rms_mm"])
        out["fold_train_rms_mm"].append(train_rms)
        out["n_fitted"].append(count)
    if fits.failure is not None:
        fold, model, error = fits.failure
        out["n_parameters"] = model.n
        out["failed"] = f"fold of rows {fold.tolist()}: {error}"
        infinite = dict(rms_mm=math.inf, mean_mm=math.inf, max_mm=math.inf, rms_se_mm=math.inf)
        return out | infinite | {"errors_mm": None}
    _, se = rms_standard_error(errors**2)
    return out | norm_stats_mm(errors) | {"rms_se_mm": se, "errors_mm": errors.tolist()}


def repeated_kfold(
    robot: Robot,
    measurements: Measurements,
    settings: CalibrationSettings = FAST_SETTINGS,
    model_factory: ModelFactory = CANDIDATES["dh+frame+tool"],
    k: int = 5,
    seed: int = 0,
    repeats: int = 1,
) -> dict[str, Any]:
    """:func:`kfold_residuals` over ``repeats`` fold assignments (seeds ``seed .. seed + repeats - 1``).

    Each row's squared held-out error is averaged over the repeats, then pooled: repeating
    lowers the part of the CV figure's spread that comes from how the rows fell into folds.

    Args:
        robot: a :class:`study.kinematics.Robot`.
        measurements: a :class:`study.measurements.Measurements`.
        settings: calibration settings (``holdout`` is ignored).
        model_factory: ``(robot, measurements) -> parameterization``.
        k: number of folds.
        seed: the first fold assignment's seed.
        repeats: the number of fold assignments (>= 1).

    Returns:
        A dict: ``rms_mm``, ``rms_se_mm``, ``max_mm``, ``repeats``, ``runs`` (each
        :func:`kfold_residuals` result) and ``failed`` (the first failure, or None).
    """
    if repeats < 1:
        raise IdentificationError(f"CV repeats {repeats}: expected at least 1")
    runs = [
        kfold_residuals(robot, measurements, settings, model_factory, k, seed + i)
        for i in range(repeats)
    ]
    failed = next((run["failed"] for run in runs if run["failed"]), None)
    out = {
        "repeats": repeats,
        "runs": runs,
        "failed": failed,
        "k": k,
        "seed": seed,
        "rows": len(measurements),
    }
    if failed:
        return out | {"rms_mm": math.inf, "rms_se_mm": math.inf, "max_mm": math.inf}
    rms, se = rms_standard_error(np.mean([np.square(run["errors_mm"]) for run in runs], axis=0))
    return out | {
        "rms_mm": rms,
        "rms_se_mm": se,
        "max_mm": float(max(run["max_mm"] for run in runs)),
    }
