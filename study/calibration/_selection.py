"""Choosing how much of the kinematics a data set can carry, by cross-validation.

:func:`choose_model` runs :func:`study.calibration.repeated_kfold` for several candidate
parameterizations on the training rows only and keeps the best (by default the
simplest one within one standard error of the lowest CV RMS), so that the held-out rows
of a final check (:func:`holdout_check`) stay unseen. :func:`study.calibration.model_for`
(:mod:`study.calibration._choice`) is what ``study calibrate --model`` fits. The standard candidates
(:data:`study.models.CANDIDATES`):

``nominal``: the nominal arm and tool, the frame by Kabsch alignment (nothing fitted);
``frame+tool``: the measurement frame and the measured point, the arm held at nominal;
``theta+frame+tool``: plus the six joint zero offsets Δθ (those the data can see);
``dh+frame+tool``: plus every identifiable modified-D-H offset;
``complete+frame+tool``: the complete model (a 6-D error on every link), identifiable part.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import TYPE_CHECKING, Any

import numpy as np

from study.errors import IdentificationError
from study.kinematics import Robot
from study.models import CANDIDATES, KinematicModel

from ._calibrate import model_inputs
from ._crossval import FAST_SETTINGS, fit, fitted_rms_mm, repeated_kfold
from ._fastcv import STEP_RULE, kept_fit, step_cv_row
from ._information import AICC_SUPPORT, information_row
from ._settings import CalibrationSettings
from ._split import split_rows
from ._stats import error_stats_mm, noise_sigma
from ._types import ModelFactory

if TYPE_CHECKING:
    from study.measurements import Measurements

#: The selection rules: by k-fold CV, the simplest candidate within one standard error of
#: the best (the default) or the best; from one fit per candidate on all the rows
#: (:mod:`study.calibration._information`), the simplest within 2 of the lowest AICc
#: or within one standard error of the lowest GCV.
RULES = ("one_se", "min", "aicc", "gcv", STEP_RULE)
#: The rules judged by one fit per candidate on all the rows, no folds.
ONE_FIT_RULES = ("aicc", "gcv")

Candidates = dict[str, ModelFactory] | Iterable[str] | None


def _select(table: list[dict[str, Any]], rule: str) -> dict[str, Any]:
    key = {"gcv": "gcv_rms_mm", "aicc": "aicc"}.get(rule, "cv_rms_mm")
    feasible = [row for row in table if math.isfinite(row[key])]
    if not feasible:
        raise IdentificationError(
            "model choice: no candidate could be fitted on every fold; measure more poses"
        )
    best = min(feasible, key=lambda row: row[key])
    if rule == "min":
        return best
    limit = best[key] + (AICC_SUPPORT if rule == "aicc" else best[key.replace("_mm", "_se_mm")])
    within = [row for row in feasible if row[key] <= limit]
    # one_se_step: on a tie of fitted parameters (a compliance clipped to 0), the smaller model
    if rule == STEP_RULE:
        return min(within, key=lambda row: (row["n_fitted"], row["n_parameters"], row[key]))
    return min(within, key=lambda row: (row["n_fitted"], row[key]))


def _factories(candidates: Candidates) -> dict[str, ModelFactory]:
    """Candidate names and factories: a dict as given, else names of CANDIDATES (None: all)."""
    if candidates is None:
        return dict(CANDIDATES)
    if isinstance(candidates, dict):
        return candidates
    unknown = [name for name in candidates if name not in CANDIDATES]
    if unknown:
        raise IdentificationError(
            f"model candidates {unknown}: expected names among {', '.join(CANDIDATES)}"
        )
    return {name: CANDIDATES[name] for name in candidates}


def _table_row(name: str, cv: dict[str, Any]) -> dict[str, Any]:
    """One candidate's line of the choice table, from its :func:`repeated_kfold` result."""
    fitted = [n for run in cv["runs"] for n in run["n_fitted"]]
    train = [t for run in cv["runs"] for t in run["fold_train_rms_mm"]]
    return {
        "name": name,
        "n_parameters": cv["runs"][0]["n_parameters"],
        "n_fitted": int(np.median(fitted)) if fitted else 0,
        "cv_rms_mm": cv["rms_mm"],
        "cv_rms_se_mm": cv["rms_se_mm"],
        "cv_max_mm": cv["max_mm"],
        "train_rms_mm": float(np.mean(train)) if train and not cv["failed"] else math.inf,
        "failed": cv["failed"],
    }


