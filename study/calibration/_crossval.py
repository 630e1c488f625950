"""K-fold cross-validation, and choosing how much of the kinematics a data set can carry.

A calibration's training RMS always falls as parameters are added; what matters is the
error on rows the fit did not see. :func:`kfold_residuals` calibrates on k-1 folds and
predicts the held-out fold, for every fold, and pools the held-out errors.
:func:`choose_model` runs it for several candidate parameterizations on the training rows
only and keeps the best (by default the simplest one within one standard error of the
lowest CV RMS), so that the held-out rows of a final check stay unseen.

A candidate is a ``model_factory(robot, measurements) -> parameterization``: it is
called on each fold's training rows, so that the Kabsch start of an unknown
measurement frame uses those rows only. :data:`CANDIDATES` holds the standard ones:

``nominal``: the nominal arm and tool, the frame by Kabsch alignment (nothing fitted);
``frame+tool``: the measurement frame and the measured point, the arm held at nominal;
``theta+frame+tool``: plus the six joint zero offsets Δθ (those the data can see);
``dh+frame+tool``: plus every identifiable modified-D-H offset;
``complete+frame+tool``: the complete model (a 6-D error on every link), identifiable part.

Fitting only some parameters of a :class:`study.parameterization.Parameterization` goes
through :class:`SubsetParameterization`, which holds the others at zero and offers the
same interface (so :func:`study.identify.calibrate` takes it as it is).

Example (a simulated UR5 cell with a tracker at an unknown pose):
    >>> import numpy as np
    >>> from study import load_robot
    >>> from study.measurements import Measurements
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

import numpy as np

from study.errors import IdentificationError
from study.models import CANDIDATES, build_model

from ._calibrate import CalibrationSettings, calibrate, residual_stats_mm, split_rows

#: Least squares only, plain loss: fast and deterministic, for the many fits of a CV.
FAST_SETTINGS = CalibrationSettings(method="lm", loss="linear")
#: The default selection rule: the simplest candidate within one standard error of the best.
RULES = ("one_se", "min")


# --- fitting and predicting ------------------------------------------------------------
def fit(robot, measurements, settings: CalibrationSettings, model) -> tuple[np.ndarray, int, float]:
    """Calibrate ``model`` on all of ``measurements``: ``(x, parameters fitted, training RMS mm)``.

    A model with nothing to fit (``nominal``, n = 0) is returned as it is.
    """
    if model.n == 0:
        x, fitted = np.zeros(0), 0
    else:
        result = calibrate(robot, measurements, _whole(settings), model=model, progress=False)
        x, fitted = result.x, int(result.identified.sum())
    rms = residual_stats_mm(model.positions(measurements.q, x) - measurements.positions_m)["rms_mm"]
    return x, fitted, rms


def _whole(settings: CalibrationSettings) -> CalibrationSettings:
    from dataclasses import replace

    return settings if settings.holdout == 0 else replace(settings, holdout=0.0)


def fold_indices(n: int, k: int, seed: int) -> list[np.ndarray]:
    """k seeded folds of ``range(n)`` (sizes differ by at most one), each sorted."""
    if not 2 <= k <= n:
        raise IdentificationError(
            f"k-fold cross-validation: k = {k} with {n} rows; expected 2 <= k <= {n}"
        )
    order = np.random.default_rng(seed).permutation(n)
    return [np.sort(fold) for fold in np.array_split(order, k)]


def kfold_residuals(
    robot,
    measurements,
    settings: CalibrationSettings = FAST_SETTINGS,
    model_factory=CANDIDATES["dh+frame+tool"],
    k: int = 5,
    seed: int = 0,
) -> dict:
    """K-fold cross-validation of one parameterization.

    For each fold: build the model on the other folds' rows (``model_factory(robot,
    rows)``), calibrate it there, and predict the fold (``model.positions(q, x)``).

    Args:
        robot: a :class:`study.robot.Robot`.
        measurements: a :class:`study.measurements.Measurements`.
        settings: calibration settings (``holdout`` is ignored: each fold is the holdout).
        model_factory: ``(robot, measurements) -> parameterization``, e.g. a value of
            :data:`CANDIDATES`.
        k: number of folds (``len(measurements)``: leave-one-out).
        seed: seeds the fold assignment.

    Returns:
        A dict: ``rms_mm`` (pooled held-out RMS of |error|), ``mean_mm``, ``max_mm``,
        ``folds`` (k), ``rows``, ``k``, ``seed``, ``fold_rms_mm`` (per fold),
        ``fold_train_rms_mm``, ``fold_rows``, ``n_parameters`` (of the model),
        ``n_fitted`` (identifiable parameters fitted, per fold), ``errors_mm`` (per row,
        in the order of the measurements), ``rms_se_mm`` (standard error of the pooled
        RMS, from the spread of the per-row squared errors), ``failed`` (the reason, if a
        fold could not be fitted; then the figures are infinite).
    """
    n = len(measurements)
    folds = fold_indices(n, k, seed)
    errors = np.full(n, np.nan)
    out = {
        "k": k,
        "seed": seed,
        "rows": n,
        "folds": len(folds),
        "fold_rows": [],
        "fold_rms_mm": [],
        "fold_train_rms_mm": [],
        "n_fitted": [],
        "n_parameters": None,
        "failed": None,
    }
    for fold in folds:
        train = np.setdiff1d(np.arange(n), fold)
        training = measurements.subset(train)
        model = model_factory(robot, training)
        out["n_parameters"] = model.n
        try:
            x, fitted, train_rms = fit(robot, training, settings, model)
        except IdentificationError as error:
            out["failed"] = f"fold of rows {fold.tolist()}: {error}"
            break
        e = (
            np.linalg.norm(
                model.positions(measurements.q[fold], x) - measurements.positions_m[fold], axis=1
            )
            * 1e3
        )
        errors[fold] = e
        out["fold_rows"].append(fold.tolist())
        out["fold_rms_mm"].append(float(np.sqrt(np.mean(e**2))))
        out["fold_train_rms_mm"].append(train_rms)
        out["n_fitted"].append(fitted)
    if out["failed"]:
        out.update(
            rms_mm=math.inf, mean_mm=math.inf, max_mm=math.inf, rms_se_mm=math.inf, errors_mm=None
        )
        return out
    squared = errors**2
    rms = float(np.sqrt(np.mean(squared)))
    # delta method: se(sqrt(m)) = se(m) / (2 sqrt(m)), se(m) = std(e^2) / sqrt(n)
    se = float(np.std(squared, ddof=1) / math.sqrt(n) / (2 * rms)) if rms > 0 else 0.0
    out.update(
        rms_mm=rms,
        mean_mm=float(np.mean(errors)),
        max_mm=float(np.max(errors)),
        rms_se_mm=se,
        errors_mm=errors.tolist(),
    )
    return out


def _select(table: list[dict], rule: str) -> dict:
    feasible = [row for row in table if math.isfinite(row["cv_rms_mm"])]
    if not feasible:
        raise IdentificationError(
            "model choice: no candidate could be fitted on every fold; measure more poses"
        )
    best = min(feasible, key=lambda row: row["cv_rms_mm"])
    if rule == "min":
        return best
    limit = best["cv_rms_mm"] + best["cv_rms_se_mm"]
    within = [row for row in feasible if row["cv_rms_mm"] <= limit]
    return min(within, key=lambda row: (row["n_fitted"], row["cv_rms_mm"]))


def repeated_kfold(
    robot,
    measurements,
    settings: CalibrationSettings = FAST_SETTINGS,
    model_factory=CANDIDATES["dh+frame+tool"],
    k: int = 5,
    seed: int = 0,
    repeats: int = 1,
) -> dict:
    """:func:`kfold_residuals` over ``repeats`` fold assignments (seeds ``seed .. seed + repeats - 1``).

    Each row's squared held-out error is averaged over the repeats, then pooled: repeating
    lowers the part of the CV figure's spread that comes from how the rows fell into folds.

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
    squared = np.mean([np.square(run["errors_mm"]) for run in runs], axis=0)
    rms = float(np.sqrt(np.mean(squared)))
    se = float(np.std(squared, ddof=1) / math.sqrt(len(squared)) / (2 * rms)) if rms > 0 else 0.0
    return out | {
        "rms_mm": rms,
        "rms_se_mm": se,
        "max_mm": float(max(run["max_mm"] for run in runs)),
    }


