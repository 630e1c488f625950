"""``study register``: a moved tracker re-registered, the arm of a calibration kept.

One hidden true robot is measured from two stations (``study simulate --device-pose``):
a calibration with an unknown frame on the first, then rows of the second. Registering on
every 10th row of the second session must recover the known station move, and predicting
the other rows with the new folder must give errors at the noise floor, while the old
calibration is off by the move.

Floors: a fit of p parameters to n rows leaves, averaged over its rows, an estimation
error of σ²·p/(3n) per axis (the hat matrix' trace); the registration (p = 6 or 9 on n
rows) and the calibration (its rank on its rows) both add theirs, so the move, carried
onto the measured points, is off by about √3·σ·√(p/3n + p_cal/3n_cal) in 3-D, and a new
row's error is √3·σ·√(1 + p/3n + p_cal/3n_cal).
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

NOISE_MM = 0.02
STATION_1 = "1.5,0.5,0.2,0,0,30"
STATION_2 = "-1.0,2.0,0.5,10,-5,-40"  # 3.8 m and 70 degrees from station 1
MARKER_1, MARKER_2 = "30,-20,80", "36,-12,95"  # a marker put back 13 mm off
#: Multiples of the floors (module docstring) the tests allow.
MOVE_FLOORS = 4.0
ERROR_RATIO = 1.25


def pose(text: str) -> np.ndarray:
    """The base in the device frame, as ``--device-pose x,y,z,roll,pitch,yaw`` (m, deg) gives it."""
    v = np.array([float(t) for t in text.split(",")])
    out = np.eye(4)
    out[:3, :3], out[:3, 3] = pin.rpy.rpyToMatrix(*np.deg2rad(v[3:])), v[:3]
    return out


def split_every_10th(source: Path, fit: Path, rest: Path) -> None:
    lines = source.read_text(encoding="utf-8").splitlines()
    header, rows = lines[0], lines[1:]
    fit.write_text("\n".join([header, *rows[::10]]) + "\n", encoding="utf-8")
    rest.write_text(
        "\n".join([header, *(r for i, r in enumerate(rows) if i % 10)]) + "\n", encoding="utf-8"
    )


def points(path: Path) -> np.ndarray:
    with path.open(encoding="utf-8") as f:
        return np.array([[float(r[k]) for k in "xyz"] for r in csv.DictReader(f)])


def errors_mm(path: Path) -> np.ndarray:
    with path.open(encoding="utf-8") as f:
        return np.array([float(r["error_mm"]) for r in csv.DictReader(f)])


def report(folder: Path) -> dict:
    return json.loads((folder / "report.json").read_text(encoding="utf-8"))


def sessions(folder: Path, robot: str, extra1: list[str], extra2: list[str], calibrate: list[str]):
    """Calibrate on station 1 (100 rows), measure 200 rows from station 2, split them."""
    common = ["simulate", "--robot", robot, "--noise-mm", str(NOISE_MM)]
    run_cli(
        [
            *common,
            "--poses",
            "100",
            "--seed",
            "1",
            "--device-pose",
            STATION_1,
            *extra1,
            "--out",
            "a.csv",
        ],
        folder,
        check=True,
    )
    run_cli(
        [
            "calibrate",
            "--robot",
            robot,
            "--measurements",
            "a.csv",
            "--measurement-frame",
            "unknown",
            "--method",
            "lm",
            "--cv",
            "0",
            "--quiet",
            *calibrate,
            "--out",
            "cal",
        ],
        folder,
        check=True,
    )
    run_cli(
        [
            *common,
            "--poses",
            "200",
            "--seed",
            "2",
            f"--device-pose={STATION_2}",
            *extra2,
            "--out",
            "b.csv",
        ],
        folder,
        check=True,
    )
    split_every_10th(folder / "b.csv", folder / "b_fit.csv", folder / "b_rest.csv")


def check_registration(folder: Path, new: str, p: int, marker_change_mm: float = 0.0) -> None:
    """The move within its floor; predictions at the noise floor with NEW, off by the move with CAL.

    CAL's errors are the move's displacement of the points, give or take the noise floor
    and a marker moved by ``marker_change_mm`` (CAL still has the old one).
    """
    rank, rows_cal = report(folder / "cal")["identifiability"]["rank"], 100
    n = 20
    spread = 3 * (p / (3 * n) + rank / (3 * rows_cal))
    move = pose(STATION_1) @ np.linalg.inv(pose(STATION_2))
    found = np.array(report(folder / new)["station_move"]["device_new_in_device_old"])
    fitted = points(folder / "b_fit.csv")
    off = fitted @ (found - move)[:3, :3].T + (found - move)[:3, 3]
    off_mm = math.sqrt(np.mean(np.sum(off**2, axis=1))) * 1e3
    assert off_mm <= MOVE_FLOORS * NOISE_MM * math.sqrt(spread), off_mm
    for calibration, out in ((new, "p_new.csv"), ("cal", "p_old.csv")):
        run_cli(
            ["predict", "--calibration", calibration, "--measurements", "b_rest.csv", "--out", out],
            folder,
            check=True,
        )
    new_rms = math.sqrt(np.mean(errors_mm(folder / "p_new.csv") ** 2))
    floor = NOISE_MM * math.sqrt(3 + spread)
    assert new_rms <= ERROR_RATIO * floor, (new_rms, floor)
    rest = points(folder / "b_rest.csv")
    by_move = rest @ (move - np.eye(4))[:3, :3].T + (move - np.eye(4))[:3, 3]
    move_rms = math.sqrt(np.mean(np.sum(by_move**2, axis=1))) * 1e3
    old_rms = math.sqrt(np.mean(errors_mm(folder / "p_old.csv") ** 2))
    allowed = MOVE_FLOORS * floor + marker_change_mm
    assert abs(old_rms - move_rms) <= allowed, (old_rms, move_rms)


def parameters(folder: Path) -> dict[str, float]:
    data = json.loads((folder / "parameters.json").read_text(encoding="utf-8"))
    return {p["name"]: p["value"] for p in data["parameters"]}


@pytest.fixture(scope="module")
def ur5(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("register")
    sessions(folder, "ur5", [], [], ["--model", "complete"])
    return folder


def test_register_recovers_the_station_move(ur5: Path):
    done = run_cli(
        ["register", "--calibration", "cal", "--measurements", "b_fit.csv", "--out", "new"],
        ur5,
        check=True,
    )
    assert "the station moved" in done.stdout and "residual RMS" in done.stdout
    check_registration(ur5, "new", 6)
    old, new = parameters(ur5 / "cal"), parameters(ur5 / "new")
    arm = [name for name in old if not name.startswith("frame_")]
    assert [new[name] for name in arm] == [old[name] for name in arm]  # exactly kept
    names = list(new)
    cov_old = json.loads((ur5 / "cal" / "covariance.json").read_text(encoding="utf-8"))
    cov_new = json.loads((ur5 / "new" / "covariance.json").read_text(encoding="utf-8"))
    i_old = [cov_old["parameters"].index(n) for n in arm]
    i_new = [names.index(n) for n in arm]
    old_block = np.array(cov_old["covariance"], dtype=float)[np.ix_(i_old, i_old)]
    new_block = np.array(cov_new["covariance"], dtype=float)[np.ix_(i_new, i_new)]
    assert np.array_equal(old_block, new_block)
    frame = [names.index(n) for n in names if n.startswith("frame_")]
    full = np.array(cov_new["covariance"], dtype=float)
    assert np.all(np.diag(full)[frame] > 0)
    # a covariance: positive semi-definite, the frame's correlation to the arm included
    values = np.linalg.eigvalsh(full)
    assert values[0] >= -1e-9 * values[-1], values[0]
    # sigma_new is the calibration's: its leftover variance carried over, report.html written
    assert (ur5 / "new" / "new_measurement.json").read_bytes() == (
        ur5 / "cal" / "new_measurement.json"
    ).read_bytes()
    assert "sigma_new_mm" in (ur5 / "p_new.csv").read_text(encoding="utf-8").splitlines()[0]
    assert (ur5 / "new" / "report.html").is_file()


def test_register_with_the_marker_put_back(tmp_path: Path):
    marker1, marker2 = ["--marker-mm", MARKER_1], ["--marker-mm", MARKER_2]
    sessions(tmp_path, "ur5", marker1, marker2, ["--model", "complete", "--tool-point", "unknown"])
    run_cli(
        [
            "register",
            "--calibration",
            "cal",
            "--measurements",
            "b_fit.csv",
            "--tool-point",
            "unknown",
            "--out",
            "new",
        ],
        tmp_path,
        check=True,
    )
    true = np.subtract(
        [float(v) for v in MARKER_2.split(",")], [float(v) for v in MARKER_1.split(",")]
    )
    check_registration(tmp_path, "new", 9, float(np.linalg.norm(true)))
    marker = report(tmp_path / "new")["marker_mm"]
    change = np.subtract(marker["after"], marker["before"])
    # the marker's own floor, 3-D: σ·√(p/n) on the rows, and the calibration's
    rank = report(tmp_path / "cal")["identifiability"]["rank"]
    floor = NOISE_MM * math.sqrt(3 * (9 / 60 + rank / 300))
    assert np.linalg.norm(change - true) <= MOVE_FLOORS * floor, (change, true)
    # without --tool-point unknown the old marker is kept: the rows are then not fitted
    run_cli(
        ["register", "--calibration", "cal", "--measurements", "b_fit.csv", "--out", "kept"],
        tmp_path,
        check=True,
    )
    kept = report(tmp_path / "kept")["residuals"]["train"]["after"]["rms_mm"]
    assert kept > 10 * NOISE_MM * math.sqrt(3), kept


def test_register_same_seed_same_bytes(ur5: Path):
    for out in ("d1", "d2"):
        run_cli(
            [
                "register",
                "--calibration",
                "cal",
                "--measurements",
                "b.csv",
                "--holdout",
                "0.3",
                "--seed",
                "3",
                "--out",
                out,
            ],
            ur5,
            check=True,
        )
    files = sorted(p.name for p in (ur5 / "d1").iterdir())
    assert files == sorted(p.name for p in (ur5 / "d2").iterdir())
    for name in files:
        if name != "timing.json":  # wall times, kept apart
            assert (ur5 / "d1" / name).read_bytes() == (ur5 / "d2" / name).read_bytes(), name
    held = report(ur5 / "d1")["residuals"]["holdout"]["after"]
    assert held["rows"] == 60


def test_register_a_serial_arm(tmp_path: Path):
    sessions(tmp_path, "z1", [], [], ["--model", "complete", "--tool-point", "unknown"])
    run_cli(
        ["register", "--calibration", "cal", "--measurements", "b_fit.csv", "--out", "new"],
        tmp_path,
        check=True,
    )
    check_registration(tmp_path, "new", 6)


def test_register_a_compliant_calibration(tmp_path: Path):
    truth = ["--truth-compliance", "0,2e-5,2e-5,5e-5,5e-5,5e-5", "--payload-kg", "0:5"]
    sessions(tmp_path, "ur5", truth, truth, ["--model", "complete", "--compliance"])
    run_cli(
        ["register", "--calibration", "cal", "--measurements", "b_fit.csv", "--out", "new"],
        tmp_path,
        check=True,
    )
    assert (tmp_path / "new" / "compliance.json").is_file()
    assert "compliance" in report(tmp_path / "new")["model"]
    check_registration(tmp_path, "new", 6)
