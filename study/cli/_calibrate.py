"""``study calibrate``: calibrate from a measurement file into a calibration folder.

Every setting a study config's ``[calibration]`` and ``[ga]`` sections can set has an
option here of the same name (``prior_length_mm``: ``--prior-length-mm``), and both
become :class:`~study.calibration.CalibrationSettings` through one builder,
:func:`study.calibration.calibration_settings_from`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from study.calibration import CalibrationSettings

import argparse
import sys
import time

from ._drift import add_drift
from ._newmeasure import add_beyond_geometry
from ._parser import (
    add_force,
    add_payload_com,
    add_quiet,
    add_robot,
    fraction,
    non_negative,
    non_negative_int,
    positive,
    positive_int,
    probability,
)

#: What ``--model`` takes (registration and offsets: a serial arm's names).
MODEL_NAMES = (
    "dh",
    "complete",
    "frame+tool",
    "theta+frame+tool",
    "registration",
    "offsets",
    "auto",
)


def add_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Declare ``study calibrate`` and its options."""
    p = subparsers.add_parser("calibrate", help="calibrate from a measurement file")
    add_robot(p)
    p.add_argument(
        "--measurements",
        required=True,
        help="a measurement CSV (its columns: study help measurements)",
    )
    p.add_argument(
        "--mapping",
        help="column mapping: a TOML file, a name in configs/mappings, or 'x=x1,...,unit=mm'",
    )
    p.add_argument("--out", required=True, help="the output folder (refused if it exists)")
    _add_model_options(p)
    p.add_argument(
        "--compliance",
        action="store_true",
        help="fit joint compliances (rad/Nm) with the geometry: the joints twist under "
        "gravity and the payload (the payload_kg column), the URDF's inertias giving the "
        "torques; the model is then complete unless --model says otherwise",
    )
    add_payload_com(p)
    add_beyond_geometry(p)
    add_drift(p)
    _add_choice_options(p)
    _add_fit_options(p)
    _add_ga_options(p)
    p.add_argument(
        "--seed", type=int, default=0, help="seeds the GA, the holdout split, the folds (default 0)"
    )
    add_force(p, "output folder")
    add_quiet(p)
    p.set_defaults(func=run, figure_process=None)  # set by study.cli.main
    return p


def _add_model_options(p: argparse.ArgumentParser) -> None:
    """The options that choose the model and what it fits.

    ``--method``, ``--model``, ``--orientation-weight-mm-per-deg``, ``--cv``,
    ``--measurement-frame``, ``--tool-point``.
    """
    p.add_argument(
        "--method",
        choices=("ga", "lm", "ga+lm"),
        default="ga+lm",
        help="ga: the paper's genetic algorithm; lm: least squares from the nominal model; "
        "ga+lm: the GA finds the basin, least squares finishes (default)",
    )
    p.add_argument(
        "--model",
        choices=MODEL_NAMES,
        default=None,
        help="dh: the paper's 24 D-H offsets (default; complete with --compliance; on a serial arm "
        "4 per joint of the D-H table derived from its URDF); complete: 6-D errors per link; "
        "frame+tool: only the measurement frame and the measured point; theta+frame+tool: "
        "those and the joint zero offsets; auto: chosen among these on the training rows "
        "(--model-choice); registration, offsets: a serial arm's "
        "frame+tool and theta+frame+tool (robots with [chain], e.g. tiago)",
    )
    p.add_argument(
        "--orientation-weight-mm-per-deg",
        type=non_negative,
        default=0.0,
        help="fit measured orientations too: 1 degree counts like this many mm (default 0: positions only)",
    )
    p.add_argument(
        "--cv",
        type=int,
        default=5,
        help="k of the k-fold cross-validated residuals in the report (default 5; 0: none; "
        "left out above 1000 training rows)",
    )
    p.add_argument(
        "--measurement-frame",
        choices=("known", "unknown"),
        default="known",
        help="known: points are in the robot's base frame (default); unknown: in a device "
        "frame whose pose is fitted too",
    )
    p.add_argument(
        "--tool-point",
        choices=("known", "unknown"),
        default="known",
        help="known: the measured point is the tool frame's origin (default); unknown: a marker "
        "whose offset is fitted too",
    )