def choose_model(
    robot,
    measurements,
    candidates=None,
    settings: CalibrationSettings = FAST_SETTINGS,
    k: int = 5,
    seed: int = 0,
    rule: str = "one_se",
    repeats: int = 1,
) -> dict:
    """Compare candidate parameterizations by k-fold CV on ``measurements`` and pick one.

    Give it the training rows only: the rows of a final check must stay unseen.

    Args:
        robot: a :class:`study.robot.Robot`.
        measurements: the training rows (:class:`study.measurements.Measurements`).
        candidates: a dict name -> ``model_factory(robot, measurements)``, or a list of
            names of :data:`CANDIDATES` (default: all of :data:`CANDIDATES`).
        settings: calibration settings of every fit.
        k: folds (``len(measurements)``: leave-one-out); seed: the fold assignment.
        rule: ``"one_se"`` (default): the candidate with the fewest fitted parameters
            whose CV RMS is within one standard error of the lowest; ``"min"``: the lowest.
        repeats: fold assignments averaged (:func:`repeated_kfold`).

    Returns:
        A dict: ``chosen`` (name), ``factory`` (its model factory), ``model`` and ``x``
        (the chosen model calibrated on all of ``measurements``), ``train_rms_mm``,
        ``noise_mm_per_axis`` (dof-corrected, from the chosen fit's residuals), ``rule``,
        ``k``, ``seed``, ``repeats``, and ``table``: one dict per candidate with ``name``,
        ``n_parameters`` (in the model), ``n_fitted`` (identifiable, fitted, median over
        folds), ``cv_rms_mm``, ``cv_rms_se_mm``, ``cv_max_mm``, ``train_rms_mm`` (mean
        over folds) and ``failed``.
    """
    if rule not in RULES:
        raise IdentificationError(f"model choice rule {rule!r}: expected one of {', '.join(RULES)}")
    if candidates is None:
        candidates = dict(CANDIDATES)
    elif not isinstance(candidates, dict):
        unknown = [name for name in candidates if name not in CANDIDATES]
        if unknown:
            raise IdentificationError(
                f"model candidates {unknown}: expected names among {', '.join(CANDIDATES)}"
            )
        candidates = {name: CANDIDATES[name] for name in candidates}
    table = []
    for name, factory in candidates.items():
        cv = repeated_kfold(robot, measurements, settings, factory, k, seed, repeats)
        fitted = [n for run in cv["runs"] for n in run["n_fitted"]]
        train = [t for run in cv["runs"] for t in run["fold_train_rms_mm"]]
        table.append(
            {
                "name": name,
                "n_parameters": cv["runs"][0]["n_parameters"],
                "n_fitted": int(np.median(fitted)) if fitted else 0,
                "cv_rms_mm": cv["rms_mm"],
                "cv_rms_se_mm": cv["rms_se_mm"],
                "cv_max_mm": cv["max_mm"],
                "train_rms_mm": float(np.mean(train)) if train and not cv["failed"] else math.inf,
                "failed": cv["failed"],
            }
        )
    chosen = _select(table, rule)["name"]
    factory = candidates[chosen]
    model = factory(robot, measurements)
    x, fitted, train_rms = fit(robot, measurements, settings, model)
    return {
        "chosen": chosen,
        "factory": factory,
        "model": model,
        "x": x,
        "n_fitted": fitted,
        "train_rms_mm": train_rms,
        "noise_mm_per_axis": noise_per_axis_mm(model, x, measurements, fitted),
        "rule": rule,
        "k": k,
        "seed": seed,
        "repeats": repeats,
        "table": table,
    }


