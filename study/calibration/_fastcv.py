"""K-fold cross-validation from one fit: each fold's fit one Gauss-Newton step from the full fit.

Exact k-fold CV (:func:`study.calibration.repeated_kfold`) refits a candidate on the
rows outside each fold: k fits per fold assignment. Here the candidate is fitted once,
on every training row (x̂, the parameters it fitted, its Jacobian J and residuals r
there), and each fold's fit is the Gauss-Newton step from x̂ with that fold's rows
removed from the normal equations::

    A = Jᵀ J + Λ,   g = Jᵀ r + Λ x̂            (Λ: a MAP fit's prior, σ_n² / σ_j²; else 0)
    δ_F = −(A − J_Fᵀ J_F)⁻¹ (g − J_Fᵀ r_F)

and the fold is predicted by the model itself at x̂ + δ_F (not by its linearisation).
For a model linear in its parameters this is exact k-fold CV (the PRESS idea, fold by
fold); for a calibration, whose residuals are nearly linear in the small errors fitted,
it agrees with the refitted folds (docs/method.md, "One rule for ``--model auto``", where
the choice and the fresh-row error of both are compared on simulated cells). What it
leaves out: each fold's own identifiability analysis (the fold keeps the full fit's
fitted columns; a direction a fold cannot see is solved by least norm), a compliance's
clipping at zero, and stated-σ row weights (the full fit is unweighted too, so a file
with stated σ is fitted once a candidate, not twice). Its cost is one fit per candidate and k
small solves per fold assignment, so several fold assignments cost nothing more.

:func:`step_cv_row` gives one candidate's line of the choice table, with the keys of an
exact CV's line; ``choose_model(..., rule="one_se_step")`` judges the table by the
one-SE rule.

Example (a simulated UR5 cell with a tracker at an unknown pose):
    >>> import numpy as np
    >>> from study import load_robot
    >>> from study.measurements import Measurements
    >>> from study.models import CANDIDATES
    >>> from study.calibration import FAST_SETTINGS
    >>> robot = load_robot("ur5")
    >>> rng = np.random.default_rng(0)
    >>> q = robot.sample_configurations(30, rng)
    >>> points = robot.tool_position(q) + [0.5, 0.2, 0.1] + rng.normal(0, 1e-4, (30, 3))
    >>> data = Measurements.from_arrays(q, points)
    >>> row = step_cv_row(robot, data, FAST_SETTINGS, CANDIDATES["frame+tool"], "frame+tool")
    >>> row["name"], row["cv"], bool(0.1 < row["cv_rms_mm"] < 0.4)
    ('frame+tool', 'one-step', True)
"""

from __future__ import annotations

import hashlib
import math
from collections import OrderedDict
from dataclasses import fields, replace
from typing import TYPE_CHECKING, Any

import numpy as np

from study.errors import IdentificationError
from study.kinematics import Robot
from study.models import KinematicModel, WithPrior

from ._calibrate import model_inputs
from ._compliant import calibrate_model
from ._crossval import FAST_SETTINGS
from ._map import MAP_NOISE_M
from ._residual_map import PerFold, fold_map
from ._robust import term_prior_weights
from ._settings import CalibrationSettings
from ._split import fold_indices
from ._stats import error_stats_mm, noise_sigma, parameter_covariance, rms_standard_error
from ._types import ModelFactory

if TYPE_CHECKING:
    from study.measurements import Measurements

#: The ``choose_model`` rule: one-SE on the one-step k-fold CV figure of this module.
STEP_RULE = "one_se_step"
#: A fitted column whose diagonal of A is below this share of the largest is not seen.
UNSEEN = 1e-14
#: Singular values of a fold's scaled normal matrix below this share of the largest are
#: dropped (a combination the fold's rows do not determine: least-norm step).
RCOND = 1e-10
#: Above this many training rows ``study calibrate`` estimates σ_new's τ² from one-step
#: folds (:func:`step_cv_residuals`) unless the report's cross-validation refitted the
#: same folds (then it reads those); at or below it from refitted folds. Fixed on
#: simulated cells where the truth is known (docs/method.md, "σ_new at scale").
STEP_SIGMA_ROWS = 100
#: A floor on a MAP fold's normal-matrix diagonal in its scaling (no division by zero).
TINY_DIAGONAL = 1e-300