def _add_choice_options(p: argparse.ArgumentParser) -> None:
    """How ``--model auto`` chooses: ``--model-choice``, ``--cv-repeats``."""
    p.add_argument(
        "--model-choice",
        choices=("aicc", "gcv", "one_se", "one_se_step", "staged"),
        default=None,
        help="how --model auto chooses on the training rows. staged (default), the one rule "
        "of every arm: at each stage (the geometry; compliance, harmonics and drift; the "
        "residual map) the simplest candidate within one standard error of the best 5-fold "
        "CV RMS, each fold's fit one Gauss-Newton step from the candidate's fit on every "
        "training row (fixed on simulated cells, see study help method). Single-stage rules "
        "among the geometric candidates (and a D-H arm's +compliance), no harmonics, no map: "
        "one_se_step, that one-SE rule; one_se, the same on refitted folds; aicc, the fewest "
        "fitted parameters within 2 of the lowest small-sample AIC (the serial arms' former "
        "default, chosen after consulting the TIAGo's validation file); gcv, within one "
        "standard error of the lowest generalised cross-validation",
    )
    p.add_argument(
        "--cv-repeats",
        type=positive_int,
        default=3,
        help="fold assignments averaged by --model auto's CV (staged, one_se_step, one_se; default 3)",
    )


def _add_fit_options(p: argparse.ArgumentParser) -> None:
    """``--fitness``, ``--loss``, the prior sigmas, ``--holdout``."""
    from study.calibration import CalibrationSettings as S

    p.add_argument(
        "--fitness",
        choices=("absolute", "paper"),
        default="absolute",
        help="the GA's fitness: absolute, the RMS position error in mm (default); paper: eq. 6",
    )
    p.add_argument(
        "--loss",
        choices=("linear", "soft_l1", "huber"),
        default="soft_l1",
        help="least-squares loss; soft_l1 and huber resist outliers (default soft_l1)",
    )
    p.add_argument(
        "--prior-length-mm",
        type=positive,
        default=S.prior_length_mm,
        help="prior sigma of the length offsets, mm: least squares' prior and, times --bound, "
        f"the GA's search box (default {S.prior_length_mm:g})",
    )
    p.add_argument(
        "--prior-angle-deg",
        type=positive,
        default=S.prior_angle_deg,
        help=f"prior sigma of the angle offsets, degrees, likewise (default {S.prior_angle_deg:g})",
    )
    p.add_argument(
        "--holdout",
        type=fraction,
        default=0.0,
        help="fraction of the rows held out for judging, in [0, 1), e.g. 0.3043 = 7 of 23 (default 0)",
    )


def _add_ga_options(p: argparse.ArgumentParser) -> None:
    """The GA's options: the [ga] section of a study config, and ``--ga-poses``."""
    from study.calibration import CalibrationSettings
    from study.calibration import GASettings as G

    p.add_argument(
        "--population", type=positive_int, default=200, help="GA population (default 200)"
    )
    p.add_argument(
        "--generations",
        type=positive_int,
        default=300,
        help="GA generations at most (default 300)",
    )
    p.add_argument(
        "--ga-poses",
        type=positive_int,
        default=CalibrationSettings.ga_poses,
        help="the GA uses at most this many training poses; least squares uses them all "
        f"(default {CalibrationSettings.ga_poses})",
    )
    options = (  # option, type, help
        (
            "--threshold",
            non_negative,
            "the GA stops at this fitness, the paper's step 8, mm with --fitness absolute; "
            "with ga+lm, 0 hands over at the 0.3 mm basin",
        ),
        ("--crossover-probability", probability, "GA crossover probability per pair"),
        ("--mutation-probability", probability, "GA mutation probability per individual"),
        ("--tournament", positive_int, "GA tournament size"),
        ("--eta", positive, "crowding degree of the GA's SBX crossover"),
        ("--bound", positive, "half-width of the GA's search box, in prior sigmas"),
        ("--elite", non_negative_int, "best individuals the GA copies into each generation"),
    )
    for option, kind, text in options:
        default = getattr(G, option[2:].replace("-", "_"))
        p.add_argument(option, type=kind, default=default, help=f"{text} (default {default:g})")


def settings_from_args(args: argparse.Namespace) -> CalibrationSettings:
    """The :class:`~study.calibration.CalibrationSettings` that ``args`` ask for."""
    from study.calibration import CALIBRATION_KEYS, GA_KEYS, calibration_settings_from

    return calibration_settings_from(
        {k: getattr(args, k) for k in CALIBRATION_KEYS}, {k: getattr(args, k) for k in GA_KEYS}
    )


