"""``study simulate``: measurements of a hidden true robot, written as a measurement CSV."""

from __future__ import annotations

import argparse

import numpy as np

from ._parser import (
    add_force,
    add_payload_com,
    add_robot,
    floats_type,
    fraction,
    non_negative,
    positive_int,
)


def _truth_help() -> str:
    """The help of ``--truth``: the truth kinds, what each needs, the real calibrations."""
    from study.resources import DATA_ENV
    from study.simulation import FACTORY_FILES, TRUTH_KINDS

    return (
        f"the hidden true robot: {'; '.join(TRUTH_KINDS.values())}. factory-like: a UR5 drawn "
        "with real UR5s' link errors; offsets: random D-H offsets; factory:NAME: "
        f"{', '.join(FACTORY_FILES)} (read from ${DATA_ENV}) or a .yaml path; "
        "placement-errors: seeded errors on every joint placement. A robot file with a [dh] "
        "table has a 6R D-H table; a [chain] or [dh_table] one has not (default: "
        "factory-like:seed=1 with a 6R D-H table, else placement-errors:seed=1, one robot "
        "whatever --seed)"
    )


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Declare ``study simulate`` and its options."""
    p = subparsers.add_parser(
        "simulate", help="write simulated measurements of a hidden true robot"
    )
    add_robot(p)
    p.add_argument("--truth", help=_truth_help())
    p.add_argument(
        "--poses",
        type=positive_int,
        help="measured configurations, drawn feasible: in the joint limits, no self-collision "
        "(where the robot has a collision model), above the mounting plane where the robot "
        "file's [workcell] declares one (the URs': 5 cm above z = 0) (default 50)",
    )
    p.add_argument(
        "--poses-from",
        help="measure at these poses instead: a plan.csv (header q1..qn for the robot's n "
        "joints, rad, m for a prismatic joint) from 'study plan'",
    )
    p.add_argument(
        "--noise-mm",
        type=non_negative,
        default=0.02,
        help="position noise sigma per axis, mm (default 0.02)",
    )
    p.add_argument(
        "--orientation-noise-deg",
        type=non_negative,
        help="also write measured orientations, with this noise",
    )
    p.add_argument(
        "--outliers", type=fraction, default=0.0, help="fraction of rows with a gross error"
    )
    p.add_argument(
        "--outlier-mm", type=non_negative, default=5.0, help="size of a gross error, mm (default 5)"
    )
    p.add_argument(
        "--device-pose",
        type=floats_type(6, "--device-pose"),
        help="x,y,z (m),roll,pitch,yaw (deg) of the base in the device frame",
    )
    p.add_argument(
        "--marker-mm",
        type=floats_type(3, "--marker-mm"),
        help="measured point in the tool frame, mm",
    )
    _add_payload_options(p)
    p.add_argument(
        "--seed",
        type=int,
        default=0,
        help="seeds the poses, noise and payloads, and a truth without a seed of its own (default 0)",
    )
    p.add_argument("--out", required=True, help="the measurement CSV to write")
    add_force(p, "file")
    p.set_defaults(func=run)
    return p


def _check_compliance_count(compliance: np.ndarray | None, robot) -> None:
    """``--truth-compliance`` has one value per joint of ``robot``, else a usage error."""
    n = int(robot.model.nv)
    if compliance is not None and len(compliance) != n:
        text = ",".join(f"{c:g}" for c in compliance)
        from study.errors import ConfigError

        raise ConfigError(
            f"--truth-compliance: expected {n} comma-separated finite numbers (one per joint "
            f"of {robot.name}), found {text!r}"
        )


def _add_payload_options(p: argparse.ArgumentParser) -> None:
    """``--truth-compliance``, ``--payload-kg``, ``--payload-com-mm``."""
    p.add_argument(
        "--truth-compliance",
        type=floats_type(None, "--truth-compliance"),
        help="joint compliances of the true robot, rad/Nm, one per joint, c1..c6 on a UR (e.g. "
        "0,1e-5,2e-5,1e-4,1e-4,1e-4), c1..cn on a serial arm (m/N for a prismatic joint): "
        "its joints twist under gravity and payload (default: rigid)",
    )
    p.add_argument(
        "--payload-kg",
        help="the mass at the tool, kg: a value (2) or a range low:high (0:5) drawn per pose; "
        "written as the payload_kg column (default: none)",
    )
    add_payload_com(p)


def _measured_frame(args: argparse.Namespace, tool_in_base: np.ndarray) -> np.ndarray:
    """The frames the device sees, (N, 4, 4): the marker on the tool, in the device frame."""
    if args.marker_mm is not None:
        marker = np.eye(4)
        marker[:3, 3] = args.marker_mm * 1e-3
        tool_in_base = tool_in_base @ marker
    if args.device_pose is not None:
        from study.kinematics._ur import _homogeneous, _rpy

        v = args.device_pose
        base_in_device = _homogeneous(_rpy(*np.deg2rad(v[3:])), v[:3])
        tool_in_base = base_in_device @ tool_in_base
    return tool_in_base


def _poses(args: argparse.Namespace, robot, rng: np.random.Generator) -> np.ndarray:
    """The configurations to measure (N, n_joints), rad: feasible draws, or a plan's rows."""
    from study.errors import ConfigError, MeasurementError
    from study.kinematics import FeasibilityChecker, sample_feasible

    if args.poses_from is None:
        n = 50 if args.poses is None else args.poses
        return sample_feasible(robot, n, rng, FeasibilityChecker(robot))
    if args.poses is not None:
        raise ConfigError("--poses and --poses-from: give one (the plan sets the poses)")
    from study.planning import read_plan

    q = read_plan(args.poses_from, robot.n_joints)
    lower, upper = robot.model.lowerPositionLimit, robot.model.upperPositionLimit
    outside = np.argwhere((q < lower) | (q > upper))
    if outside.size:
        row, j = (int(v) for v in outside[0])
        raise MeasurementError(
            f"{args.poses_from} line {row + 2}, column 'q{j + 1}': found {q[row, j]:.6g}; "
            f"expected within {robot.name}'s limits [{lower[j]:.6g}, {upper[j]:.6g}] of joint "
            f"{robot.model.names[j + 1]!r} (a plan for another robot?)"
        )
    return q


