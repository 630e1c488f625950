"""The command line on a serial arm from its URDF (robots with ``[chain]``, e.g. tiago, z1).

What works is run (``--model dh`` on the D-H table derived from the URDF); what needs a
typed D-H table refuses with one line naming the robot and what is not supported, exit
status 2, and no output written; so does ``--model dh`` on a chain with no D-H form.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from helpers import data_file, needs_data, run_cli, tilted_z1

from study import load_robot
from study.measurements import Measurements
from study.models import serial_model

NOISE_M = 1e-4


def _refused(done, robot: str, what: str) -> None:
    lines = done.stderr.strip().splitlines()
    assert done.returncode == 2 and len(lines) == 1, done.stderr
    assert f"robot {robot!r} has no typed D-H table" in lines[0] and what in lines[0]
    assert "needs one" in lines[0] and "Traceback" not in done.stderr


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


@pytest.mark.parametrize("model", [[], ["--model", "dh"]])
def test_calibrate_dh_on_z1_recovers_a_simulated_offset_vector(tmp_path, model):
    """The paper's D-H offsets (the default model) on the Z1's derived table, at the noise floor.

    The Z1 has a six-row revolute D-H form: the model ``--model dh`` fits is its family's
    (:func:`study.calibration.model_for`), the typed D-H offsets on the derived table.
    """
    from study.calibration import model_for
    from study.export import load_calibration

    robot, rng, n = load_robot("z1"), np.random.default_rng(11), 150
    q = robot.sample_configurations(n, rng)
    truth, _ = model_for(robot, Measurements.from_arrays(q, q[:, :3]), "dh", "known", "known")
    x_true = rng.normal(0, 1e-3, truth.n)  # 1 mm and 1 mrad on every offset
    points = truth.positions(q, x_true) + rng.normal(0, NOISE_M, (n, 3))
    csv = _write_csv(tmp_path / "z1.csv", q, points)
    args = ["calibrate", "--robot", "z1", "--measurements", str(csv), "--out", "cal"]
    run_cli(
        args + model + ["--method", "lm", "--holdout", "0", "--cv", "0", "--quiet"],
        tmp_path,
        True,
    )
    _, model, x = load_calibration(tmp_path / "cal")
    assert model.describe()["kind"] == "dh" and model.names == truth.names
    parameters = json.loads((tmp_path / "cal" / "parameters.json").read_text(encoding="utf-8"))
    p = sum(1 for row in parameters["parameters"] if row["identified"])
    fresh = robot.sample_configurations(300, rng)
    error = np.linalg.norm(model.positions(fresh, x) - truth.positions(fresh, x_true), axis=1)
    floor_m = NOISE_M * np.sqrt(p / (3 * n))  # per axis, σ·√(p/3n)
    assert np.sqrt(np.mean(error**2)) < 1.5 * np.sqrt(3) * floor_m  # |error|: three axes
    urdf = pin.buildModelFromUrdf(str(tmp_path / "cal" / "calibrated.urdf"))
    data, base, tool = (
        urdf.createData(),
        urdf.getFrameId("link00"),
        urdf.getFrameId("gripperStator", pin.FrameType.BODY),
    )
    for qi, expected in zip(fresh[:5], model.positions(fresh[:5], x), strict=True):
        q_full = pin.neutral(urdf)
        q_full[:6] = qi
        pin.framesForwardKinematics(urdf, data, q_full)
        assert np.allclose(data.oMf[base].actInv(data.oMf[tool]).translation, expected, atol=1e-9)


def test_calibrate_dh_refuses_a_chain_without_dh_form(tmp_path):
    """Joints 2 and 3 a micro-radian from parallel: one line naming the file and joints, exit 2."""
    robot_file = tilted_z1(tmp_path, 1e-6)
    q = load_robot("z1").sample_configurations(20, np.random.default_rng(0))
    csv = _write_csv(tmp_path / "z1.csv", q, np.random.default_rng(0).normal(0, 0.3, (20, 3)))
    args = ["calibrate", "--robot", str(robot_file), "--measurements", str(csv), "--out", "c"]
    done = run_cli(args + ["--model", "dh"], tmp_path)
    lines = done.stderr.strip().splitlines()
    assert done.returncode == 2 and len(lines) == 1, done.stderr
    assert str(robot_file) in lines[0] and "'joint2' and 'joint3'" in lines[0]
    assert "no D-H form" in lines[0] and "--model complete" in lines[0]
    assert not (tmp_path / "c").exists()


@pytest.mark.parametrize(
    ("args", "what"),
    [
        (["check", "--robot", "tiago"], "study check"),
        (
            ["plan", "--robot", "tiago", "--poses", "10", "--model", "dh", "--out", "p.csv"],
            "--model dh",
        ),
    ],
)
def test_dh_only_commands_refuse_on_a_serial_arm(tmp_path, args, what):
    done = run_cli(args, tmp_path)
    _refused(done, "tiago", what)
    assert list(tmp_path.iterdir()) == []


def test_a_tracker_needs_a_collision_model(tmp_path):
    """The line of sight is tested on any arm with meshes; a D-H table robot has none."""
    args = ["plan", "--robot", "wam", "--poses", "10", "--tracker-m", "1,0,1", "--out", "p.csv"]
    done = run_cli(args, tmp_path)
    lines = done.stderr.strip().splitlines()
    assert done.returncode == 2 and len(lines) == 1, done.stderr
    assert "robot 'wam' has no collision model" in lines[0] and "line of sight" in lines[0]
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


TIAGO_TRAINING = "figaroh_tiago_mocap_training_2021-11-30.csv"
TIAGO_VALIDATION = "figaroh_tiago_mocap_validation_2021-11-26.csv"
FIGAROH_FULL_PARAMS_MM = 3.07  # FIGAROH's published validation norm RMSE of full_params


def _tiago_issue_command(tmp_path, *choice):
    """Issue 17's command: auto on the training file, then predict the validation file."""
    frames = ["--measurement-frame", "unknown", "--tool-point", "unknown"]
    run_cli(
        ["calibrate", "--robot", "tiago", "--measurements", str(data_file(TIAGO_TRAINING)),
         "--mapping", "figaroh_tiago", *frames, "--model", "auto", *choice, "--out", "cal",
         "--quiet"],
        tmp_path,
        check=True,
    )  # fmt: skip
    report = json.loads((tmp_path / "cal" / "report.json").read_text(encoding="utf-8"))
    done = run_cli(
        ["predict", "--calibration", "cal", "--measurements", str(data_file(TIAGO_VALIDATION)),
         "--mapping", "figaroh_tiago", "--out", "validation.csv"],
        tmp_path,
        check=True,
    )  # fmt: skip
    rows = (tmp_path / "validation.csv").read_text(encoding="utf-8").splitlines()
    header = rows[0].split(",")
    table = np.array([[float(r.split(",")[header.index(c)]) for c in ("error_mm", "sigma_new_mm")]
                      for r in rows[1:]])  # fmt: skip
    groups = [r.split(",")[header.index("posture_group")] for r in rows[1:]]
    assert [groups.count(g) for g in ("repeated", "new", "out of range")] == [37, 16, 9]
    assert "repeated 37: " in done.stdout and "out of range 9: " in done.stdout
    return report, table