def _choice_table(
    robot: Robot,
    measurements: Measurements,
    factories: dict[str, ModelFactory],
    settings: CalibrationSettings,
    rule: str,
    folds: tuple[int, int, int],
) -> list[dict[str, Any]]:
    """One row per candidate: one fit on all the rows (AICc, GCV) or repeated k-fold CV (k, seed, repeats)."""
    if rule in ONE_FIT_RULES:
        return [
            information_row(robot, measurements, settings, f, name) for name, f in factories.items()
        ]
    if rule == STEP_RULE:  # one-SE on one-step folds from one fit (study.calibration._fastcv)
        return [
            step_cv_row(robot, measurements, settings, f, name, *folds)
            for name, f in factories.items()
        ]
    return [
        _table_row(name, repeated_kfold(robot, measurements, settings, f, *folds))
        for name, f in factories.items()
    ]


def choose_model(
    robot: Robot,
    measurements: Measurements,
    candidates: Candidates = None,
    settings: CalibrationSettings = FAST_SETTINGS,
    k: int = 5,
    seed: int = 0,
    rule: str = "one_se",
    repeats: int = 1,
) -> dict[str, Any]:
    """Compare candidate parameterizations by k-fold CV on ``measurements`` and pick one.

    Give it the training rows only: the rows of a final check must stay unseen.

    Args:
        robot: a :class:`study.kinematics.Robot`.
        measurements: the training rows (:class:`study.measurements.Measurements`).
        candidates: a dict name -> ``model_factory(robot, measurements)``, or a list of
            names of :data:`study.models.CANDIDATES` (default: all of them).
        settings: calibration settings of every fit.
        k: folds (``len(measurements)``: leave-one-out).
        seed: the fold assignment.
        rule: ``"one_se"`` (default): the candidate with the fewest fitted parameters
            whose CV RMS is within one standard error of the lowest; ``"min"``: the lowest;
            ``"aicc"``: the fewest fitted parameters within 2 of the lowest AICc;
            ``"gcv"``: the one-SE rule on the generalised cross-validation estimate
            (these two: one fit per candidate on all the rows; ``k``, ``repeats`` unused).
        repeats: fold assignments averaged (:func:`study.calibration.repeated_kfold`).

    Returns:
        A dict: ``chosen`` (name), ``factory`` (its model factory), ``model`` and ``x``
        (the chosen model calibrated on all of ``measurements``), ``train_rms_mm``,
        ``noise_mm_per_axis`` (dof-corrected, from the chosen fit's residuals), ``rule``,
        ``k``, ``seed``, ``repeats``, and ``table``: one dict per candidate with ``name``,
        ``n_parameters`` (in the model), ``n_fitted`` (identifiable, fitted, median over
        folds), ``cv_rms_mm``, ``cv_rms_se_mm``, ``cv_max_mm``, ``train_rms_mm`` (mean
        over folds) and ``failed`` (with ``rule="aicc"`` or ``"gcv"``: the rows of
        :func:`study.calibration.information_row`).
    """
    if rule not in RULES:
        raise IdentificationError(f"model choice rule {rule!r}: expected one of {', '.join(RULES)}")
    factories = _factories(candidates)
    table = _choice_table(robot, measurements, factories, settings, rule, (k, seed, repeats))
    chosen = _select(table, rule)
    factory = factories[chosen["name"]]
    return {
        "chosen": chosen["name"],
        "factory": factory,
        **_chosen_fit(robot, measurements, settings, factory, chosen),
        "rule": rule,
        "k": k,
        "seed": seed,
        "repeats": repeats,
        "table": table,
    }


def _chosen_fit(
    robot: Robot,
    measurements: Measurements,
    settings: CalibrationSettings,
    factory: ModelFactory,
    row: dict[str, Any],
) -> dict[str, Any]:
    """The chosen candidate fitted on every row: its model, x and figures.

    Under the one-step rule the choice has fitted it on these rows already (unweighted,
    the same fit where the rows state no σ): that fit is read, not repeated.
    """
    kept = kept_fit(robot, measurements, settings, factory)
    if kept is None:
        model = factory(robot, measurements)
        x, fitted, train_rms = fit(robot, measurements, settings, model)
    else:
        model, x, _, _, fitted = kept
        train_rms = fitted_rms_mm(model, x, measurements)
    p = row.get("effective_parameters", fitted)  # a MAP fit's, from the choice table
    return {
        "model": model,
        "x": x,
        "n_fitted": fitted,
        "train_rms_mm": train_rms,
        "noise_mm_per_axis": noise_per_axis_mm(model, x, measurements, p),
    }