def run(args: argparse.Namespace) -> int:
    """Measure a true robot at feasible (or planned) poses with a noisy device; write the CSV atomically."""
    from study.export import output_file, write_measurements
    from study.kinematics import NO_COLLISION_MODEL, load_robot
    from study.measurements import Measurements
    from study.simulation import (
        MeasuringDevice,
        default_truth,
        draw_payloads,
        make_truth,
        payload_range,
    )

    from ._parser import payload_com_m

    robot = load_robot(args.robot)
    _check_compliance_count(args.truth_compliance, robot)
    spec = args.truth or default_truth(robot)
    streams = [np.random.default_rng(s) for s in np.random.SeedSequence(args.seed).spawn(4)]
    truth = make_truth(robot, spec, streams[0])
    if args.truth_compliance is not None:
        truth = truth.with_compliance(args.truth_compliance, payload_com_m(args, robot))
    q = _poses(args, robot, streams[1])
    payload = None
    if args.payload_kg is not None:
        payload = draw_payloads(payload_range(args.payload_kg), len(q), streams[3])
    device = MeasuringDevice(
        noise_m=args.noise_mm * 1e-3,
        orientation_noise_rad=np.deg2rad(args.orientation_noise_deg or 0.0),
        outlier_fraction=args.outliers,
        outlier_m=args.outlier_mm * 1e-3,
    )
    measured = _measured_frame(args, truth.tool_pose(q, 0.0 if payload is None else payload))
    positions, rotations, outliers = device.measure(measured, streams[2])
    quaternions = None
    if args.orientation_noise_deg is not None:
        from scipy.spatial.transform import Rotation

        xyzw = Rotation.from_matrix(rotations).as_quat()
        quaternions = np.column_stack([xyzw[:, 3], xyzw[:, :3]])
    with output_file(args.out, args.force) as temporary:
        write_measurements(
            temporary, Measurements.from_arrays(q, positions, quaternions, payload_kg=payload)
        )
    print(
        f"wrote {args.out}: {len(q)} poses of {truth.description}, noise {args.noise_mm} mm"
        + (f", payloads {args.payload_kg} kg" if payload is not None else "")
        + (f", outlier lines {[int(i) + 2 for i in outliers]}" if len(outliers) else "")
    )
    if not robot.has_collision_model:
        print(f"  note: {NO_COLLISION_MODEL} (built from its D-H table); joint limits only")
    return 0