@needs_data(TIAGO_TRAINING, TIAGO_VALIDATION)
def test_the_issue_command_under_aicc_beats_figaroh_on_its_validation_session(tmp_path):
    """AICc (the serial arms' former default, chosen after consulting this validation file)."""
    report, table = _tiago_issue_command(tmp_path, "--model-choice", "aicc")
    assert report["model_choice"]["rule"] == "aicc"
    assert report["model_choice"]["chosen"].endswith("+compliance")
    statuses = {j["name"]: j["status"] for j in report["compliance"]["joints"]}
    assert statuses["torso_lift_joint"] == statuses["arm_1_joint"] == "not loaded"
    assert statuses["arm_2_joint"] == statuses["arm_3_joint"] == "fitted"
    assert (tmp_path / "cal" / "compliance.json").is_file()
    assert np.sqrt(np.mean(table[:, 0] ** 2)) <= FIGAROH_FULL_PARAMS_MM  # 2.83 mm


@needs_data(TIAGO_TRAINING, TIAGO_VALIDATION)
def test_the_issue_command_under_the_one_rule_states_an_uncertainty_that_holds(tmp_path):
    """The default auto (staged, the one rule): its sigma_new holds on the validation session.

    Issue 23: E[|e|^2 / sigma_new^2] within 0.5-2 on the held-out rows of every real set;
    the validation RMS itself (3.51 mm, behind FIGAROH's 3.07) is reported, not asserted.
    """
    report, table = _tiago_issue_command(tmp_path)
    choice = report["model_choice"]
    assert choice["rule"] == "one_se_step" and len(choice["stages"]) == 2
    assert "residual_map_choice" in report
    ratio = float(np.mean((table[:, 0] / table[:, 1]) ** 2))
    assert 0.5 <= ratio <= 2.0, ratio


