"""``study plan``: N feasible poses chosen for the accuracy they buy at the targets.

Writes ``plan.csv`` (``q1..qn`` in rad, in measuring order), ``plan.json`` beside it
(each method's criteria and predicted σ per target, the Pareto front) and
``plan_front.png`` (the GA's front of predicted accuracy against measuring time).
With ``--after FOLDER`` (a calibration folder) the N poses are chosen to add to the ones
that calibration was fitted on (its ``training_postures.csv``): every figure is then of
the union.
"""

from __future__ import annotations

import argparse
from contextlib import ExitStack
from pathlib import Path

import numpy as np

from ._parser import (
    ChoicesOf,
    add_force,
    add_robot,
    floats,
    floats_type,
    positive_int,
    require_dh_table,
)


def named_point(text: str) -> tuple[str, np.ndarray]:
    """An argparse type: ``NAME=x,y,z`` (mm), e.g. ``A=515.5,0,132.5``."""
    name, sep, xyz = text.partition("=")
    if not sep or not name.strip():
        raise argparse.ArgumentTypeError(f"expected NAME=x,y,z (mm), found {text!r}")
    return name.strip(), floats(xyz, 3, f"--targets-mm {name.strip()}")


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Declare ``study plan`` and its options."""
    p = subparsers.add_parser(
        "plan", help="choose N feasible poses to measure, for the accuracy at the targets"
    )
    add_robot(p)
    p.add_argument("--poses", type=positive_int, required=True, help="poses to measure, N")
    p.add_argument(
        "--out", required=True, help="plan.csv to write (plan.json, plan_front.png beside it)"
    )
    p.add_argument(
        "--targets-mm",
        type=named_point,
        action="append",
        help="NAME=x,y,z: a target in the base frame, mm, tool pointing down; repeat for "
        "several (default: the paper's A=515.5,0,132.5 and B=432.3,256.7,132.5; a serial "
        "arm's: mid, the tool at the middle of the joint limits; its targets are points, the "
        "tool in any orientation)",
    )
    criterion = p.add_argument(
        "--criterion",
        default="targets",
        help="targets: predicted RMS error at the targets (default); d-optimal; o1, o3: "
        "Sun & Hollerbach's observability indices",
    )
    criterion.choices = ChoicesOf("study.planning", "CRITERIA")  # imported only if looked at
    p.add_argument(
        "--model",
        choices=("complete", "dh"),
        default="complete",
        help="the model to be fitted (a serial arm: complete, its joint-placement errors)",
    )
    p.add_argument(
        "--candidates",
        type=positive_int,
        default=5000,
        help="feasible candidates drawn to choose from (default 5000)",
    )
    p.add_argument(
        "--tracker-m",
        type=floats_type(3, "--tracker-m"),
        help="x,y,z of the tracker in the base frame, m: also test the line of sight and "
        "the marker's incidence (default: the robot file's [workcell] tracker_position_m, "
        "else no tracker tests; needs the robot's collision meshes: not a [dh_table] robot)",
    )
    p.add_argument("--seed", type=int, default=0, help="seeds candidates, baseline and GA")
    p.add_argument(
        "--after",
        metavar="FOLDER",
        help="a folder written by 'study calibrate': choose the N poses to add to the "
        "postures it was fitted on (its training_postures.csv); the figures are the union's",
    )
    add_force(p, "plan")
    p.set_defaults(func=run)
    return p


def _targets_m(args: argparse.Namespace) -> dict | None:
    """The targets (name -> (3,) m), None for the default; a repeated name is an error."""
    from study.errors import ConfigError

    if not args.targets_mm:
        return None
    out = {}
    for name, xyz_mm in args.targets_mm:
        if name in out:
            raise ConfigError(f"--targets-mm {name}: given twice; expected distinct names")
        out[name] = tuple(float(v) * 1e-3 for v in xyz_mm)
    return out


def _paths(args: argparse.Namespace) -> tuple[Path, Path, Path]:
    """plan.csv, plan.json and plan_front.png; refused before any work if one exists."""
    from study.errors import OutputError

    csv_path = Path(args.out)
    paths = (
        csv_path,
        csv_path.with_suffix(".json"),
        csv_path.with_name(csv_path.stem + "_front.png"),
    )
    if csv_path.suffix != ".csv":
        raise OutputError(f"--out {csv_path}: expected a .csv file name")
    for path in paths:
        if path.exists() and not args.force:
            raise OutputError(f"{path}: exists already; pass --force to replace it")
    return paths


def given_postures(folder: str, robot) -> np.ndarray:
    """The training postures (G, n) of the calibration folder ``folder``, for ``--after``.

    Raises:
        ConfigError: the folder, or its ``training_postures.csv``, is missing, or its
            ``parameters.json`` names another robot.
        MeasurementError: the postures file is not ``robot``'s joint table.
    """
    import json

    from study.errors import ConfigError, MeasurementError
    from study.export import POSTURES_FILE
    from study.planning import read_plan

    path = Path(folder) / POSTURES_FILE
    if not path.is_file():
        what = (
            " (a calibration from before they were saved has none: calibrate again)"
            if Path(folder).is_dir()
            else f" ({folder} is not a folder)"
        )
        raise ConfigError(
            f"--after {path}: not found; expected a folder written by 'study calibrate'{what}"
        )
    parameters = Path(folder) / "parameters.json"
    try:
        name = json.loads(parameters.read_text(encoding="utf-8")).get("robot")
    except (OSError, ValueError, AttributeError):
        name = None
    if name is not None and name != robot.name:
        raise ConfigError(
            f"--after {parameters}: a calibration of the {name}; expected one of the "
            f"{robot.name} (--robot)"
        )
    try:
        return read_plan(path, len(robot.joint_names))
    except MeasurementError as error:
        raise MeasurementError(f"--after {error} (a calibration of another robot?)") from None


def _write(paths, result, after: str | None = None) -> None:
    """The three files, each atomically (all three only once the plan is made)."""
    from study.export import output_file, write_json
    from study.planning import CRITERION_LABELS, criterion_key, plan_csv, plan_summary
    from study.viz import plan_plot

    key = criterion_key(result.criterion)
    methods = {m: (v[key], v["path_rad"]) for m, v in result.methods.items()}
    label = CRITERION_LABELS[result.criterion]
    figure = plan_plot(result.front_value, result.front_path_rad, methods, label)
    with ExitStack() as stack:
        csv_tmp, json_tmp, png_tmp = (
            stack.enter_context(output_file(path, True)) for path in paths
        )
        Path(csv_tmp).write_text(plan_csv(result.q, result.n_joints), encoding="utf-8")
        write_json(Path(json_tmp), plan_summary(result, after))
        # as study.viz.save_figure, the format named (the temporary name has no suffix)
        figure.savefig(png_tmp, format="png", dpi=100, metadata={"Software": None})


def run(args: argparse.Namespace) -> int:
    """Plan the poses, write the three files, print each method's figures."""
    from study.errors import ConfigError
    from study.kinematics import load_robot
    from study.planning import plan

    paths = _paths(args)
    targets = _targets_m(args)
    if args.poses > args.candidates:
        raise ConfigError(f"--poses {args.poses}: expected at most --candidates {args.candidates}")
    robot = load_robot(args.robot)
    if args.model == "dh":
        require_dh_table(robot, "--model dh (a D-H table)", "plan for --model complete")
    given = None if args.after is None else given_postures(args.after, robot)
    try:
        result = plan(
            robot,
            args.poses,
            targets_m=targets,
            criterion=args.criterion,
            model=args.model,
            candidates=args.candidates,
            tracker_m=args.tracker_m,
            seed=args.seed,
            given_q=given,
        )
    except ConfigError as error:  # the planner names its argument; name the option
        text = str(error)
        raise ConfigError(f"--{text}" if text.startswith("poses ") else text) from None
    _write(paths, result, args.after)
    _print_summary(result, paths, args)
    return 0


def _print_summary(result, paths, args: argparse.Namespace) -> None:
    """What was written, then each method's figures (after the given poses': the union's)."""
    from study.planning import criterion_key

    key = criterion_key(result.criterion)
    after = ""
    if result.given:
        after = f" to add to the {result.given} postures of {args.after} (figures: the union's)"
    print(
        f"wrote {paths[0]}: {len(result.q)} feasible poses chosen from {result.candidates}"
        f"{after} ({result.rank} parameters identifiable), {paths[1].name}, {paths[2].name}"
    )
    rows = dict(result.methods)
    if result.given:
        rows = {"given alone": result.given_figures, **rows}
    for name, values in rows.items():
        sigma = ", ".join(f"{k} {v:.4f}" for k, v in values["sigma_mm"].items())
        path = f"; path {values['path_rad']:.1f} rad" if "path_rad" in values else ""
        print(f"  {name:>15}: {key} {values[key]:.4g}; predicted sigma {sigma} mm{path}")
