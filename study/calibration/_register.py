"""Re-registering a moved measuring device: the arm of a calibration kept, the frame refitted.

A calibration's arm parameters describe the robot; its measurement frame (the base in the
device's frame) describes where the tracker stood. After the tracker is moved, the arm
still holds: :func:`register` keeps every arm parameter exactly and refits the frame
alone (6 parameters), and with ``tool_point="unknown"`` the marker too (3 more: a marker
put back on the flange). The fit starts from a Kabsch alignment of the points the
calibration predicts (in the base frame) to the measured ones
(:func:`study.models.kabsch`) and finishes by least squares (:func:`least_squares`,
linear loss).

The registered model is the calibration's own (same kind, subset and compliance) with an
unknown measurement frame (and tool point): what ``parameters.json`` stores, so that
``study predict`` and ``study compensate`` take it as any calibration.

With a residual map (base frame, :mod:`._residual_map`) the measured point is
R·(p(q) + m(q)) + t, the map's mean m(q) added before the frame (``correction``): the
frame does not absorb what the map corrects (``predict`` adds it). The map's turn with
the frame, R'(u)·m, is left out of the Jacobian (|m| over the reach, below 1e-3 of the
frame's columns); the residual is exact.

Covariance, to first order: the arm's estimate â (covariance Σ_a, the calibration's) is
held; the frame f̂ fitted with â held absorbs â's error, δf = A·δa + ε, with
A = −J_f⁺·J_a and ε the noise part σ²·(J_fᵀJ_f)⁻¹. So the new covariance is
[[Σ_a, Σ_a·Aᵀ], [A·Σ_a, A·Σ_a·Aᵀ + σ²·(J_fᵀJ_f)⁻¹]]: the arm's block kept as it was, the
frame's own added, and their correlation (a point predicted with the new frame is
uncertain by what the arm is *and* what the registration could not fix).

How far the station moved: :func:`study.calibration.station_move` (``_station.py``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from study.errors import IdentificationError
from study.models import KinematicModel, kabsch, model_from_description

from ._calibrate import CONDITION_LIMIT, model_inputs
from ._identifiability import IdentifiabilityReport, analyse
from ._lsq import LeastSquaresResult, least_squares
from ._result import CalibrationResult
from ._settings import CalibrationSettings
from ._split import split_rows
from ._station import station_move
from ._stats import error_stats_mm, noise_sigma, parameter_covariance

if TYPE_CHECKING:
    from study.measurements import Measurements

#: The fewest rows a registration fits: 4 for the frame (12 coordinates for 6 parameters),
#: 6 with the marker (18 for 9): twice the parameters in coordinates, so that the
#: residual still says something about the fit.
MIN_ROWS = {"known": 4, "unknown": 6}
#: The measured points' second-largest spread below this fraction of the largest (a line).
MIN_SPREAD = 1e-6


@dataclass(frozen=True)
class Registration:
    """A re-registration and its figures.

    Attributes:
        result: the registered calibration as a :class:`CalibrationResult` (the model
            with an unknown frame, all its parameters, their covariance), what the
            calibration folder's files are written from.
        refitted: the names of the parameters fitted (frame, and marker).
        before: (4, 4) the calibration's base-in-device frame (identity for a known frame).
        after: (4, 4) the new one.
        move: :func:`station_move` of ``before`` and ``after``.
        marker_m: ``(before, after)`` the marker parameters (3,) m, or None (not refitted).
        conditioning: the :class:`IdentifiabilityReport` of the refitted parameters.
    """

    result: CalibrationResult
    refitted: tuple[str, ...]
    before: np.ndarray
    after: np.ndarray
    move: dict[str, Any]
    marker_m: tuple[np.ndarray, np.ndarray] | None
    conditioning: IdentifiabilityReport


def refitted_names(names: tuple[str, ...], tool_point: str) -> list[str]:
    """The frame's parameters, and with ``tool_point`` unknown the marker's (``tool_*_m``)."""
    marker = tool_point == "unknown"
    return [
        n
        for n in names
        if n.startswith("frame_") or (marker and n.startswith("tool_") and n.endswith("_m"))
    ]


def registration_model(model: KinematicModel, start: np.ndarray, tool_point: str) -> KinematicModel:
    """The calibration's model with an unknown frame (starting at ``start``) and tool point.

    Same kind, subset (its free parameters, plus the frame's and the marker's) and
    compliance as ``model``; ``tool_point`` ``"known"`` keeps the model's own.
    """
    described = dict(model.describe())
    described["measurement_frame"] = "unknown"
    if tool_point == "unknown":
        described["tool_point"] = "unknown"
    if "free_parameters" in described:
        plain = {k: v for k, v in described.items() if k not in ("free_parameters", "compliance")}
        full = model_from_description(model.robot, plain, start)
        kept = set(described["free_parameters"]) | set(refitted_names(full.names, tool_point))
        described["free_parameters"] = [n for n in full.names if n in kept]
    return model_from_description(model.robot, described, start)


def _check_rows(measurements: Measurements, tool_point: str) -> None:
    """Refuse too few rows, or measured points that coincide or lie on one line."""
    where, n = measurements.source, len(measurements)
    needed = MIN_ROWS[tool_point]
    if n < needed:
        what = (
            "the frame and the marker (9 parameters) need"
            if tool_point == "unknown"
            else "the frame (6 parameters) needs"
        )
        raise IdentificationError(
            f"{where}: {n} rows to re-register; {what} at least {needed} rows"
        )
    points = measurements.positions_m
    distinct = len(np.unique(np.round(points, 12), axis=0))
    spread = np.linalg.svd(points - points.mean(axis=0), compute_uv=False)
    if distinct < 3 or spread[1] <= MIN_SPREAD * spread[0]:
        if distinct < 3:
            shape = "are all one point" if distinct == 1 else f"are only {distinct} distinct points"
        else:
            values = ", ".join(f"{v * 1e3:.3g}" for v in spread)
            shape = f"lie on one line (spread {values} mm)"
        raise IdentificationError(
            f"{where}: the {n} measured points {shape}; a frame needs at least 3 points not on "
            "one line: measure rows spread in space"
        )


def _check_conditioning(
    jacobian: np.ndarray, names: list[str], where: str, n: int
) -> IdentifiabilityReport:
    """The refitted parameters' identifiability at the start; refuse what the rows do not fix."""
    report = analyse(jacobian, names)
    what = "frame and marker" if len(names) > 6 else "frame"
    if report.rank < len(names):
        raise IdentificationError(
            f"{where}: the {n} rows do not fix the {what}: the frame-only Jacobian has rank "
            f"{report.rank} of {len(names)}; unseen: {'; '.join(report.describe_null())}; "
            "measure more varied postures"
        )
    if report.condition_number > CONDITION_LIMIT:
        raise IdentificationError(
            f"{where}: the {n} rows hardly fix the {what}: the frame-only Jacobian's condition "
            f"number is {report.condition_number:.3g} (above {CONDITION_LIMIT:g} is refused); "
            "measure more varied postures"
        )
    return report


