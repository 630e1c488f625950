"""The 3-D scene of a study run."""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from study.calibration import CalibrationResult
    from study.experiment import Study

from pathlib import Path

import numpy as np

from ._calibration_plots import (
    convergence_data,
    convergence_plot,
    error_map_plot,
    errors_plot,
    parameters_plot,
)
from ._plots import offsets_plot, trials_plot, vision_plot, workspace_plot

#: The calibrated model's 95% ellipsoids are some 0.02 mm across: drawn x1000 (2 cm).
ELLIPSOID_MAGNIFY = 1000.0


def study_scene(path: Path, study: Study, artefacts: dict) -> None:
    """The 3-D scene of a study: the robot at each target, three tool frames, the errors.

    The errors are measured minus predicted: where the hidden true robot puts its tool at
    the joint angles the nominal model commands for a target, minus that target.
    """
    from ._inputs import TRUE_COLOR, SceneFrame, compensated_posture
    from ._scene import write_scene

    robot, truth, result = study.robot, study.truth, artefacts["result"]
    calibrated_model = result.model.pinocchio_model(result.x)
    postures, frames, targets, reached = [], [], [], []
    for name, c in artefacts["commands"].items():
        q = c["calibrated"]
        posture, tool_frames = compensated_posture(robot, calibrated_model, name, q)
        postures.append(posture)
        frames += [*tool_frames, SceneFrame(f"{name} true", truth.tool_pose(q), TRUE_COLOR)]
        targets.append(c["pose"][:3, 3])
        reached.append(truth.tool_position(c["conventional"]))
    # the measurement poses, coloured by their residual after calibration (viridis, 0 to max)
    from matplotlib import colormaps

    measured = artefacts["measured"]
    residual = np.linalg.norm(
        result.model.positions(measured.q, result.x) - measured.positions_m, axis=1
    )
    colors = colormaps["viridis"](residual / max(float(residual.max()), 1e-12))[:, :3]
    covariances = None
    if result.covariance is not None and np.all(np.isfinite(result.covariance)):
        from study.calibration import point_covariance

        q = np.array([c["calibrated"] for c in artefacts["commands"].values()])
        covariances = point_covariance(result.model, result.x, result.covariance, q)
    write_scene(
        path,
        robot,
        postures,
        frames,
        np.array(targets),
        np.array(reached),
        magnify=100.0,
        points_m=measured.positions_m,
        point_colors=colors,
        title=f"study {study.config.name}: nominal-model errors; points by residual after (≤ {residual.max() * 1e3:.3f} mm)",
        covariances_m2=covariances,
        ellipsoid_magnify=ELLIPSOID_MAGNIFY,
        error_label="nominal-model errors (the true tool at the nominal command − target)",
    )


def calibration_figure_data(result: CalibrationResult, measurements) -> dict:
    """What :func:`draw_calibration_figures` draws, as arrays, lists and numbers only.

    Computed where the fit is; the drawing needs neither the model nor ``study``'s
    classes, so it can happen in another process (:class:`FigureProcess`).
    """
    from study.calibration import model_inputs

    model = result.model
    poses = model_inputs(model, measurements)
    measured = measurements.positions_m
    holdout = np.zeros(len(measured), bool)
    holdout[result.holdout_index] = True
    fitted = f"{int(result.identified.sum())} of {model.n} fitted"
    return {
        "measured": measured,
        "before": measured - model.positions(poses, np.zeros(model.n)),
        "after": measured - model.positions(poses, result.x),
        "holdout": holdout,
        "noise_mm": result.noise_mm,
        "parameters": result.parameters(),
        "title": f"{model.describe().get('subset', model.kind)}: {fitted}",
        "convergence": (
            convergence_data(result)
            if result.ga is not None or (result.lm or {}).get("trace")
            else None
        ),
    }


#: The figures of a calibration folder, in the order drawn.
FIGURE_NAMES = ("errors.png", "error_map.png", "parameters.png", "convergence.png")


def draw_calibration_figures(
    folder: Path, data: dict, names: tuple[str, ...] = FIGURE_NAMES
) -> None:
    """The figures of :func:`calibration_figures` from its :func:`calibration_figure_data`.

    Args:
        folder: where to write them.
        data: :func:`calibration_figure_data`.
        names: which of :data:`FIGURE_NAMES` to draw (convergence only with a trace).
    """
    if "errors.png" in names:
        errors_plot(data["before"], data["after"], data["holdout"], data["noise_mm"],
                    folder / "errors.png")  # fmt: skip
    if "error_map.png" in names:
        error_map_plot(data["measured"], data["after"], data["holdout"], folder / "error_map.png")
    if "parameters.png" in names:
        parameters_plot(data["parameters"], data["title"], folder / "parameters.png")
    if "convergence.png" in names and data["convergence"] is not None:
        convergence_plot(data["convergence"], folder / "convergence.png")


def calibration_figures(folder: Path, result: CalibrationResult, measurements) -> None:
    """The figures of a calibration folder (names in :data:`study.export.CALIBRATION_FIGURES`).

    ``errors.png`` (|error| per pose before and after, held-out rows marked, and the
    spread against the noise), ``error_map.png`` (where the measured points are, by
    error), ``parameters.png`` (the fit with σ) and ``convergence.png`` (every stage).
    """
    draw_calibration_figures(folder, calibration_figure_data(result, measurements))


def study_figures(folder: Path, report: dict, artefacts: dict, study: Study) -> None:
    """The figures of a study folder: convergence, trials, workspace, offsets, vision, scene.

    Pass it as ``figures`` to :func:`study.experiment.run_study` or ``run_sweep``.
    """
    result = artefacts["result"]
    calibration_figures(folder / "calibration", result, artefacts["measured"])
    if result.ga is not None or (result.lm or {}).get("trace"):
        convergence_plot(result, folder / "convergence.png")
    trials_plot(report, folder / "trials.png")
    workspace_plot(artefacts["before"], artefacts["after"], folder / "workspace.png")
    offsets_plot(result, artefacts["x_reference"], folder / "offsets.png")
    if artefacts.get("vision"):
        vision_plot(artefacts["vision"], folder / "vision.png")
    if study.config.experiment.scene:
        study_scene(folder / "scene.html", study, artefacts)
