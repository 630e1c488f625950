"""The leftover variance and the residual map: fitted by ``calibrate``, used by ``predict`` and ``compensate``.

``calibrate`` cross-validates the chosen model on the training rows (5 folds, least
squares), with ``--residual-map`` also a Gaussian-process map of the residual fitted in
each fold, and keeps τ² (:mod:`study.calibration._newmeasure`) in
``new_measurement.json`` and the map in ``residual_map.npz``, in the robot's base frame
(fitted on Rᵀ·r, R the fitted measurement frame's rotation). ``predict`` adds the map's
correction turned into the folder's device frame (R·m, R the folder's own frame: after
``study register`` the new station's) and writes ``sigma_new_mm``; ``compensate`` aims
at the target minus the correction (m, in the base frame the target is in) and reports
σ_new at the pose it commands.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

#: Folds of the cross-validation that estimates τ² (fewer when there are fewer rows).
NEW_MEASUREMENT_FOLDS = 5
#: Above this many training rows the k-fold residuals are left out of the report: held-out
#: rows and the noise estimate say enough, and k more fits would double the run time.
CV_MAX_ROWS = 1000
#: Fixed-point steps of a compensation through the residual map (the map varies slowly).
MAP_STEPS = 3


@dataclass
class Leftover:
    """What ``calibrate`` adds: report sections and the files behind them."""

    sections: dict[str, Any] = field(default_factory=dict)
    tau2_m2: np.ndarray | None = None
    residual_map: Any = None

    def write(self, folder: Path) -> None:
        """Write ``new_measurement.json`` (and ``residual_map.npz``) into ``folder``."""
        from study.export import write_new_measurement, write_residual_map

        if self.tau2_m2 is not None:
            write_new_measurement(
                folder,
                self.tau2_m2,
                self.sections["new_measurement"],
                residual_map=self.residual_map is not None,
            )
        if self.residual_map is not None:
            write_residual_map(folder, self.residual_map)


def add_beyond_geometry(p) -> None:
    """``calibrate``'s ``--residual-map`` and ``--harmonics``."""
    from ._parser import non_negative_int

    p.add_argument(
        "--residual-map",
        action="store_true",
        help="also fit a Gaussian-process map of the residual in joint space (sin/cos of the "
        "joints), kept in residual_map.npz, applied by predict and compensate; its gain is "
        "cross-validated on the training rows",
    )
    p.add_argument(
        "--harmonics",
        type=non_negative_int,
        default=0,
        help="K: fit K harmonics of each joint's own angle (transmission errors, "
        "q_i + sum_k a_ik cos(k q_i) + b_ik sin(k q_i)) with the model (default 0: none)",
    )


def with_harmonics(order: int, wrap):
    """``wrap`` (a model wrapper or None) preceded by K = ``order`` joint harmonics (0: none)."""
    if order == 0:
        return wrap
    from study.models import HarmonicModel

    def harmonic(model):
        model = model if isinstance(model, HarmonicModel) else HarmonicModel(model, order)
        return model if wrap is None else wrap(model)

    return harmonic


def compliant_wrapper(args, robot):
    """With ``--compliance``: a function wrapping a model in a CompliantModel; else None.

    Raises:
        ConfigError: the robot's URDF carries no inertias (checked here, before any fit).
    """
    if not args.compliance:
        return None
    from study.kinematics import GravityModel, model_source
    from study.models import CompliantModel

    from ._parser import payload_com_m

    com = payload_com_m(args, robot)
    GravityModel(robot.model, robot.tool_frame_id, com, f"--compliance: {model_source(robot)}")
    return lambda model: model if isinstance(model, CompliantModel) else CompliantModel(model, com)


def _model_variance(result, train) -> np.ndarray:
    """Σ_aa (N, 3), m², of the full fit at the training rows (zero without a covariance)."""
    from study.calibration import model_inputs, point_covariance

    if result.covariance is None:
        return np.zeros((len(train), 3))
    point = point_covariance(
        result.model, result.x, result.covariance, model_inputs(result.model, train)
    )
    return np.nan_to_num(np.diagonal(point, axis1=1, axis2=2))