def _start(
    model: KinematicModel,
    x: np.ndarray,
    measurements: Measurements,
    tool_point: str,
    correction: np.ndarray,
) -> tuple[KinematicModel, np.ndarray, np.ndarray, IdentificationError | None]:
    """The registration model and its start: the Kabsch frame, the arm as calibrated.

    ``correction``: (N, 3) the residual map's mean at the rows, base frame, m (zeros: none).
    """
    predicted = model.positions(model_inputs(model, measurements), x)[:, :3]
    in_base = np.linalg.inv(model.measurement_frame_pose(x))
    base_points = predicted @ in_base[:3, :3].T + in_base[:3, 3] + correction
    try:
        start, failed = kabsch(base_points, measurements.positions_m), None
    except IdentificationError as error:  # said after the Jacobian's rank, which says more
        start, failed = np.eye(4), IdentificationError(f"{measurements.source}: {error}")
    new = registration_model(model, start, tool_point)
    refit = refitted_names(new.names, tool_point)
    values = dict(zip(model.names, np.asarray(x, float), strict=True))
    x0 = np.array(
        [0.0 if name.startswith("frame_") else values.get(name, 0.0) for name in new.names]
    )
    return new, x0, np.array([new.names.index(name) for name in refit], dtype=int), failed


def _fit(
    new: KinematicModel,
    x0: np.ndarray,
    index: np.ndarray,
    measurements: Measurements,
    failed: IdentificationError | None,
    correction: np.ndarray,
) -> tuple[np.ndarray, LeastSquaresResult, np.ndarray, IdentifiabilityReport]:
    """Least squares of the refitted parameters, the rest held: ``(x, lsq, J, conditioning)``.

    Refuses rows that do not fix them (:func:`_check_conditioning`), then a failed Kabsch
    start (``failed``, an error or None). ``correction`` as for :func:`_start`.
    """
    at = new.at(model_inputs(new, measurements))
    target = measurements.positions_m

    def full(u: np.ndarray) -> np.ndarray:
        x = x0.copy()
        x[index] = u
        return x

    def residual(u: np.ndarray) -> np.ndarray:
        return (at.positions(full(u))[:, :3] - target).ravel() + _turned(new, full(u), correction)

    def jacobian(u: np.ndarray) -> np.ndarray:
        return at.jacobians(full(u))[:, :3, :].reshape(-1, new.n)

    settings = CalibrationSettings()
    prior = new.prior_sigma(settings.prior_length_mm * 1e-3, math.radians(settings.prior_angle_deg))
    where = str(measurements.source)
    first = jacobian(x0[index])
    conditioning = _check_conditioning(
        first[:, index], [new.names[i] for i in index], where, len(measurements)
    )
    if failed is not None:
        raise failed
    lsq = least_squares(residual, lambda u: jacobian(u)[:, index], x0[index], x_scale=prior[index])
    x = full(lsq.x)
    return x, lsq, jacobian(lsq.x), conditioning


