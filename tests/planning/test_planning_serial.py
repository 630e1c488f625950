"""Planning on serial arms from their URDF: n joints through the design, the order and the files."""

from __future__ import annotations

import numpy as np
import pytest

from study.errors import CompensationError, ConfigError, MeasurementError
from study.kinematics import FeasibilityChecker, load_robot
from study.models import SerialParameterization
from study.planning import (
    SERIAL_TARGET,
    GASettings,
    path_length,
    plan,
    plan_csv,
    plan_targets,
    planning_model,
    reach_point,
    read_plan,
)

FAST = GASettings(population=8, accuracy_generations=3, front_generations=2)


@pytest.fixture(scope="module")
def tiago():
    return load_robot("tiago")


@pytest.fixture(scope="module")
def tiago_plan(tiago):
    return plan(tiago, 15, candidates=300, seed=1, ga=FAST)


def test_plan_has_every_joint(tiago, tiago_plan):
    result = tiago_plan
    assert result.q.shape == (15, 8) and result.n_joints == 8
    assert FeasibilityChecker(tiago).feasible(result.q).all()
    # the path is over all eight joints, the torso's metres included
    assert result.methods["ga"]["path_rad"] == pytest.approx(path_length(result.q, 8))
    assert path_length(result.q, 8) > path_length(result.q, 6)
    m = result.methods
    assert m["ga"]["targets_mm"] <= m["greedy+exchange"]["targets_mm"] < m["random"]["targets_mm"]
    assert "no SRDF" in result.feasibility


def test_plan_csv_reads_back_bit_for_bit(tmp_path, tiago_plan):
    path = tmp_path / "plan.csv"
    path.write_text(plan_csv(tiago_plan.q, tiago_plan.n_joints))
    assert path.read_text().splitlines()[0] == "q1,q2,q3,q4,q5,q6,q7,q8"
    assert np.array_equal(read_plan(path, 8), tiago_plan.q)
    with pytest.raises(MeasurementError, match="line 1: expected the header q1,q2,q3,q4,q5,q6 "):
        read_plan(path)


def test_default_target_is_the_middle_of_the_limits(tiago):
    targets_m, targets_q = plan_targets(tiago)
    middle = (tiago.lower_rad + tiago.upper_rad) / 2
    assert list(targets_m) == [SERIAL_TARGET] and np.array_equal(targets_q, middle[None])
    assert np.allclose(targets_m[SERIAL_TARGET], tiago.tool_position(middle), atol=1e-15)


def test_planning_model_of_a_serial_arm(tiago):
    assert isinstance(planning_model(tiago), SerialParameterization)
    with pytest.raises(ConfigError, match="no D-H table"):
        planning_model(tiago, "dh")


@pytest.mark.parametrize("name", ["z1", "tiago"])
def test_given_targets_are_reached_in_any_orientation(name):
    robot = load_robot(name)
    q = robot.sample_configurations(5, np.random.default_rng(4))
    points = {f"T{i}": tuple(p) for i, p in enumerate(robot.tool_position(q))}
    targets_m, targets_q = plan_targets(robot, points)
    assert targets_m == points and targets_q.shape == (5, robot.n_joints)
    assert np.all((targets_q >= robot.lower_rad) & (targets_q <= robot.upper_rad))
    reached = robot.tool_position(targets_q)
    assert np.abs(reached - np.array(list(points.values()))).max() < 1e-9
    with pytest.raises(CompensationError, match=r"T at \(3000.0, 0.0, 0.0\) mm: unreachable"):
        reach_point(robot, (3.0, 0.0, 0.0), "T")
