"""Compensation at A and B: with the true model known, the true robot reaches the target."""

import numpy as np
import pytest
from helpers import needs_data

from study.compensation import IK_MAX_STEP_RAD, compensate, ik_step, solve_ik, tool_down_pose
from study.errors import CompensationError
from study.models import Parameterization
from study.simulation import make_truth

TARGETS_M = {"A": [0.5155, 0.0, 0.1325], "B": [0.4323, 0.2567, 0.1325]}
POSITION_TOL_M = 1e-9
FIRST_ORDER_TOL_M = 1e-5  # the second-order remainder of N·Δp on a few-mm error: a few µm


@pytest.fixture(scope="module")
def known_truth(robot):
    truth = make_truth(robot, "offsets", np.random.default_rng(21))
    return truth, Parameterization(robot, "dh"), truth.offsets.to_vector()


@pytest.mark.parametrize("point", ["A", "B"])
def test_ik_on_the_true_model_reaches_the_target(robot, known_truth, point):
    truth, model, x = known_truth
    pose = tool_down_pose(TARGETS_M[point])
    q = compensate(robot, model, x, pose, "ik")
    assert np.linalg.norm(truth.tool_position(q) - pose[:3, 3]) < POSITION_TOL_M
    q_nominal = solve_ik(robot, robot.model, pose)
    assert np.linalg.norm(truth.tool_position(q_nominal) - pose[:3, 3]) > 1e-4
    low, high = robot.model.lowerPositionLimit, robot.model.upperPositionLimit
    assert np.all((low <= q) & (q <= high))
    assert np.all(np.abs(q - q_nominal) < 0.1)  # the nominal solution's branch


@pytest.mark.parametrize("point", ["A", "B"])
def test_first_order_strategy_reaches_the_target(robot, known_truth, point):
    truth, model, x = known_truth
    pose = tool_down_pose(TARGETS_M[point])
    q = compensate(robot, model, x, pose, "first-order")
    assert np.linalg.norm(truth.tool_position(q) - pose[:3, 3]) < FIRST_ORDER_TOL_M


@needs_data("ur_real_calibration_ur5_foodbanana.yaml")
def test_complete_model_compensation_on_a_factory_truth(robot):
    from study.calibration import fit_subspace
    from study.simulation import factory_truth

    truth = factory_truth(robot, "foodbanana")
    model = Parameterization(robot, "complete")
    q = robot.sample_configurations(200, np.random.default_rng(0))
    x = fit_subspace(
        model,
        q,
        truth.tool_position(q),
        np.ones(model.n, bool) & _identifiable(model, q),
        np.full(model.n, 1e-3),
    )
    for point in TARGETS_M.values():
        pose = tool_down_pose(point)
        assert (
            np.linalg.norm(truth.tool_position(compensate(robot, model, x, pose)) - pose[:3, 3])
            < 1e-7
        )


def _identifiable(model, q):
    from study.calibration import analyse

    report = analyse(model.jacobians(q, np.zeros(model.n)).reshape(-1, model.n), model.names)
    mask = np.zeros(model.n, bool)
    mask[report.identifiable] = True
    return mask


def test_unreachable_target_names_the_pose(robot):
    with pytest.raises(CompensationError, match=r"target at \(2000.0, 0.0, 0.0\) mm: unreachable"):
        solve_ik(robot, robot.model, tool_down_pose([2.0, 0.0, 0.0]))


def test_unknown_strategy(robot, known_truth):
    _, model, x = known_truth
    with pytest.raises(CompensationError, match="strategy"):
        compensate(robot, model, x, tool_down_pose(TARGETS_M["A"]), "magic")


#: Wrist angles q5 at and near the singularity (joints 4 and 6 aligned), and away from it.
WRIST_Q5 = (0.0, 1e-3, None)
SEED_SPREAD_RAD = 0.2  # the seed is this far (sigma per joint) from the configuration


@pytest.mark.parametrize("q5", WRIST_Q5)
def test_ik_near_the_wrist_singularity_converges_on_the_seed_branch(robot, q5):
    rng = np.random.default_rng(5)
    for q in robot.sample_configurations(40, rng):
        if q5 is not None:
            q[4] = q5
        pose = robot.tool_pose(q[None])[0]
        seed = q + rng.normal(0.0, SEED_SPREAD_RAD, 6)
        solved = solve_ik(robot, robot.model, pose, seed)
        reached = robot.tool_pose(solved[None])[0]
        assert np.linalg.norm(reached[:3, 3] - pose[:3, 3]) < POSITION_TOL_M
        # a joint 2π from where it started would be the same pose on another branch
        assert np.all(np.abs(solved - seed) < np.pi)


