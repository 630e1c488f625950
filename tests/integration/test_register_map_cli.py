"""A residual map carried by ``study register``: kept in the base frame, turned with the station.

One hidden true UR5 with a smooth non-geometric error (the complete model's link errors,
0.2 mm / 0.2 mrad, plus K = 2 harmonics of each joint's angle, 0.5 mrad: what no rigid
geometry absorbs, as in tests/calibration/test_auto_rule.py) is measured from two
stations, 0.02 mm noise per axis:

- station A: 200 rows, calibrated with ``--model complete --residual-map
  --measurement-frame unknown --tool-point unknown``;
- station B, 3.8 m away and turned 70 degrees about z: 200 other poses, registered on
  every 10th (20 rows), the other 180 judged; the same 180 poses measured from A too (fresh
  noise), the map in its own station.

Floors. The noise's, per measured point in 3-D: σ·√3. The registration's: a frame of p = 6
parameters fitted to n = 20 rows whose residual (after the map) has RMS s in 3-D carries an
error of s·√(p/3n) onto a new point (the hat matrix' trace, as in
tests/integration/test_register_cli.py); the map's own error is the same in both stations,
so the registered folder's RMS² may exceed the first station's by that floor² only.
"""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from helpers import run_cli

from study import load_robot
from study.calibration import model_inputs
from study.export import write_measurements
from study.measurements import Measurements
from study.models import HarmonicModel, Parameterization

NOISE_M = 2e-5
STATION_A = (1.5, 0.5, 0.2, 0.0, 0.0, 30.0)
STATION_B = (-1.0, 2.0, 0.5, 0.0, 0.0, -40.0)  # 70 degrees about z from A, 3.8 m away
ROWS, EVERY, FRAME_PARAMETERS = 200, 10, 6
#: Multiples of the floors (module docstring) the tests allow or ask for.
REGISTRATION_FLOORS, GAIN_FLOORS = 2.0, 4.0
#: A few base-frame targets inside the cell's workspace, m.
TARGETS = ((0.4, 0.1, 0.3), (-0.3, 0.35, 0.25), (0.2, -0.45, 0.2), (0.5, -0.1, 0.45))


def station(values: tuple[float, ...]) -> np.ndarray:
    """The base in the device frame (4, 4) from x, y, z (m), roll, pitch, yaw (deg)."""
    out = np.eye(4)
    out[:3, :3] = pin.rpy.rpyToMatrix(*np.deg2rad(values[3:]))
    out[:3, 3] = values[:3]
    return out


class Truth:
    """The hidden true UR5: complete link errors and two harmonics per joint."""

    def __init__(self) -> None:
        self.robot = load_robot("ur5")
        rng = np.random.default_rng(100)
        base = Parameterization(self.robot, "complete")
        self.model = HarmonicModel(base, 2)
        amplitudes = rng.normal(0, 5e-4, (self.model.n_joints, 4))
        amplitudes[5:] = 0.0  # joint 6 turns the tool point about itself: unseen
        self.x = np.r_[rng.normal(0, 2e-4, base.n), amplitudes.ravel()]

    def base_points(self, q: np.ndarray) -> np.ndarray:
        """The true tool points (N, 3) at q, base frame, m."""
        rows = Measurements.from_arrays(q, np.zeros((len(q), 3)))
        return self.model.positions(model_inputs(self.model, rows), self.x)[:, :3]

    def measure(self, q: np.ndarray, where: tuple[float, ...], seed: int, path: Path) -> None:
        """Write the points at q measured from station ``where`` (noise seeded)."""
        pose = station(where)
        noise = np.random.default_rng(seed).normal(0, NOISE_M, (len(q), 3))
        points = self.base_points(q) @ pose[:3, :3].T + pose[:3, 3] + noise
        write_measurements(path, Measurements.from_arrays(q, points))