def _turned(model: KinematicModel, x: np.ndarray, correction: np.ndarray) -> np.ndarray:
    """The base-frame ``correction`` (N, 3) in the device frame of x, R·m, flattened."""
    return (correction @ model.measurement_frame_pose(x)[:3, :3].T).ravel()


def _covariance(
    old: KinematicModel,
    covariance: np.ndarray | None,
    new: KinematicModel,
    index: np.ndarray,
    jacobian: np.ndarray,
    sigma: float,
) -> np.ndarray | None:
    """The new model's covariance: the arm's block kept, the frame's own added (module doc)."""
    if covariance is None:
        return None
    refit = set(index.tolist())
    kept = np.array([i for i, n in enumerate(new.names) if i not in refit and n in old.names], int)
    kept_old = np.array([old.names.index(new.names[i]) for i in kept], dtype=int)
    arm = np.asarray(covariance, float)[np.ix_(kept_old, kept_old)]
    j_f, j_a = jacobian[:, index], jacobian[:, kept]
    a = -np.linalg.lstsq(j_f, j_a, rcond=None)[0]
    out = np.zeros((new.n, new.n))
    out[np.ix_(kept, kept)] = arm
    out[np.ix_(index, kept)] = a @ arm
    out[np.ix_(kept, index)] = (a @ arm).T
    out[np.ix_(index, index)] = parameter_covariance(j_f, sigma) + a @ arm @ a.T
    return out


def _residuals(
    new: KinematicModel,
    x_start: np.ndarray,
    x: np.ndarray,
    measurements: Measurements,
    rows: tuple[np.ndarray, np.ndarray],
    correction: np.ndarray,
) -> dict[str, dict[str, Any]]:
    """Before (the Kabsch start) and after the fit, on the fitted and the held-out rows.

    ``rows``: (fitted, held-out) indices; ``correction``: (N, 3) the map's, every row.
    """
    train, holdout = rows
    inputs = model_inputs(new, measurements)
    errors = {
        label: new.positions(inputs, values)[:, :3]
        + _turned(new, values, correction).reshape(-1, 3)
        - measurements.positions_m
        for label, values in (("before", x_start), ("after", x))
    }
    return {
        name: {label: error_stats_mm(e[rows]) for label, e in errors.items()}
        for name, rows in (("train", train), ("holdout", holdout))
    }


