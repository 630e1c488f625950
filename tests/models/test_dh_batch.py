"""The D-H member's NumPy Jacobians (``DHChainAt``) against the CasADi graph they replaced."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from study import load_robot
from study.models import BaseParameterization, Parameterization
from study.models._dh_batch import DHChainAt


def _relative(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


@pytest.mark.parametrize("robot_name", ["ur5", "ur10"])
@pytest.mark.parametrize("kind", ["dh", "complete"])
@pytest.mark.parametrize("frame", ["known", "unknown"])
@pytest.mark.parametrize("tool", ["known", "unknown"])
def test_dh_jacobians_are_casadis(robot_name, kind, frame, tool):
    robot = load_robot(robot_name)
    rng = np.random.default_rng(5)
    start = np.eye(4)
    start[:3, 3] = [0.4, -3.2, 0.2]
    start[:3, :3] = pin.exp3(np.array([0.3, -0.2, 1.4]))
    model = Parameterization(robot, kind, start, frame, tool, tool_point_m=[0.01, -0.02, 0.1])
    q = robot.sample_configurations(40, rng)
    x = rng.normal(0.0, 0.02, model.n)  # errors of 2 cm and 20 mrad: far from nominal
    fast_x, fast_q = DHChainAt(model, q).jacobians_with_joints(x)
    graph_x, graph_q = BaseParameterization.jacobians_with_joints(model, q, x)
    assert _relative(fast_x, graph_x) <= 1e-12
    assert _relative(fast_q, graph_q) <= 1e-12
    assert _relative(model.at(q).jacobians(x), model.casadi_at(q).jacobians(x)) <= 1e-12
    again_x, again_q = model.jacobians_with_joints(q, x)
    assert np.array_equal(again_x, fast_x) and np.array_equal(again_q, fast_q)
