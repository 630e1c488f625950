"""The paper's vision chain inside a study: hand-eye homography, then the pick loop.

Two ways, as in the paper's cell: conventional (nominal kinematics, H estimated with the
nominal model) and calibrated (calibrated kinematics, H estimated with them). The error
is the distance between where the true robot's tool ends and where the object really is.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from study.calibration import CalibrationResult
from study.compensation import compensate, solve_ik, tool_down_pose

from ._handeye import calibrate_hand_eye, homography_report
from ._pick import pick_loop
from ._settings import CameraSettings

RANDOM_PICKS = 20


def _mover(study, result, jitter_sigma_m: float, rng):
    """Points (K, 3) -> where the true tool ends when the robot, by its model, goes there."""
    robot, truth = study.robot, study.truth

    def move(points):
        reached = []
        for k, point in enumerate(points):
            pose = tool_down_pose(point)
            label = f"vision point {k}"
            if result is None:
                q = solve_ik(robot, robot.model, pose, label=label)
            else:
                q = compensate(
                    robot, result.model, result.x, pose, study.config.experiment.strategy, label
                )
            reached.append(truth.tool_position(q) + rng.normal(0.0, jitter_sigma_m, 3))
        return np.array(reached)

    return move


def _trial_table(named: dict, trials: int, objects: np.ndarray, picks: dict) -> list[dict]:
    """One row per trial at each named target: the pick errors of both ways, mm."""
    table = []
    for name in named:
        for trial in range(1, trials + 1):
            k = len(table)
            table.append(
                {
                    "trial": trial,
                    "point": name,
                    "target_mm": (objects[k] * 1e3).tolist(),
                    "calibrated_mm": float(picks["calibrated"].error_mm[k]),
                    "conventional_mm": float(picks["conventional"].error_mm[k]),
                }
            )
    return table


def vision_section(study: Any, result: CalibrationResult) -> dict:
    """The ``vision`` section of a study report.

    Args:
        study: the :class:`study.experiment.Study` (its config, robot, truth and seeded
            generators).
        result: the study's calibration.

    Returns:
        The section: camera settings, homography reports, the pick table and summaries.
    """
    from study.simulation import RP_PER_SIGMA

    config = study.config
    settings = CameraSettings.from_dict(config.camera)
    camera = settings.build_camera()
    grid = settings.grid_xy_m()
    z = settings.plane_z_m
    rng = study.rng["vision"]
    jitter = config.experiment.repeatability_mm * 1e-3 / RP_PER_SIGMA
    named = {n: np.array(v) * 1e-3 for n, v in config.experiment.targets_mm.items()}
    half = 0.5 * settings.grid_size_m
    center = np.array(settings.center_xy_m)
    random_xy = center + rng.uniform(-half, half, (RANDOM_PICKS, 2))
    objects = [p for p in named.values() for _ in range(config.experiment.trials)]
    objects += [np.array([x, y, z]) for x, y in random_xy]
    objects = np.array(objects)
    out = {
        "settings": {k: v for k, v in vars(settings).items()},
        "homography": {},
        "table": [],
        "summary": {},
        "_picks": {},
    }
    picks = {}
    for key, model in (("conventional", None), ("calibrated", result)):
        move = _mover(study, model, jitter, rng)
        homography = calibrate_hand_eye(camera, move, grid, z, rng, settings.sigma_px)
        out["homography"][key] = homography_report(homography, camera, grid, z)
        picks[key] = pick_loop(camera, homography, objects, move, rng, settings.sigma_px)
        out["summary"][key] = {"mean_mm": picks[key].mean_mm, "max_mm": picks[key].max_mm}
        out["_picks"][key] = {
            "objects_m": picks[key].objects_in_base.tolist(),
            "reached_m": picks[key].reached.tolist(),
        }
    out["table"] = _trial_table(named, config.experiment.trials, objects, picks)
    k = len(out["table"])
    for key in picks:
        at_targets = picks[key].error_mm[:k]
        out["summary"][key]["targets_mean_mm"] = float(at_targets.mean())
        out["summary"][key]["targets_max_mm"] = float(at_targets.max())
    out["noise_floor_mm"] = float(
        settings.sigma_px * camera.ground_sample_m(z) * np.sqrt(np.pi / 2) * 1e3
    )
    return out
