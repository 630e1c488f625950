"""What a calibration writes: parameters, an honest report, a calibrated URDF, plots.

Files (see ``docs/cli/README.md``): ``calibrated.urdf``, ``parameters.json``, ``parameters.csv``,
``covariance.json`` (the parameters' covariance, :mod:`._covariance`), ``report.json``
(same seed, same bytes), ``timing.json`` (wall times, kept apart),
``report.md`` and ``report.html`` (:mod:`._html`), ``logbook.csv`` (when the GA ran), the
figures of :data:`CALIBRATION_FIGURES` (drawn by the caller's ``figures``), and
``compliance.json`` for a compliant model (:mod:`study.export._compliance`).
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Callable
from dataclasses import asdict
from pathlib import Path

import numpy as np

from study.kinematics import NO_COLLISION_MODEL
from study.models import (
    MIN_TORQUE_SPAN_NM,
    CompliantModel,
    DriftModel,
    frame_notes,
    linearisation_check,
)

from ._atomic import clean, write_json
from ._compliance import write_compliance
from ._covariance import write_covariance
from ._postures import write_training_postures
from ._report_page import write_calibration_pages
from ._urdf import calibrated_urdf_text
from ._urexport import DEFAULT_KINEMATICS, ur_calibration_yaml

#: The first-order check of a calibration runs on at most this many of its training poses.
LINEARISATION_POSES = 500

#: Above this ratio of held-out RMS to what the noise explains, the report warns of overfitting.
OVERFIT_RATIO = 1.5


def _prior_note(result, record: dict) -> str:
    """What a MAP fit's prior does, in place of the identifiability line."""
    report = result.identifiability
    scale = result.model.describe().get("map_scale")
    sigma = f"σ = {scale:g} mm and {scale:g} mrad" if scale is not None else "its σ"
    return (
        f"a Gaussian prior ({sigma} on every joint error; offsets, frame and marker flat) "
        f"holds the {len(report.unidentifiable)} of {report.n_parameters} directions the data "
        "alone do not see near zero and shrinks the weakly seen ones: all "
        f"{report.n_parameters} parameters are estimated, worth "
        f"{record['effective_parameters']:.1f} effective parameters (trace of the hat matrix); "
        "fitted by MAP least squares from zero, so neither the GA nor the robust loss ran."
    )


def verdict(result) -> list[str]:
    """Plain-language notes on what the data can and cannot support."""
    notes = []
    report = result.identifiability
    record = result.lm or {}
    if record.get("loss") == "map":  # a Gaussian prior: every parameter is estimated
        notes.append(_prior_note(result, record))
    elif report.unidentifiable:
        notes.append(
            f"{len(report.unidentifiable)} of {report.n_parameters} parameters are not identifiable from these data "
            f"and stay at their prior value: {', '.join(report.unidentifiable)}. Unseen combinations: "
            f"{'; '.join(report.describe_null())}."
        )
    train = result.residuals["train"]["after"]
    rows = train["rows"] or 0
    n_fit = int(np.sum(result.identified))
    if record.get("loss") == "map":
        n_fit = math.ceil(record["effective_parameters"])
    if rows < n_fit and math.isfinite(result.noise_mm):
        notes.append(
            f"only {3 * rows} coordinates for {n_fit} parameters: the fit is not over-determined enough to trust."
        )
    floor = result.noise_mm * math.sqrt(3)
    notes += _fit_notes(result, rows - len(result.outlier_rows), n_fit)
    held = result.residuals["holdout"]["after"]
    if held["rows"]:
        # what held-out rows should show if the model is right: the noise plus the
        # estimation error of n_fit parameters from 3·rows coordinates
        expected = floor * math.sqrt(1 + n_fit / max(3 * rows, 1))
        ratio = held["rms_mm"] / max(expected, 1e-12)
        if ratio > OVERFIT_RATIO:
            notes.append(
                f"held-out RMS {held['rms_mm']:.4g} mm is {ratio:.2f}x what the noise explains ({expected:.4g} mm): "
                f"the data cannot support this model; use fewer parameters (--model auto or frame+tool) or more poses."
            )
    if result.outlier_rows:
        notes.append(
            f"{len(result.outlier_rows)} rows flagged as outliers and left out of the final fit: lines {result.outlier_rows}."
        )
    return notes + frame_notes(result.model)