#: What :class:`FullFit` keeps of its fit: ``(fitted model, x, columns, prior, n_fitted)``.
FitState = tuple[KinematicModel, np.ndarray, np.ndarray, np.ndarray, int]


def _fit_state(
    robot: Robot, measurements: Measurements, settings: CalibrationSettings, model: KinematicModel
) -> FitState:
    """Fit ``model`` on every row, unweighted: the :data:`FitState` of :class:`FullFit`."""
    # the folds' steps are unweighted: so is x̂ (no stated-σ refit, a second fit)
    unweighted = replace(measurements, position_std_m=None)
    result = calibrate_model(robot, unweighted, replace(settings, holdout=0.0), model)
    fitted = result.model
    x = np.asarray(result.x, dtype=np.float64)
    declared = _map_sigma(fitted) if (result.lm or {}).get("loss") == "map" else None
    if declared is not None:
        columns = np.arange(fitted.n)
        sigma = np.asarray(declared, dtype=np.float64)
        with np.errstate(divide="ignore"):
            precision = np.square(np.float64(MAP_NOISE_M) / sigma)
        prior = np.where(np.isfinite(sigma), precision, 0.0)
    else:  # least squares: the identified columns, with a harmonic's prior where declared
        columns = np.flatnonzero(result.identified)
        noise = (result.lm or {}).get("term_prior_noise_m", MAP_NOISE_M)  # the fit's weights
        weights = term_prior_weights(fitted, noise)
        prior = np.zeros(columns.size) if weights is None else np.square(weights[columns])
    return fitted, x, columns, prior, int(np.sum(result.identified))


def _map_sigma(model: KinematicModel) -> np.ndarray | None:
    """The prior σ a MAP fit of ``model`` used (:class:`study.models.WithPrior`), or None."""
    return model.map_sigma() if isinstance(model, WithPrior) else None


class FullFit:
    """A candidate fitted on every training row, with what each fold's step needs.

    Attributes:
        model: the fitted model (a compliant one's clipped joints in it).
        x: shape (n,), its parameters.
        poses: the model's inputs of every row.
        columns: the fitted parameters' indices.
        jacobian: shape (N, 3, p), d(position)/d(fitted parameters) at ``x``.
        measured: shape (N, 3), the measured points, m.
        residual: shape (N, 3), model minus measured, m.
        prior: shape (p,), Λ's diagonal (0 without a prior).
        n_fitted: the number of parameters fitted.
        state: the fit itself (:data:`FitState`, :func:`_fit_state`'s on these rows).
    """

    def __init__(self, measurements: Measurements, state: FitState):
        self.state = state
        self.model, self.x, self.columns, self.prior, self.n_fitted = self.state
        self.poses = model_inputs(self.model, measurements)
        self.jacobian = self.model.jacobians(self.poses, self.x)[:, :, self.columns]
        self.measured = measurements.positions_m
        self.residual = self.model.positions(self.poses, self.x) - self.measured

    def fold_errors_m(self, fold: np.ndarray, normal: tuple[np.ndarray, np.ndarray]) -> np.ndarray:
        """|error| (m) of the fold's rows predicted by the step from x̂ without them."""
        predicted = self.model.positions(self.poses[fold], self.fold_step(fold, normal))
        return np.linalg.norm(predicted - self.measured[fold], axis=1)

    def fold_step(self, fold: np.ndarray, normal: tuple[np.ndarray, np.ndarray]) -> np.ndarray:
        """x̂ + δ_F: the Gauss-Newton step from x̂ with the fold's rows removed, (n,)."""
        a = normal[0]
        a_train, g_train = self.without(fold, normal)
        # columns scaled to a unit diagonal; one the rows and the prior do not see stays
        diagonal = np.diag(a)
        seen = diagonal > UNSEEN * np.max(diagonal, initial=0.0)
        scale = np.sqrt(diagonal[seen])
        scaled = a_train[np.ix_(seen, seen)] / np.outer(scale, scale)
        solved = np.linalg.lstsq(scaled, g_train[seen] / scale, rcond=RCOND)[0]
        x = self.x.copy()
        x[self.columns[seen]] -= solved / scale
        return x

    def without(
        self, fold: np.ndarray, normal: tuple[np.ndarray, np.ndarray]
    ) -> tuple[np.ndarray, np.ndarray]:
        """The normal equations ``(A, g)`` with the fold's rows removed."""
        a, g = normal
        jf = self.jacobian[fold].reshape(-1, self.columns.size)
        rf = self.residual[fold].ravel()
        return a - jf.T @ jf, g - jf.T @ rf

    def normal_equations(self) -> tuple[np.ndarray, np.ndarray]:
        """A = JᵀJ + Λ and g = Jᵀr + Λx̂ on every row."""
        j = self.jacobian.reshape(-1, self.columns.size)
        a = j.T @ j + np.diag(self.prior)
        g = j.T @ self.residual.ravel() + self.prior * self.x[self.columns]
        return a, g