@dataclass(frozen=True)
class MapCV:
    """:func:`map_cv`'s map and folds for a model, kept to be used again."""

    fits: Any
    fitted_map: Any
    inside: np.ndarray | None
    cv: dict[str, Any]


def leftover_fit(
    args, robot, measurements, result, factory, name="model", decided=None, done=None
) -> Leftover:
    """Cross-validate the chosen model (and the map) on the training rows: τ², the map.

    Also the report's ``cross_validation`` (``--cv``): where its k is σ_new's, both come
    from one set of fold fits. ``name``: the model's, in the map stage's lines;
    ``decided``: the map stage's ``keep``, ``lines`` and ``chosen``, decided already
    (:mod:`study.cli._mapstage`), or None;
    ``done``: a :class:`MapCV` of this model and these rows computed already, or None.
    """
    from study.calibration import FAST_SETTINGS, fold_fits, kfold_residuals

    train = measurements.subset(result.train_index)
    k = min(NEW_MEASUREMENT_FOLDS, len(train))
    k_report = report_folds(args, len(train))
    fits = None if done is None else done.fits
    if fits is None and k_report is not None and k_report == k:
        fits = fold_fits(robot, train, FAST_SETTINGS, factory, k, args.seed)
    sections: dict[str, Any] = {}
    if k_report is not None:
        sections["cross_validation"] = kfold_residuals(
            robot, train, FAST_SETTINGS, factory, k_report, args.seed, fits
        )
    if k < 2:
        return Leftover(sections)
    leftover = _leftover(
        args, robot, train, result, factory, k, fits, sections, name, decided, done
    )
    if leftover.residual_map is not None and len(result.holdout_index):
        held = measurements.subset(result.holdout_index)
        leftover.sections["residual_map"] |= _holdout_with_map(result, held, leftover.residual_map)
    return leftover


def _holdout_with_map(result, held, fitted_map) -> dict[str, Any]:
    """The held-out rows' residual with the map's correction, as ``predict`` gives it.

    The report's ``residuals.holdout`` is the model's alone (the map is fitted after it).
    """
    from study.calibration import model_inputs

    predicted = result.model.positions(model_inputs(result.model, held), result.x)
    rotation = result.model.measurement_frame_pose(result.x)[:3, :3]
    mean, _ = fitted_map.in_device(held.q[:, : fitted_map.n_joints], rotation)
    norms = np.linalg.norm(held.positions_m - predicted - mean, axis=1) * 1e3
    return {
        "holdout_with_map": {
            "rows": len(held),
            "rms_mm": float(np.sqrt(np.mean(norms**2))),
            "mean_mm": float(np.mean(norms)),
            "max_mm": float(np.max(norms)),
        }
    }


def report_folds(args, rows: int) -> int | None:
    """The k of the report's ``cross_validation`` (``--cv``) on ``rows`` training rows, or None."""
    return min(args.cv, rows) if args.cv > 1 and rows <= CV_MAX_ROWS else None


def staged_map(args) -> bool:
    """Whether ``calibrate`` runs ``--model auto``'s stage 3 (the rule decides on the map)."""
    from study.calibration import STAGED

    return args.model == "auto" and args.model_choice in (None, STAGED) and not args.residual_map


def may_revert(args, choice: dict[str, Any] | None) -> bool:
    """Whether stage 3 may replace the stage-2 choice by the stage-1 choice with its map."""
    stages = (choice or {}).get("stages", [])
    return staged_map(args) and len(stages) == 2 and stages[0] != stages[1]