def choice_summary(choice: dict[str, Any]) -> dict[str, Any]:
    """The JSON-ready part of a :func:`choose_model` result (no model objects), for ``report.json``.

    Args:
        choice: a :func:`choose_model` result.

    Returns:
        The result without ``factory``, ``model``, ``x`` and the staged rule's
        ``first_fit``, and with ``parameters``: name -> fitted value.
    """
    dropped = ("factory", "model", "x", "first_fit")
    out = {key: value for key, value in choice.items() if key not in dropped}
    out["parameters"] = dict(
        zip(choice["model"].names, (float(v) for v in choice["x"]), strict=True)
    )
    return out


def noise_per_axis_mm(
    model: KinematicModel, x: np.ndarray, measurements: Measurements, n_fitted: float
) -> float:
    """The per-axis noise sigma from a fit's residuals, dof-corrected: sqrt(RSS / (3N - p)), mm.

    Args:
        model: the parameterization.
        x: shape (n,), its fitted parameters.
        measurements: the rows it was fitted on.
        n_fitted: p, the number of parameters fitted (a MAP fit's effective number).

    Returns:
        σ per axis, mm.
    """
    poses = model_inputs(model, measurements)
    residual = (model.positions(poses, x) - measurements.positions_m).ravel()
    return noise_sigma(residual, n_fitted) * 1e3


def _holdout_row(
    robot: Robot,
    training: Measurements,
    factory: ModelFactory,
    held: Measurements,
    settings: CalibrationSettings,
) -> dict[str, Any]:
    """One candidate fitted on the training rows and judged on the held-out rows.

    Judged at the poses the model takes (:func:`study.calibration.model_inputs`: a
    compliant model's payloads, a drift model's column), not the bare joint angles.
    """
    model = factory(robot, training)
    try:
        x, fitted, train_rms = fit(robot, training, settings, model)
    except IdentificationError as error:
        return {"failed": str(error)}
    predicted = model.positions(model_inputs(model, held), x)
    held_rms = error_stats_mm(predicted - held.positions_m)["rms_mm"]
    return {"train_rms_mm": train_rms, "holdout_rms_mm": held_rms, "n_fitted": fitted}


def holdout_check(
    robot: Robot,
    measurements: Measurements,
    seed: int,
    holdout: float = 7 / 23,
    candidates: Candidates = None,
    settings: CalibrationSettings = FAST_SETTINGS,
    k: int = 5,
    rule: str = "one_se",
    repeats: int = 1,
) -> dict[str, Any]:
    """Choose a model by CV on a seeded training split, then judge it on the held-out rows.

    The split is :func:`study.calibration.split_rows(len(measurements), holdout, seed)`;
    the CV folds use the same seed. Every candidate is also fitted on the training rows
    and judged on the held-out ones, for comparison (not used by the choice).

    Args:
        robot: a :class:`study.kinematics.Robot`.
        measurements: all the rows (:class:`study.measurements.Measurements`).
        seed: seeds the split and the folds.
        holdout: the share of rows held out.
        candidates: as for :func:`choose_model`.
        settings: calibration settings of every fit.
        k: CV folds.
        rule: the selection rule (:data:`RULES`).
        repeats: CV fold assignments averaged.

    Returns:
        A dict: ``seed``, ``train_rows``, ``holdout_rows`` (0-based indices), ``chosen``,
        ``holdout_rms_mm`` and ``train_rms_mm`` of the chosen model, ``choice`` (the
        :func:`choose_model` result, without the model objects), and ``candidates``: name ->
        ``{"train_rms_mm", "holdout_rms_mm", "n_fitted"}``.
    """
    train, held = split_rows(len(measurements), holdout, seed)
    training = measurements.subset(train)
    choice = choose_model(robot, training, candidates, settings, k, seed, rule, repeats)
    factories = candidates if isinstance(candidates, dict) else CANDIDATES
    held_rows = measurements.subset(held)
    per = {
        row["name"]: _holdout_row(robot, training, factories[row["name"]], held_rows, settings)
        for row in choice["table"]
    }
    chosen = choice["chosen"]
    return {
        "seed": seed,
        "train_rows": train.tolist(),
        "holdout_rows": held.tolist(),
        "chosen": chosen,
        "holdout_rms_mm": per[chosen]["holdout_rms_mm"],
        "train_rms_mm": per[chosen]["train_rms_mm"],
        "choice": choice_summary(choice),
        "candidates": per,
    }
