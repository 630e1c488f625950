"""``study predict``: the points a calibration predicts for a measurement file, and the errors."""

from __future__ import annotations

import argparse

import numpy as np

from ._drift import add_drift_values
from ._parser import add_calibration, add_force


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Declare ``study predict`` and its options."""
    p = subparsers.add_parser(
        "predict", help="predict measured points of a file with a calibration"
    )
    add_calibration(p)
    p.add_argument(
        "--measurements",
        required=True,
        help="a measurement CSV (its x,y,z are compared; its payload_kg column, if any, "
        "loads a calibration with compliances)",
    )
    p.add_argument("--mapping", help="column mapping, as for 'study calibrate'")
    p.add_argument(
        "--out",
        required=True,
        help="the CSV to write: line, predicted x,y,z (m), error_mm, the predicted "
        "uncertainty sigma_mm, sx_mm, sy_mm, sz_mm (when the folder has covariance.json), "
        "sigma_new_mm (a new measurement's, when it has new_measurement.json) and "
        "posture_group: repeated, new or out of range against the calibration's training "
        "postures (when the folder has training_postures.csv)",
    )
    add_force(p, "file")
    add_drift_values(p)
    p.set_defaults(func=run)
    return p


def _sigma_columns(folder, model, x, q, map_variance=None) -> tuple[list[str], np.ndarray | None]:
    """The predicted-uncertainty columns' names and values (N, 4 or 5), mm, or none for old folders.

    ``sigma_mm`` and its axes (the model's prediction), then ``sigma_new_mm`` (a new
    measurement there: :mod:`study.cli._newmeasure`) when the folder has
    ``new_measurement.json``.
    """
    from study.calibration import axis_sigma_mm, point_covariance, sigma_mm_from_covariance
    from study.export import COVARIANCE_FILE, load_covariance

    from ._newmeasure import sigma_new

    covariance = load_covariance(folder, model.names)
    if covariance is None:
        print(f"note: {folder} has no {COVARIANCE_FILE} (an older calibration): no sigma columns")
        return [], None
    point = point_covariance(model, x, covariance, q)
    values = np.column_stack([sigma_mm_from_covariance(point), axis_sigma_mm(point)])
    names = ["sigma_mm", "sx_mm", "sy_mm", "sz_mm"]
    new = sigma_new(folder, model, x, covariance, q, map_variance)
    if new is None:
        return names, values
    return [*names, "sigma_new_mm"], np.column_stack([values, new])


def _groups(folder, q: np.ndarray) -> np.ndarray | None:
    """Each row's posture group relative to the calibration's training postures, or None."""
    from study.measurements import posture_groups

    trained = training_postures(folder, q.shape[1])
    return None if trained is None else posture_groups(trained, q)


def training_postures(folder, n_joints: int) -> np.ndarray | None:
    """The folder's ``training_postures.csv`` (M, n_joints), or None (written before it existed)."""
    from pathlib import Path

    from study.export import POSTURES_FILE
    from study.planning import read_plan

    path = Path(folder) / POSTURES_FILE
    return read_plan(path, n_joints) if path.is_file() else None


def _group_summary(groups: np.ndarray | None, error_mm: np.ndarray) -> str:
    """``repeated N: R mm, new ..``: the RMS per posture group, for the printed line."""
    from study.measurements import group_rms_mm

    if groups is None:
        return ""
    parts = [
        f"{name} {int(np.sum(groups == name))}: {rms:.4f} mm"
        for name, rms in group_rms_mm(groups, error_mm).items()
        if rms is not None
    ]
    return "; by posture group (against the training postures): " + ", ".join(parts)


def run(args: argparse.Namespace) -> int:
    """Predict each row's point, write ``line,x,y,z,error_mm[,sigma_mm,..]`` atomically, print the RMS."""
    from study.calibration import model_inputs
    from study.export import load_calibration, output_file

    from ._drift import with_values
    from ._newmeasure import map_correction
    from ._parser import read_for_calibration

    robot, model, x = load_calibration(args.calibration)
    measurements = read_for_calibration(
        args.measurements, args.mapping, robot, model, args.calibration
    )
    poses = model_inputs(model, with_values(args, model, measurements))
    predicted = model.positions(poses, x)
    mapped = map_correction(args.calibration, model, x, measurements.q)
    if mapped is not None:  # the residual map's correction, turned into the measuring frame
        predicted = predicted + mapped[0]
    error_mm = np.linalg.norm(predicted - measurements.positions_m, axis=1) * 1e3
    names, sigma = _sigma_columns(
        args.calibration, model, x, poses, None if mapped is None else mapped[1]
    )
    groups = _groups(args.calibration, measurements.q)
    with output_file(args.out, args.force) as temporary:
        group_column = [] if groups is None else ["posture_group"]
        lines = [",".join(["line", "x", "y", "z", "error_mm", *names, *group_column])]
        for i, (row, p, e) in enumerate(zip(measurements.rows, predicted, error_mm, strict=True)):
            cells = [str(int(row)), *(repr(float(v)) for v in p), repr(float(e))]
            cells += [] if sigma is None else [repr(float(v)) for v in sigma[i]]
            cells += [] if groups is None else [str(groups[i])]
            lines.append(",".join(cells))
        temporary.write_text("\n".join(lines) + "\n", encoding="utf-8")
    summary = (
        ""
        if sigma is None
        else f", predicted sigma RMS {np.sqrt(np.mean(sigma[:, 0] ** 2)):.4f} mm"
    )
    if sigma is not None and "sigma_new_mm" in names:
        ratio = np.mean((error_mm / sigma[:, -1]) ** 2)
        summary += f", sigma_new RMS {np.sqrt(np.mean(sigma[:, -1] ** 2)):.4f} mm (mean (e/sigma_new)^2 {ratio:.3g})"
    print(
        f"wrote {args.out}: {len(measurements)} rows, RMS error {np.sqrt(np.mean(error_mm**2)):.4f} mm, "
        f"max {error_mm.max():.4f} mm{summary}{_group_summary(groups, error_mm)}"
    )
    return 0