def test_ik_step_is_damped_and_limited_at_a_singular_jacobian():
    jacobian = np.diag([1.0, 1.0, 1.0, 1.0, 1.0, 0.0])  # one direction the joints cannot move
    error = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 1e-3])
    step = ik_step(jacobian, error)
    assert np.all(np.isfinite(step)) and np.linalg.norm(step) == 0.0
    rng = np.random.default_rng(0)
    for scale in (1e-6, 1e-3, 1.0):  # nearly singular to regular, errors small to large
        u, _, vt = np.linalg.svd(rng.normal(size=(6, 6)))
        nearly = u @ np.diag([1.0, 1.0, 0.5, 0.5, 1e-4, 1e-9]) @ vt
        assert np.linalg.norm(ik_step(nearly, rng.normal(0.0, scale, 6))) <= IK_MAX_STEP_RAD * (
            1 + 1e-12
        )
    # the limit binds: an error the damping alone would turn into a 0.5 rad step
    assert np.linalg.norm(ik_step(1e-3 * np.eye(6), np.full(6, 1e-3 / 6**0.5))) == pytest.approx(
        IK_MAX_STEP_RAD
    )
    near = np.full(6, 1e-7)  # close to the solution: Gauss-Newton's step
    np.testing.assert_allclose(ik_step(np.eye(6), near), near, rtol=1e-11)


def test_wrapping_keeps_the_seed_branch_on_two_pi_joints(robot):
    from study.compensation import wrap_near

    low, high = robot.model.lowerPositionLimit, robot.model.upperPositionLimit
    seed = np.array([3.0, -1.8, 1.9, -1.67, 4.5, -5.0])  # joints 5 and 6 beyond ±π
    q = seed + 0.01 - np.array([0, 0, 0, 0, 2 * np.pi, -2 * np.pi])  # their 2π twins
    np.testing.assert_allclose(wrap_near(q, seed, low, high), seed + 0.01, atol=1e-12)
    beyond = np.array([0.0, 0.0, 3.2, 0.0, 0.0, 0.0])  # elbow limited to ±π: wrapped inside
    assert -np.pi <= wrap_near(beyond, np.zeros(6), low, high)[2] <= np.pi


@pytest.mark.parametrize("unknown", [False, True])
def test_compensating_with_an_unknown_frame_and_tool_warns(robot, tmp_path, capsys, unknown):
    import json

    from helpers import simulate

    from study.calibration import CalibrationSettings, calibrate
    from study.cli import main
    from study.export import output_folder, write_calibration
    from study.models import build_model

    measurements, _, _ = simulate(robot, poses=30, noise_m=2e-5, seed=31)
    how = ("unknown", "unknown") if unknown else ("known", "known")
    model = build_model(robot, measurements, "dh", *how)
    result = calibrate(robot, measurements, CalibrationSettings(method="lm"), model, False)
    with output_folder(tmp_path / "cal") as folder:
        report = write_calibration(folder, robot, measurements, result)
    capsys.readouterr()
    target = ",".join(str(v) for v in TARGETS_M["A"])
    assert main(["compensate", "--calibration", str(tmp_path / "cal"), "--target", target]) == 0
    out, err = capsys.readouterr()
    warnings = [line for line in err.splitlines() if line.startswith("study compensate: warning:")]
    notes = json.loads(out)["notes"]
    assert len(warnings) == len(notes) == (2 if unknown else 0)
    assert all(note in report["notes"] for note in notes)
    if unknown:
        assert "joint 1" in notes[0] and "marker" in notes[1]


def test_nearest_posture_weighs_position_and_orientation():
    """The posture at the target's pose wins; a twin 2π away in joint 1 ties, the first is kept."""
    import pinocchio as pin

    from study import load_robot
    from study.compensation import ORIENTATION_WEIGHT_M, nearest_posture

    robot = load_robot("ur5")
    rng = np.random.default_rng(3)
    postures = robot.sample_configurations(50, rng)
    target = robot.tool_pose(postures[17])
    np.testing.assert_array_equal(nearest_posture(robot, postures, target), postures[17])
    # turned about the tool's z by 0.5 rad: position-only still finds it; the rotation
    # counts ORIENTATION_WEIGHT_M per radian (pin.log3 of the relative rotation)
    turned = target.copy()
    turned[:3, :3] = target[:3, :3] @ pin.rpy.rpyToMatrix(0.0, 0.0, 0.5)
    near = postures[17] + np.r_[0.0, 0.0, 0.0, 0.0, 0.0, 0.5]
    both = np.vstack([postures[17], near])
    np.testing.assert_allclose(nearest_posture(robot, both, turned), near)
    np.testing.assert_allclose(nearest_posture(robot, both, turned, position_only=True), both[0])
    angle = np.linalg.norm(pin.log3(target[:3, :3].T @ turned[:3, :3]))
    assert abs(ORIENTATION_WEIGHT_M * angle - 0.05) < 1e-12
