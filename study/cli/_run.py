"""``study run``: a study config (Table 1 and more), or the sweep its list-valued keys make."""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from study.experiment import StudyConfig

import argparse
from pathlib import Path

import numpy as np

from study.errors import StudyError

from ._parser import add_force, add_quiet, positive_int


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Declare ``study run`` and its options."""
    p = subparsers.add_parser(
        "run", help="run a study config (default configs/paper.toml): Table 1 and more"
    )
    p.add_argument(
        "config", nargs="?", default=None, help="a study TOML (default configs/paper.toml)"
    )
    p.add_argument("--out", help="output folder (default runs/<config name>)")
    p.add_argument("--seed", type=int, help="replace the config's seed")
    p.add_argument(
        "--workers", type=positive_int, help="worker processes for a sweep (default: the config's)"
    )
    p.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="run a sweep on Dask distributed: a scheduler's address (tcp://host:8786), or "
        "'local' for a LocalCluster of --workers processes; the same reports as --workers "
        "(needs the extra: pip install 'study[dask]'; study help cluster)",
    )
    add_force(p, "output folder")
    add_quiet(p)
    p.set_defaults(func=run)
    return p


def check_study_inputs(config: StudyConfig, grid: list[StudyConfig]) -> None:
    """Refuse, before anything is written, a robot that does not load or a target the nominal robot cannot reach.

    The messages name the config file and the key.

    Raises:
        StudyError: the robot's or the IK's error, prefixed with the file and key.
    """
    from study.compensation import solve_ik, tool_down_pose
    from study.kinematics import load_robot

    seen = set()
    for point in grid:
        try:
            robot = load_robot(point.robot)
        except StudyError as error:
            raise type(error)(f"{config.source}: key 'robot': {error}") from None
        for name, xyz_mm in point.experiment.targets_mm.items():
            if (point.robot, name, tuple(xyz_mm)) in seen:
                continue
            seen.add((point.robot, name, tuple(xyz_mm)))
            label = f"{config.source} [experiment]: key 'targets_mm.{name}': target {name}"
            solve_ik(robot, robot.model, tool_down_pose(np.array(xyz_mm) * 1e-3), label=label)


def run(args: argparse.Namespace) -> int:
    """Load the config, check its inputs, run the study (or the sweep) with its figures."""
    from study.experiment import expand_grid, load_config, run_one, run_sweep
    from study.viz import study_figures, sweep_plot

    config = load_config(args.config)
    if args.seed is not None:
        import dataclasses

        config = dataclasses.replace(config, seed=args.seed)
    out = Path(args.out) if args.out else Path("runs") / config.name
    grid = expand_grid(config)
    check_study_inputs(config, grid)
    if len(grid) > 1:
        return run_sweep(
            config,
            grid,
            out,
            args.force,
            args.workers,
            not args.quiet,
            figures=study_figures,
            sweep_figure=sweep_plot,
            scheduler=args.scheduler,
        )
    return run_one(config, out, args.force, not args.quiet, figures=study_figures)
