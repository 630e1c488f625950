"""Identification: the paper's GA, a least-squares stage, and their honest record.

Methods:
    ``ga``: the paper's method (:mod:`study.calibration._ga`) on the identifiable
    parameters, with the fitness of :mod:`study.calibration._fitness`;
    ``lm``: Levenberg-Marquardt (:mod:`study.calibration._lsq`, the minimiser of
    ``scipy.optimize.least_squares``' cost) with the exact Jacobian, from zero;
    ``ga+lm`` (default): the GA finds the basin, least squares polishes
    (:mod:`study.calibration._robust`).

Only the parameters the data can see are fitted (QR with column pivoting, see
:mod:`study.calibration._identifiability`); the others stay at their prior value (zero)
and are reported as such. Fitting all 24 D-H offsets lets θ5 and a5 drift by degrees
while the fit looks good.
"""

from __future__ import annotations

import math
import re
import time
from collections.abc import Sequence
from dataclasses import replace
from typing import TYPE_CHECKING, TypeGuard

import numpy as np

from study.kinematics import Robot
from study.models import FitModel, KinematicModel, Parameterization, WithPrior

from ._fitness import _fitness_function
from ._ga import GAResult, run_ga
from ._identifiability import (
    IdentifiabilityReport,
    analyse,
    check_identifiable,
    effective_sigma,
    stacked_jacobian,
)
from ._map import MAP_NOISE_M
from ._result import CalibrationResult
from ._robust import StageFit, lm_stage, term_prior_weights
from ._settings import CalibrationSettings
from ._split import Split, split_rows
from ._stats import noise_sigma, residual_table
from ._targets import fit_targets, model_inputs
from ._weights import RowWeighted, model_error_variance, row_weights, weighted_targets

if TYPE_CHECKING:
    from study.measurements import Measurements

    from ._map import PriorModel

#: A re-analysis at the fit may add parameters only while the problem stays this well
#: conditioned: near-parallel joints otherwise "see" D-H d offsets that walk to hundreds
#: of metres (as UR controllers store them).
CONDITION_LIMIT = 1e4
#: With ga+lm, the GA hands over after this many generations without progress.
GA_LM_STALL = 30


def _prepare(
    model: KinematicModel,
    fit_model: KinematicModel,
    q: np.ndarray,
    where: str,
    settings: CalibrationSettings,
) -> tuple[IdentifiabilityReport, np.ndarray]:
    """What the training poses see at zero, and the search sigmas (n,) of the fitted ones."""
    jacobian_at_zero = stacked_jacobian(fit_model, q, np.zeros(model.n))
    report = check_identifiable(fit_model, q, where, jacobian_at_zero)
    prior = model.prior_sigma(
        settings.prior_length_mm * 1e-3, math.radians(settings.prior_angle_deg)
    )
    return report, effective_sigma(jacobian_at_zero, report.identifiable, prior)


#: Parameters whose error can be a large angle: a joint's zero (a motor swapped and
#: re-zeroed wrong) and the tracker frame's rotation. Least squares from nominal cannot
#: leave a wrong half-turn of these (``benchmarks/bench_basin.py``: it fails at 180°), so
#: the GA of ``ga+lm`` searches them over ±π; the others over ±bound prior sigmas.
GLOBAL_ANGLE = re.compile(r"^(d_theta_rad\[\d+\]|joint\d+_rz_rad|frame_r[xyz]_rad)$")


def search_sigma(names: Sequence[str], sigma: np.ndarray, bound: float) -> np.ndarray:
    """The GA's search sigmas (n,): ``sigma``, widened to π/bound on the global angles.

    Args:
        names: the model's parameter names.
        sigma: shape (n,), the prior sigmas of the fitted parameters (SI units).
        bound: the GA's box half-width in sigmas.

    Returns:
        Shape (n,): the box is then ±π on :data:`GLOBAL_ANGLE` parameters.
    """
    wide = np.array([bool(GLOBAL_ANGLE.match(name)) for name in names])
    out = sigma.copy()
    out[wide] = np.maximum(sigma[wide], math.pi / bound)
    return out