def map_cv(args, robot, train, result, factory, k, fits, with_map: bool):
    """The map on ``result``'s training residuals (if ``with_map``) and the k-fold residuals.

    Returns:
        ``(fitted_map or None, inside: the residuals in the base frame, cv)``.
    """
    from study.calibration import (
        FAST_SETTINGS,
        STEP_SIGMA_ROWS,
        cv_residuals,
        fit_residual_map,
        model_inputs,
        step_cv_residuals,
    )

    fitted_map, hyper, inside = None, None, None
    if with_map:
        inside = train.positions_m - result.model.positions(
            model_inputs(result.model, train), result.x
        )
        rotation = result.model.measurement_frame_pose(result.x)[:3, :3]  # base in device
        fitted_map = fit_residual_map(
            train.q, inside, args.seed, n_joints=train.q.shape[1], rotation=rotation
        )
        inside = inside @ rotation  # in the base frame, the map's
        hyper = _fold_hyper(fitted_map, len(train))
    if fits is None and len(train) > STEP_SIGMA_ROWS:  # one fit, each fold one step from it
        cv = step_cv_residuals(robot, train, factory, k, args.seed, FAST_SETTINGS, hyper)
    else:
        cv = cv_residuals(robot, train, factory, k, args.seed, FAST_SETTINGS, hyper, fits)
    return fitted_map, inside, cv


def _leftover(
    args, robot, train, result, factory, k, fits, sections, name, decided, done
) -> Leftover:
    """:func:`leftover_fit`'s τ² and map on the training rows ``train`` (k folds)."""
    from study.calibration import cv_summary, leftover_variance

    # auto's staged rule, stage 3: the rule decides on the map
    staged = staged_map(args)
    with_map = args.residual_map or staged
    if done is not None and with_map:
        fitted_map, inside, cv = done.fitted_map, done.inside, done.cv
    else:
        fitted_map, inside, cv = map_cv(args, robot, train, result, factory, k, fits, with_map)
    choice = None
    if staged:
        choice = _map_stage(result, train, inside, fitted_map, cv, name, decided)
        if not choice["keep"]:
            fitted_map, cv = None, _without_map(cv)
    tau2 = leftover_variance(cv, _model_variance(result, train))
    summary = cv_summary(cv)
    sections["new_measurement"] = {
        "leftover_sigma_mm_per_axis": (np.sqrt(tau2) * 1e3).tolist(),
        "cross_validation": summary,
        "rule": "tau^2 per axis: maximum likelihood of the held-out residuals, "
        "r_i ~ N(0, tau^2 + S_i), S_i the fold fit's J C J^T at row i [+ the fold map's variance]",
    }
    if choice is not None:
        sections["residual_map_choice"] = choice
    if fitted_map is not None:
        sections["residual_map"] = fitted_map.describe() | {
            "cv_mean_mm_without": summary["mean_mm"],
            "cv_mean_mm_with": summary["with_map_mean_mm"],
            "cv_gain_mm": summary["mean_mm"] - summary["with_map_mean_mm"],
        }
    return Leftover(sections, tau2, fitted_map)


def _fold_hyper(fitted_map, rows: int):
    """The folds' map hyperparameters: each fold's own up to ``HYPER_ROWS`` training rows.

    Fixed from the map on every training row, the held-out rows took part in choosing
    them: on simulated geometric UR5 cells of 80 rows that made a map look better than
    none (CV RMS 0.0390 → 0.0373 mm) where nested folds show it worse (0.0410). Above
    ``HYPER_ROWS`` rows the hyperparameters are fitted once, on a seeded subsample, and
    reused (five more fits would cost minutes; the leak of 14 numbers fades with the rows).
    """
    from study.calibration import HYPER_ROWS, PER_FOLD

    if rows <= HYPER_ROWS:
        return PER_FOLD
    return (fitted_map.constant, fitted_map.length_scales, fitted_map.noise)


def _map_stage(result, train, inside, fitted_map, cv, name, decided) -> dict[str, Any]:
    """``--model auto``'s stage 3: keep the residual map only if the rule prefers it.

    ``inside``: the training residuals in the base frame, the map's (the rules read sums
    of squares, which the rotation keeps). ``name``: the choice's, for the stage's lines;
    ``decided``: the stage decided over every stage's choice (its ``keep``, ``lines``,
    ``chosen``: :mod:`study.cli._mapstage`), or None.
    """
    from study.calibration import AUTO_RULE, effective_parameters, keep_residual_map
    from study.calibration._auto import map_stage_lines

    p_model = effective_parameters(result)
    choice = keep_residual_map(AUTO_RULE, inside, p_model, fitted_map, train.q, cv)
    if decided is not None:
        return choice | decided
    return choice | {"lines": map_stage_lines(name, p_model, fitted_map, train.q, cv)}


