"""``study register``: re-register a moved measuring device, the arm of a calibration kept.

The calibration's arm parameters are kept exactly; the measurement frame (the base in
the device's frame) is refitted to rows measured from the moved device, and with
``--tool-point unknown`` the marker too (:func:`study.calibration.register`). The output
is a calibration folder that ``study predict`` and ``study compensate`` take; the
calibration's residual map (kept in the base frame) is carried into it.
"""

from __future__ import annotations

import argparse

from ._parser import add_calibration, add_force, fraction


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Declare ``study register`` and its options."""
    p = subparsers.add_parser(
        "register",
        help="re-register a moved measuring device: refit a calibration's measurement frame",
    )
    add_calibration(p)
    p.add_argument(
        "--measurements",
        required=True,
        help="rows measured from the moved device (a measurement CSV; its payload_kg column, "
        "if any, for a calibration with compliances)",
    )
    p.add_argument("--mapping", help="column mapping, as for 'study calibrate'")
    p.add_argument(
        "--tool-point",
        choices=("known", "unknown"),
        default="known",
        help="known: the calibration's measured point (marker) is kept (default); unknown: "
        "refitted too (a marker put back on the flange)",
    )
    p.add_argument(
        "--holdout",
        type=fraction,
        default=0.0,
        help="fraction of the rows held out for judging, in [0, 1) (default 0)",
    )
    p.add_argument("--seed", type=int, default=0, help="seeds the holdout split (default 0)")
    p.add_argument(
        "--out", required=True, help="the calibration folder to write (refused if it exists)"
    )
    add_force(p, "output folder")
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    """Read the calibration and the rows, refit the frame, write the folder, print the move."""
    import time

    from study.calibration import register
    from study.export import (
        calibration_identified,
        load_calibration,
        load_covariance,
        load_residual_map,
        output_folder,
        write_registration,
    )

    from ._parser import read_for_calibration

    start = time.perf_counter()
    robot, model, x = load_calibration(args.calibration)
    fitted_map = load_residual_map(args.calibration)  # a damaged one refused before it is carried
    measurements = read_for_calibration(
        args.measurements, args.mapping, robot, model, args.calibration, frame="device"
    )
    # the map's mean at the rows (base frame): the frame is fitted to the arm and the map
    correction = None if fitted_map is None else fitted_map.predict(measurements.q)[0]
    registration = register(
        model,
        x,
        measurements,
        args.tool_point,
        load_covariance(args.calibration, model.names),
        calibration_identified(args.calibration),
        args.holdout,
        args.seed,
        correction,
    )
    registration.result.timing_s["total_s"] = time.perf_counter() - start
    with output_folder(args.out, args.force) as folder:
        report = write_registration(folder, args.calibration, robot, measurements, registration)
    _print_summary(args, report)
    return 0


def _print_summary(args: argparse.Namespace, report: dict) -> None:
    """The station's move, the residual, the marker."""
    move, res = report["station_move"], report["residuals"]
    after = res["train"]["after"]
    t = ", ".join(f"{v:.3f}" for v in move["translation_mm"])
    held = res["holdout"]["after"]
    print(
        f"re-registered {args.calibration} ({report['robot']}) from {after['rows']} rows of "
        f"{args.measurements}: the station moved {move['distance_mm']:.3f} mm ({t} mm) and "
        f"turned {move['rotation_deg']:.4f} deg; residual RMS {after['rms_mm']:.4f} mm, mean "
        f"|e| {after['mean_mm']:.4f} mm, max {after['max_mm']:.4f} mm"
        + (f"; held-out RMS {held['rms_mm']:.4f} mm ({held['rows']} rows)" if held["rows"] else "")
        + f"; wrote {args.out}"
    )
    if report["residual_map"] is not None:
        print(
            f"  residual map carried ({report['residual_map']['frame']} frame): predict turns "
            "it with this station's rotation"
        )
    marker = report["marker_mm"]
    if marker is not None:
        before = ", ".join(f"{v:.3f}" for v in marker["before"])
        now = ", ".join(f"{v:.3f}" for v in marker["after"])
        print(f"  marker ({', '.join(report['refitted'][:3])}): {before} -> {now} mm")