def _ga_stage(
    fit_model: FitModel,
    q: np.ndarray,
    targets: np.ndarray,
    settings: CalibrationSettings,
    sigma: np.ndarray,
    index: np.ndarray,
    progress: bool,
) -> tuple[np.ndarray, GAResult]:
    """The GA on a seeded subset of the training poses: ``(x, result)``.

    With ``ga+lm`` it searches the global angles over ±π (:func:`search_sigma`), the
    nominal robot seeded into its first generation; ``ga`` alone is the paper's search,
    ±bound prior sigmas around nominal.
    """
    rng = np.random.default_rng(settings.seed)
    subset = np.sort(rng.choice(len(q), size=min(settings.ga_poses, len(q)), replace=False))
    ga_settings = replace(settings.ga, seed=settings.seed)
    initial = None
    if settings.method == "ga+lm":
        sigma = search_sigma(fit_model.names, sigma, ga_settings.bound)
        initial = np.zeros(len(index))
        if ga_settings.threshold == 0 and settings.fitness == "absolute":
            ga_settings = replace(ga_settings, threshold=settings.basin_mm)
        if ga_settings.stall == 0:
            ga_settings = replace(ga_settings, stall=GA_LM_STALL)
    fitness = _fitness_function(fit_model, q[subset], targets[subset], settings, sigma, index)
    result = run_ga(fitness, len(index), ga_settings, initial=initial, progress=progress)
    x = np.zeros(fit_model.n)
    x[index] = result.best * sigma[index]
    return x, result


def _lm_refined(
    fit_model: FitModel,
    q: np.ndarray,
    targets: np.ndarray,
    x0: np.ndarray,
    report: IdentifiabilityReport,
    sigma: np.ndarray,
    settings: CalibrationSettings,
    rows: np.ndarray,
    prior: np.ndarray | None = None,
) -> tuple[StageFit, IdentifiabilityReport]:
    """The least-squares stage, then again with what the data see at its solution.

    What the data see can depend on where the fit lands (a marker found off axis 6
    makes its rotation visible): analyse again there, and refit if more is seen.
    Parameters are added only if the data then pin them down better than the prior.
    """
    index = report.identifiable
    stage = lm_stage(fit_model, q, targets, x0, index, sigma, settings, rows, prior)
    refined = analyse(stacked_jacobian(fit_model, q, stage.x), fit_model.names)
    if refined.rank > report.rank and refined.condition_number <= CONDITION_LIMIT:
        added = np.setdiff1d(refined.identifiable, index)
        again = lm_stage(
            fit_model, q, targets, stage.x, refined.identifiable, sigma, settings, rows, prior
        )
        if np.all(again.std[added] < sigma[added]):
            record = {
                **(again.record or {}),
                "added_at_fit": [fit_model.names[i] for i in added],
                "trace": (stage.record or {}).get("trace", [])
                + (again.record or {}).get("trace", []),
            }
            return again._replace(record=record), refined
    return stage, report


def _weighted_refit(
    fit_model: FitModel,
    q: np.ndarray,
    targets: np.ndarray,
    fitted: tuple[StageFit, IdentifiabilityReport],
    sigma: np.ndarray,
    settings: CalibrationSettings,
    rows: np.ndarray,
    std_m: np.ndarray,
    prior: np.ndarray | None = None,
) -> tuple[StageFit, IdentifiabilityReport]:
    """The least-squares stage again, rows weighted by their stated σ and the model error.

    ``fitted`` is the unweighted fit, whose noise gives the model-error variance τ² and
    whose solution is the start (:mod:`study.calibration._weights`). Equal weights (every
    row's variance the same) leave the fit as it is.
    """
    stage, report = fitted
    tau2 = model_error_variance(stage.noise, std_m)
    weights = row_weights(std_m, tau2)
    record = {
        "model_error_mm": math.sqrt(tau2) * 1e3,
        "stated_std_median_mm": float(np.median(std_m)) * 1e3,
        "weight_min": float(weights.min()) if weights.size else 1.0,
        "weight_max": float(weights.max()) if weights.size else 1.0,
    }
    if not np.all(weights == 1.0):
        poses = np.column_stack([q, weights])
        stage, report = _lm_refined(
            RowWeighted(fit_model), poses, weighted_targets(targets, weights), stage.x,
            report, sigma, settings, rows, prior,
        )  # fmt: skip
    return stage._replace(record={**(stage.record or {}), "row_weights": record}), report


