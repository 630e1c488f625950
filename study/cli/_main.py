"""The ``study`` command line.

Error policy (every command): bad input gives one line on stderr naming the file and
the row, column or key, and exit status 2; a bug gives exit status 1 and its traceback
in a log file whose path is printed; outputs appear whole or not at all.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import sys
import tempfile
import threading
import time
import traceback
from pathlib import Path

import numpy as np

from study.errors import StudyError

#: Above this many training rows the k-fold residuals are left out of the report: held-out
#: rows and the noise estimate say enough, and k more fits would double the run time.
CV_MAX_ROWS = 1000


def _floats(text: str, n: int, what: str) -> np.ndarray:
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"{what}: expected {n} comma-separated numbers, found {text!r}"
        ) from None
    if len(values) != n or not all(np.isfinite(values)):
        raise argparse.ArgumentTypeError(
            f"{what}: expected {n} comma-separated finite numbers, found {text!r}"
        )
    return np.array(values)


def _checked(text: str, convert, ok, expected: str):
    """``convert(text)`` if it parses and passes ``ok``, else an argparse error naming ``expected``."""
    try:
        value = convert(text)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected {' '.join(expected.split()[:2])}, found {text!r}"
        ) from None
    if not ok(value):
        raise argparse.ArgumentTypeError(f"expected {expected}, found {text!r}")
    return value


def _fraction(text: str) -> float:
    return _checked(text, float, lambda v: 0 <= v < 1, "a number in [0, 1)")


def _non_negative(text: str) -> float:
    return _checked(text, float, lambda v: v >= 0, "a number >= 0")


def _positive_int(text: str) -> int:
    return _checked(text, int, lambda v: v >= 1, "an integer >= 1")


# --- commands -----------------------------------------------------------------------
def cmd_check(args) -> int:
    """The foundation's model check: D-H vs URDF, CasADi vs Pinocchio, ΔP = N·Δp, identifiability."""
    from study.calibration import analyse
    from study.kinematics import DHOffsets, load_robot, parameter_names
    from study.models import SymbolicModel, first_order_check

    robot = load_robot(args.robot)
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


def cmd_simulate(args) -> int:
    from study.export import output_file, write_measurements
    from study.kinematics import load_robot
    from study.measurements import Measurements
    from study.simulation import MeasuringDevice, make_truth

    robot = load_robot(args.robot)
    streams = [np.random.default_rng(s) for s in np.random.SeedSequence(args.seed).spawn(3)]
    truth = make_truth(robot, args.truth, streams[0])
    q = robot.sample_configurations(args.poses, streams[1])
    device = MeasuringDevice(
        noise_m=args.noise_mm * 1e-3,
        orientation_noise_rad=np.deg2rad(args.orientation_noise_deg or 0.0),
        outlier_fraction=args.outliers,
        outlier_m=args.outlier_mm * 1e-3,
    )
    tool_in_base = truth.tool_pose(q)
    if args.marker_mm is not None:
        marker = np.eye(4)
        marker[:3, 3] = args.marker_mm * 1e-3
        tool_in_base = tool_in_base @ marker
    if args.device_pose is not None:
        from study.kinematics._ur import _homogeneous, _rpy

        v = args.device_pose
        base_in_device = _homogeneous(_rpy(*np.deg2rad(v[3:])), v[:3])
        tool_in_base = base_in_device @ tool_in_base
    positions, rotations, outliers = device.measure(tool_in_base, streams[2])
    quaternions = None
    if args.orientation_noise_deg is not None:
        from scipy.spatial.transform import Rotation

        xyzw = Rotation.from_matrix(rotations).as_quat()
        quaternions = np.column_stack([xyzw[:, 3], xyzw[:, :3]])
    with output_file(args.out, args.force) as temporary:
        write_measurements(temporary, Measurements.from_arrays(q, positions, quaternions))
    print(
        f"wrote {args.out}: {args.poses} poses of {truth.description}, noise {args.noise_mm} mm"
        + (f", outlier lines {[int(i) + 2 for i in outliers]}" if len(outliers) else "")
    )
    return 0