def rms_mm(path: Path) -> tuple[float, float]:
    """The RMS error_mm of a ``study predict`` CSV and its mean (e/sigma_new)²."""
    with path.open(encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    error = np.array([float(r["error_mm"]) for r in rows])
    sigma = np.array([float(r["sigma_new_mm"]) for r in rows])
    return math.sqrt(np.mean(error**2)), float(np.mean((error / sigma) ** 2))


def report(folder: Path) -> dict:
    return json.loads((folder / "report.json").read_text(encoding="utf-8"))


@pytest.fixture(scope="module")
def cell(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("register_map")
    truth = Truth()
    rng = np.random.default_rng(1)
    truth.measure(truth.robot.sample_configurations(ROWS, rng), STATION_A, 1, folder / "a.csv")
    q_b = truth.robot.sample_configurations(ROWS, np.random.default_rng(2))
    fit, rest = np.arange(ROWS)[::EVERY], np.setdiff1d(np.arange(ROWS), np.arange(ROWS)[::EVERY])
    truth.measure(q_b[fit], STATION_B, 2, folder / "b_fit.csv")
    truth.measure(q_b[rest], STATION_B, 3, folder / "b_rest.csv")
    truth.measure(q_b[rest], STATION_A, 4, folder / "a_rest.csv")  # the same poses from A
    calibrate = ["calibrate", "--measurements", "a.csv", "--model", "complete", "--method", "lm"]
    calibrate += ["--measurement-frame", "unknown", "--tool-point", "unknown"]
    calibrate += ["--cv", "0", "--seed", "1", "--quiet"]
    run_cli([*calibrate, "--residual-map", "--out", "cal"], folder, True)
    run_cli([*calibrate, "--out", "cal_plain"], folder, True)
    for source, out in (("cal", "reg"), ("cal_plain", "reg_plain")):
        args = ["register", "--calibration", source, "--measurements", "b_fit.csv"]
        run_cli([*args, "--out", out], folder, True)
    for calibration, rows in (("cal", "a_rest"), ("reg", "b_rest"), ("reg_plain", "b_rest")):
        args = ["predict", "--calibration", calibration, "--measurements", f"{rows}.csv"]
        run_cli([*args, "--out", f"p_{calibration}.csv"], folder, True)
    return folder


def test_register_carries_the_map_in_the_base_frame(cell: Path):
    assert (cell / "reg" / "residual_map.npz").read_bytes() == (
        cell / "cal" / "residual_map.npz"
    ).read_bytes()
    carried = report(cell / "reg")["residual_map"]
    assert carried == {"file": "residual_map.npz", "carried": True, "frame": "base"}
    assert report(cell / "reg_plain")["residual_map"] is None
    assert report(cell / "cal")["residual_map"]["frame"] == "base"


def test_the_carried_map_corrects_in_the_new_station(cell: Path):
    """Registered, the map predicts as well as in its own station, up to the registration's floor."""
    same, _ = rms_mm(cell / "p_cal.csv")
    registered, ratio = rms_mm(cell / "p_reg.csv")
    plain, _ = rms_mm(cell / "p_reg_plain.csv")
    n = len(range(0, ROWS, EVERY))
    residual = report(cell / "reg")["residuals"]["train"]["after"]["rms_mm"]
    floor = residual * math.sqrt(FRAME_PARAMETERS / (3 * n))
    assert registered**2 <= same**2 + (REGISTRATION_FLOORS * floor) ** 2, (registered, same, floor)
    # the map is worth keeping: well below the map-less registration's error
    noise_floor_mm = NOISE_M * 1e3 * math.sqrt(3)
    assert plain - registered >= GAIN_FLOORS * noise_floor_mm, (plain, registered)
    # the frame was fitted to the arm and the map: its residual is after the map
    plain_residual = report(cell / "reg_plain")["residuals"]["train"]["after"]["rms_mm"]
    assert plain_residual - residual >= GAIN_FLOORS * noise_floor_mm, (plain_residual, residual)
    # sigma_new (the leftover carried, the map's variance turned) still holds: 4 standard
    # errors of mean(|e|²/σ²) for the judged rows and τ²'s own from the training rows
    judged = ROWS - n
    assert abs(ratio - 1) < 4 * math.sqrt(2 / (3 * judged) + 2 / (3 * ROWS)), ratio


def _compensated(cell: Path, calibration: str, target: tuple[float, ...]) -> dict:
    args = ["compensate", "--calibration", calibration, "--target=" + ",".join(map(str, target))]
    return json.loads(run_cli(args, cell, True).stdout)


def test_compensate_applies_the_map_in_the_base_frame(cell: Path):
    """Where the tracker stands does not change the compensation; the map improves it.

    Judged where it is identifiable: the true tool point measured from station B against
    the target put into B's frame by the registered folder's frame (an unknown frame
    leaves the base's placement about joint 1 unidentified).
    """
    truth, frame_b = Truth(), station(STATION_B)
    errors: dict[str, list[float]] = {"reg": [], "reg_plain": []}
    for target in TARGETS:
        commanded = {}
        for folder in errors:
            answer = _compensated(cell, folder, target)
            assert answer["residual_map"] is (folder == "reg")
            commanded[folder] = q = np.array(answer["q_calibrated_rad"])
            measured = truth.base_points(q[None])[0] @ frame_b[:3, :3].T + frame_b[:3, 3]
            fitted = np.array(report(cell / folder)["measurement_frame"])
            aimed = fitted[:3, :3] @ np.array(target) + fitted[:3, 3]
            errors[folder].append(float(np.linalg.norm(measured - aimed)) * 1e3)
        # the same arm and marker: the registered folder commands what the calibration does
        q_cal = _compensated(cell, "cal", target)["q_calibrated_rad"]
        assert np.allclose(commanded["reg"], q_cal, atol=1e-9, rtol=0)
    with_map, without = (math.sqrt(np.mean(np.square(errors[f]))) for f in ("reg", "reg_plain"))
    assert without - with_map >= GAIN_FLOORS * NOISE_M * 1e3 * math.sqrt(3), errors


def test_register_refuses_a_map_without_its_frame(cell: Path, tmp_path: Path):
    folder = tmp_path / "old"
    folder.mkdir()
    for path in (cell / "cal").iterdir():
        if path.is_file():
            (folder / path.name).write_bytes(path.read_bytes())
    npz = folder / "residual_map.npz"
    arrays = {k: v for k, v in np.load(npz, allow_pickle=False).items() if k != "frame"}
    np.savez(npz, **arrays)
    args = ["register", "--calibration", str(folder), "--measurements", str(cell / "b_fit.csv")]
    done = run_cli([*args, "--out", str(tmp_path / "new")], tmp_path)
    assert done.returncode == 2 and done.stderr.count("\n") == 1, done.stderr
    assert f"{npz}: no 'frame' array" in done.stderr, done.stderr
    assert not (tmp_path / "new").exists()