def _lm_weighted(
    fit_model: FitModel,
    q: np.ndarray,
    targets: np.ndarray,
    x: np.ndarray,
    report: IdentifiabilityReport,
    sigma: np.ndarray,
    settings: CalibrationSettings,
    measurements: Measurements,
    train: np.ndarray,
    prior: np.ndarray | None = None,
) -> tuple[StageFit, IdentifiabilityReport]:
    """:func:`_lm_from`, then with stated σ (``position_std_m``) the weighted refit."""
    rows = measurements.rows[train]
    fitted = _lm_from(fit_model, q, targets, x, report, sigma, settings, rows, prior)
    if measurements.position_std_m is None:
        return fitted
    std_m = measurements.position_std_m[train]
    return _weighted_refit(fit_model, q, targets, fitted, sigma, settings, rows, std_m, prior)


def _lm_with_term_prior(
    model: KinematicModel,
    fit_model: FitModel,
    rows: tuple[np.ndarray, np.ndarray],
    x: np.ndarray,
    report: IdentifiabilityReport,
    sigma: np.ndarray,
    settings: CalibrationSettings,
    measurements: Measurements,
    train: np.ndarray,
) -> tuple[StageFit, IdentifiabilityReport]:
    """:func:`_lm_weighted`; a declared term prior weighed against the fit's own noise.

    A model with a least-squares prior (:class:`study.models.WithTermPrior`: a harmonic's
    amplitudes) is fitted twice: with the prior weighed against :data:`MAP_NOISE_M` (a
    strong prior, so that cancelling amplitudes cannot set the noise), then from there
    against that fit's per-axis noise σ̂ (weights σ̂/σ_j, the Gaussian posterior's at
    noise σ̂: one empirical-Bayes step). ``rows``: the training poses and targets.
    """
    q, targets = rows
    prior = term_prior_weights(model, MAP_NOISE_M)
    args = (sigma, settings, measurements, train)
    stage, seen = _lm_weighted(fit_model, q, targets, x, report, *args, prior)
    if prior is None:
        return stage, seen
    noise = stage.noise if math.isfinite(stage.noise) and stage.noise > 0 else MAP_NOISE_M
    prior = term_prior_weights(model, noise)
    stage, seen = _lm_weighted(fit_model, q, targets, stage.x, report, *args, prior)
    return stage._replace(record={**(stage.record or {}), "term_prior_noise_m": noise}), seen


def _lm_from(
    fit_model: FitModel,
    q: np.ndarray,
    targets: np.ndarray,
    x: np.ndarray,
    report: IdentifiabilityReport,
    sigma: np.ndarray,
    settings: CalibrationSettings,
    rows: np.ndarray,
    prior: np.ndarray | None = None,
) -> tuple[StageFit, IdentifiabilityReport]:
    """Least squares from the GA's best ``x``; for ``ga+lm`` also from nominal, the lower wins.

    Starting from nominal as well costs one more least-squares stage and makes ``ga+lm``
    never worse than ``lm``: the GA's start is kept only if its fit ends with the lower
    residual noise.
    """
    stage = _lm_refined(fit_model, q, targets, x, report, sigma, settings, rows, prior)
    start = "the GA's best" if np.any(x) else "nominal"
    if settings.method == "ga+lm" and np.any(x):
        zero = np.zeros(x.size)
        plain = _lm_refined(fit_model, q, targets, zero, report, sigma, settings, rows, prior)
        if plain[0].noise < stage[0].noise:
            stage, start = plain, "nominal (it ended lower than from the GA's best)"
    fit = stage[0]
    return fit._replace(record={**(fit.record or {}), "start": start}), stage[1]