#: Full fits kept by :func:`full_fit` (their states: no Jacobians), the last of them.
FIT_MEMO_SIZE = 16

_FITS: OrderedDict[tuple[int, int, str, str], tuple[ModelFactory, Robot, FitState]] = OrderedDict()


def rows_digest(measurements: Measurements) -> str:
    """A digest of every field of a ``Measurements`` (arrays by their bytes): the same rows."""
    digest = hashlib.sha256()
    for item in fields(measurements):
        value = getattr(measurements, item.name)
        digest.update(item.name.encode())
        if isinstance(value, np.ndarray):
            digest.update(f"{value.dtype}{value.shape}".encode())
            digest.update(np.ascontiguousarray(value).tobytes())
        else:
            digest.update(repr(value).encode())
    return digest.hexdigest()


def _memo(
    robot: Robot, measurements: Measurements, settings: CalibrationSettings, factory: ModelFactory
) -> tuple[tuple[int, int, str, str], FitState | None]:
    """:func:`full_fit`'s key of these rows, and the fit kept under it (None: not kept)."""
    unweighted = replace(measurements, position_std_m=None)
    key = (id(factory), id(robot), repr(settings), rows_digest(unweighted))
    hit = _FITS.get(key)
    if hit is None or hit[0] is not factory or hit[1] is not robot:
        return key, None
    _FITS.move_to_end(key)
    return key, hit[2]


def kept_fit(
    robot: Robot, measurements: Measurements, settings: CalibrationSettings, factory: ModelFactory
) -> FitState | None:
    """The :func:`full_fit` of ``factory`` on these rows if one was kept and it is the plain fit.

    The kept fit is unweighted: it is the fit of these rows only where they state no σ
    (else a weighted fit differs from it, and None is returned).
    """
    if measurements.position_std_m is not None:
        return None
    return _memo(robot, measurements, settings, factory)[1]