def _fit_notes(result, rows: int, n_fit: int) -> list[str]:
    """The noise estimate (or why there is none), and a least-squares stop at its limit."""
    train = result.residuals["train"]["after"]
    if math.isfinite(result.noise_mm):
        floor = result.noise_mm * math.sqrt(3)
        notes = [
            f"estimated device noise {result.noise_mm:.4g} mm per axis (|error| floor about {floor:.4g} mm); "
            f"training RMS after calibration {train['rms_mm']:.4g} mm."
        ]
    else:
        notes = [
            f"estimated device noise NaN: {3 * rows} coordinates for {n_fit} parameters leave no degree of "
            f"freedom, so nothing tells the noise, and the parameters' standard deviations are NaN "
            f"(null in the files); training RMS after calibration {train['rms_mm']:.4g} mm. Measure more poses."
        ]
    if (result.lm or {}).get("status") == 0:
        notes.append(
            f"least squares stopped at its limit of {result.lm['nfev']} evaluations before converging: the "
            "parameters may not be the best fit; check the data (outliers, the unit, the frame)."
        )
    return notes


def measurements_section(measurements, result) -> dict:
    """The report's ``measurements``: the file, its rows, the split and the duplicate rows."""
    return {
        "file": str(measurements.source),
        "rows": len(measurements),
        "training_rows": len(result.train_index),
        "holdout_rows": len(result.holdout_index),
        "duplicate_rows": [list(pair) for pair in measurements.duplicates],
    }


def calibration_report(robot, measurements, result) -> dict:
    """The JSON-ready report of one calibration (no wall times)."""
    settings = result.settings
    # Pinocchio, pose by pose: the first LINEARISATION_POSES training poses are plenty
    check = _linearisation(result, measurements.q[result.train_index[:LINEARISATION_POSES]])
    ga = result.ga
    return clean(
        {
            "robot": robot.name,
            "measurements": measurements_section(measurements, result),
            "model": result.model.describe(),
            "method": "map" if (result.lm or {}).get("loss") == "map" else settings.method,
            "seed": settings.seed,
            "settings": asdict(settings),
            "residuals": result.residuals,
            "noise_mm_per_axis_estimated": result.noise_mm,
            "identifiability": result.identifiability.summary(),
            "ga": None
            if ga is None
            else {
                "generations": ga.generations,
                "evaluations": ga.evaluations,
                "best_fitness": ga.best_fitness,
                "stopped_by": ga.stopped_by,
                "fitness": settings.fitness,
            },
            "least_squares": result.lm,
            "outlier_rows": result.outlier_rows,
            "first_order_check": check,
            "measurement_frame": result.model.measurement_frame_pose(result.x),
            "collision_model": robot.collision_model,
            "notes": verdict(result)
            + _compliance_notes(_compliance(result))
            + _collision_notes(robot),
            **({"compliance": _compliance(result)} if _compliance(result) else {}),
        }
    )


def _collision_notes(robot) -> list[str]:
    """What the report says of a robot without a collision model (one from a D-H table)."""
    if robot.collision_model:
        return []
    return [
        f"{NO_COLLISION_MODEL} (built from its D-H table): the poses simulated or planned "
        "for it are tested against the joint limits only."
    ]


def _compliance(result) -> dict | None:
    """The compliance summary of a compliant model's fit, else None."""
    if not isinstance(result.model, CompliantModel):
        return None
    from study.calibration import compliance_summary

    return compliance_summary(result)


def _compliance_notes(summary: dict | None) -> list[str]:
    """What the report says of the compliances held at zero."""
    if summary is None:
        return []
    notes = []
    for status, why in (
        (
            "not loaded",
            f"their gravity torque varies by less than {MIN_TORQUE_SPAN_NM:g} Nm over the "
            "training rows",
        ),
        ("not identifiable", "the data do not determine them"),
        ("clipped", "fitted below zero (unphysical), then fixed"),
    ):
        held = [j for j in summary["joints"] if j["status"] == status]
        if held:
            numbers = ", ".join(str(j["joint"]) for j in held)
            names = ", ".join(j["name"] for j in held)
            notes.append(f"compliance of joint(s) {numbers} ({names}) held at 0: {why}.")
    return notes


def _linearisation(result, q: np.ndarray) -> dict:
    """The first-order check of the geometry (a compliant model's rigid part)."""
    model, x = result.model, result.x
    if isinstance(model, DriftModel):  # the geometry at the reference
        model, x = model.base, x[: model.n_base]
    if isinstance(model, CompliantModel):
        model, x = model.base, model.geometric(x)
    return linearisation_check(model, x, q)


def parameters_csv(result) -> str:
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(["name", "unit", "value", "std", "identified"])
    for p in result.parameters():
        writer.writerow(
            [
                p["name"],
                p["unit"],
                repr(p["value"]),
                "" if p["std"] is None else repr(p["std"]),
                str(p["identified"]).lower(),
            ]
        )
    return out.getvalue()