def _result(
    model: KinematicModel,
    measurements: Measurements,
    poses: np.ndarray,
    settings: CalibrationSettings,
    report: IdentifiabilityReport,
    stage: StageFit,
    ga_result: GAResult | None,
    split: tuple[np.ndarray, np.ndarray],
    timing: dict[str, float],
) -> CalibrationResult:
    """The record of a fit, with its error statistics on the training and holdout rows."""
    train, holdout = split
    splits = {"train": train, "holdout": holdout}
    residuals = residual_table(model, poses, measurements.positions_m, stage.x, splits)
    identified = np.zeros(model.n, bool)
    identified[report.identifiable] = True
    return CalibrationResult(
        model,
        stage.x,
        stage.std,
        identified,
        report,
        residuals,
        stage.noise * 1e3,
        stage.outliers,
        ga_result,
        stage.record,
        train,
        holdout,
        settings,
        timing,
        stage.covariance,
    )


def _has_prior(model: KinematicModel) -> TypeGuard[PriorModel]:
    """Whether ``model`` declares a prior (:class:`study.models.WithPrior`) and has one."""
    return isinstance(model, WithPrior) and model.map_sigma() is not None


def calibrate(
    robot: Robot,
    measurements: Measurements,
    settings: CalibrationSettings = CalibrationSettings(),  # noqa: B008 (frozen)
    model: KinematicModel | None = None,
    progress: bool = True,
    split: Split | None = None,
) -> CalibrationResult:
    """Identify the robot's kinematics from measured tool positions.

    Args:
        robot: a :class:`study.kinematics.Robot`.
        measurements: a :class:`study.measurements.Measurements` (positions in the base frame).
            With ``position_std_m``, the least-squares stage is redone with row weights
            from those σ and the model error (:mod:`study.calibration._weights`).
        settings: :class:`CalibrationSettings`.
        model: a :class:`study.models.KinematicModel` (default: ``dh``; :func:`build_model`).
        progress: show progress bars.
        split: ``(training, held-out)`` rows as :func:`split_rows` draws them (else drawn here).

    Returns: a :class:`CalibrationResult`.
    """
    model = model or Parameterization(robot, "dh")
    train, holdout = split or split_rows(len(measurements.q), settings.holdout, settings.seed)
    if _has_prior(model):  # a prior: the MAP fit
        from ._map import map_stage

        poses = model_inputs(model, measurements)  # with a payload or drift column
        clock = time.perf_counter()
        stage, report = map_stage(model, poses[train], measurements.positions_m[train])
        report = replace(report, identifiable=np.arange(model.n))
        timing = {"map_s": time.perf_counter() - clock}
        split = (train, holdout)
        return _result(model, measurements, poses, settings, report, stage, None, split, timing)
    fit_model, targets = fit_targets(model, measurements, settings)
    poses = model_inputs(model, measurements)
    q, targets = poses[train], targets[train]
    clock = time.perf_counter()
    report, sigma = _prepare(model, fit_model, q, str(measurements.source), settings)
    timing = {"identifiability_s": time.perf_counter() - clock}
    x, ga_result = np.zeros(model.n), None
    if "ga" in settings.method:
        clock = time.perf_counter()
        x, ga_result = _ga_stage(
            fit_model, q, targets, settings, sigma, report.identifiable, progress
        )
        timing["ga_s"] = time.perf_counter() - clock
    if "lm" in settings.method:
        clock = time.perf_counter()
        stage, report = _lm_with_term_prior(
            model, fit_model, (q, targets), x, report, sigma, settings, measurements, train
        )
        timing["lm_s"] = time.perf_counter() - clock
    else:
        residual = (model.positions(q, x) - measurements.positions_m[train]).ravel()
        noise = noise_sigma(residual, len(report.identifiable))
        stage = StageFit(x, np.full(model.n, np.nan), [], noise, None)
    return _result(
        model, measurements, poses, settings, report, stage, ga_result, (train, holdout), timing
    )
