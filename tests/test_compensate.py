"""Compensation at A and B: with the true model known, the true robot reaches the target."""

import numpy as np
import pytest

from study.compensation import compensate, solve_ik, tool_down_pose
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
    assert np.all(np.abs(q) <= np.pi)


@pytest.mark.parametrize("point", ["A", "B"])
def test_first_order_strategy_reaches_the_target(robot, known_truth, point):
    truth, model, x = known_truth
    pose = tool_down_pose(TARGETS_M[point])
    q = compensate(robot, model, x, pose, "first-order")
    assert np.linalg.norm(truth.tool_position(q) - pose[:3, 3]) < FIRST_ORDER_TOL_M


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