def write_calibration(
    folder: Path,
    robot,
    measurements,
    result,
    extra: dict | None = None,
    figures: Callable[[Path, object, object], None] | None = None,
) -> dict:
    """Write every calibration file into ``folder``; return the report.

    Args:
        folder: the (empty) folder to write into.
        robot: the :class:`study.kinematics.Robot` calibrated.
        measurements: the :class:`study.measurements.Measurements` fitted.
        result: the :class:`study.calibration.CalibrationResult`.
        figures: called as ``figures(folder, result, measurements)`` to draw the figures
            (:func:`study.viz.calibration_figures`); None draws none. ``report.md`` and
            ``report.html`` show those of :data:`CALIBRATION_FIGURES` it drew.
        extra: more report sections, e.g. ``model_choice`` (a
            :func:`study.crossval.choose_model` result) and ``cross_validation``.
    """
    report = calibration_report(robot, measurements, result)
    for key, value in (extra or {}).items():
        if key == "model_choice":
            from study.calibration import choice_summary

            value = choice_summary(value)
        report[key] = clean(value)
    write_json(folder / "report.json", report)
    _write_parameters(folder, robot, result)
    _write_models(folder, robot, result)
    training = np.setdiff1d(np.arange(len(measurements)), result.holdout_index)
    write_training_postures(folder, measurements.q[training])
    if report.get("compliance"):
        write_compliance(folder, report["compliance"])
    if result.ga is not None:
        (folder / "logbook.csv").write_text(result.ga.logbook_csv(), encoding="utf-8")
    if figures is not None:
        figures(folder, result, measurements)
    write_calibration_pages(folder, report, result.parameters())
    return report


def _write_parameters(folder: Path, robot, result) -> None:
    """parameters.json and .csv, covariance.json, timing.json and measurement_frame.json."""
    model = result.model
    write_json(
        folder / "parameters.json",
        {
            "robot": robot.name,
            "robot_file": str(robot.spec.source.resolve()),
            "model": model.describe(),
            "base_in_measurement_start": model.base_in_measurement,
            "parameters": result.parameters(),
        },
    )
    (folder / "parameters.csv").write_text(parameters_csv(result), encoding="utf-8")
    write_covariance(folder, model.names, result.covariance, result.noise_mm)
    write_json(folder / "timing.json", {k: round(v, 6) for k, v in result.timing_s.items()})
    write_json(
        folder / "measurement_frame.json",
        {
            "base_in_measurement": model.measurement_frame_pose(result.x),
            "identified": model.measurement_frame == "unknown",
        },
    )


def _write_models(folder: Path, robot, result) -> None:
    """calibrated.urdf, and for a UR its controller's calibration.yaml."""
    model = result.model
    pin_model = model.pinocchio_model(result.x)
    _, tool = model.links(result.x)
    tool_in_joint6 = None
    point = None
    if model.tool_point == "unknown":
        nominal_tool = robot.tool_in_flange
        point = (np.linalg.inv(nominal_tool) @ tool)[:3, 3]
        tool_in_joint6 = robot.model.frames[robot.tool_frame_id].placement.homogeneous
    (folder / "calibrated.urdf").write_text(
        calibrated_urdf_text(robot, pin_model, point, tool_in_joint6, _compliance(result)),
        encoding="utf-8",
    )
    if robot.name in DEFAULT_KINEMATICS:  # a UR: also its controller's kinematics format
        yaml = ur_calibration_yaml(robot, model, result.x)
        (folder / "calibration.yaml").write_text(yaml, encoding="utf-8")


def load_calibration(folder: Path | str):
    """Read a calibration folder back: ``(robot, parameterization, x)``.

    Raises:
        StudyError: the folder or its ``parameters.json`` is missing or malformed.
    """
    import json

    from study.errors import ConfigError
    from study.kinematics import load_robot
    from study.models import model_from_description

    path = Path(folder) / "parameters.json"
    if not path.is_file():
        raise ConfigError(
            f"{path}: not found; expected a folder written by 'study calibrate' or 'study run'"
        )
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
        robot_file = Path(data["robot_file"])
        robot = load_robot(robot_file if robot_file.is_file() else data["robot"])
        described = data["model"]
        start = np.array(data["base_in_measurement_start"], dtype=float)
        model = model_from_description(robot, described, start)
        names = [p["name"] for p in data["parameters"]]
        x = np.array([p["value"] for p in data["parameters"]], dtype=float)
    except (KeyError, TypeError, ValueError) as error:
        raise ConfigError(f"{path}: malformed ({type(error).__name__}: {error})") from None
    if tuple(names) != model.names:
        raise ConfigError(f"{path}: parameter names do not match a {described['kind']} model")
    return robot, model, x