def _result(
    new: KinematicModel,
    xs: tuple[np.ndarray, np.ndarray],
    index: np.ndarray,
    cov: np.ndarray | None,
    identified: dict[str, bool] | None,
    conditioning: IdentifiabilityReport,
    lsq: LeastSquaresResult,
    residuals: dict[str, dict[str, Any]],
    rows: tuple[np.ndarray, np.ndarray],
    settings: CalibrationSettings,
) -> CalibrationResult:
    """The registered calibration as a :class:`CalibrationResult` (the files' source).

    ``xs`` is (start, fitted x); ``residuals`` :func:`_residuals`'; ``rows`` (fitted,
    held-out) indices; ``settings`` the registration's (linear least squares, the holdout
    and seed).
    """
    x0, x_new = xs
    flags = identified or {}
    refit = set(index.tolist())
    return CalibrationResult(
        model=new,
        x=x_new,
        std=np.full(new.n, np.nan) if cov is None else np.sqrt(np.clip(np.diag(cov), 0, None)),
        identified=np.array(
            [i in refit or flags.get(n, True) for i, n in enumerate(new.names)], dtype=bool
        ),
        identifiability=conditioning,
        residuals=residuals,
        noise_mm=noise_sigma(lsq.fun, index.size) * 1e3,
        outlier_rows=[],
        ga=None,
        lm={"nfev": lsq.nfev, "status": lsq.status, "message": lsq.message, "loss": "linear"},
        train_index=rows[0],
        holdout_index=rows[1],
        settings=settings,
        covariance=cov,
    )


def register(
    model: KinematicModel,
    x: np.ndarray,
    measurements: Measurements,
    tool_point: str = "known",
    covariance: np.ndarray | None = None,
    identified: dict[str, bool] | None = None,
    holdout: float = 0.0,
    seed: int = 0,
    correction: np.ndarray | None = None,
) -> Registration:
    """Refit a calibration's measurement frame (and marker) to rows of a moved device.

    Args:
        model: the calibrated model (``study.export.load_calibration``).
        x: shape (model.n,), its parameters.
        measurements: rows measured from the moved device (its frame).
        tool_point: ``"known"`` (the calibration's marker kept) or ``"unknown"`` (refitted).
        covariance: the calibration's covariance (model.n, model.n), or None.
        identified: the calibration's identified flag by parameter name (default: all).
        holdout: fraction of the rows held out for judging, in [0, 1).
        seed: seeds the holdout split.
        correction: (N, 3) the calibration's residual map's mean at the rows, in the
            base frame, m (the map is registered with the arm: module docstring), or
            None: no map.

    Returns:
        The :class:`Registration`.

    Raises:
        IdentificationError: too few fitted rows, measured points that coincide or lie on
            a line, or rows that do not fix the frame (and marker), naming the file.
    """
    train, held = split_rows(len(measurements), holdout, seed)
    fitted = measurements.subset(train)
    _check_rows(fitted, tool_point)
    offsets = np.zeros((len(measurements), 3)) if correction is None else correction
    new, x0, index, failed = _start(model, x, fitted, tool_point, offsets[train])
    x_new, lsq, jacobian, conditioning = _fit(new, x0, index, fitted, failed, offsets[train])
    sigma = noise_sigma(lsq.fun, index.size)
    cov = _covariance(model, covariance, new, index, jacobian, sigma)
    rows = (train, held)
    settings = CalibrationSettings(method="lm", loss="linear", holdout=holdout, seed=seed)
    residuals = _residuals(new, x0, x_new, measurements, rows, offsets)
    result = _result(
        new, (x0, x_new), index, cov, identified, conditioning, lsq, residuals, rows, settings
    )
    before, after = model.measurement_frame_pose(x), new.measurement_frame_pose(x_new)
    marker = [i for i in index if not new.names[i].startswith("frame_")]
    return Registration(
        result=result,
        refitted=tuple(new.names[i] for i in index),
        before=before,
        after=after,
        move=station_move(before, after),
        marker_m=(x0[marker], x_new[marker]) if marker else None,
        conditioning=conditioning,
    )
