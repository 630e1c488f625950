"""``study view``: a 3-D scene (meshcat static HTML) of a calibration at the paper's targets."""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from ._parser import add_calibration


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Declare ``study view`` and its options."""
    p = subparsers.add_parser(
        "view", help="write a 3-D scene (meshcat static HTML) of a calibration"
    )
    add_calibration(p)
    p.add_argument(
        "--out",
        help="the HTML file to write (default CALIBRATION/scene.html, replaced if it exists)",
    )
    p.add_argument("--force", action="store_true", help="replace an existing --out file")
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    """Compensate the paper's targets with the calibration; draw the postures and tool frames.

    Nothing is measured at the targets: the arrows are the correction compensation makes
    (the nominal tool point at the compensated q − the target), labelled so. With a fitted
    marker (``--tool-point unknown``) the marker is drawn on the tool, to scale, and no
    correction: the nominal model has no marker to compare with.
    """
    from study.compensation import compensate, tool_down_pose
    from study.experiment import PAPER_TARGETS_MM
    from study.export import load_calibration, output_file
    from study.viz import compensated_posture, tool_marker, write_scene

    robot, model, x = load_calibration(args.calibration)
    calibrated = model.pinocchio_model(x)
    postures, frames, targets, markers = [], [], [], []
    for name, xyz_mm in PAPER_TARGETS_MM.items():
        pose = tool_down_pose(np.array(xyz_mm) * 1e-3)
        q = compensate(robot, model, x, pose, "ik", f"target {name}")
        posture, tool_frames = compensated_posture(robot, calibrated, name, q)
        postures.append(posture)
        frames += tool_frames
        targets.append(pose[:3, 3])
        markers.append(tool_marker(robot, calibrated, f"{name} marker", q))
    marker = model.tool_point == "unknown"
    with output_file(_out(args), args.force or args.out is None) as temporary:
        write_scene(
            temporary,
            robot,
            postures,
            frames,
            np.array(targets),
            None if marker else np.array([m.tool_origin_m for m in markers]),
            title=f"calibration {args.calibration}",
            markers=markers if marker else (),
            error_label="correction (the nominal tool point at the compensated q − target; "
            "predicted, not measured)",
        )
    print(f"wrote {_out(args)}")
    return 0


def _out(args: argparse.Namespace) -> Path:
    """The page to write: ``--out``, or CALIBRATION/scene.html."""
    return Path(args.out) if args.out else Path(args.calibration) / "scene.html"