def _calibration_settings(args):
    from study.calibration import CalibrationSettings, GASettings

    ga = GASettings(population=args.population, generations=args.generations, seed=args.seed)
    return CalibrationSettings(
        orientation_weight_mm_per_deg=args.orientation_weight_mm_per_deg,
        method=args.method,
        fitness=args.fitness,
        loss=args.loss,
        holdout=args.holdout,
        seed=args.seed,
        ga=ga,
    )


def cmd_calibrate(args) -> int:
    from study.calibration import FAST_SETTINGS, calibrate, kfold_residuals, model_for, split_rows
    from study.export import output_folder, write_calibration
    from study.kinematics import load_robot
    from study.measurements import read_measurements
    from study.viz import calibration_figures

    start = time.perf_counter()
    robot = load_robot(args.robot)
    if args.model in ("frame+tool", "theta+frame+tool"):
        args.measurement_frame = args.tool_point = "unknown"
    frame = "device" if args.measurement_frame == "unknown" else "base"
    measurements = read_measurements(
        args.measurements, mapping=args.mapping, robot=robot, frame=frame
    )
    settings = _calibration_settings(args)
    with output_folder(args.out, args.force) as folder:
        train, _ = split_rows(len(measurements), args.holdout, args.seed)
        model, choice = model_for(
            robot,
            measurements,
            args.model,
            args.measurement_frame,
            args.tool_point,
            train,
            args.seed,
            args.cv_repeats,
        )
        result = calibrate(robot, measurements, settings, model=model, progress=not args.quiet)
        extra = {}
        if choice is not None:
            extra["model_choice"] = choice
        if args.cv > 1 and len(train) <= CV_MAX_ROWS:
            factory = (
                (
                    lambda r, m: model_for(
                        r, m, args.model, args.measurement_frame, args.tool_point
                    )[0]
                )
                if choice is None
                else choice["factory"]
            )
            extra["cross_validation"] = kfold_residuals(
                robot,
                measurements.subset(train),
                FAST_SETTINGS,
                factory,
                k=min(args.cv, len(train)),
                seed=args.seed,
            )
        result.timing_s["total_s"] = time.perf_counter() - start
        report = write_calibration(folder, robot, measurements, result, extra, calibration_figures)
    res = report["residuals"]
    print(
        f"calibrated {robot.name} from {len(measurements)} rows ({report['model'].get('subset', report['model']['kind'])}, {report['method']}): "
        f"training RMS {res['train']['before']['rms_mm']:.4f} -> {res['train']['after']['rms_mm']:.4f} mm"
        + (
            f", held-out RMS {res['holdout']['before']['rms_mm']:.4f} -> {res['holdout']['after']['rms_mm']:.4f} mm"
            if res["holdout"]["after"]["rows"]
            else ""
        )
        + f"; wrote {args.out}"
    )
    if "model_choice" in report:
        print(f"  model chosen by cross-validation: {report['model_choice']['chosen']}")
    if "cross_validation" in report:
        print(
            f"  {report['cross_validation']['k']}-fold cross-validated RMS over the "
            f"{report['cross_validation']['rows']} training rows: {report['cross_validation']['rms_mm']:.4f} mm"
        )
    for note in report["notes"]:
        print(f"  note: {note}")
    return 0


def cmd_compensate(args) -> int:
    from study.compensation import compensate, solve_ik
    from study.export import load_calibration

    robot, model, x = load_calibration(args.calibration)
    scale = 1e-3 if args.units == "mm" else 1.0
    distance_m = float(np.linalg.norm(args.target)) * scale
    if args.units == "m" and distance_m > 10 * robot.reach_m:
        from study.errors import CompensationError

        raise CompensationError(
            f"--target {','.join(f'{v:g}' for v in args.target)} m is {distance_m:g} m from the "
            f"base, far beyond the arm's reach ({robot.reach_m:.2f} m): millimetres? add --units mm"
        )
    pose = np.eye(4)
    pose[:3, 3] = args.target * scale
    import pinocchio as pin

    rpy = np.deg2rad(args.rpy) if args.rpy is not None else np.array([np.pi, 0.0, 0.0])
    pose[:3, :3] = pin.rpy.rpyToMatrix(*rpy)
    label = "target " + ",".join(f"{v:g}" for v in args.target) + f" {args.units}"
    q_nominal = solve_ik(robot, robot.model, pose, label=label)
    q_calibrated = compensate(robot, model, x, pose, args.strategy, label)
    print(
        json.dumps(
            {
                "target_m": pose[:3, 3].tolist(),
                "rpy_deg": np.rad2deg(rpy).tolist(),
                "strategy": args.strategy,
                "q_nominal_rad": q_nominal.tolist(),
                "q_calibrated_rad": q_calibrated.tolist(),
                "joint_names": robot.joint_names,
            },
            indent=2,
        )
    )
    return 0


