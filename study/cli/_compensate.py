"""``study compensate``: the joint angles that put the calibrated robot at a target, as JSON."""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np

from ._drift import add_drift_values
from ._parser import add_calibration, floats_type, non_negative, require_dh_table


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Declare ``study compensate`` and its options."""
    p = subparsers.add_parser(
        "compensate", help="joint angles that put the calibrated robot at a target, as JSON"
    )
    add_calibration(p)
    p.add_argument(
        "--target",
        required=True,
        type=floats_type(3, "--target"),
        help="X,Y,Z in the base frame, in --units",
    )
    p.add_argument(
        "--rpy",
        type=floats_type(3, "--rpy"),
        help="roll,pitch,yaw in degrees (default: tool pointing down, 180,0,0; on a serial arm "
        "from its URDF, whose tool axis the package does not know: the position only, any "
        "orientation)",
    )
    p.add_argument(
        "--units",
        choices=("m", "mm"),
        default="m",
        help="unit of --target (default m); the output is in m and rad",
    )
    p.add_argument(
        "--strategy",
        choices=("ik", "first-order"),
        default="ik",
        help="ik: inverse kinematics of the calibrated model (default); first-order: nominal IK "
        "corrected by the error model",
    )
    p.add_argument(
        "--payload-kg",
        type=non_negative,
        default=0.0,
        help="the mass at the tool, kg: a calibration with compliances (study calibrate "
        "--compliance) then commands the joints to where they twist onto the target (default 0)",
    )
    add_drift_values(p)
    p.set_defaults(func=run)
    return p


def _target_pose(
    args: argparse.Namespace, reach_m: float, position_only: bool = False
) -> tuple[np.ndarray, np.ndarray | None]:
    """The target's pose in the base frame, (4, 4), m, and its roll, pitch, yaw, (3,), rad.

    ``position_only`` (an arm whose cell does not say ``approach = "down"``: its tool's z
    axis need not be its approach) and no ``--rpy``: the position only (rpy None, the rotation unused).

    Raises:
        CompensationError: a target in m far beyond the arm's reach (millimetres?), or one
            in mm within a hundredth of the reach of the base's origin (metres?).
    """
    import pinocchio as pin

    from study.errors import CompensationError

    scale = 1e-3 if args.units == "mm" else 1.0
    distance_m = float(np.linalg.norm(args.target)) * scale
    given = ",".join(f"{v:g}" for v in args.target)
    if args.units == "m" and distance_m > 10 * reach_m:
        raise CompensationError(
            f"--target {given} m is {distance_m:g} m from the "
            f"base, far beyond the arm's reach ({reach_m:.2f} m): millimetres? add --units mm"
        )
    if args.units == "mm" and distance_m < 0.01 * reach_m:
        raise CompensationError(
            f"--target {given} mm is {distance_m * 1e3:g} mm from the base's origin, inside "
            f"the arm's base (its reach is {reach_m * 1e3:.0f} mm): metres? drop --units mm"
        )
    pose = np.eye(4)
    pose[:3, 3] = args.target * scale
    if args.rpy is None and position_only:  # the position only: rpy None
        return pose, None
    rpy = np.deg2rad(args.rpy) if args.rpy is not None else np.array([np.pi, 0.0, 0.0])
    pose[:3, :3] = pin.rpy.rpyToMatrix(*rpy)
    return pose, rpy


def _sigma(model, x, covariance, q: np.ndarray) -> dict:
    """The predicted uncertainty at the compensated pose: σ and its axes in mm (None: no covariance)."""
    if covariance is None:
        return {"predicted_sigma_mm": None, "predicted_sigma_axes_mm": None}
    from study.calibration import axis_sigma_mm, point_covariance, sigma_mm_from_covariance

    point = point_covariance(model, x, covariance, q)
    return {
        "predicted_sigma_mm": float(sigma_mm_from_covariance(point)[0]),
        "predicted_sigma_axes_mm": axis_sigma_mm(point)[0].tolist(),
    }


def _notes(folder, robot, model, q: np.ndarray) -> tuple[list[str], str | None]:
    """The notes (each also a warning line on stderr) and the commanded posture's group.

    The group is ``study predict``'s (:func:`study.measurements.posture_groups`, against the
    folder's ``training_postures.csv``; None without one). ``out of range`` adds a note
    naming the joint farthest beyond its training range: the calibration extrapolates there.
    """
    from study.models import frame_notes

    from ._predict import training_postures

    notes = frame_notes(model)
    trained = training_postures(folder, len(q))
    group = None
    if trained is not None:
        from study.measurements import posture_groups

        group = str(posture_groups(trained, q)[0])
        if group == "out of range":
            notes.append(_beyond(robot, trained, q))
    for note in notes:
        print(f"study compensate: warning: {note}", file=sys.stderr)
    return notes, group


def _beyond(robot, trained: np.ndarray, q: np.ndarray) -> str:
    """The note of a commanded posture outside the training postures' range."""
    low, high = trained.min(axis=0), trained.max(axis=0)
    j = int(np.argmax(np.maximum(low - q, q - high)))
    scale, unit = (1.0, "m") if robot.joint_kinds[j] == "prismatic" else (180 / np.pi, "deg")
    return (
        f"the commanded joints leave the training postures' range: {robot.joint_names[j]} at "
        f"{q[j] * scale:.4g} {unit}, trained on {low[j] * scale:.4g} to {high[j] * scale:.4g} "
        f"{unit}; the calibration extrapolates there (see predicted_sigma_mm): give a target, "
        "or an --rpy, that the measured postures cover"
    )