def _without_map(cv: dict[str, Any]) -> dict[str, Any]:
    """A :func:`cv_residuals` result without its map's columns."""
    return {key: value for key, value in cv.items() if not key.startswith("map_")}


def summary_lines(report: dict) -> list[str]:
    """The printed lines of the leftover and the map."""
    lines = []
    new = report.get("new_measurement")
    if new:
        tau = ", ".join(f"{v:.4f}" for v in new["leftover_sigma_mm_per_axis"])
        cv = new["cross_validation"]
        how = " (one-step folds)" if cv.get("folds") == "one-step" else ""
        lines.append(
            f"  new-measurement uncertainty: leftover sigma per axis ({tau}) mm from "
            f"{cv['k']}-fold CV{how} (mean |e| {cv['mean_mm']:.4f} mm)"
        )
    stage = report.get("residual_map_choice")
    if stage:
        verdict = "kept" if stage["keep"] else "not kept"
        lines.append(f"  residual map ({stage['rule']}, --model auto's last stage): {verdict}")
        if len(stage.get("lines", [])) > 2:  # weighed over the stage-1 choice too (_mapstage)
            weighed = ", ".join(
                f"{line['name']} {line['cv_rms_mm']:.4f}" for line in stage["lines"]
            )
            lines.append(f"  map stage, CV RMS mm: {weighed}; chose {stage['chosen']}")
    if report.get("residual_map"):
        mapped = report["residual_map"]
        lines.append(
            f"  residual map ({mapped['rows']} rows): CV mean |e| "
            f"{mapped['cv_mean_mm_without']:.4f} -> {mapped['cv_mean_mm_with']:.4f} mm"
        )
        held = mapped.get("holdout_with_map")
        if held:
            lines.append(
                f"  held-out RMS with the residual map (as study predict gives it): "
                f"{held['rms_mm']:.4f} mm, mean |e| {held['mean_mm']:.4f} mm ({held['rows']} rows; "
                "the held-out RMS above is the model's alone)"
            )
    return lines


def map_correction(folder, model, x, q: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    """The folder's residual map at joint angles q, in its device frame, or None (no map).

    Returns ``(mean (N, 3) m, variance (N, 3) m² per device axis)``. The map is kept in
    the base frame; R (the base in the device frame) is the folder's own fitted frame,
    ``model.measurement_frame_pose(x)``: after ``study register``, the new station's.
    """
    from study.export import load_residual_map

    fitted = load_residual_map(folder)
    if fitted is None:
        return None
    rotation = model.measurement_frame_pose(x)[:3, :3]
    return fitted.in_device(np.atleast_2d(q)[:, : fitted.n_joints], rotation)


def sigma_new(folder, model, x, covariance, q, map_variance) -> np.ndarray | None:
    """σ_new (N,), mm, at poses q (the model's inputs), or None for a folder without τ²."""
    from study.calibration import point_covariance, sigma_new_mm
    from study.export import load_new_measurement

    tau2 = load_new_measurement(folder)
    if tau2 is None or covariance is None:
        return None
    return sigma_new_mm(point_covariance(model, x, covariance, q), tau2, map_variance)


def compensated_with_map(folder, model, x, pose, solve) -> tuple[np.ndarray, np.ndarray | None]:
    """``solve(pose)`` aimed at the target minus the map's correction (in the base frame).

    The map is kept in the base frame, as the target is: its mean m(q) is subtracted as
    it is, whatever station the folder was registered to.

    Returns:
        The joint angles and the map's variance there, per base axis (None: the folder
        has no map). σ_new reads its sum, which no rotation changes.
    """
    from study.export import load_residual_map

    fitted = load_residual_map(folder)
    q = solve(pose)
    if fitted is None:
        return q, None
    variance = None
    for _ in range(MAP_STEPS):
        mean, variance = fitted.predict(np.atleast_2d(q)[:, : fitted.n_joints])
        aimed = pose.copy()
        aimed[:3, 3] = pose[:3, 3] - mean[0]
        q = solve(aimed)
    return q, variance
