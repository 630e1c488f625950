"""``study check``: the model check of the foundation, as JSON on stdout."""

from __future__ import annotations

import argparse
import json

import numpy as np

from ._parser import add_robot, positive_int, require_dh_table


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Declare ``study check`` and its options."""
    p = subparsers.add_parser(
        "check",
        help="the model check: D-H vs URDF, CasADi vs Pinocchio, first-order model, identifiability",
    )
    add_robot(p)
    p.add_argument(
        "--poses", type=positive_int, default=50, help="random configurations checked (default 50)"
    )
    p.add_argument("--seed", type=int, default=0, help="seeds the configurations (default 0)")
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    """The foundation's model check: D-H vs URDF, CasADi vs Pinocchio, ΔP = N·Δp, identifiability."""
    from study.calibration import analyse
    from study.kinematics import DHOffsets, load_robot, parameter_names
    from study.models import SymbolicModel, first_order_check

    robot = load_robot(args.robot)
    require_dh_table(
        robot,
        "study check (D-H vs URDF, the CasADi D-H model)",
        "study calibrate takes it with --model dh (its derived D-H table), registration, offsets, "
        "complete or auto",
    )
    rng = np.random.default_rng(args.seed)
    q = robot.sample_configurations(args.poses, rng)
    offsets = DHOffsets.from_vector(
        rng.normal(0, 1, 24) * np.where(np.arange(24) // 6 % 2 == 0, np.deg2rad(0.05), 0.5e-3)
    )
    symbolic = SymbolicModel.for_robot(robot)
    casadi_gap = np.max(
        np.abs(symbolic.positions(q, offsets.to_vector()) - robot.tool_position(q, offsets))
    )
    report = analyse(symbolic.jacobians(q, np.zeros(24)).reshape(-1, 24), parameter_names())
    out = {
        "robot": robot.name,
        "poses": args.poses,
        "seed": args.seed,
        "casadi_vs_pinocchio_max_m": float(casadi_gap),
        "first_order_check": first_order_check(robot, offsets, q),
        "identifiability": {k: v for k, v in report.summary().items() if k != "singular_values"},
    }
    print(json.dumps(out, indent=2))
    return 0
