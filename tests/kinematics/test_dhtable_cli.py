"""The WAM (a robot from its D-H table) and the UR10 through the command line.

simulate -> calibrate recovers the hidden truth to a multiple of the noise floor, judged
by ``predict`` on fresh noise-free rows of the same truth (``simulate`` draws the truth
from its seed alone, the poses from another stream); plan, compensate and the calibrated
URDF of a robot without a URDF.
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from helpers import run_cli

from study import load_robot
from study.kinematics import NO_COLLISION_MODEL

NOISE_MM = 0.02
FLOOR_MULTIPLE = 3.0  # the fresh-pose RMS error against the 3-D floor sigma * sqrt(p / n)


def write_plan(path: Path, q: np.ndarray) -> None:
    header = ",".join(f"q{i}" for i in range(1, q.shape[1] + 1))
    np.savetxt(path, q, delimiter=",", header=header, comments="", fmt="%.17g")


def column(path: Path, name: str) -> np.ndarray:
    with path.open(newline="", encoding="utf-8") as f:
        return np.array([float(row[name]) for row in csv.DictReader(f)])


def simulate_calibrate_predict(folder: Path, robot: str, poses: int, seed: int) -> dict:
    """Train rows, fresh truth rows, a complete LM calibration and its fresh-row errors."""
    truth = ["simulate", "--robot", robot, "--seed", str(seed)]
    run_cli(
        [*truth, "--poses", str(poses), "--noise-mm", str(NOISE_MM), "--out", "train.csv"],
        folder,
        check=True,
    )
    arm = load_robot(robot)
    write_plan(folder / "fresh_plan.csv", arm.sample_configurations(200, np.random.default_rng(7)))
    run_cli(
        [*truth, "--poses-from", "fresh_plan.csv", "--noise-mm", "0", "--out", "fresh.csv"],
        folder,
        check=True,
    )
    calibrate = [
        "calibrate",
        "--robot",
        robot,
        "--measurements",
        "train.csv",
        "--model",
        "complete",
        "--method",
        "lm",
        "--out",
        "cal",
        "--quiet",
    ]
    done = run_cli(calibrate, folder, check=True)
    predict = ["predict", "--calibration", "cal", "--measurements", "fresh.csv", "--out", "p.csv"]
    run_cli(predict, folder, check=True)
    report = json.loads((folder / "cal" / "report.json").read_text(encoding="utf-8"))
    p = len(report["identifiability"]["identifiable"])
    error = column(folder / "p.csv", "error_mm")
    return {
        "report": report,
        "stdout": done.stdout,
        "rms_mm": float(np.sqrt(np.mean(error**2))),
        "floor_mm": NOISE_MM * np.sqrt(p / poses),
    }


@pytest.fixture(scope="module")
def wam_run(tmp_path_factory):
    folder = tmp_path_factory.mktemp("wam")
    return folder, simulate_calibrate_predict(folder, "wam", 60, 3)


def test_wam_complete_calibration_recovers_the_truth(wam_run):
    _, run = wam_run
    before = run["report"]["residuals"]["train"]["before"]["rms_mm"]
    assert before > 30 * run["floor_mm"]  # there was an error to find
    assert run["rms_mm"] < FLOOR_MULTIPLE * run["floor_mm"]


def test_wam_reports_that_self_collision_is_not_checked(wam_run):
    folder, run = wam_run
    assert run["report"]["collision_model"] is False
    assert any(NO_COLLISION_MODEL in note for note in run["report"]["notes"])
    assert NO_COLLISION_MODEL in run["stdout"]


def test_wam_calibrated_urdf_is_the_calibrated_chain(wam_run):
    folder, _ = wam_run
    model = pin.buildModelFromUrdf(str(folder / "cal" / "calibrated.urdf"))
    assert model.nq == 7 and list(model.names[1:]) == [f"joint_{i}" for i in range(1, 8)]
    data = model.createData()
    q = np.loadtxt(folder / "fresh_plan.csv", delimiter=",", skiprows=1)[:20]
    predicted = np.column_stack([column(folder / "p.csv", k)[:20] for k in "xyz"])
    tool = model.getFrameId("tool")
    for qi, expected in zip(q, predicted, strict=True):
        pin.framesForwardKinematics(model, data, qi)
        assert np.linalg.norm(data.oMf[tool].translation - expected) < 1e-9


def test_wam_plan_and_compensate(wam_run):
    folder, _ = wam_run
    run_cli(
        ["plan", "--robot", "wam", "--poses", "10", "--seed", "1", "--out", "plan.csv"],
        folder,
        check=True,
    )
    plan = json.loads((folder / "plan.json").read_text(encoding="utf-8"))
    assert plan["poses"] == 10 and NO_COLLISION_MODEL in plan["feasibility"]
    target = load_robot("wam").tool_position(np.array([0.3, 0.5, -0.2, 1.2, 0.1, 0.4, 0.0]))
    done = run_cli(
        ["compensate", "--calibration", "cal", "--target", ",".join(f"{v:.6f}" for v in target)],
        folder,
        check=True,
    )
    q = np.array(json.loads(done.stdout)["q_calibrated_rad"])
    calibrated = json.loads((folder / "cal" / "parameters.json").read_text(encoding="utf-8"))
    assert calibrated["robot"] == "wam" and q.shape == (7,)
    # the calibrated chain (its URDF) puts the tool on the target
    model = pin.buildModelFromUrdf(str(folder / "cal" / "calibrated.urdf"))
    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    assert np.linalg.norm(data.oMf[model.getFrameId("tool")].translation - target) < 1e-6


@pytest.mark.parametrize("model", ["dh", "auto"])
def test_wam_dh_and_auto_models_run(wam_run, model):
    folder, _ = wam_run
    run_cli(
        [
            "calibrate",
            "--robot",
            "wam",
            "--measurements",
            "train.csv",
            "--model",
            model,
            "--method",
            "lm",
            "--out",
            f"cal_{model}",
            "--quiet",
        ],
        folder,
        check=True,
    )
    report = json.loads((folder / f"cal_{model}" / "report.json").read_text(encoding="utf-8"))
    assert (
        report["residuals"]["train"]["after"]["rms_mm"]
        < report["residuals"]["train"]["before"]["rms_mm"]
    )


def test_ur10_complete_calibration_recovers_the_truth(tmp_path):
    run = simulate_calibrate_predict(tmp_path, "ur10", 60, 4)
    assert run["report"]["collision_model"] is True
    assert run["report"]["residuals"]["train"]["before"]["rms_mm"] > 30 * run["floor_mm"]
    assert run["rms_mm"] < FLOOR_MULTIPLE * run["floor_mm"]
    assert (tmp_path / "cal" / "calibration.yaml").is_file()  # a UR: its controller's format