def choice_summary(choice: dict) -> dict:
    """The JSON-ready part of a :func:`choose_model` result (no model objects), for ``report.json``."""
    out = {key: value for key, value in choice.items() if key not in ("factory", "model", "x")}
    out["parameters"] = dict(
        zip(choice["model"].names, (float(v) for v in choice["x"]), strict=True)
    )
    return out


def noise_per_axis_mm(model, x: np.ndarray, measurements, n_fitted: int) -> float:
    """The per-axis noise sigma from a fit's residuals, dof-corrected: sqrt(RSS / (3N - p)), mm."""
    residual = (model.positions(measurements.q, x) - measurements.positions_m).ravel()
    return math.sqrt(float(residual @ residual) / max(residual.size - n_fitted, 1)) * 1e3


def holdout_check(
    robot,
    measurements,
    seed: int,
    holdout: float = 7 / 23,
    candidates=None,
    settings: CalibrationSettings = FAST_SETTINGS,
    k: int = 5,
    rule: str = "one_se",
    repeats: int = 1,
) -> dict:
    """Choose a model by CV on a seeded training split, then judge it on the held-out rows.

    The split is :func:`study.identify.split_rows(len(measurements), holdout, seed)`; the
    CV folds use the same seed. Every candidate is also fitted on the training rows and
    judged on the held-out ones, for comparison (not used by the choice).

    Returns:
        A dict: ``seed``, ``train_rows``, ``holdout_rows`` (0-based indices), ``chosen``,
        ``holdout_rms_mm`` and ``train_rms_mm`` of the chosen model, ``choice`` (the
        :func:`choose_model` result, without the model objects), and ``candidates``: name ->
        ``{"train_rms_mm", "holdout_rms_mm", "n_fitted"}``.
    """
    train, held = split_rows(len(measurements), holdout, seed)
    training = measurements.subset(train)
    choice = choose_model(robot, training, candidates, settings, k, seed, rule, repeats)
    per = {}
    for row in choice["table"]:
        name = row["name"]
        factory = (candidates if isinstance(candidates, dict) else CANDIDATES)[name]
        model = factory(robot, training)
        try:
            x, fitted, train_rms = fit(robot, training, settings, model)
        except IdentificationError as error:
            per[name] = {"failed": str(error)}
            continue
        held_rms = residual_stats_mm(
            model.positions(measurements.q[held], x) - measurements.positions_m[held]
        )["rms_mm"]
        per[name] = {"train_rms_mm": train_rms, "holdout_rms_mm": held_rms, "n_fitted": fitted}
    chosen = choice["chosen"]
    summary = choice_summary(choice)
    return {
        "seed": seed,
        "train_rows": train.tolist(),
        "holdout_rows": held.tolist(),
        "chosen": chosen,
        "holdout_rms_mm": per[chosen]["holdout_rms_mm"],
        "train_rms_mm": per[chosen]["train_rms_mm"],
        "choice": summary,
        "candidates": per,
    }