def cmd_predict(args) -> int:
    from study.export import load_calibration, output_file
    from study.measurements import read_measurements

    robot, model, x = load_calibration(args.calibration)
    frame = "device" if model.measurement_frame == "unknown" else "base"
    measurements = read_measurements(
        args.measurements, mapping=args.mapping, robot=robot, frame=frame
    )
    predicted = model.positions(measurements.q, x)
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


def cmd_view(args) -> int:
    from study.compensation import compensate, tool_down_pose
    from study.experiment import PAPER_TARGETS_MM
    from study.export import load_calibration, output_file
    from study.viz import compensated_posture, write_scene

    robot, model, x = load_calibration(args.calibration)
    calibrated = model.pinocchio_model(x)
    postures, frames, targets = [], [], []
    for name, xyz_mm in PAPER_TARGETS_MM.items():
        pose = tool_down_pose(np.array(xyz_mm) * 1e-3)
        q = compensate(robot, model, x, pose, "ik", f"target {name}")
        posture, tool_frames = compensated_posture(robot, calibrated, name, q)
        postures.append(posture)
        frames += tool_frames
        targets.append(pose[:3, 3])
    out = Path(args.out) if args.out else Path(args.calibration) / "scene.html"
    with output_file(out, args.force or args.out is None) as temporary:
        write_scene(
            temporary,
            robot,
            postures,
            frames,
            np.array(targets),
            np.array([robot.tool_position(p.q) for p in postures]),
            title=f"calibration {args.calibration}",
        )
    print(f"wrote {out}")
    return 0


