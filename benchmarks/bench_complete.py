"""The complete model on simulated real UR5s: noise floor, unknown frames, outliers.

    python benchmarks/bench_complete.py [--seeds 10] [--poses 50]

For each real UR5 factory calibration as the true robot and each seed: 50 poses, 0.02 mm
noise per axis. The error is judged on 500 fresh configurations, noise free: the RMS of
|true − predicted| measured point, mm. The noise floor is σ·√(p/3n) per axis (σ·√(p/n) for the 3-D error) with p the number of
identified parameters and n the poses. Cases:

- ``dh``: the paper's 24 D-H offsets (19 identified);
- ``complete``: 6-D errors per link and on the tool, reduced to what the data see;
- ``complete, frame+marker unknown``: the same, measured by a tracker 2.5 m away at an
  unknown pose, of a marker at an unknown offset from the flange;
- ``complete, 5% outliers``: 5 % of the rows with a 5 mm gross error, robust fit
  (soft_l1, then rows beyond 5 sigma dropped), against plain least squares.
"""

from __future__ import annotations

import argparse
import math

import numpy as np
import pinocchio as pin

from study import load_robot
from study.calibration import CalibrationSettings, calibrate
from study.measurements import Measurements
from study.models import build_model
from study.simulation import MeasuringDevice, make_truth

TRUTHS = ("factory:tungkw", "factory:foodbanana", "factory:calibconf")
NOISE_M = 2e-5


def device_pose(rng):
    pose = np.eye(4)
    pose[:3, :3] = pin.rpy.rpyToMatrix(*rng.uniform(-np.pi, np.pi, 3))
    pose[:3, 3] = rng.normal(size=3) / np.sqrt(3) * 2.5
    return pose


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=10)
    parser.add_argument("--poses", type=int, default=50)
    args = parser.parse_args()
    robot = load_robot("ur5")
    rows = {k: [] for k in ("dh", "complete", "frame+marker", "outliers robust", "outliers plain")}
    floors, flagged, p_frame = [], [], []
    for truth_spec in TRUTHS:
        for seed in range(args.seeds):
            rng = np.random.default_rng(seed)
            truth = make_truth(robot, truth_spec, rng)
            q = robot.sample_configurations(args.poses, rng)
            fresh = robot.sample_configurations(500, np.random.default_rng(10_000 + seed))
            poses = truth.tool_pose(q)
            positions, _, _ = MeasuringDevice(noise_m=NOISE_M).measure(poses, rng)
            clean = Measurements.from_arrays(q, positions)

            def fresh_rms(result, expected, fresh=fresh):
                error = result.model.positions(fresh, result.x) - expected
                return math.sqrt(np.mean(np.sum(error**2, axis=1))) * 1e3

            expected = truth.tool_position(fresh)
            settings = CalibrationSettings(method="lm", seed=seed)
            for kind in ("dh", "complete"):
                result = calibrate(
                    robot, clean, settings, model=build_model(robot, clean, kind), progress=False
                )
                rows[kind].append(fresh_rms(result, expected))
                if kind == "complete":
                    floors.append(
                        NOISE_M * 1e3 * math.sqrt(result.identifiability.rank / args.poses)
                    )
            # tracker frame and marker unknown
            frame, marker = device_pose(rng), rng.uniform(-0.05, 0.05, 3) + [0, 0, 0.05]
            seen = (poses[:, :3, :3] @ marker + poses[:, :3, 3]) @ frame[:3, :3].T + frame[:3, 3]
            seen = seen + rng.normal(0, NOISE_M, seen.shape)
            device = Measurements.from_arrays(q, seen)
            model = build_model(robot, device, "complete", "unknown", "unknown")
            result = calibrate(robot, device, settings, model=model, progress=False)
            truth_seen = (truth.tool_pose(fresh)[:, :3, :3] @ marker + expected) @ frame[
                :3, :3
            ].T + frame[:3, 3]
            rows["frame+marker"].append(fresh_rms(result, truth_seen))
            p_frame.append(result.identifiability.rank)
            # gross outliers
            noisy, _, outliers = MeasuringDevice(
                noise_m=NOISE_M, outlier_fraction=0.05, outlier_m=5e-3
            ).measure(poses, np.random.default_rng(seed + 77))
            bad = Measurements.from_arrays(q, noisy)
            model = build_model(robot, bad, "complete")
            robust = calibrate(robot, bad, settings, model=model, progress=False)
            plain = calibrate(
                robot,
                bad,
                CalibrationSettings(method="lm", loss="linear"),
                model=model,
                progress=False,
            )
            rows["outliers robust"].append(fresh_rms(robust, expected))
            rows["outliers plain"].append(fresh_rms(plain, expected))
            flagged.append(sorted(robust.outlier_rows) == sorted((outliers + 2).tolist()))
    floor = float(np.mean(floors))
    print(
        f"{len(TRUTHS)} true robots × {args.seeds} seeds, {args.poses} poses, noise {NOISE_M * 1e3} mm per axis"
    )
    print(
        f"noise floor σ·√(p/n) (3-D; σ·√(p/3n) per axis) = {floor:.4f} mm (p = 25 identified of 42)\n"
    )
    print(f"{'case':<34}{'mean RMS mm':>12}{'max RMS mm':>12}{'× floor':>9}")
    labels = {
        "dh": "dh (paper's 24 offsets)",
        "complete": "complete",
        "frame+marker": f"complete, frame+marker unknown ({int(np.median(p_frame))} id.)",
        "outliers robust": "complete, 5% outliers, robust",
        "outliers plain": "complete, 5% outliers, plain LS",
    }
    for key, values in rows.items():
        values = np.array(values)
        print(
            f"{labels[key]:<34}{values.mean():>12.4f}{values.max():>12.4f}{values.mean() / floor:>9.2f}"
        )
    ratio = np.array(rows["outliers robust"]) / np.array(rows["complete"])
    print(
        f"\nrobust fit with outliers / clean fit: mean {ratio.mean():.2f}, max {ratio.max():.2f} (target ≤ 1.5)"
    )
    print(f"outlier rows flagged exactly: {sum(flagged)} of {len(flagged)} runs")


if __name__ == "__main__":
    main()