#: What ``study calibrate --model`` takes.
MODEL_CHOICES = ("dh", "complete", "frame+tool", "theta+frame+tool", "auto")


def model_for(
    robot,
    measurements,
    name,
    measurement_frame="known",
    tool_point="known",
    train=None,
    seed=0,
    repeats=1,
):
    """The parameterization ``study calibrate --model NAME`` fits, and the CV choice if ``auto``.

    Args:
        robot, measurements: as for :func:`study.identify.calibrate`.
        name: one of :data:`MODEL_CHOICES`. ``frame+tool`` and ``theta+frame+tool`` imply
            an unknown measurement frame and tool point.
        measurement_frame, tool_point: ``"known"`` or ``"unknown"`` (``dh``, ``complete``
            and the candidates of ``auto`` when the frame is known).
        train: the training row indices (``auto`` chooses on these rows only).
        seed, repeats: the folds of ``auto``'s cross-validation.

    Returns:
        ``(model, choice)``; ``choice`` is None unless ``name == "auto"``.
    """
    if name in ("dh", "complete"):
        return build_model(robot, measurements, name, measurement_frame, tool_point), None
    if name in CANDIDATES:
        return CANDIDATES[name](robot, measurements), None
    if name != "auto":
        raise IdentificationError(f"model {name!r}: expected one of {', '.join(MODEL_CHOICES)}")
    if measurement_frame == "unknown":
        candidates = dict(CANDIDATES)
    else:
        candidates = {
            kind: (lambda r, m, kind=kind: build_model(r, m, kind, measurement_frame, tool_point))
            for kind in ("dh", "complete")
        }
    rows = measurements if train is None else measurements.subset(train)
    choice = choose_model(robot, rows, candidates, k=min(5, len(rows)), seed=seed, repeats=repeats)
    return choice["factory"](robot, measurements), choice
