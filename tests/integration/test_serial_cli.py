"""The command line on a serial arm from its URDF (robots with ``[chain]``, e.g. tiago, z1).

What works is run; what needs a D-H table refuses with one line naming the robot and
what is not supported, exit status 2, and no output written.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from helpers import run_cli

from study import load_robot
from study.measurements import Measurements
from study.models import serial_model

NOISE_M = 1e-4


def _refused(done, robot: str, what: str) -> None:
    lines = done.stderr.strip().splitlines()
    assert done.returncode == 2 and len(lines) == 1, done.stderr
    assert f"robot {robot!r} is a serial arm" in lines[0] and what in lines[0]
    assert "not supported for serial arms" in lines[0] and "Traceback" not in done.stderr


def _write_csv(path: Path, q: np.ndarray, points_m: np.ndarray) -> Path:
    header = [f"q{i + 1}" for i in range(q.shape[1])] + ["x", "y", "z"]
    rows = [",".join(header)] + [
        ",".join(repr(float(v)) for v in r) for r in np.hstack([q, points_m])
    ]
    path.write_text("\n".join(rows) + "\n", encoding="utf-8")
    return path


@pytest.fixture(scope="module")
def tiago_csv(tmp_path_factory):
    """60 simulated TIAGo rows: the tool-frame origin of a robot with joint offsets, in the base."""
    robot = load_robot("tiago")
    rng = np.random.default_rng(7)
    q = robot.sample_configurations(60, rng)
    truth = serial_model(
        robot, Measurements.from_arrays(q, robot.tool_position(q)), "offsets", "known", "known"
    )
    points = truth.positions(q, rng.normal(0, 2e-3, truth.n)) + rng.normal(0, NOISE_M, (60, 3))
    return _write_csv(tmp_path_factory.mktemp("tiago") / "tiago.csv", q, points)


@pytest.mark.parametrize("model", [None, "dh"])
def test_calibrate_dh_refuses_on_a_serial_arm(tmp_path, tiago_csv, model):
    args = ["calibrate", "--robot", "tiago", "--measurements", str(tiago_csv), "--out", "c"]
    done = run_cli(args + ([] if model is None else ["--model", model]), tmp_path)
    _refused(done, "tiago", "--model dh")
    assert "registration, offsets, complete or auto" in done.stderr
    assert not (tmp_path / "c").exists()


@pytest.mark.parametrize(
    ("args", "what"),
    [
        (["check", "--robot", "tiago"], "study check"),
        (
            ["plan", "--robot", "tiago", "--poses", "10", "--model", "dh", "--out", "p.csv"],
            "--model dh",
        ),
        (
            ["plan", "--robot", "tiago", "--poses", "10", "--tracker-m", "1,0,1", "--out", "p.csv"],
            "--tracker-m",
        ),
        (
            ["simulate", "--robot", "tiago", "--truth-compliance", "0,0,0,0,0,0", "--out", "s.csv"],
            "--truth-compliance",
        ),
    ],
)
def test_dh_only_commands_refuse_on_a_serial_arm(tmp_path, args, what):
    done = run_cli(args, tmp_path)
    _refused(done, "tiago", what)
    assert list(tmp_path.iterdir()) == []


@pytest.fixture(scope="module")
def tiago_calibration(tmp_path_factory, tiago_csv):
    """A complete-model TIAGo calibration folder (least squares, known frame and tool)."""
    cwd = tmp_path_factory.mktemp("tiago_cal")
    args = ["calibrate", "--robot", "tiago", "--measurements", str(tiago_csv), "--out", "cal"]
    run_cli(args + ["--model", "complete", "--method", "lm", "--cv", "0", "--quiet"], cwd, True)
    return cwd / "cal"


def test_calibrated_urdf_is_the_calibrated_model(tiago_calibration):
    from study.export import load_calibration

    robot, model, x = load_calibration(tiago_calibration)
    urdf = pin.buildModelFromUrdf(str(tiago_calibration / "calibrated.urdf"))
    assert urdf.nq > 8, "the whole robot: the chain calibrated, the other joints as they were"
    q = robot.sample_configurations(10, np.random.default_rng(8))
    base, tool = urdf.getFrameId(robot.base_frame), urdf.getFrameId(robot.tool_frame)
    data = urdf.createData()
    q_full = pin.neutral(urdf)
    for joint, value in robot.spec.locked.items():
        q_full[urdf.joints[urdf.getJointId(joint)].idx_q] = value
    index = [urdf.joints[urdf.getJointId(name)].idx_q for name in robot.joint_names]
    before = np.abs(model.positions(q, x) - model.positions(q, np.zeros(model.n))).max()
    assert before > 1e-3  # the calibration moved the tool: the check can fail
    for qi, expected in zip(q, model.positions(q, x), strict=True):
        q_full[index] = qi
        pin.framesForwardKinematics(urdf, data, q_full)
        assert np.allclose(data.oMf[base].actInv(data.oMf[tool]).translation, expected, atol=1e-9)


def test_compensate_puts_the_calibrated_tiago_on_target(tiago_calibration):
    from study.export import load_calibration

    robot, model, x = load_calibration(tiago_calibration)
    q_reach = robot.sample_configurations(1, np.random.default_rng(9))[0]
    pose = robot.tool_pose(q_reach)
    target = ",".join(repr(float(v)) for v in pose[:3, 3])
    rpy = ",".join(repr(float(v)) for v in np.rad2deg(pin.rpy.matrixToRpy(pose[:3, :3])))
    args = ["compensate", "--calibration", str(tiago_calibration), "--target", target]
    done = run_cli(args + ["--rpy", rpy], tiago_calibration.parent, True)
    out = json.loads(done.stdout)
    q = np.array(out["q_calibrated_rad"])
    assert len(q) == 8 and out["joint_names"] == robot.joint_names
    assert np.all(q >= robot.model.lowerPositionLimit - 1e-9)
    assert np.all(q <= robot.model.upperPositionLimit + 1e-9)
    reached = robot.tool_pose(q, model.pinocchio_model(x))
    assert np.allclose(reached, pose, atol=1e-8)
    first_order = run_cli(
        args + ["--rpy", rpy, "--strategy", "first-order"], tiago_calibration.parent
    )
    _refused(first_order, "tiago", "--strategy first-order")