def full_fit(
    robot: Robot,
    measurements: Measurements,
    settings: CalibrationSettings,
    factory: ModelFactory,
    model: KinematicModel | None = None,
) -> FullFit:
    """The :class:`FullFit` of ``factory``'s model on these rows, fitted once per calibration.

    ``--model auto``'s one-step choice fits each candidate once on the training rows;
    σ_new's one-step folds (:func:`step_cv_residuals`) need the chosen one's fit on the
    same rows with the same settings: that fit is kept (the last :data:`FIT_MEMO_SIZE`,
    keyed by the factory and robot objects, the settings and :func:`rows_digest` of the
    unweighted rows) and reused, the Jacobian recomputed.

    Args:
        robot: the robot.
        measurements: the rows.
        settings: the fit's settings.
        factory: ``(robot, measurements) -> model``.
        model: ``factory(robot, measurements)`` if already built (else built on a miss).
    """
    key, hit = _memo(robot, measurements, settings, factory)
    if hit is None:
        built = factory(robot, measurements) if model is None else model
        hit = _fit_state(robot, measurements, settings, built)
        _FITS[key] = (factory, robot, hit)
        if len(_FITS) > FIT_MEMO_SIZE:
            _FITS.popitem(last=False)
    return FullFit(measurements, hit)


def step_cv_errors_mm(fitted: FullFit, n: int, k: int, seed: int, repeats: int) -> np.ndarray:
    """Each row's held-out |error|² (mm²), averaged over ``repeats`` fold assignments."""
    squared = np.zeros(n)
    if fitted.columns.size == 0:
        return np.sum(np.square(fitted.residual), axis=1) * 1e6
    normal = fitted.normal_equations()
    for i in range(repeats):
        for fold in fold_indices(n, k, seed + i):
            squared[fold] += (fitted.fold_errors_m(fold, normal) * 1e3) ** 2
    return squared / repeats


def _failed(row: dict[str, Any], reason: str) -> dict[str, Any]:
    figures = ("cv_rms_mm", "cv_rms_se_mm", "cv_max_mm", "train_rms_mm")
    return row | {"n_fitted": 0, "failed": reason} | dict.fromkeys(figures, math.inf)


def step_cv_row(
    robot: Robot,
    measurements: Measurements,
    settings: CalibrationSettings,
    factory: ModelFactory,
    name: str,
    k: int = 5,
    seed: int = 0,
    repeats: int = 1,
) -> dict[str, Any]:
    """One candidate's line of the choice table from one fit and one-step folds.

    Args:
        robot: the robot.
        measurements: the training rows.
        settings: calibration settings of the one fit (``holdout`` is ignored).
        factory: ``(robot, measurements) -> model``.
        name: the candidate's name.
        k: folds.
        seed: the first fold assignment's seed.
        repeats: fold assignments averaged (seeds ``seed .. seed + repeats - 1``).

    Returns:
        The keys of an exact CV's line (``name``, ``n_parameters``, ``n_fitted``,
        ``cv_rms_mm``, ``cv_rms_se_mm``, ``cv_max_mm``, ``train_rms_mm``, ``failed``:
        then the figures are infinite) and ``cv``: ``"one-step"``.
    """
    model = factory(robot, measurements)
    row: dict[str, Any] = {"name": name, "n_parameters": model.n, "cv": "one-step", "failed": None}
    n = len(measurements)
    if model.n == 0:
        residual = model.positions(model_inputs(model, measurements), np.zeros(0))
        squared = np.sum(np.square(residual - measurements.positions_m), axis=1) * 1e6
        train_rms, fitted_count = float(np.sqrt(np.mean(squared))), 0
    else:
        try:
            fitted = full_fit(robot, measurements, settings, factory, model)
        except IdentificationError as error:
            return _failed(row, str(error))
        squared = step_cv_errors_mm(fitted, n, k, seed, repeats)
        train_rms = error_stats_mm(fitted.residual)["rms_mm"]
        fitted_count = fitted.n_fitted
    if not np.all(np.isfinite(squared)):
        return _failed(row, "a fold's step did not give a finite prediction")
    rms, se = rms_standard_error(squared)
    return row | {
        "n_fitted": fitted_count,
        "cv_rms_mm": rms,
        "cv_rms_se_mm": se,
        "cv_max_mm": float(np.sqrt(np.max(squared))),
        "train_rms_mm": train_rms,
    }