def run(args: argparse.Namespace) -> int:
    """Solve the nominal and the compensated joint angles; print them as JSON."""
    from study.compensation import compensate, nearest_posture, seeded_ik
    from study.export import load_calibration, load_covariance
    from study.models import CompliantModel

    from ._drift import compensate_value
    from ._newmeasure import compensated_with_map, sigma_new
    from ._predict import training_postures

    robot, model, x = load_calibration(args.calibration)
    value = compensate_value(args, model)  # the drift variable at the target, or None
    if args.strategy == "first-order":
        require_dh_table(robot, "--strategy first-order (the D-H error model)", "use --strategy ik")
    covariance = load_covariance(args.calibration, model.names)
    # the paper's cell (approach = "down"): the tool pointing down
    pose, rpy = _target_pose(args, robot.reach_m, position_only=not robot.approach_down)
    label = "target " + ",".join(f"{v:g}" for v in args.target) + f" {args.units}"
    free = rpy is None  # the orientation free
    # the IK starts at the training posture nearest the target: the branch the arm was measured on
    trained = training_postures(args.calibration, len(robot.joint_names))
    seed = None if trained is None else nearest_posture(robot, trained, pose, free)
    q_nominal = seeded_ik(robot, pose, seed, label, free)
    q_calibrated, map_variance = compensated_with_map(
        args.calibration,
        model,
        x,
        pose,
        lambda aimed: compensate(
            robot, model, x, aimed, args.strategy, label, args.payload_kg, free, value, seed
        ),
    )
    poses = q_calibrated if value is None else model.with_column(q_calibrated[None], value)
    new = sigma_new(args.calibration, model, x, covariance, poses, map_variance)
    notes, group = _notes(args.calibration, robot, model, q_calibrated)
    print(
        json.dumps(
            {
                "target_m": pose[:3, 3].tolist(),
                "rpy_deg": None if rpy is None else np.rad2deg(rpy).tolist(),
                "strategy": args.strategy,
                "payload_kg": args.payload_kg,
                **({} if value is None else {model.variable: value}),
                "compliance": isinstance(model, CompliantModel),
                "q_nominal_rad": q_nominal.tolist(),
                "q_calibrated_rad": q_calibrated.tolist(),
                "joint_names": robot.joint_names,
                "notes": notes,
                **_sigma(model, x, covariance, poses),
                "residual_map": map_variance is not None,
                "posture_group": group,
                "new_measurement_sigma_mm": None if new is None else float(new[0]),
            },
            indent=2,
        )
    )
    return 0