def _check_study_inputs(config, grid) -> None:
    """Refuse, before anything is written, a robot that does not load or a target the nominal robot cannot reach.

    The messages name the config file and the key.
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


def cmd_run(args) -> int:
    from study.experiment import expand_grid, load_config, run_one, run_sweep
    from study.viz import study_figures, sweep_plot

    config = load_config(args.config)
    if args.seed is not None:
        import dataclasses

        config = dataclasses.replace(config, seed=args.seed)
    out = Path(args.out) if args.out else Path("runs") / config.name
    grid = expand_grid(config)
    _check_study_inputs(config, grid)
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
        )
    return run_one(config, out, args.force, not args.quiet, figures=study_figures)


# --- the parser ---------------------------------------------------------------------
class OneLineParser(argparse.ArgumentParser):
    """Usage errors in one line on stderr, exit status 2."""

    def error(self, message):
        print(f"{self.prog}: error: {message} (see '{self.prog} --help')", file=sys.stderr)
        raise SystemExit(2)


def build_parser() -> argparse.ArgumentParser:
    from study.kinematics import available_robots
    from study.simulation import FACTORY_FILES

    parser = OneLineParser(
        prog="study",
        description="Kinematic calibration of a 6R arm (the paper's GA, least squares, compensation).",
    )
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser(
        "run", help="run a study config (default configs/paper.toml): Table 1 and more"
    )
    p.add_argument(
        "config", nargs="?", default=None, help="a study TOML (default configs/paper.toml)"
    )
    p.add_argument("--out", help="output folder (default runs/<config name>)")
    p.add_argument("--seed", type=int, help="replace the config's seed")
    p.add_argument(
        "--workers", type=_positive_int, help="worker processes for a sweep (default: the config's)"
    )
    p.add_argument("--force", action="store_true", help="replace an existing output folder")
    p.add_argument("--quiet", action="store_true", help="no progress bars")
    p.set_defaults(func=cmd_run)

    p = sub.add_parser(
        "check",
        help="the model check: D-H vs URDF, CasADi vs Pinocchio, first-order model, identifiability",
    )
    p.add_argument(
        "--robot",
        default="ur5",
        help=f"a robot of robots/ ({', '.join(available_robots())}) or a robot TOML file (default ur5)",
    )
    p.add_argument(
        "--poses", type=_positive_int, default=50, help="random configurations checked (default 50)"
    )
    p.add_argument("--seed", type=int, default=0, help="seeds the configurations (default 0)")
    p.set_defaults(func=cmd_check)

    p = sub.add_parser("simulate", help="write simulated measurements of a hidden true robot")
    p.add_argument(
        "--robot",
        default="ur5",
        help=f"a robot of robots/ ({', '.join(available_robots())}) or a robot TOML file (default ur5)",
    )
    p.add_argument(
        "--truth",
        default="factory-like:seed=1",
        help="factory-like[:seed=..,scale=..] (a UR5 drawn with real UR5s' link errors; "
        "from --seed unless seed= is given), "
        "offsets[:length_mm=..,angle_deg=..] (random D-H offsets) or factory:NAME, a real "
        f"UR5 calibration ({', '.join(FACTORY_FILES)}) or a .yaml path (default factory-like:seed=1: one robot whatever --seed)",
    )
    p.add_argument(
        "--poses", type=_positive_int, default=50, help="measured configurations (default 50)"
    )
    p.add_argument(
        "--noise-mm",
        type=_non_negative,
        default=0.02,
        help="position noise sigma per axis, mm (default 0.02)",
    )
    p.add_argument(
        "--orientation-noise-deg",
        type=_non_negative,
        help="also write measured orientations, with this noise",
    )
    p.add_argument(
        "--outliers", type=_fraction, default=0.0, help="fraction of rows with a gross error"
    )
    p.add_argument(
        "--outlier-mm",
        type=_non_negative,
        default=5.0,
        help="size of a gross error, mm (default 5)",
    )
    p.add_argument(
        "--device-pose",
        type=lambda t: _floats(t, 6, "--device-pose"),
        help="x,y,z (m),roll,pitch,yaw (deg) of the base in the device frame",
    )
    p.add_argument(
        "--marker-mm",
        type=lambda t: _floats(t, 3, "--marker-mm"),
        help="measured point in the tool frame, mm",
    )
    p.add_argument(
        "--seed", type=int, default=0, help="seeds the truth, poses and noise (default 0)"
    )
    p.add_argument("--out", required=True, help="the measurement CSV to write")
    p.add_argument("--force", action="store_true", help="replace an existing file")
    p.set_defaults(func=cmd_simulate)

    p = sub.add_parser("calibrate", help="calibrate from a measurement file")
    p.add_argument(
        "--robot",
        default="ur5",
        help=f"a robot of robots/ ({', '.join(available_robots())}) or a robot TOML file (default ur5)",
    )
    p.add_argument(
        "--measurements", required=True, help="a measurement CSV (see docs/measurements.md)"
    )
    p.add_argument(
        "--mapping",
        help="column mapping: a TOML file, a name in configs/mappings, or 'x=x1,...,unit=mm'",
    )
    p.add_argument("--out", required=True, help="the output folder (refused if it exists)")
    p.add_argument(
        "--method",
        choices=("ga", "lm", "ga+lm"),
        default="ga+lm",
        help="ga: the paper's genetic algorithm; lm: least squares from the nominal model; "
        "ga+lm: the GA finds the basin, least squares finishes (default)",
    )
    p.add_argument(
        "--model",
        choices=("dh", "complete", "frame+tool", "theta+frame+tool", "auto"),
        default="dh",
        help="dh: the paper's 24 D-H offsets (default); complete: 6-D errors per link; "
        "frame+tool: only the measurement frame and the measured point; theta+frame+tool: "
        "those and the joint zero offsets; auto: chosen among these by k-fold "
        "cross-validation on the training rows",
    )
    p.add_argument(
        "--orientation-weight-mm-per-deg",
        type=_non_negative,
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
        "--cv-repeats",
        type=_positive_int,
        default=3,
        help="fold assignments averaged by --model auto (default 3)",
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
        "--holdout",
        type=_fraction,
        default=0.0,
        help="fraction of the rows held out for judging, in [0, 1), e.g. 0.3043 = 7 of 23 (default 0)",
    )
    p.add_argument(
        "--population", type=_positive_int, default=200, help="GA population (default 200)"
    )
    p.add_argument(
        "--generations",
        type=_positive_int,
        default=300,
        help="GA generations at most (default 300)",
    )
    p.add_argument(
        "--seed", type=int, default=0, help="seeds the GA, the holdout split, the folds (default 0)"
    )
    p.add_argument("--force", action="store_true", help="replace an existing output folder")
    p.add_argument("--quiet", action="store_true", help="no progress bars")
    p.set_defaults(func=cmd_calibrate)

    p = sub.add_parser(
        "compensate", help="joint angles that put the calibrated robot at a target, as JSON"
    )
    p.add_argument("--calibration", required=True, help="a folder written by 'study calibrate'")
    p.add_argument(
        "--target",
        required=True,
        type=lambda t: _floats(t, 3, "--target"),
        help="X,Y,Z in the base frame, in --units",
    )
    p.add_argument(
        "--rpy",
        type=lambda t: _floats(t, 3, "--rpy"),
        help="roll,pitch,yaw in degrees (default: tool pointing down, 180,0,0)",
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
    p.set_defaults(func=cmd_compensate)

    p = sub.add_parser("predict", help="predict measured points of a file with a calibration")
    p.add_argument("--calibration", required=True, help="a folder written by 'study calibrate'")
    p.add_argument(
        "--measurements", required=True, help="a measurement CSV (its x,y,z are compared)"
    )
    p.add_argument("--mapping", help="column mapping, as for 'study calibrate'")
    p.add_argument(
        "--out", required=True, help="the CSV to write: line, predicted x,y,z (m), error_mm"
    )
    p.add_argument("--force", action="store_true", help="replace an existing file")
    p.set_defaults(func=cmd_predict)

    p = sub.add_parser("view", help="write a 3-D scene (meshcat static HTML) of a calibration")
    p.add_argument("--calibration", required=True, help="a folder written by 'study calibrate'")
    p.add_argument(
        "--out",
        help="the HTML file to write (default CALIBRATION/scene.html, replaced if it exists)",
    )
    p.add_argument("--force", action="store_true", help="replace an existing --out file")
    p.set_defaults(func=cmd_view)
    return parser


def _bug_log(error: BaseException) -> Path:
    handle, name = tempfile.mkstemp(prefix="study-bug-", suffix=".log")
    with os.fdopen(handle, "w") as log:
        log.write("".join(traceback.format_exception(error)))
    return Path(name)


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exit_:
        return int(exit_.code or 0)
    from study.export import _atomic as outputs

    outputs.reset_interrupt()
    previous = signal.getsignal(signal.SIGINT)
    catch = (
        previous is signal.default_int_handler
        and threading.current_thread() is threading.main_thread()
    )
    if catch:  # remember a Ctrl-C even where a library swallows the KeyboardInterrupt
        signal.signal(signal.SIGINT, outputs.note_interrupt)
    try:
        status = int(args.func(args) or 0)
        if outputs.interrupt_requested():
            raise KeyboardInterrupt
        return status
    except StudyError as error:
        print(f"study {args.command}: error: {error}", file=sys.stderr)
        return error.exit_code
    except BrokenPipeError:  # e.g. `study check | head`
        sys.stderr = open(os.devnull, "w")  # noqa: SIM115 - nothing more can be printed
        return 0
    except KeyboardInterrupt:
        print(f"study {args.command}: interrupted; nothing was written", file=sys.stderr)
        return 130
    except Exception as error:  # a bug: keep the traceback, say where
        log = _bug_log(error)
        print(
            f"study {args.command}: internal error ({type(error).__name__}: {error}); traceback in {log}",
            file=sys.stderr,
        )
        return 1
    finally:
        outputs.reset_interrupt()
        if catch:
            signal.signal(signal.SIGINT, previous)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