def _fold_covariance(fitted: FullFit, a_train: np.ndarray, train: np.ndarray, inside: np.ndarray):
    """The fold fit's covariance of the fitted columns, as its own fit would state it.

    Least squares: σ_F²·(J_Fᵀ J_F)⁻¹ (:func:`parameter_covariance` of the fold's rows of
    x̂'s Jacobian), σ_F from the fold's training residuals with p dof; a MAP fit:
    σ_F²·A_F⁻¹ (A_F with the prior), dof from the trace of the hat matrix (``_map.py``).
    """
    j = fitted.jacobian[train].reshape(-1, fitted.columns.size)
    r = inside.ravel()
    if not np.any(fitted.prior):
        return parameter_covariance(j, noise_sigma(r, fitted.columns.size))
    scale = np.sqrt(np.clip(np.diag(a_train), TINY_DIAGONAL, None))
    inverse = np.linalg.pinv(a_train / np.outer(scale, scale)) / np.outer(scale, scale)
    dof = r.size - float(np.trace(inverse @ (j.T @ j)))
    noise2 = float(r @ r) / dof if dof > 0 else math.nan
    return inverse * noise2


def step_cv_residuals(
    robot: Robot,
    measurements: Measurements,
    factory: ModelFactory,
    k: int = 5,
    seed: int = 0,
    settings: CalibrationSettings | None = None,
    residual_map: tuple | PerFold | None = None,
) -> dict[str, Any]:
    """:func:`study.calibration.cv_residuals` with each fold's fit one step from one fit.

    The candidate is fitted once on every row (:class:`FullFit`); each fold's fit is the
    Gauss-Newton step from it without the fold's rows (:meth:`FullFit.fold_step`; the fit
    is :func:`full_fit`'s, the choice's own where ``--model auto`` fitted it), its
    covariance that of the fold's rows at x̂ (:func:`_fold_covariance`), its residual map
    fitted to its own training residuals at the step. Cost: one fit, not k.

    Args:
        robot: the robot.
        measurements: the training rows.
        factory: ``(robot, measurements) -> model``.
        k: the number of folds.
        seed: seeds the folds.
        settings: the one fit's settings (default :data:`FAST_SETTINGS`).
        residual_map: the map's fixed hyperparameters, or ``PER_FOLD`` (each fold's
            own, :func:`study.calibration.fold_map`), or None: no map.

    Returns:
        The keys of :func:`~study.calibration.cv_residuals` and ``folds``: ``"one-step"``.
    """
    fitted = full_fit(robot, measurements, settings or FAST_SETTINGS, factory)
    n = len(measurements)
    residual, own = np.zeros((n, 3)), np.zeros((n, 3))
    after, variance = np.zeros((n, 3)), np.zeros((n, 3))
    normal = fitted.normal_equations()
    for fold in fold_indices(n, k, seed):
        train = np.setdiff1d(np.arange(n), fold)
        x = fitted.fold_step(fold, normal)
        residual[fold] = fitted.measured[fold] - fitted.model.positions(fitted.poses[fold], x)
        inside = fitted.measured[train] - fitted.model.positions(fitted.poses[train], x)
        covariance = _fold_covariance(fitted, fitted.without(fold, normal)[0], train, inside)
        jf = fitted.jacobian[fold]  # (F, 3, p)
        own[fold] = np.nan_to_num(np.einsum("fap,pq,faq->fa", jf, covariance, jf))
        if residual_map is not None:  # in the fold fit's base frame, as calibrate keeps it
            q, rotation = measurements.q, fitted.model.measurement_frame_pose(x)[:3, :3]
            mean, variance[fold] = fold_map(q[train], inside, q[fold], residual_map, rotation)
            after[fold] = residual[fold] - mean
    out: dict[str, Any] = {"k": k, "seed": seed, "rows": n, "residual_m": residual}
    out |= {"fold_variance_m2": own, "folds": "one-step"}
    if residual_map is not None:
        out |= {"map_residual_m": after, "map_variance_m2": variance}
    return out