def test_calibrate_with_compliance_on_a_serial_arm(tmp_path, tiago_csv):
    done = run_cli(
        ["calibrate", "--robot", "tiago", "--measurements", str(tiago_csv), "--model", "complete",
         "--compliance", "--method", "lm", "--out", "cal", "--quiet"],
        tmp_path,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    joints = json.loads((tmp_path / "cal" / "compliance.json").read_text(encoding="utf-8"))[
        "joints"
    ]
    assert [j["name"] for j in joints] == load_robot("tiago").joint_names
    assert joints[0]["status"] == joints[1]["status"] == "not loaded"  # torso lift, arm_1
    assert all(j["compliance_rad_per_nm"] >= 0 for j in joints)
    assert "study:compliance" in (tmp_path / "cal" / "calibrated.urdf").read_text(encoding="utf-8")


def test_a_compliant_serial_truth_is_simulated_and_recovered(tmp_path):
    """Noise-free rows of a TIAGo whose arm_2 and arm_3 twist: the compliances come back exactly.

    The truth's geometry is nominal (placement errors of size 0), so its gravity torques
    are the fit's: nothing but the compliances to find. With placement errors the fit's
    torques, computed on the nominal geometry, differ from the truth's by their first
    order (0.4 % on arm_2, 0.8 % on arm_3 here): tests/models/test_compliance_serial.py
    computes that bias and judges noisy fits against it and the floor.
    """
    truth = [0, 0, 5e-4, 2e-3, 0, 0, 0, 0]  # rad/Nm: arm_2 and arm_3 twist, as the real one's
    text = ",".join(f"{c:g}" for c in truth)
    run_cli(
        ["simulate", "--robot", "tiago", "--truth", "placement-errors:length_mm=0,angle_mrad=0",
         "--truth-compliance", text, "--poses", "60", "--noise-mm", "0", "--seed", "3",
         "--out", "s.csv"],
        tmp_path,
        check=True,
    )  # fmt: skip
    run_cli(
        ["calibrate", "--robot", "tiago", "--measurements", "s.csv", "--model", "complete",
         "--compliance", "--method", "lm", "--loss", "linear", "--out", "cal", "--quiet"],
        tmp_path,
        check=True,
    )  # fmt: skip
    joints = json.loads((tmp_path / "cal" / "compliance.json").read_text(encoding="utf-8"))[
        "joints"
    ]
    fitted = np.array([j["compliance_rad_per_nm"] for j in joints])
    assert [j["status"] for j in joints][2:4] == ["fitted", "fitted"]
    assert np.allclose(fitted, truth, rtol=1e-6, atol=1e-9)
    wrong = run_cli(["simulate", "--robot", "tiago", "--truth-compliance", "0,0,0,0,0,0",
                     "--out", "w.csv"], tmp_path)  # fmt: skip
    assert wrong.returncode == 2 and not (tmp_path / "w.csv").exists()
    assert "--truth-compliance: expected 8 comma-separated finite numbers" in wrong.stderr


def test_compensate_without_rpy_puts_a_serial_arm_s_point_on_target(tiago_calibration):
    """A serial arm's tool axis is not known: without --rpy the position alone is the target."""
    from study.export import load_calibration

    robot, model, x = load_calibration(tiago_calibration)
    q_reach = robot.sample_configurations(1, np.random.default_rng(10))[0]
    target_m = robot.tool_position(q_reach)
    target = ",".join(repr(float(v)) for v in target_m)
    done = run_cli(
        ["compensate", "--calibration", str(tiago_calibration), "--target", target],
        tiago_calibration.parent,
        True,
    )
    out = json.loads(done.stdout)
    assert out["rpy_deg"] is None
    q = np.array(out["q_calibrated_rad"])
    reached = robot.tool_pose(q, model.pinocchio_model(x))[:3, 3]
    assert np.allclose(reached, target_m, atol=1e-8)
    nominal = robot.tool_position(np.array(out["q_nominal_rad"]))
    assert np.allclose(nominal, target_m, atol=1e-8)
    assert np.linalg.norm(robot.tool_position(q) - target_m) > 1e-4  # the calibration moved it


def test_predict_a_file_of_another_robot_says_whose_calibration_it_is(tiago_calibration, tmp_path):
    robot = load_robot("z1")
    q = robot.sample_configurations(5, np.random.default_rng(3))
    z1_csv = _write_csv(tmp_path / "z1.csv", q, robot.tool_position(q))
    done = run_cli(
        ["predict", "--calibration", str(tiago_calibration), "--measurements", str(z1_csv),
         "--out", "p.csv"],
        tmp_path,
    )  # fmt: skip
    lines = done.stderr.strip().splitlines()
    assert done.returncode == 2 and len(lines) == 1 and not (tmp_path / "p.csv").exists()
    assert "is of the tiago, joints torso_lift_joint, arm_1_joint" in lines[0]
