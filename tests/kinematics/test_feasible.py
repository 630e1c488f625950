"""Feasible configurations: hand-made poses classified right, coal's distances agree, sampling."""

from dataclasses import replace

import numpy as np
import pinocchio as pin
import pytest

from study.errors import ConfigError
from study.kinematics import Box, FeasibilityChecker, load_robot, sample_feasible

UPRIGHT = [0.0, -np.pi / 2, 0.0, -np.pi / 2, 0.0, 0.0]  # arm straight up, wrist bent
FOLDED = [0.0, -np.pi / 2, 2.9, 0.0, 0.0, 0.0]  # forearm folded back onto the upper arm
ELBOW_DOWN = [0.0, 0.6, -1.2, 0.0, 0.0, 0.0]  # upper arm pointing 34° below the horizontal
TOOL_DOWN_AT_A = [2.928, -1.254, 2.042, -2.359, -1.571, -1.784]  # the paper's A, tool down


@pytest.fixture(scope="module")
def robot():
    return load_robot("ur5")


@pytest.fixture(scope="module")
def checker(robot):
    return FeasibilityChecker(robot)


def test_hand_made_poses(checker):
    report = checker.check(np.array([UPRIGHT, FOLDED, ELBOW_DOWN, TOOL_DOWN_AT_A]))
    assert report.feasible.tolist() == [True, False, False, True]
    assert report.self_collision.tolist() == [False, True, False, False]
    assert report.below_plane.tolist() == [False, False, True, False]
    assert report.in_limits.all()
    outside = checker.check(np.array([[0.0, -np.pi / 2, 0.0, -np.pi / 2, 0.0, 3.2]]))
    assert not outside.in_limits[0] and not outside.feasible[0]


def test_plane_margin_is_the_lowest_vertex(robot):
    """At the tool-down pose at A (tool 132.5 mm up) the lowest vertex is the flange's:
    feasible with a 10 cm margin, not with a 15 cm one."""
    q = np.array([TOOL_DOWN_AT_A])
    assert FeasibilityChecker(robot, replace(robot.workcell, clearance_m=0.10)).feasible(q)[0]
    assert not FeasibilityChecker(robot, replace(robot.workcell, clearance_m=0.15)).feasible(q)[0]


def test_collision_agrees_with_coal_distance(robot, checker):
    """Collision found iff some checked pair's distance is <= 0 (coal's computeDistances)."""
    q = np.random.default_rng(3).uniform(-np.pi, np.pi, (300, 6))
    report = checker.check(q)
    geom, gdata = checker.geometry, checker.geometry_data
    data = robot.model.createData()
    distance = np.array(
        [
            (
                pin.computeDistances(robot.model, data, geom, gdata, qk),
                min(r.min_distance for r in gdata.distanceResults),
            )[1]
            for qk in q
        ]
    )
    assert np.array_equal(report.self_collision, distance <= 0)
    assert 20 < report.self_collision.sum() < 100  # both classes present (about 14%)


def test_short_circuit_gives_the_same_verdict(checker):
    q = np.random.default_rng(4).uniform(-np.pi, np.pi, (500, 6))
    assert np.array_equal(checker.feasible(q), checker.check(q).feasible)


def test_line_of_sight_and_incidence(robot):
    q = np.array(UPRIGHT)
    tool = robot.tool_pose(q)
    in_front = tool[:3, 3] + 1.5 * tool[:3, 2]
    behind = tool[:3, 3] - 1.5 * tool[:3, 2]
    front = FeasibilityChecker(robot, tracker_m=in_front).check(q)
    assert front.feasible[0] and not front.sight_blocked[0]
    assert front.incidence_deg[0] == pytest.approx(0.0, abs=1e-6)
    back = FeasibilityChecker(robot, tracker_m=behind).check(q)
    assert back.sight_blocked[0] and back.incidence_deg[0] == pytest.approx(180.0, abs=1e-6)
    side = tool[:3, 3] + 1.5 * (np.cos(0.7) * tool[:3, 2] + np.sin(0.7) * tool[:3, 0])
    angled = FeasibilityChecker(robot, tracker_m=side).check(q)  # 40° off the SMR's axis
    assert angled.incidence_deg[0] == pytest.approx(np.degrees(0.7), abs=1e-6)
    assert not angled.feasible[0]
    assert FeasibilityChecker(robot, tracker_m=side, incidence_deg=45.0).feasible(q)[0]


def test_obstacle_box(robot):
    q = np.array([UPRIGHT])
    tool_m = robot.tool_position(q[0])
    around_tool = Box(tuple(tool_m), (0.1, 0.1, 0.1))
    far = Box((2.0, 2.0, 0.2), (0.5, 0.5, 0.4))
    assert FeasibilityChecker(robot, obstacle=around_tool).check(q).obstacle_collision[0]
    assert FeasibilityChecker(robot, obstacle=far).feasible(q)[0]
    # the box also blocks the line of sight through it
    tracker = tool_m + 1.5 * robot.tool_pose(q[0])[:3, 2]
    between = Box(tuple(tool_m + 0.75 * robot.tool_pose(q[0])[:3, 2]), (0.2, 0.2, 0.2))
    assert FeasibilityChecker(robot, obstacle=between, tracker_m=tracker).check(q).sight_blocked[0]
    with pytest.raises(ConfigError):
        Box((0.0, 0.0, 0.0), (0.1, 0.0, 0.1))


def test_uniform_poses_mostly_infeasible(checker):
    """The issue's figure: about 65% of uniform ±π poses collide or go below the plane.

    2000 draws: the binomial standard error is 0.011, the band ±0.05 about it."""
    q = np.random.default_rng(5).uniform(-np.pi, np.pi, (2000, 6))
    fractions = checker.check(q).fractions()
    assert 0.60 < 1 - fractions["feasible"] < 0.75
    assert 0.10 < fractions["self_collision"] < 0.20


def test_sample_feasible(robot, checker):
    q = sample_feasible(robot, 40, np.random.default_rng(6), checker)
    assert q.shape == (40, 6) and checker.feasible(q).all()
    again = sample_feasible(robot, 40, np.random.default_rng(6), checker)
    assert np.array_equal(q, again)
    hopeless = FeasibilityChecker(robot, replace(robot.workcell, clearance_m=2.0))
    with pytest.raises(ConfigError, match="feasible configurations"):
        sample_feasible(robot, 2, np.random.default_rng(0), hopeless)


def test_batched_joint_frames_match_pinocchio(robot, checker):
    q = np.random.default_rng(7).uniform(-np.pi, np.pi, (20, 6))
    frames = checker.plane.joint_frames(q)
    data = robot.model.createData()
    for k, qk in enumerate(q):
        pin.forwardKinematics(robot.model, data, qk)
        for i in range(6):
            assert np.allclose(frames[k, i], data.oMi[i + 1].homogeneous, atol=1e-12)
