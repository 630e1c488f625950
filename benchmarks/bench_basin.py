"""Where is the GA needed? Success of lm, ga and ga+lm against the starting error.

Each case is a simulated UR5 cell (50 poses, 0.02 mm noise per axis, the ``complete``
model, plain least squares) whose true robot or measurement frame starts far from what the
fit starts from:

- ``dh L/A``: the true robot is the nominal one plus random D-H offsets of sigma L mm
  and A degrees (up to 50 mm and 30°);
- ``theta jJ D``: joint J's zero is off by D degrees (a motor swapped and re-zeroed
  wrong), up to 180°;
- ``frame R``: the tracker frame is unknown and the fit starts from a guess rotated R
  degrees about the vertical (``z``) or horizontal (``x``) axis from the truth, instead
  of the Kabsch alignment the package uses by default (``kabsch`` is that default).

Success means the calibrated model's RMS error over 300 fresh noise-free configurations
is within 1.5x the noise floor sigma * sqrt(p / n) of the 3-D error (sigma * sqrt(p / 3n) per
axis; p parameters fitted, n poses): the
figure a fit that found the right basin reaches. The table gives, per case and method,
the number of successes and the median ratio to the floor.

Run: ``python benchmarks/bench_basin.py [--seeds 3]`` (about 3 minutes here).
"""

from __future__ import annotations

import argparse
import math
import statistics

import numpy as np
import pinocchio as pin

from study import (
    CalibrationSettings,
    DHOffsets,
    IdentificationError,
    Measurements,
    Parameterization,
    calibrate,
    load_robot,
)
from study.calibration import GASettings
from study.models import build_model
from study.simulation import MeasuringDevice, TrueRobot

NOISE_M = 2e-5
POSES = 50
SUCCESS_RATIO = 1.5
METHODS = ("lm", "ga", "ga+lm")
#: The tracker's true pose (base in device frame): 1.6 m away, tilted.
DEVICE_FROM_BASE = np.eye(4)
DEVICE_FROM_BASE[:3, :3] = pin.rpy.rpyToMatrix(0.3, -0.2, 1.0)
DEVICE_FROM_BASE[:3, 3] = [1.5, -0.4, 0.2]


def dh_truth(robot, length_mm: float, angle_deg: float, seed: int) -> TrueRobot:
    """The nominal robot plus Gaussian D-H offsets."""
    rng = np.random.default_rng(1000 + seed)
    angle, length = math.radians(angle_deg), length_mm * 1e-3
    vector = np.concatenate(
        [rng.normal(0, s, 6) for s in (angle, length, angle, length)]
    )  # alpha, a, theta, d
    offsets = DHOffsets.from_vector(vector)
    return TrueRobot(robot, robot.model_with_offsets(offsets), "dh", offsets)


def theta_truth(robot, joint: int, angle_deg: float) -> TrueRobot:
    """The nominal robot with one joint's zero off by ``angle_deg``."""
    vector = np.zeros(24)
    vector[12 + joint] = math.radians(angle_deg)
    offsets = DHOffsets.from_vector(vector)
    return TrueRobot(robot, robot.model_with_offsets(offsets), "theta", offsets)


def cell(robot, truth: TrueRobot, seed: int, in_device: bool) -> Measurements:
    """Measurements of ``truth`` (in the device frame when ``in_device``)."""
    rng = np.random.default_rng(seed)
    q = robot.sample_configurations(POSES, rng)
    positions, _, _ = MeasuringDevice(noise_m=NOISE_M).measure(truth.tool_pose(q), rng)
    if in_device:
        positions = positions @ DEVICE_FROM_BASE[:3, :3].T + DEVICE_FROM_BASE[:3, 3]
    return Measurements.from_arrays(q, positions)


def frame_guess(axis: str, angle_deg: float) -> np.ndarray:
    """The true device frame, rotated about its base-side ``axis`` and shifted 0.2 m."""
    rotation = pin.exp3(np.eye(3)["xyz".index(axis)] * math.radians(angle_deg))
    guess = DEVICE_FROM_BASE.copy()
    guess[:3, :3] = DEVICE_FROM_BASE[:3, :3] @ rotation
    guess[:3, 3] += [0.2, 0.0, 0.0]
    return guess


def ratio_to_floor(robot, truth, data, model, method: str, seed: int) -> float:
    """Fresh-configuration RMS of the calibrated model over the noise floor."""
    settings = CalibrationSettings(method=method, loss="linear", seed=seed, ga=GASettings())
    try:
        result = calibrate(robot, data, settings, model=model, progress=False)
    except IdentificationError:
        return math.inf
    q = robot.sample_configurations(300, np.random.default_rng(99))
    true = truth.tool_position(q)
    if model.measurement_frame == "unknown":
        true = true @ DEVICE_FROM_BASE[:3, :3].T + DEVICE_FROM_BASE[:3, 3]
    error = np.linalg.norm(result.model.positions(q, result.x) - true, axis=1)
    floor = NOISE_M * math.sqrt(int(result.identified.sum()) / POSES)
    return float(np.sqrt(np.mean(error**2)) / floor)


def cases(robot):
    """(label, truth factory(seed), model factory(data), in device frame)."""
    for length, angle in ((1, 0.1), (5, 1), (20, 5), (50, 10), (50, 30)):
        yield (
            f"dh {length} mm / {angle} deg",
            lambda s, length=length, angle=angle: dh_truth(robot, length, angle, s),
            lambda data: build_model(robot, data, "complete"),
            False,
        )
    for joint in (0, 1, 4):
        for angle in (45, 90, 180):
            yield (
                f"theta j{joint + 1} {angle} deg",
                lambda s, joint=joint, angle=angle: theta_truth(robot, joint, angle),
                lambda data: build_model(robot, data, "complete"),
                False,
            )
    yield (
        "frame kabsch",
        lambda s: dh_truth(robot, 1, 0.1, s),
        lambda data: build_model(robot, data, "complete", "unknown"),
        True,
    )
    for axis in ("z", "x"):
        for angle in (30, 90, 135, 180):
            yield (
                f"frame {axis} {angle} deg",
                lambda s: dh_truth(robot, 1, 0.1, s),
                lambda data, axis=axis, angle=angle: Parameterization(
                    robot, "complete", frame_guess(axis, angle), "unknown", "known"
                ),
                True,
            )


def main() -> None:
    """Print the success table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=3, help="noise seeds per case (default 3)")
    args = parser.parse_args()
    robot = load_robot("ur5")
    print(f"{POSES} poses, {NOISE_M * 1e3} mm noise, complete model; success = fresh RMS")
    print(f"<= {SUCCESS_RATIO}x sigma*sqrt(p/n); cells: successes/seeds (median x floor)\n")
    print(f"{'case':<24}" + "".join(f"{m:>20}" for m in METHODS))
    for label, make_truth, make_model, in_device in cases(robot):
        cells = []
        for method in METHODS:
            ratios = []
            for seed in range(args.seeds):
                truth = make_truth(seed)
                data = cell(robot, truth, seed, in_device)
                ratios.append(ratio_to_floor(robot, truth, data, make_model(data), method, seed))
            ok = sum(r <= SUCCESS_RATIO for r in ratios)
            median = statistics.median(ratios)
            cells.append(f"{ok}/{len(ratios)} ({median:.3g})")
        print(f"{label:<24}" + "".join(f"{c:>20}" for c in cells), flush=True)


if __name__ == "__main__":
    main()