def run(args: argparse.Namespace) -> int:
    """Read the measurements, fit the model, write the calibration folder, print a summary."""
    from study.viz import FigureProcess

    # The figures' process imports matplotlib while this one imports the rest and fits
    # (study.viz.FigureProcess); `study` forks it before parsing (args.figure_process).
    if args.figure_process is not None:
        return _run(args, args.figure_process)
    with FigureProcess() as drawer:
        return _run(args, drawer)


def _run(args: argparse.Namespace, drawer) -> int:
    """:func:`run` with the process that draws the figures."""
    from study.export import output_folder, write_calibration
    from study.kinematics import load_robot
    from study.measurements import read_measurements

    from ._calfit import fit
    from ._mapstage import over_every_stage
    from ._newmeasure import leftover_fit

    start = time.perf_counter()
    robot = load_robot(args.robot)
    if args.model is None:
        args.model = "complete" if args.compliance else "dh"
    if args.model in ("frame+tool", "theta+frame+tool", "registration", "offsets"):
        args.measurement_frame = args.tool_point = "unknown"
    frame = "device" if args.measurement_frame == "unknown" else "base"
    measurements = read_measurements(
        args.measurements, mapping=args.mapping, robot=robot, frame=frame
    )
    settings = settings_from_args(args)
    with output_folder(args.out, args.force) as folder, drawer.stopped_on_error():

        def fitted(result):  # the figures are drawn while cross-validation runs
            drawer.submit(folder, result, measurements)

        result, extra, factory = fit(args, robot, measurements, settings, fitted)
        name = extra.get("model_choice", {}).get("chosen", args.model)
        leftover = leftover_fit(args, robot, measurements, result, factory, name)
        chosen = (result, extra, factory, leftover)
        result, extra, factory, leftover = over_every_stage(
            args, robot, measurements, settings, chosen
        )
        extra.update(leftover.sections)
        result.timing_s["total_s"] = time.perf_counter() - start
        figures = drawer.calibration_figures
        report = write_calibration(folder, robot, measurements, result, extra, figures)
        leftover.write(folder)
    _print_summary(args, robot, measurements, report)
    if (result.lm or {}).get("status") == 0:
        print(
            f"study calibrate: warning: least squares stopped at its limit of {result.lm['nfev']} "
            "evaluations before converging (see report.md)",
            file=sys.stderr,
        )
    return 0


def _print_summary(args: argparse.Namespace, robot, measurements, report: dict) -> None:
    """The residuals before and after, the model chosen, the cross-validation, the notes."""
    from study.export import model_label

    from ._drift import drift_lines
    from ._newmeasure import summary_lines

    res = report["residuals"]
    print(
        f"calibrated {robot.name} from {len(measurements)} rows ({model_label(report['model'])}, {report['method']}): "
        f"training RMS {res['train']['before']['rms_mm']:.4f} -> {res['train']['after']['rms_mm']:.4f} mm"
        + (
            f", held-out RMS {res['holdout']['before']['rms_mm']:.4f} -> {res['holdout']['after']['rms_mm']:.4f} mm"
            if res["holdout"]["after"]["rows"]
            else ""
        )
        + f"; wrote {args.out}"
    )
    if "model_choice" in report:
        how = {
            "gcv": "generalised cross-validation",
            "aicc": "AICc",
            "one_se_step": "cross-validation (one-step folds)",
        }.get(report["model_choice"]["rule"], "cross-validation")
        stages = report["model_choice"].get("stages", [])
        steps = f" (stages: {' -> '.join(stages)})" if len(stages) > 1 else ""
        print(f"  model chosen by {how}: {report['model_choice']['chosen']}{steps}")
    if "cross_validation" in report:
        print(
            f"  {report['cross_validation']['k']}-fold cross-validated RMS over the "
            f"{report['cross_validation']['rows']} training rows: {report['cross_validation']['rms_mm']:.4f} mm"
        )
    for joint in report.get("compliance", {}).get("joints", []):
        if joint["status"] == "fitted":
            std = joint["std_rad_per_nm"]
            print(
                f"  compliance of joint {joint['joint']} ({joint['name']}): "
                f"{joint['compliance_rad_per_nm']:.4g} rad/Nm"
                + (f" ± {std:.2g}" if std is not None else "")
            )
    for line in drift_lines(report):
        print(line)
    for line in summary_lines(report):
        print(line)
    for note in report["notes"]:
        print(f"  note: {note}")
