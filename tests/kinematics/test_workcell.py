"""The cell a robot file declares ([workcell]): the plane and the tracker, for any arm.

A UR5 described by its chain (``ur5_chain.toml``, beside this file) gets the typed UR5's
tests, the mounting plane's included; the same chain without ``[workcell]`` gets the
joint limits and self-collision only.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from study.errors import ConfigError, RobotError
from study.kinematics import (
    FeasibilityChecker,
    SerialRobot,
    Workcell,
    load_robot,
    read_workcell,
    sample_feasible,
)

HERE = Path(__file__).parent
ELBOW_DOWN = [0.0, 0.6, -1.2, 0.0, 0.0, 0.0]  # upper arm 34° below the horizontal: too low
UPRIGHT = [0.0, -np.pi / 2, 0.0, -np.pi / 2, 0.0, 0.0]


@pytest.fixture(scope="module")
def ur5():
    return load_robot("ur5")


@pytest.fixture(scope="module")
def chain_ur5():
    return load_robot(HERE / "ur5_chain.toml")


def test_a_ur5_from_its_chain_gets_the_plane_check(ur5, chain_ur5):
    assert isinstance(chain_ur5, SerialRobot) and chain_ur5.workcell == ur5.workcell
    checker = FeasibilityChecker(chain_ur5)
    assert checker.plane is not None and "above the mounting plane" in checker.description
    assert checker.srdf is not None and checker.srdf.name == "ur5.srdf"  # not by its name
    q = np.random.default_rng(11).uniform(-np.pi, np.pi, (300, 6))
    chain, typed = checker.check(q), FeasibilityChecker(ur5).check(q)
    assert 30 < chain.below_plane.sum() < 270  # both classes present: the test can fail
    for field in ("in_limits", "self_collision", "below_plane", "feasible"):
        assert np.array_equal(getattr(chain, field), getattr(typed, field)), field
    assert checker.check(np.array([ELBOW_DOWN, UPRIGHT])).feasible.tolist() == [False, True]


def test_a_robot_file_without_workcell_has_no_plane(tmp_path, chain_ur5):
    text = (HERE / "ur5_chain.toml").read_text(encoding="utf-8")
    bare = tmp_path / "ur5_bare.toml"
    bare.write_text(text.split("\n[workcell]")[0], encoding="utf-8")
    robot = load_robot(bare)
    checker = FeasibilityChecker(robot)
    assert robot.workcell is None and checker.plane is None
    assert "plane" not in checker.description and checker.self_collision
    report = checker.check(np.array([ELBOW_DOWN]))
    assert report.feasible.tolist() == [True] and not report.below_plane.any()
    assert not FeasibilityChecker(chain_ur5).feasible(np.array([ELBOW_DOWN]))[0]


def test_plane_height_and_clearance_move_the_limit(ur5):
    """The lowest vertex of the tool-down pose at A is 10 to 15 cm up: the clearance and
    the plane's height shift the verdict by the same amount."""
    q = np.array([[2.928, -1.254, 2.042, -2.359, -1.571, -1.784]])
    cell = ur5.workcell
    assert FeasibilityChecker(ur5, replace(cell, clearance_m=0.10)).feasible(q)[0]
    assert not FeasibilityChecker(ur5, replace(cell, clearance_m=0.15)).feasible(q)[0]
    raised = replace(cell, plane_height_m=0.05, clearance_m=0.05)
    assert FeasibilityChecker(ur5, raised).feasible(q)[0]
    assert not FeasibilityChecker(ur5, replace(raised, plane_height_m=0.10)).feasible(q)[0]


def test_prismatic_joint_frames_match_pinocchio():
    """The plane test's batched joint frames on the TIAGo (a prismatic torso first)."""
    tiago = load_robot("tiago")
    checker = FeasibilityChecker(tiago, Workcell(plane_height_m=0.0, clearance_m=0.0))
    q = tiago.sample_configurations(10, np.random.default_rng(2))
    frames = checker.plane.joint_frames(q)
    data = tiago.model.createData()
    for k, qk in enumerate(q):
        pin.forwardKinematics(tiago.model, data, qk)
        for i in range(tiago.n_joints):
            assert np.allclose(frames[k, i], data.oMi[i + 1].homogeneous, atol=1e-12)
    assert checker.feasible(sample_feasible(tiago, 5, np.random.default_rng(0), checker)).all()


def test_a_tracker_declared_in_the_workcell_is_tested(ur5):
    cell = replace(ur5.workcell, tracker_position_m=(-2.0, 0.0, 0.5), incidence_deg=60.0)
    checker = FeasibilityChecker(ur5, cell)
    assert checker.incidence_deg == 60.0 and "line of sight" in checker.description
    report = checker.check(np.array([UPRIGHT]))
    assert np.isfinite(report.incidence_deg).all()


def test_a_table_robot_refuses_a_plane():
    wam = load_robot("wam")
    assert FeasibilityChecker(wam).description.endswith("no collision model")
    with pytest.raises(RobotError, match="no collision model .* the mounting plane cannot"):
        FeasibilityChecker(wam, Workcell(plane_height_m=0.0))


@pytest.mark.parametrize(
    ("table", "message"),
    [
        ("x", "key 'workcell' must be a table"),
        ({"plane_hieght_m": 0.0}, "unknown key 'plane_hieght_m'; did you mean 'plane_height_m'"),
        ({"clearance_m": 0.05}, "key 'clearance_m' needs 'plane_height_m'"),
        ({"plane_height_m": 0.0, "clearance_m": -0.1}, "key 'clearance_m': expected a value >= 0"),
        ({"tracker_position_m": [1.0, 2.0]}, "key 'tracker_position_m': expected 3 numbers"),
        ({"incidence_deg": 20.0}, "key 'incidence_deg' needs 'tracker_position_m'"),
    ],
)
def test_bad_workcell_tables(table, message):
    with pytest.raises(ConfigError, match=message):
        read_workcell({"workcell": table}, Path("arm.toml"))


def test_the_tool_points_down_where_the_cell_says_so(ur5, chain_ur5):
    """``robot.approach_down``: the one reading of ``approach`` (plan's targets, compensate)."""
    import copy

    from study.planning import plan_targets

    assert ur5.approach_down and chain_ur5.approach_down  # robots/ur5.toml, its chain file
    assert not load_robot("z1").approach_down  # no [workcell]
    anywhere = copy.copy(ur5)
    anywhere.workcell = replace(ur5.workcell, approach="any")
    assert not anywhere.approach_down
    targets_m, down_q = plan_targets(ur5)  # the cell's A and B, the tool pointing down
    points = np.array(list(targets_m.values()))
    z_axis = ur5.tool_pose(down_q)[:, :3, 2]
    assert np.allclose(ur5.tool_position(down_q), points, atol=1e-6)
    assert np.allclose(z_axis, [0.0, 0.0, -1.0], atol=1e-6)
    _, any_q = plan_targets(anywhere, targets_m)  # the point only, in any orientation
    assert np.allclose(ur5.tool_position(any_q), points, atol=1e-6)
    assert not np.allclose(ur5.tool_pose(any_q)[:, :3, 2], [0.0, 0.0, -1.0], atol=1e-3)
