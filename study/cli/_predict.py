"""``study predict``: the points a calibration predicts for a measurement file, and the errors."""

from __future__ import annotations

import argparse

import numpy as np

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
        "--out", required=True, help="the CSV to write: line, predicted x,y,z (m), error_mm"
    )
    add_force(p, "file")
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    """Predict each row's point, write ``line,x,y,z,error_mm`` atomically, print the RMS."""
    from study.calibration import model_inputs
    from study.export import load_calibration, output_file
    from study.measurements import read_measurements

    robot, model, x = load_calibration(args.calibration)
    frame = "device" if model.measurement_frame == "unknown" else "base"
    measurements = read_measurements(
        args.measurements, mapping=args.mapping, robot=robot, frame=frame
    )
    predicted = model.positions(model_inputs(model, measurements), x)
    error_mm = np.linalg.norm(predicted - measurements.positions_m, axis=1) * 1e3
    with output_file(args.out, args.force) as temporary:
        lines = ["line,x,y,z,error_mm"]
        for row, p, e in zip(measurements.rows, predicted, error_mm, strict=True):
            lines.append(",".join([str(int(row)), *(repr(float(v)) for v in p), repr(float(e))]))
        temporary.write_text("\n".join(lines) + "\n", encoding="utf-8")
    print(
        f"wrote {args.out}: {len(measurements)} rows, RMS error {np.sqrt(np.mean(error_mm**2)):.4f} mm, max {error_mm.max():.4f} mm"
    )
    return 0
